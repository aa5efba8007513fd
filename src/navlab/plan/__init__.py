"""Path planning: a world model of hoops and obstacles, and OMPL's RRT* through hoops.

:class:`PlanningWorld` holds the flyable box, the hoops (:class:`HoopGeometry`) and
obstacles (:class:`BoxObstacle`, :class:`CylinderObstacle`) and checks clearance for a
drone of a given radius plus margin, in plain float maths. :func:`plan_leg` plans one
collision-free leg with OMPL (the optional ``plan`` extra: ``pip install
"navlab[plan]"``), deterministically for a seed; :func:`plan_hoops` plans a flight
through hoops in order (approach, through, away for each). :func:`three_hoops` is the
scene the tests and ``navlab bench plan`` use. Nothing here imports the simulator or
the runtime.
"""

from navlab.plan.errors import MissingExtraError, PlanError, UnreachableError, WorldError
from navlab.plan.hoops import (
    HoopPlan,
    Leg,
    LegKind,
    LegSpec,
    hoop_legs,
    opening_offsets_m,
    plan_hoops,
)
from navlab.plan.planner import LegPath, PlannerConfig, PlannerName, leg_seed, plan_leg
from navlab.plan.scenes import HoopScene, three_hoops
from navlab.plan.shapes import BoxObstacle, CylinderObstacle, HoopGeometry, Obstacle, Vec3
from navlab.plan.world import PlanningWorld

__all__ = [
    "BoxObstacle",
    "CylinderObstacle",
    "HoopGeometry",
    "HoopPlan",
    "HoopScene",
    "Leg",
    "LegKind",
    "LegPath",
    "LegSpec",
    "MissingExtraError",
    "Obstacle",
    "PlanError",
    "PlannerConfig",
    "PlannerName",
    "PlanningWorld",
    "UnreachableError",
    "Vec3",
    "WorldError",
    "hoop_legs",
    "leg_seed",
    "opening_offsets_m",
    "plan_hoops",
    "plan_leg",
    "three_hoops",
]
