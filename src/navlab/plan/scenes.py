"""Ready-made planning scenes, shared by the tests, ``navlab bench plan`` and users.

>>> scene = three_hoops()
>>> [h.id for h in scene.world.hoops], scene.order
([1, 2, 3], (1, 2, 3))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from navlab.plan.shapes import BoxObstacle, CylinderObstacle, HoopGeometry, Vec3
from navlab.plan.world import PlanningWorld

__all__ = ["HoopScene", "three_hoops"]


@dataclass(frozen=True, slots=True)
class HoopScene:
    """A world, where the drone starts, and the hoops to fly in order.

    Attributes
    ----------
    world : PlanningWorld
    start_m : (3,) floats
        The drone's start, m.
    order : tuple of int
        Hoop ids in flying order.
    end_m : (3,) floats or None
        Where to finish (None: just after the last hoop).
    """

    world: PlanningWorld
    start_m: Vec3
    order: tuple[int, ...]
    end_m: Vec3 | None = None


def three_hoops() -> HoopScene:
    """Three hoops in a 4 × 3 × 2 m arena, with three poles that block every approach.

    The hoops (inner radius 0.25 m, tube 0.03 m, centres near z = 1 m) face +x, +y and
    150° from +x; a drone of radius 0.08 m keeps a 0.04 m margin. Each straight line
    from the start or from a hoop's run-out point to the next hoop's entry is blocked:
    a cylinder before hoop 1, a yawed box before hoop 2, a cylinder before hoop 3.

    Returns
    -------
    HoopScene
        Start (-1.7, 0.3, 1.0) m, order (1, 2, 3), no end point.
    """
    c150, s150 = math.cos(math.radians(150.0)), math.sin(math.radians(150.0))
    hoops = (
        HoopGeometry((-1.0, -0.7, 1.0), (1.0, 0.0, 0.0), 0.25, 0.03, 1),
        HoopGeometry((1.1, 0.0, 1.1), (0.0, 1.0, 0.0), 0.25, 0.03, 2),
        HoopGeometry((-0.4, 0.85, 0.95), (c150, s150, 0.0), 0.25, 0.03, 3),
    )
    obstacles = (
        CylinderObstacle((-1.5, -0.2), 0.15, 0.0, 2.0),
        BoxObstacle((0.4, -0.5, 1.0), (0.3, 0.6, 2.0), 0.3),
        CylinderObstacle((0.5, 0.7), 0.18, 0.0, 2.0),
    )
    world = PlanningWorld(
        (-2.0, -1.5, 0.0),
        (2.0, 1.5, 2.0),
        hoops,
        obstacles,
        drone_radius_m=0.08,
        margin_m=0.04,
        approach_m=0.35,
    )
    return HoopScene(world, (-1.7, 0.3, 1.0), (1, 2, 3))
