"""Planning one leg with OMPL: around an obstacle, deterministic for a seed, clear failures."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from navlab.errors import InputError
from navlab.plan import (
    BoxObstacle,
    CylinderObstacle,
    MissingExtraError,
    PlannerConfig,
    PlanningWorld,
    UnreachableError,
    WorldError,
    plan_leg,
)

pytest.importorskip("ompl")

LO, HI = (-2.0, -1.5, 0.0), (2.0, 1.5, 2.0)
POLE = PlanningWorld(LO, HI, obstacles=(CylinderObstacle((0.0, 0.0), 0.2, 0.0, 2.0),))
START, GOAL = (-1.0, 0.0, 1.0), (1.0, 0.0, 1.0)
# Shortest way around the pole inflated to R = 0.32 m: two tangents and an arc.
R = 0.32
SHORTEST = 2 * math.sqrt(1 - R * R) + R * (math.pi - 2 * math.acos(R))
FAST = PlannerConfig(max_checks=1500)


@pytest.mark.parametrize("planner", ["rrtstar", "informed", "bitstar"])
def test_leg_around_a_pole(planner: str) -> None:
    """Each planner goes around the pole: exact, clear, >= 50 points, near the shortest path."""
    leg = plan_leg(POLE, START, GOAL, PlannerConfig(planner=planner, max_checks=1500))  # type: ignore[arg-type]
    assert leg.exact
    assert leg.method == planner
    assert leg.points_m.shape[0] >= 50
    assert leg.points_m.shape[1] == 3
    np.testing.assert_array_equal(leg.points_m[0], START)
    np.testing.assert_array_equal(leg.points_m[-1], GOAL)
    assert POLE.path_clearance_m(leg.points_m, step_m=0.002) >= 0.0
    assert SHORTEST - 1e-6 <= leg.length_m <= 1.02 * SHORTEST
    assert leg.length_m == pytest.approx(
        np.linalg.norm(np.diff(leg.points_m, axis=0), axis=1).sum()
    )


def test_free_straight_leg_is_returned_directly() -> None:
    """A free straight segment is the shortest path: returned unplanned, 50 points."""
    leg = plan_leg(POLE, (-1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    assert leg.method == "direct"
    assert leg.deterministic
    assert leg.points_m.shape == (50, 3)
    assert leg.length_m == pytest.approx(2.0)


def test_same_seed_same_path() -> None:
    """The same seed gives bit-identical points, call after call, after other seeds."""
    first = plan_leg(POLE, START, GOAL, FAST).points_m
    plan_leg(POLE, START, GOAL, PlannerConfig(seed=5, max_checks=1500))
    again = plan_leg(POLE, START, GOAL, FAST)
    assert again.deterministic
    np.testing.assert_array_equal(first, again.points_m)
    others = [plan_leg(POLE, START, GOAL, PlannerConfig(seed=s, max_checks=1500)) for s in (1, 2)]
    assert any(not np.array_equal(first, o.points_m) for o in others)
    stream = plan_leg(POLE, START, GOAL, FAST, stream=1).points_m
    assert not np.array_equal(first, stream)


def test_same_seed_same_path_in_another_process() -> None:
    """A fresh interpreter plans the same points for the same seed."""
    here = plan_leg(POLE, START, GOAL, FAST).points_m
    code = (
        "import sys; from tests.plan.test_planner import POLE, START, GOAL, FAST; "
        "from navlab.plan import plan_leg; "
        "sys.stdout.write(plan_leg(POLE, START, GOAL, FAST).points_m.tobytes().hex())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    ).stdout
    assert bytes.fromhex(out) == here.tobytes()


def test_time_cap_is_reported() -> None:
    """A search cut by the clock instead of the count says it is not deterministic."""
    leg = plan_leg(POLE, START, GOAL, PlannerConfig(budget_s=0.05, max_checks=10**9))
    assert leg.exact
    assert not leg.deterministic


def test_unreachable_goal() -> None:
    """A goal behind a wall from floor to ceiling: UnreachableError naming the leg."""
    wall = BoxObstacle((0.0, 0.0, 1.0), (4.5, 0.1, 2.5))
    world = PlanningWorld(LO, HI, obstacles=(wall,))
    with pytest.raises(UnreachableError, match=r"hoop 2, approach: no path within 0\.1 s"):
        plan_leg(
            world, (0, -1, 1), (0, 1, 1), PlannerConfig(budget_s=0.1), label="hoop 2, approach"
        )


def test_start_or_goal_not_free() -> None:
    """An end inside an obstacle is bad input, named."""
    with pytest.raises(WorldError, match=r"leg: goal \(0.00, 0.00, 1.00\) is not free"):
        plan_leg(POLE, START, (0.0, 0.0, 1.0))


def test_missing_ompl(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without OMPL, a leg that needs planning names the extra to install."""
    monkeypatch.setitem(sys.modules, "ompl", None)
    with pytest.raises(MissingExtraError, match='pip install "navlab\\[plan\\]"') as err:
        plan_leg(POLE, START, GOAL, FAST)
    assert isinstance(err.value, InputError)
    assert plan_leg(POLE, (-1.0, 1.0, 1.0), (1.0, 1.0, 1.0)).method == "direct"


def test_config_validation() -> None:
    """Bad planner settings are refused by name."""
    with pytest.raises(WorldError, match="points_per_leg must be >= 50"):
        PlannerConfig(points_per_leg=49)
    with pytest.raises(WorldError, match="planner must be one of"):
        PlannerConfig(planner="prm")  # type: ignore[arg-type]
    with pytest.raises(WorldError, match="budget_s must be > 0"):
        PlannerConfig(budget_s=0.0)
