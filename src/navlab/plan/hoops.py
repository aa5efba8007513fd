"""A flight through hoops in order: three legs per hoop, each planned by :func:`plan_leg`.

For each hoop, with ``a = approach_m`` and the hoop's axis ``n`` (the way through):

``approach``
    from the previous point (the start, or the last hoop's run-out point) to the entry
    point ``centre - a n``; planned around whatever is in the way.
``through``
    entry to exit point ``centre + a n``, straight along the axis through the opening
    (the world checks this segment is free when it is built).
``away``
    exit to the run-out point ``centre + 2 a n``, straight on along the axis, so the
    drone leaves the hoop square rather than turning inside it (shortened, in eighths
    of ``a``, to the free part of the axis when a wall or obstacle is nearer); for the
    last hoop with ``end_m``, exit to ``end_m`` instead (planned).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.plan.errors import WorldError
from navlab.plan.planner import LegPath, PlannerConfig, plan_leg
from navlab.plan.shapes import HoopGeometry, Vec3
from navlab.plan.world import PlanningWorld

__all__ = ["HoopPlan", "Leg", "LegKind", "LegSpec", "hoop_legs", "opening_offsets_m", "plan_hoops"]

LegKind = Literal["approach", "through", "away"]


@dataclass(frozen=True, slots=True)
class LegSpec:
    """Where one leg of a hoop flight goes (before it is planned).

    Attributes
    ----------
    hoop : int
        The hoop's id.
    leg : {"approach", "through", "away"}
    start_m, goal_m : (3,) floats
        Its ends, m.
    """

    hoop: int
    leg: LegKind
    start_m: Vec3
    goal_m: Vec3

    @property
    def label(self) -> str:
        """The leg's name in messages: ``"hoop 2, approach"``."""
        return f"hoop {self.hoop}, {self.leg}"


@dataclass(frozen=True, slots=True)
class Leg:
    """One planned leg: which hoop, which part of its passage, and the path."""

    hoop: int
    leg: LegKind
    path: LegPath


def _vec3(value: Sequence[float], where: str) -> Vec3:
    p = tuple(float(v) for v in value)
    if len(p) != 3:
        raise WorldError(f"{where} must have 3 values, got {value!r}")
    return (p[0], p[1], p[2])


def hoop_legs(
    world: PlanningWorld,
    start_m: Sequence[float],
    order: Sequence[int],
    *,
    end_m: Sequence[float] | None = None,
) -> tuple[LegSpec, ...]:
    """The legs of a flight from ``start_m`` through the hoops ``order`` (ids), in order.

    Raises
    ------
    WorldError
        If ``order`` is empty or names a hoop the world does not have.
    """
    if not order:
        raise WorldError("order: name at least one hoop")
    legs: list[LegSpec] = []
    here = _vec3(start_m, "start_m")
    end = None if end_m is None else _vec3(end_m, "end_m")
    a = world.approach_m
    for k, hoop_id in enumerate(order):
        hoop = world.hoop(int(hoop_id))
        entry, exit_ = hoop.point_on_axis(-a), hoop.point_on_axis(a)
        last = k == len(order) - 1
        after = end if last and end is not None else _run_out(world, hoop)
        legs.append(LegSpec(hoop.id, "approach", here, entry))
        legs.append(LegSpec(hoop.id, "through", entry, exit_))
        legs.append(LegSpec(hoop.id, "away", exit_, after))
        here = after
    return tuple(legs)


RUN_OUT_SKIN_M = 0.02
"""A run-out point keeps at least this clearance, m: the next leg starts there, and a
start on an obstacle's inflated surface leaves the planner no way out."""


def _run_out(world: PlanningWorld, hoop: HoopGeometry) -> Vec3:
    """The run-out point: ``approach_m`` on past the exit, or as far as the axis is free.

    "Free" also asks :data:`RUN_OUT_SKIN_M` of clearance at the point itself.
    """
    a = world.approach_m
    exit_ = hoop.point_on_axis(a)
    for eighths in range(8, 0, -1):
        p = hoop.point_on_axis(a + a * eighths / 8.0)
        if world.clearance_m(*p) >= RUN_OUT_SKIN_M and world.motion_free(exit_, p):
            return p
    return exit_


