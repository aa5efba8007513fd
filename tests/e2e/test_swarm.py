"""Many drones in lockstep: the issue's acceptance flights, judged against the truth.

Minutes of simulated flight each, so CI runs them as their own step (``pytest -m
swarm``); the README's test command leaves them out. Every run also replays the paper's
nearest-previous-position identification on the same recorded frames.
"""

from __future__ import annotations

from typing import Any

import pytest

from navlab.apps.formation_demo import run_formation_demo

pytestmark = [pytest.mark.slow, pytest.mark.swarm, pytest.mark.timeout(900)]


def _two_minutes(pattern: str, drones: int, seconds: float) -> dict[str, Any]:
    """Two simulated minutes with one marker detection in ten missing (seeded)."""
    result = run_formation_demo(pattern, drones=drones, seconds=seconds, seed=1, dropout=0.1)
    assert result.log.seconds >= 120.0
    return result.to_json()


def test_rotation_three_drones_two_minutes() -> None:
    """The paper's rotation formation: no swap, ≤ 5 cm from the slots, never closer than 25 cm."""
    r = _two_minutes("rotation", 3, 110.0)
    assert r["id_swaps"] == 0
    assert r["baseline_id_swaps"] > 0  # the paper's method on the same frames (README)
    assert r["formation_rms_m"] <= 0.05
    assert r["min_separation_m"] >= 0.25
    assert r["collisions"] == 0
    assert r["lost_drones"] == []
    assert r["ok"]


def test_crossing_ten_drones_at_one_height_two_minutes() -> None:
    """Ten drones swap sides through the centre line, again and again: no identity swaps."""
    r = _two_minutes("crossing", 10, 94.0)
    assert r["id_swaps"] == 0
    assert r["formation_rms_m"] <= 0.08
    assert r["min_separation_m"] >= 0.25
    assert r["collisions"] == 0
    assert r["ok"]


@pytest.mark.parametrize("pattern", ["circle", "square", "line", "grid", "v"])
def test_every_pattern_keeps_its_separation(pattern: str) -> None:
    r = run_formation_demo(pattern, seconds=12.0, seed=2).to_json()
    assert r["min_separation_m"] is None or r["min_separation_m"] >= 0.25
    assert r["collisions"] == 0
    assert r["id_swaps"] == 0
    assert r["ok"]


def test_fifty_drones_fly_a_transition_and_land() -> None:
    """Fifty drones form a grid, contract and expand, land in sequence; nobody touches.

    One drone at the image corner can be refused at take-off (its estimate on the floor
    falls below the arena's floor bound): the safety check doing its job, allowed here.
    """
    result = run_formation_demo("grid", drones=50, seconds=6.0, seed=3)
    r = result.to_json()
    assert r["plan"]["steps"] >= 2  # formed, then the transition
    assert r["collisions"] == 0
    assert r["min_separation_m"] >= 0.25
    assert r["completed"] >= 48
    assert not any(result.log.armed_end)  # every drone on the ground and disarmed
    assert not any(result.log.crashed)
