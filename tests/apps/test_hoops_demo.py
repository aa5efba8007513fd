"""`navlab demo hoops`: hoops located from tags in the rendered camera, planned, flown, judged."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from navlab.apps.hoops_demo import TAG_INWARD_M, hoops_arena, inward_tag_offset
from navlab.cli import app


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("hoops")
    result = CliRunner().invoke(app, ["demo", "hoops", "--seed", "3", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    payload: dict[str, Any] = json.loads(result.stdout)
    payload["_out"] = str(out)
    return payload


def test_three_hoops_passed_without_collision(demo: dict[str, Any]) -> None:
    assert demo["hoops"] == 3
    assert demo["hoops_passed"] == 3
    assert demo["collisions"] == 0
    assert demo["min_clearance_m"] > 0.0
    assert all(p["passed"] and p["offset_m"] < 0.17 for p in demo["passes"])
    assert demo["ok"]


def test_planned_fast_and_near_the_long_run_length(demo: dict[str, Any]) -> None:
    assert demo["plan_time_s"] <= 1.0  # the paper: up to 180 s for three hoops
    assert demo["path_len_ratio"] <= 1.05
    assert len(demo["legs"]) == 9
    assert demo["path_len_m"] > 0.0
    assert demo["flight_time_s"] > 10.0


def test_hoops_located_from_their_tags(demo: dict[str, Any]) -> None:
    assert demo["survey_frames"] == 30
    assert demo["unseen_tags"] == []
    assert demo["hoop_pose_err_m"] <= 0.01
    assert demo["hoop_pose_err_deg"] <= 2.0


def test_figures_are_written(demo: dict[str, Any]) -> None:
    out = Path(demo["_out"]) / "hoops"
    for name in ("hoops_top.png", "hoops_side.png"):
        assert (out / name).stat().st_size > 10_000
    metrics = json.loads((Path(demo["_out"]) / "metrics.json").read_text())
    assert metrics["hoops"]["hoops_passed"] == 3


def test_each_seed_moves_the_hoops_and_keeps_the_tags_inward() -> None:
    a, b = hoops_arena(3, 0), hoops_arena(3, 1)
    assert a.hoops[0].centre_m != b.hoops[0].centre_m
    for hoop in a.hoops:
        mount = hoop.mount(0)
        assert mount is not None
        tag, _ = mount.tag_pose(hoop.centre_m, hoop.yaw_rad)
        assert tag[2] == pytest.approx(0.0)  # on the floor
        foot = math.hypot(*hoop.centre_m[:2])
        assert math.hypot(tag[0], tag[1]) == pytest.approx(foot - TAG_INWARD_M, abs=1e-3)
    assert inward_tag_offset((0.0, 0.0, 1.0), 0.0) == (TAG_INWARD_M, 0.0, 1.0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["hoops", "--hoops", "9"], "--hoops must be within 1..5"),
        (["hoops", "--planner", "prm"], "--planner must be rrtstar, informed or bitstar"),
        (["hover", "--hoops", "2"], "--hoops is for `navlab demo hoops`"),
    ],
)
def test_bad_input_exits_2(args: list[str], message: str, tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["demo", *args, "--out", str(tmp_path)])
    assert result.exit_code == 2, result.output
    assert message in result.output
