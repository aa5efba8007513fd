"""The taut-string pass: never longer, still free, near the shortest path around a pole."""

from __future__ import annotations

import itertools
import math

from navlab.plan import CylinderObstacle, PlanningWorld
from navlab.plan.tighten import Point, shortcut, tighten

WORLD = PlanningWorld(
    (-2.0, -1.5, 0.0), (2.0, 1.5, 2.0), obstacles=(CylinderObstacle((0.0, 0.0), 0.2, 0.0, 2.0),)
)
R = 0.32  # the pole inflated by radius + margin
SHORTEST = 2 * math.sqrt(1 - R * R) + R * (math.pi - 2 * math.acos(R))


def _free(a: Point, b: Point) -> bool:
    return WORLD.motion_free(a, b)


def _length(path: list[Point]) -> float:
    return sum(math.dist(a, b) for a, b in itertools.pairwise(path))


def test_detour_is_pulled_tight() -> None:
    """A wide, climbing detour around the pole comes within 2 % of the shortest path."""
    detour: list[Point] = [(-1.0, 0.0, 1.0), (-0.6, 0.8, 1.3), (0.6, 0.8, 1.2), (1.0, 0.0, 1.0)]
    assert all(_free(a, b) for a, b in itertools.pairwise(detour))
    path = tighten(detour, _free, WORLD.clearance_m, skin=2 * WORLD.min_step_m)
    assert path[0] == detour[0]
    assert path[-1] == detour[-1]
    assert all(_free(a, b) for a, b in itertools.pairwise(path))
    assert SHORTEST <= _length(path) <= 1.02 * SHORTEST < _length(detour)


def test_shortcut_drops_needless_vertices() -> None:
    """Collinear free vertices collapse to the two ends; a blocked chord keeps its corner."""
    line: list[Point] = [(-1.0, 1.0, 1.0), (0.0, 1.0, 1.0), (1.0, 1.0, 1.0)]
    assert shortcut(line, _free) == [line[0], line[-1]]
    corner: list[Point] = [(-1.0, 0.0, 1.0), (0.0, 0.6, 1.0), (1.0, 0.0, 1.0)]
    assert shortcut(corner, _free) == corner
