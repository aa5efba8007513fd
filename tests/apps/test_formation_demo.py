"""``navlab demo formation``: its JSON contract, and bad input refused with exit 2."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from navlab.apps.formation_demo import run_formation_demo
from tests.conftest import Ran

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_short_rotation_has_every_field_of_the_contract(tmp_path: Path) -> None:
    r = run_formation_demo("rotation", seconds=3.0, seed=0, out=tmp_path).to_json()
    for key in (
        "pattern", "drones", "id_swaps", "baseline_id_swaps", "formation_rms_m",
        "min_separation_m", "collisions", "lost_drones", "latency_ms", "drones_detail",
    ):  # fmt: skip
        assert key in r, key
    assert r["pattern"] == "rotation"
    assert r["drones"] == 3
    assert set(r["latency_ms"]) >= {"capture", "detect", "identify", "estimate", "control"}
    assert [set(d) >= {"hold_rms_xy_m", "id_swaps"} for d in r["drones_detail"]] == [True] * 3
    assert r["id_swaps"] == 0
    assert r["collisions"] == 0
    assert (tmp_path / "formation.png").stat().st_size > 10_000
    assert (tmp_path / "log.csv").exists()


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (("--pattern", "spiral"), "unknown pattern 'spiral'"),
        (("--pattern", "square", "--drones", "5"), "2 or 3 drones"),
        (("--pattern", "grid", "--drones", "60"), "--drones must be within 1..50"),
        (("--pattern", "line", "--drones", "4", "--config", str(EXAMPLES / "formation.yaml")),
         "the arena file has 10 start positions"),
        (("--dropout", "0.9"), "--dropout must be within 0..0.5"),
    ],
)  # fmt: skip
def test_bad_formation_input_exits_2_with_one_message(
    args: tuple[str, ...], says: str, navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    ran = navlab_main("demo", "formation", "--out", str(tmp_path), *args)
    assert ran.code == 2, ran.err
    errors = [line for line in ran.err.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1
    assert says in errors[0]
    assert not (tmp_path / "metrics.json").exists()


def test_a_formation_mission_that_cannot_fit_the_arena_is_refused_by_fly(
    navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    mission = tmp_path / "wide.yaml"
    mission.write_text("kind: formation\npattern: line\nspacing_m: 0.9\n")
    ran = navlab_main(
        "fly", str(EXAMPLES / "formation.yaml"), "--mission", str(mission), "--sim", "--json"
    )
    assert ran.code == 2, ran.err
    assert "outside the arena" in ran.err
    assert json.loads(ran.out or "null") is None


def test_formation_flags_are_refused_for_other_demos(
    navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    ran = navlab_main("demo", "hover", "--pattern", "grid", "--out", str(tmp_path))
    assert ran.code == 2
    assert "--pattern is for `navlab demo formation`" in ran.err
