"""`navlab demo landing`: a trial lands on the moving robot, rides it, and is judged by truth."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from navlab.apps.landing_demo import run_landing_demo
from navlab.cli import app
from navlab.config import ArenaConfig, RobotConfig, load_arena


@pytest.fixture(scope="module")
def result():  # type: ignore[no-untyped-def]
    return run_landing_demo(trials=1, seed=3, path="figure8")


def test_a_trial_lands_on_the_deck_and_rides_it(result) -> None:  # type: ignore[no-untyped-def]
    out = result.to_json()
    run = out["runs"][0]
    assert run["landed"], run
    assert run["touchdown_err_m"] < 0.05
    assert out["crashes"] == 0
    # disarmed on the deck, carried along: it moved with the robot after touchdown
    assert run["rode_m"] > 0.2
    for key in ("trials", "success_rate", "touchdown_err_mean_m", "touchdown_err_p95_m",
                "time_to_land_s", "aborts", "crashes", "runs"):  # fmt: skip
        assert key in out
    assert {"seed", "speed_m_s", "path", "landed", "touchdown_err_m", "time_s"} <= set(run)


def test_bad_speeds_and_paths_exit_2(tmp_path: Path) -> None:
    runner = CliRunner()
    for args in (
        ["--speed", "3.5"],
        ["--speed-range", "0.3,0.1"],
        ["--speed-range", "fast"],
        ["--path", "spiral"],
        ["--speed", "0.2", "--speed-range", "0.1,0.3"],
    ):
        r = runner.invoke(app, ["demo", "landing", "--trials", "1", "--out", str(tmp_path), *args])
        assert r.exit_code == 2, (args, r.output)


def _write(tmp_path: Path, robot: dict[str, object]) -> Path:
    base = load_arena("examples/landing.yaml").model_dump(mode="json", exclude_none=True)
    base.pop("mission", None)
    base["robot"] = {**base["robot"], **robot}
    path = tmp_path / "arena.json"
    path.write_text(json.dumps(base))
    return path


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        ({"path": {"ellipse_m": [3.5, 3.0]}}, "leaves the camera's view"),
        ({"deck_size_m": [0.08, 0.08]}, "smaller than the drone"),
        ({"speed": {"kind": "constant", "speed_m_s": 3.5}}, "faster than a Pluto can follow"),
        ({"marker": {"outer_m": 0.08, "inner_m": 0.04}}, "diameter ratio"),
    ],
)
def test_an_arena_the_drone_cannot_land_in_is_refused(
    tmp_path: Path,
    robot: dict[str, object],
    message: str,
) -> None:
    path = _write(tmp_path, robot)
    r = CliRunner().invoke(app, ["fly", str(path), "--sim", "--json"])
    assert r.exit_code == 2, r.output
    assert message in r.output


def test_robot_defaults_take_the_drones_ratio() -> None:
    arena = ArenaConfig(robot=RobotConfig())
    marker = arena.robot.marker_for(arena.marker) if arena.robot else None
    assert marker is not None
    assert marker.inner_m / marker.outer_m == pytest.approx(
        arena.marker.inner_m / arena.marker.outer_m
    )


def test_a_landing_mission_needs_a_robot() -> None:
    r = CliRunner().invoke(
        app, ["fly", "examples/sim.yaml", "--mission", "examples/missions/landing.yaml", "--sim"]
    )
    assert r.exit_code == 2, r.output
    assert "needs a robot" in r.output
