"""The planning world: validation messages, segment checks that miss nothing, path clearance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.errors import InputError
from navlab.plan import BoxObstacle, CylinderObstacle, HoopGeometry, PlanningWorld, WorldError

LO, HI = (-2.0, -1.5, 0.0), (2.0, 1.5, 2.0)
HOOP = HoopGeometry((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), 0.25, 0.03, 1)  # tube circle R 0.265


def test_hoop_too_small_for_the_drone() -> None:
    """An opening not larger than radius + margin is refused, naming the hoop."""
    small = HoopGeometry((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), 0.10, 0.03, 2)
    message = "hoop 2: inner radius 0.10 m is not larger than the drone's radius plus margin 0.12 m"
    with pytest.raises(WorldError, match=message) as err:
        PlanningWorld(LO, HI, hoops=(small,))
    assert isinstance(err.value, ValueError)
    assert isinstance(err.value, InputError)


def test_hoop_outside_the_bounds() -> None:
    """A hoop whose entry point lies outside the bounds (less radius + margin) is refused."""
    near_wall = HoopGeometry((-1.7, 0.0, 1.0), (1.0, 0.0, 0.0), 0.25, 0.03, 4)
    with pytest.raises(WorldError, match=r"hoop 4: entry point \(-2.05, 0.00, 1.00\) is outside"):
        PlanningWorld(LO, HI, hoops=(near_wall,))
    low = HoopGeometry((0.0, 0.0, 0.05), (1.0, 0.0, 0.0), 0.25, 0.03, 5)
    with pytest.raises(WorldError, match=r"hoop 5: centre .* is outside"):
        PlanningWorld(LO, HI, hoops=(low,))


def test_other_validation() -> None:
    """Inverted bounds, duplicate ids and a blocked way through are refused by name."""
    with pytest.raises(WorldError, match=r"bounds_min_m .* must be below bounds_max_m"):
        PlanningWorld((0.0, 0.0, 2.0), (1.0, 1.0, 1.0))
    with pytest.raises(WorldError, match="hoops: two hoops have id 1"):
        PlanningWorld(LO, HI, hoops=(HOOP, HOOP))
    pole = CylinderObstacle((0.3, 0.0), 0.05, 0.0, 2.0)
    with pytest.raises(WorldError, match=r"hoop 1: the way through .* is blocked"):
        PlanningWorld(LO, HI, hoops=(HOOP,), obstacles=(pole,))
    with pytest.raises(WorldError, match="margin_m must be >= 0"):
        PlanningWorld(LO, HI, margin_m=-0.1)
    with pytest.raises(WorldError, match="order: no hoop 9 \\(hoops: 1\\)"):
        PlanningWorld(LO, HI, hoops=(HOOP,)).hoop(9)


def test_motion_catches_a_graze_between_samples() -> None:
    """A segment dipping 1 mm into the tube's inflated shell for 4 cm is blocked.

    Samples every 4 cm from the ends (x = ±0.02, ±0.06, ...) are all free, so a fixed-step check
    misses it; sphere tracing does not. A segment 3 mm clear of the shell is free.
    """
    world = PlanningWorld(LO, HI, hoops=(HOOP,))
    y = 0.265 + 0.134  # 0.134 m from the tube's centre circle: clearance -1 mm at x = 0
    assert world.clearance_m(0.0, y, 1.0) == pytest.approx(-0.001)
    samples = np.arange(-0.3, 0.3 + 1e-9, 0.04)  # -0.3, ..., -0.02, 0.02, ..., 0.3
    assert all(world.is_free(x, y, 1.0) for x in samples)
    assert not world.motion_free((-0.3, y, 1.0), (0.3, y, 1.0))
    clear = 0.265 + 0.138  # clearance +3 mm > min_step_m 2 mm
    assert world.motion_free((-0.3, clear, 1.0), (0.3, clear, 1.0))
    assert world.path_clearance_m([(-0.3, clear, 1.0), (0.3, clear, 1.0)]) == pytest.approx(
        0.003, abs=1e-4
    )


def test_motion_through_the_opening_and_into_obstacles() -> None:
    """Along the axis through the hoop is free; through a box or the floor is not."""
    box = BoxObstacle((1.0, 0.5, 1.0), (0.2, 0.2, 0.2), 0.3)
    world = PlanningWorld(LO, HI, hoops=(HOOP,), obstacles=(box,))
    assert world.motion_free((-0.5, 0.0, 1.0), (0.5, 0.0, 1.0))
    assert not world.motion_free((0.5, 0.5, 1.0), (1.5, 0.5, 1.0))
    assert not world.motion_free((1.0, -1.0, 1.0), (1.0, -1.0, 0.05))
    assert world.motion_free((1.0, -1.0, 1.0), (1.0, -1.0, 1.0))


def test_path_clearance_of_a_polyline() -> None:
    """The minimum over a polyline around a pole is the hand-computed closest approach."""
    pole = CylinderObstacle((0.0, 0.0), 0.2, 0.0, 2.0)
    world = PlanningWorld(LO, HI, obstacles=(pole,))
    path = [(-1.0, 0.5, 1.0), (1.0, 0.5, 1.0)]  # passes 0.5 m from the axis
    assert world.path_clearance_m(path, step_m=0.001) == pytest.approx(0.5 - 0.2 - 0.12, abs=1e-6)
    with pytest.raises(WorldError, match="shape"):
        world.path_clearance_m(np.zeros((3, 2)))
    assert math.isfinite(world.path_clearance_m([(0.0, 1.0, 1.0)]))
