"""Identities in the loop: an occluded drone keeps its identity; the paper's method swaps."""

from __future__ import annotations

import numpy as np
import pytest

from navlab.apps.flight_demo import paper_arena
from navlab.missions import MissionSpec
from navlab.runtime.flight import Fault, FlightLog, fly_lockstep
from navlab.runtime.swarm_metrics import id_swaps, replay_nearest


def _fly(identity: str) -> FlightLog:
    arena = paper_arena(2).model_copy(update={"identity": identity})
    starts = [d.start_m for d in arena.drones]
    missions = [MissionSpec.hover((s[0], s[1], 1.0), 9.0) for s in starts]
    # drone 0's marker hidden for 1 s while both hover
    return fly_lockstep(arena, missions, seed=4, faults=(Fault("occlude", 0, 5.0, 1.0),))


@pytest.fixture(scope="module")
def gated() -> FlightLog:
    return _fly("gated")


def test_an_occluded_drone_keeps_its_identity(gated: FlightLog) -> None:
    assert id_swaps(gated.truth_m, gated.observed_m).tolist() == [0, 0]
    recovered = [e for i, e in gated.events if i == 0 and e.kind == "recovered"]
    assert recovered  # held through the occlusion and took its own marker back
    assert not [e for i, e in gated.events if i == 1 and e.kind in ("lost", "separation")]
    assert not any(gated.crashed)


def test_nearest_previous_position_swaps_on_the_same_frames(gated: FlightLog) -> None:
    """Replayed on the frames recorded above: drone 0, served first, takes drone 1's marker."""
    starts = np.array([d.start_m for d in paper_arena(2).drones])
    assigned, _ = replay_nearest(starts, gated.observations)
    assert id_swaps(gated.truth_m, assigned).sum() >= 1


def test_identity_nearest_flies_the_papers_method() -> None:
    """``identity: nearest`` in the arena file: the loop itself uses it, and swaps."""
    log = _fly("nearest")
    assert id_swaps(log.truth_m, log.observed_m).sum() >= 1
