"""Flights through hoops: every hoop passed inside its opening, clear paths, the JSON contract."""

from __future__ import annotations

import json

import numpy as np
import pytest

from navlab.plan import (
    BoxObstacle,
    HoopGeometry,
    PlannerConfig,
    PlanningWorld,
    UnreachableError,
    WorldError,
    hoop_legs,
    opening_offsets_m,
    plan_hoops,
    three_hoops,
)

pytest.importorskip("ompl")

FAST = PlannerConfig(max_checks=2000)


def test_three_hoops_scene_is_planned() -> None:
    """Nine legs, >= 50 points each, clear, each through leg inside its opening."""
    scene = three_hoops()
    world = scene.world
    plan = plan_hoops(world, scene.start_m, scene.order, FAST)
    assert [(leg.hoop, leg.leg) for leg in plan.legs] == [
        (h, kind) for h in (1, 2, 3) for kind in ("approach", "through", "away")
    ]
    for leg in plan.legs:
        assert leg.path.points_m.shape[0] >= 50
        assert leg.path.exact
    assert {leg.path.method for leg in plan.legs if leg.leg == "approach"} == {"rrtstar"}
    assert {leg.path.method for leg in plan.legs if leg.leg != "approach"} == {"direct"}
    assert plan.min_clearance_m >= 0.0
    assert world.path_clearance_m(plan.points_m, step_m=0.002) >= 0.0
    assert plan.points_m.shape[0] == sum(len(leg.path.points_m) for leg in plan.legs) - 8
    np.testing.assert_array_equal(plan.points_m[0], scene.start_m)
    assert plan.length_m == pytest.approx(sum(leg.path.length_m for leg in plan.legs))
    assert plan.plan_time_s == pytest.approx(sum(leg.path.plan_s for leg in plan.legs))
    assert plan.deterministic
    for leg in plan.legs:
        if leg.leg == "through":
            hoop = world.hoop(leg.hoop)
            offsets = opening_offsets_m(leg.path.points_m, hoop)
            assert len(offsets) == 1
            assert offsets[0] < hoop.inner_radius_m - world.drone_radius_m


def test_plan_json_contract() -> None:
    """to_json has exactly the contract's fields, and survives json.dumps."""
    scene = three_hoops()
    data = plan_hoops(scene.world, scene.start_m, scene.order, FAST).to_json()
    assert set(data) == {"hoops", "paths", "plan_time_s"}
    assert [h["id"] for h in data["hoops"]] == [1, 2, 3]
    assert set(data["hoops"][0]) == {"id", "center_m", "normal", "radius_m"}
    assert data["hoops"][0]["radius_m"] == 0.25
    assert len(data["paths"]) == 9
    assert set(data["paths"][0]) == {"hoop", "leg", "points", "length_m", "plan_s"}
    assert data["paths"][1]["leg"] == "through"
    assert len(data["paths"][0]["points"]) >= 50
    assert len(data["paths"][0]["points"][0]) == 3
    json.dumps(data)


def test_end_point_and_legs() -> None:
    """With end_m the last away leg goes there; otherwise to the run-out point on the axis."""
    scene = three_hoops()
    legs = hoop_legs(scene.world, scene.start_m, (2,))
    hoop = scene.world.hoop(2)
    assert legs[1].start_m == hoop.point_on_axis(-0.35)
    assert legs[2].goal_m == pytest.approx(hoop.point_on_axis(0.7))
    end = (1.5, -1.0, 0.5)
    plan = plan_hoops(scene.world, scene.start_m, (2,), FAST, end_m=end)
    np.testing.assert_array_equal(plan.points_m[-1], end)
    with pytest.raises(WorldError, match="order: no hoop 9"):
        hoop_legs(scene.world, scene.start_m, (1, 9))


def test_run_out_is_shortened_before_a_wall() -> None:
    """A hoop 0.6 m from a wall runs out only as far as the axis is free."""
    hoop = HoopGeometry((0.0, 0.9, 1.0), (0.0, 1.0, 0.0), 0.25, 0.03, 1)
    world = PlanningWorld((-2.0, -1.5, 0.0), (2.0, 1.5, 2.0), hoops=(hoop,))
    away = hoop_legs(world, (0.0, -1.0, 1.0), (1,))[2]
    assert away.start_m[1] == pytest.approx(1.25)
    assert 1.25 <= away.goal_m[1] <= 1.38


def test_unreachable_hoop_names_the_leg() -> None:
    """A hoop behind a wall from floor to ceiling: the approach leg is named in the error."""
    hoop = HoopGeometry((0.0, 0.6, 1.0), (0.0, 1.0, 0.0), 0.25, 0.03, 2)
    wall = BoxObstacle((0.0, 0.0, 1.0), (4.5, 0.1, 2.5))
    world = PlanningWorld((-2.0, -1.5, 0.0), (2.0, 1.5, 2.0), hoops=(hoop,), obstacles=(wall,))
    with pytest.raises(UnreachableError, match=r"hoop 2, approach: no path within 0\.1 s"):
        plan_hoops(world, (0.0, -1.0, 1.0), (2,), PlannerConfig(budget_s=0.1))
