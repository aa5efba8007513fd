"""The course as the camera sees it: the survey of the tags, the planning world, the judge."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from typer.testing import CliRunner

from navlab.apps.course import course_world, judge_flight, sim_survey_frames, survey_course
from navlab.cli import app
from navlab.config import load_arena
from navlab.plan import BoxObstacle, CylinderObstacle

FloatArray = NDArray[np.float64]
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def arena():  # type: ignore[no-untyped-def]
    return load_arena(EXAMPLES / "hoops.yaml")


def test_the_survey_locates_every_tagged_object_from_rendered_frames(arena) -> None:  # type: ignore[no-untyped-def]
    camera = arena.camera_models()[0]
    survey = survey_course(arena, sim_survey_frames(arena, 8, seed=4), camera)
    assert survey.frames == 8
    assert survey.unseen == ()
    assert sorted(survey.located) == [1, 2, 3, 10, 11]
    assert all(found.frames == 8 for found in survey.located.values())
    dist, ang = survey.hoop_errors(arena.hoops)
    assert max(dist) < 0.01
    assert max(ang) < 2.0
    for got, want in zip(survey.obstacles, arena.obstacles, strict=True):
        assert math.dist(got.centre_m, want.centre_m) < 0.01


def test_the_planning_world_holds_the_course(arena) -> None:  # type: ignore[no-untyped-def]
    solid = course_world(arena, judge=True)
    assert len(solid.hoops) == 3
    kinds = [type(o) for o in solid.obstacles]
    assert kinds == [CylinderObstacle, BoxObstacle]  # floor tags are no obstacles
    assert solid.margin_m == arena.plan.margin_m
    assert not solid.is_free(0.1, -0.45, 1.0)  # inside the pole
    # the pole's top (1.7 m) hides a cone below it that leans away from the camera
    camera = arena.camera_models()[0].position_m
    k = (camera[2] - 1.0) / (camera[2] - 1.7)
    hidden = (camera[0] + (0.1 - camera[0]) * k, camera[1] + (-0.45 - camera[1]) * k, 1.0)
    assert solid.is_free(*hidden)
    world = course_world(arena)
    assert len(world.obstacles) > len(solid.obstacles)
    assert not world.is_free(*hidden)
    blind = arena.model_copy(update={"plan": arena.plan.model_copy(update={"keep_visible": False})})
    assert course_world(blind).is_free(*hidden)


def _line(a: tuple[float, ...], b: tuple[float, ...], n: int = 400) -> FloatArray:
    return np.linspace(np.array(a, dtype=np.float64), np.array(b, dtype=np.float64), n)


def test_the_judge_passes_a_centred_crossing_and_counts_a_collision(arena) -> None:  # type: ignore[no-untyped-def]
    hoop = arena.hoops[0]  # at (-0.70, -0.55, 1.00), crossed along +x
    x, y, z = hoop.centre_m
    through = _line((x - 0.5, y + 0.05, z), (x + 0.5, y + 0.05, z))
    beside = _line((x - 0.5, y + 0.6, z), (x + 0.5, y + 0.6, z))
    into_pole = _line((-0.3, -0.45, 1.0), (0.5, -0.45, 1.0))
    path = np.vstack((through, beside, into_pole))
    t: FloatArray = np.arange(len(path), dtype=np.float64) * 0.01
    j = judge_flight(arena, t, path, airborne=np.ones(len(path), dtype=bool))
    assert j.passes[0].passed
    assert j.passes[0].offset_m == pytest.approx(0.05, abs=1e-3)
    assert j.hoops_passed == 1
    assert not j.passes[1].passed
    assert j.collisions == 1
    assert j.min_clearance_m < -0.1
    rim = _line((x - 0.5, y + 0.2, z), (x + 0.5, y + 0.2, z))  # inside the frame, not the opening
    k = judge_flight(arena, t[: len(rim)], rim, airborne=np.ones(len(rim), dtype=bool))
    assert not k.passes[0].passed
    assert k.passes[0].offset_m == pytest.approx(0.2, abs=1e-3)


def test_navlab_plan_prints_the_legs_and_draws_them(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["plan", str(EXAMPLES / "hoops.yaml"), "--seed", "3", "--out", str(tmp_path), "--json"]
    )
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    assert [h["id"] for h in out["hoops"]] == [0, 1, 2]
    assert {"id", "center_m", "normal", "radius_m"} <= set(out["hoops"][0])
    legs = [(p["hoop"], p["leg"]) for p in out["paths"]]
    assert legs == [(k, leg) for k in range(3) for leg in ("approach", "through", "away")]
    assert all(len(p["points"]) >= 50 for p in out["paths"])
    assert {"hoop", "leg", "points", "length_m", "plan_s"} <= set(out["paths"][0])
    assert out["plan_time_s"] <= 1.0
    assert (tmp_path / "plan_top.png").stat().st_size > 10_000
    assert (tmp_path / "plan_side.png").stat().st_size > 10_000
    again = CliRunner().invoke(
        app, ["plan", str(EXAMPLES / "hoops.yaml"), "--seed", "3", "--out", str(tmp_path), "--json"]
    )
    points = [p["points"] for p in json.loads(again.stdout)["paths"]]
    assert points == [p["points"] for p in out["paths"]]  # deterministic for a seed


def test_navlab_plan_bad_input(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    runner = CliRunner()
    bad = runner.invoke(app, ["plan", str(EXAMPLES / "hoops.yaml"), "--planner", "astar"])
    assert bad.exit_code == 2
    assert "--planner must be rrtstar, informed or bitstar" in bad.output
    none = runner.invoke(app, ["plan", str(EXAMPLES / "sim.yaml")])
    assert none.exit_code == 2
    assert "no hoops" in none.output
    monkeypatch.setitem(sys.modules, "ompl", None)  # import ompl now fails
    gone = runner.invoke(app, ["plan", str(EXAMPLES / "hoops.yaml"), "--out", str(tmp_path)])
    assert gone.exit_code == 2, gone.output
    assert 'pip install "navlab[plan]"' in gone.output


def test_an_unreachable_leg_exits_1_naming_it(tmp_path: Path) -> None:
    walled = {
        "drones": [{"start_m": [-1.3, 0.5, 0.0]}],
        "hoops": [
            {"centre_m": [-0.8, 0.0, 1.0], "tag": {"id": 1}},
            {"centre_m": [0.8, 0.0, 1.0], "tag": {"id": 2}},
        ],
        "obstacles": [  # a wall across the arena, up to the ceiling
            {"shape": "box", "centre_m": [0.0, 0.0], "size_m": [0.2, 4.0], "height_m": 2.0}
        ],
        "plan": {"keep_visible": False},  # the wall's blind spot would cover the hoops too
    }
    arena = tmp_path / "walled.yaml"
    arena.write_text(json.dumps(walled))
    result = CliRunner().invoke(app, ["plan", str(arena), "--budget", "0.05", "--json"])
    assert result.exit_code == 1, result.output
    assert "hoop 1, approach" in result.output
