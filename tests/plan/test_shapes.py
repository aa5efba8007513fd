"""Signed distances of the shapes and of the world's checker, against hand-computed values."""

from __future__ import annotations

import math
import random

import pytest

from navlab.plan import BoxObstacle, CylinderObstacle, HoopGeometry, PlanningWorld, WorldError

HOOP = HoopGeometry((0.0, 0.0, 1.0), (2.0, 0.0, 0.0), 0.25, 0.03, 7)  # R 0.265, r 0.015


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((0.0, 0.0, 1.0), 0.25),  # centre of the opening: the inner radius
        ((0.3, 0.0, 1.0), math.sqrt(0.265**2 + 0.3**2) - 0.015),  # on the axis
        ((0.0, 0.265, 1.0), -0.015),  # on the tube's centre circle: deepest inside
        ((0.0, 0.0, 1.5), 0.5 - 0.28),  # in the plane, beyond the outer edge
        ((0.1, -0.265, 1.0), 0.1 - 0.015),  # beside the tube, along the axis
    ],
)
def test_torus_distance(point: tuple[float, float, float], expected: float) -> None:
    """The torus distance matches the hand-computed value (the normal is normalised)."""
    assert HOOP.normal == (1.0, 0.0, 0.0)
    assert HOOP.distance_m(*point) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("box", "point", "expected"),
    [
        (BoxObstacle((0, 0, 0.5), (0.4, 0.2, 1.0), 0.0), (0.3, 0.0, 0.5), 0.1),
        (BoxObstacle((0, 0, 0.5), (0.4, 0.2, 1.0), math.pi / 2), (0.3, 0.0, 0.5), 0.2),
        (
            BoxObstacle((0, 0, 0.5), (0.4, 0.2, 1.0), math.pi / 2),
            (0.3, 0.5, 0.5),
            math.hypot(0.2, 0.3),
        ),
        (BoxObstacle((0, 0, 0.5), (0.4, 0.2, 1.0), 0.0), (0.0, 0.0, 0.5), -0.1),
        (BoxObstacle((0, 0, 0.5), (0.4, 0.2, 1.0), 0.0), (0.0, 0.0, 1.25), 0.25),
        (
            BoxObstacle((1, 1, 0.5), (0.4, 0.2, 1.0), math.radians(30)),
            (1 + 0.5 * math.cos(math.radians(30)), 1 + 0.5 * math.sin(math.radians(30)), 0.5),
            0.3,  # along the box's own x axis
        ),
    ],
)
def test_box_distance(box: BoxObstacle, point: tuple[float, float, float], expected: float) -> None:
    """The yawed box's distance matches the hand-computed value."""
    assert box.distance_m(*point) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((1.5, 1.0, 0.7), 0.3),  # beside it
        ((1.0, 1.0, 2.0), 0.5),  # above its top
        ((1.5, 1.0, 2.0), math.hypot(0.3, 0.5)),  # beyond the rim
        ((1.0, 1.0, 0.1), -0.1),  # inside, nearest the bottom
    ],
)
def test_cylinder_distance(point: tuple[float, float, float], expected: float) -> None:
    """The vertical cylinder's distance matches the hand-computed value."""
    cylinder = CylinderObstacle((1.0, 1.0), 0.2, 0.0, 1.5)
    assert cylinder.distance_m(*point) == pytest.approx(expected, abs=1e-12)


def test_bounds_clearance() -> None:
    """With nothing inside, clearance is the distance to the nearest face less radius + margin."""
    world = PlanningWorld((-2.0, -1.5, 0.0), (2.0, 1.5, 2.0))
    assert world.inflate_m == pytest.approx(0.12)
    assert world.clearance_m(0.0, 0.0, 0.5) == pytest.approx(0.38)
    assert world.clearance_m(1.9, 0.0, 1.0) == pytest.approx(-0.02)
    assert world.is_free(0.0, 0.0, 0.5)
    assert not world.is_free(1.9, 0.0, 1.0)
    assert not world.is_free(0.0, 0.0, 0.1)  # the floor


def test_checker_matches_the_shapes() -> None:
    """The inlined checker equals the minimum of the shapes' distances, and is_free agrees."""
    world = PlanningWorld(
        (-2.0, -1.5, 0.0),
        (2.0, 1.5, 2.0),
        hoops=(HOOP, HoopGeometry((-1.0, 0.5, 1.0), (1.0, 1.0, 0.0), 0.25, 0.03, 2)),
        obstacles=(
            BoxObstacle((0.0, -0.8, 0.8), (0.4, 0.3, 1.6), 0.4),
            CylinderObstacle((0.8, -0.8), 0.15, 0.0, 1.8),
        ),
    )
    shapes = [*world.hoops, *world.obstacles]
    rng = random.Random(1)
    for _ in range(5000):
        p = (rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(0, 2))
        walls = min(p[0] + 2, 2 - p[0], p[1] + 1.5, 1.5 - p[1], p[2], 2 - p[2])
        expected = min([walls] + [s.distance_m(*p) for s in shapes]) - world.inflate_m
        assert world.clearance_m(*p) == pytest.approx(expected, abs=1e-12)
        assert world.is_free(*p) == (expected >= 0.0)


def test_shape_validation() -> None:
    """Bad shapes are refused with the field named."""
    with pytest.raises(WorldError, match="hoop 3: normal must be a nonzero"):
        HoopGeometry((0, 0, 1), (0, 0, 0), 0.25, 0.03, 3)
    with pytest.raises(WorldError, match="hoop 0: tube_m must be > 0"):
        HoopGeometry((0, 0, 1), (1, 0, 0), 0.25, 0.0)
    with pytest.raises(WorldError, match="box: size_m must be > 0"):
        BoxObstacle((0, 0, 0), (0.1, 0.0, 1.0))
    with pytest.raises(WorldError, match=r"cylinder: z_min_m 1\.0 must be below z_max_m 0\.5"):
        CylinderObstacle((0, 0), 0.1, 1.0, 0.5)
    with pytest.raises(ValueError, match="centre_m must be 3"):
        BoxObstacle((0, 0), (1, 1, 1))  # type: ignore[arg-type]
