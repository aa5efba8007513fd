"""The planning benchmark runs end to end on a tiny budget (no timing targets here)."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import pytest

from navlab.bench.plan import run_plan_bench
from navlab.plan import three_hoops

pytest.importorskip("ompl")


def test_plan_bench_runs() -> None:
    """One seed, short reference runs: every planner has figures, the JSON has its fields."""
    scene = three_hoops()
    result = run_plan_bench(
        scene.world, scene.start_m, scene.order, seeds=(0,), long_budget_s=0.2, ladder=(500, 2000)
    )
    data = result.to_json()
    assert set(data) == {"legs", "reference_m", "planners", "scene", "seeds", "long_budget_s"}
    assert data["legs"] == ["hoop 1, approach", "hoop 2, approach", "hoop 3, approach"]
    assert set(data["planners"]) == {"rrtstar", "informed", "bitstar"}
    for figures in data["planners"].values():
        assert figures["first_solution_s"] > 0.0
        assert figures["length_m"] >= 0.95 * sum(data["reference_m"])
        assert figures["legs_run"] == 3
    assert data["scene"]["through_inside"] is True
    assert data["scene"]["min_clearance_m"] >= 0.0
    assert data["scene"]["length_ratio"]["max"] >= 0.95


def test_navlab_bench_plan_json(navlab_main: Callable[..., Any]) -> None:
    """`navlab bench plan --json` prints one JSON object with the planners and the scene."""
    ran = navlab_main("bench", "plan", "--json", "--seeds", "1", "--long-budget", "0.1")
    assert ran.code == 0, ran.err
    data = json.loads(ran.out)
    assert set(data["planners"]) == {"rrtstar", "informed", "bitstar"}
    assert data["scene"]["through_inside"] is True