def opening_offsets_m(points: ArrayLike, hoop: HoopGeometry) -> list[float]:
    """Distances from the hoop's centre where a polyline crosses the hoop's plane, m.

    Parameters
    ----------
    points : array_like of shape (N, 3)
        The polyline, m.
    hoop : HoopGeometry

    Returns
    -------
    list of float
        One distance per crossing, in order; a pass through the opening is below
        ``inner_radius_m`` (below ``inner_radius_m - drone radius`` for the whole drone).
    """
    pts = np.asarray(points, dtype=np.float64).tolist()
    found: list[float] = []
    for p, q in itertools.pairwise(pts):
        offset = hoop.opening_offset_m(p, q)
        if offset is not None and (not found or offset != found[-1]):
            found.append(offset)
    return found


@dataclass(frozen=True, slots=True, eq=False)
class HoopPlan:
    """A planned flight through hoops.

    Attributes
    ----------
    hoops : tuple of HoopGeometry
        The hoops, in flying order.
    legs : tuple of Leg
        Three per hoop: approach, through, away.
    length_m : float
        Length of the whole path, m.
    plan_time_s : float
        Planning time, summed over the legs, s.
    min_clearance_m : float
        Smallest clearance along the whole path (sampled every 5 mm), m.
    points_m : ndarray of shape (N, 3)
        The whole path, the legs stacked (each junction once), m.
    deterministic : bool
        Every leg was stopped by its count of checks (see :class:`LegPath`).
    """

    hoops: tuple[HoopGeometry, ...]
    legs: tuple[Leg, ...]
    length_m: float
    plan_time_s: float
    min_clearance_m: float
    points_m: NDArray[np.float64]
    deterministic: bool

    def to_json(self) -> dict[str, Any]:
        """``{"hoops": [{id, center_m, normal, radius_m}], "paths": [...], "plan_time_s"}``.

        Each path is ``{hoop, leg, points, length_m, plan_s}``; the field names are a
        contract (the viewer and the missions read them).
        """
        return {
            "hoops": [
                {
                    "id": h.id,
                    "center_m": list(h.centre_m),
                    "normal": list(h.normal),
                    "radius_m": h.inner_radius_m,
                }
                for h in self.hoops
            ],
            "paths": [
                {
                    "hoop": leg.hoop,
                    "leg": leg.leg,
                    "points": np.round(leg.path.points_m, 6).tolist(),
                    "length_m": round(leg.path.length_m, 6),
                    "plan_s": round(leg.path.plan_s, 6),
                }
                for leg in self.legs
            ],
            "plan_time_s": round(self.plan_time_s, 6),
        }


def plan_hoops(
    world: PlanningWorld,
    start_m: Sequence[float],
    order: Sequence[int],
    config: PlannerConfig | None = None,
    *,
    end_m: Sequence[float] | None = None,
) -> HoopPlan:
    """Plan a flight from ``start_m`` through the hoops in ``order``.

    Parameters
    ----------
    world : PlanningWorld
    start_m : (3,) floats
        Where the drone starts, m.
    order : sequence of int
        Hoop ids in flying order.
    config : PlannerConfig, optional
        Used for every leg; leg ``k`` draws from random stream ``k`` of its seed.
    end_m : (3,) floats, optional
        Where to finish; default: the last hoop's run-out point.

    Returns
    -------
    HoopPlan

    Raises
    ------
    UnreachableError
        If a leg has no path within the budget ("hoop 2, approach: no path within 0.3 s").
    WorldError
        If ``order`` names an unknown hoop, or the start or end is not free.
    """
    config = PlannerConfig() if config is None else config
    specs = hoop_legs(world, start_m, order, end_m=end_m)
    legs = []
    for k, spec in enumerate(specs):
        path = plan_leg(world, spec.start_m, spec.goal_m, config, label=spec.label, stream=k)
        legs.append(Leg(spec.hoop, spec.leg, path))
    points = np.concatenate(
        [legs[0].path.points_m] + [leg.path.points_m[1:] for leg in legs[1:]], axis=0
    )
    return HoopPlan(
        hoops=tuple(world.hoop(int(h)) for h in order),
        legs=tuple(legs),
        length_m=sum(leg.path.length_m for leg in legs),
        plan_time_s=sum(leg.path.plan_s for leg in legs),
        min_clearance_m=world.path_clearance_m(points),
        points_m=points,
        deterministic=all(leg.path.deterministic for leg in legs),
    )
