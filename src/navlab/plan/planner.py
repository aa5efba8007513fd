"""One leg of a flight: a collision-free path between two points, from OMPL's RRT* family.

:func:`plan_leg` first tries the straight segment: when it is free it *is* the shortest
path, and it is returned as is (``method="direct"``). Otherwise OMPL plans in
``RealVectorStateSpace(3)`` with the world's pure-float checks as its state validity
checker and as its motion validator (exact sphere tracing, see
:mod:`navlab.plan.world`), minimising path length with RRT*, Informed RRT* or BIT*, then
simplifies the path (OMPL's ``PathSimplifier``, then the deterministic taut-string pass
of :mod:`navlab.plan.tighten`) and interpolates it to ``points_per_leg`` points, every
vertex kept (as OMPL's ``PathGeometric.interpolate(count)`` does).

A search stops after ``max_checks`` checks once it holds an exact solution, so that a
seed always gives the same path (see :mod:`navlab.plan._ompl`); ``budget_s`` is only a
safety cap, and a leg cut short by it says so (``deterministic=False``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from navlab.plan._ompl import Ompl, load_ompl, reseed
from navlab.plan.errors import UnreachableError, WorldError
from navlab.plan.tighten import Point, tighten
from navlab.plan.world import PlanningWorld

__all__ = ["DEFAULT_CHECKS", "LegPath", "PlannerConfig", "PlannerName", "leg_seed", "plan_leg"]

PlannerName = Literal["rrtstar", "informed", "bitstar"]
PLANNERS: tuple[PlannerName, ...] = ("rrtstar", "informed", "bitstar")

DEFAULT_CHECKS: dict[str, int] = {"rrtstar": 6000, "informed": 6000, "bitstar": 3000}
"""Checks per leg by planner when :attr:`PlannerConfig.max_checks` is None: each about
0.1 s a leg on the three-hoop scene (BIT* spends about twice as long per check)."""


@dataclass(frozen=True, slots=True)
class PlannerConfig:
    """How :func:`plan_leg` plans.

    Attributes
    ----------
    planner : {"rrtstar", "informed", "bitstar"}
        OMPL's RRTstar, InformedRRTstar or BITstar.
    budget_s : float
        Wall-clock cap of one leg's search, s (a safety cap; see ``max_checks``).
    seed : int
        Seed of the leg's random numbers (>= 0); the same seed gives the same path.
    points_per_leg : int
        Points of each returned path (>= 50): its vertices plus points spread by length
        (more when the path has more vertices than that).
    range_m : float or None
        Longest edge the tree grows at once, m (RRT* family); None: OMPL's default
        (a fifth of the space's diagonal).
    goal_tolerance_m : float
        How near the goal an exact solution must end, m; the path then ends on the goal.
    simplify : bool
        Shorten the found path: OMPL's ``PathSimplifier``, then
        :func:`~navlab.plan.tighten.tighten` (deterministic, a few ms).
    max_checks : int or None
        Stop the search after this many checks (states plus segments) once an exact
        solution exists; without one it goes on until ``budget_s``. None: the
        planner's default in :data:`DEFAULT_CHECKS` (about 0.1 s a leg here).
    simplify_checks : int
        Checks OMPL's simplifier may spend (it usually converges well before).
    simplify_budget_s : float
        Wall-clock cap of OMPL's simplification, s.
    direct : bool
        Return the straight segment, unplanned, when it is free.
    k_nearest : bool
        RRT* and Informed RRT*: rewire among the k nearest tree nodes (OMPL's default)
        rather than within a radius (r-disc), which costs about a third as much per
        check here. BIT* keeps its default (k-nearest).
    """

    planner: PlannerName = "rrtstar"
    budget_s: float = 0.3
    seed: int = 0
    points_per_leg: int = 50
    range_m: float | None = None
    goal_tolerance_m: float = 0.005
    simplify: bool = True
    max_checks: int | None = None
    simplify_checks: int = 20000
    simplify_budget_s: float = 0.2
    direct: bool = True
    k_nearest: bool = False

    @property
    def checks(self) -> int:
        """The count of checks that ends the search (``max_checks`` or the default)."""
        return DEFAULT_CHECKS[self.planner] if self.max_checks is None else self.max_checks

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise WorldError(f"planner must be one of {', '.join(PLANNERS)}, got {self.planner!r}")
        if not self.budget_s > 0.0:
            raise WorldError(f"budget_s must be > 0, got {self.budget_s}")
        if self.seed < 0:
            raise WorldError(f"seed must be >= 0, got {self.seed}")
        if self.points_per_leg < 50:
            raise WorldError(f"points_per_leg must be >= 50, got {self.points_per_leg}")
        if self.range_m is not None and not self.range_m > 0.0:
            raise WorldError(f"range_m must be > 0 or None, got {self.range_m}")
        if not self.goal_tolerance_m > 0.0:
            raise WorldError(f"goal_tolerance_m must be > 0, got {self.goal_tolerance_m}")
        if (self.max_checks is not None and self.max_checks < 1) or self.simplify_checks < 0:
            raise WorldError("max_checks must be >= 1 and simplify_checks >= 0")
        if not self.simplify_budget_s > 0.0:
            raise WorldError(f"simplify_budget_s must be > 0, got {self.simplify_budget_s}")


@dataclass(frozen=True, slots=True, eq=False)
class LegPath:
    """A planned leg.

    Attributes
    ----------
    points_m : ndarray of shape (N, 3)
        The path from start to goal, m (N >= ``points_per_leg`` >= 50).
    length_m : float
        Its length, m.
    plan_s : float
        Wall time spent on it (checks, search, simplification), s.
    exact : bool
        It ends on the goal (always True: no exact path raises instead).
    deterministic : bool
        Stopped by its count of checks, so the seed alone fixes it; False when the
        wall-clock cap cut the search or the simplification short.
    method : str
        ``"direct"`` (the free straight segment) or the planner's name.
    checks : int
        States and segments checked.
    """

    points_m: NDArray[np.float64]
    length_m: float
    plan_s: float
    exact: bool
    deterministic: bool
    method: str
    checks: int = 0


def leg_seed(seed: int, stream: int = 0) -> int:
    """OMPL's seed (1..2**32-1) for a navlab ``seed`` and a leg's ``stream`` number."""
    state = np.random.SeedSequence((int(seed), int(stream))).generate_state(1)[0]
    return int(state) or 1


def _point(value: Sequence[float], where: str) -> tuple[float, float, float]:
    p = tuple(float(v) for v in value)
    if len(p) != 3 or not all(math.isfinite(v) for v in p):
        raise WorldError(f"{where} must be 3 finite numbers, got {value!r}")
    return (p[0], p[1], p[2])


def _resample(vertices: Sequence[Point], count: int) -> NDArray[np.float64]:
    """At least ``count`` points along the polyline: every vertex, the rest spread by length.

    Like OMPL's ``PathGeometric.interpolate(count)``: each segment gets extra points in
    proportion to its length (largest remainders first), so no corner is cut.
    """
    pts = np.asarray(vertices, dtype=np.float64)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    extra = count - len(pts)
    if extra <= 0 or seg.sum() == 0.0:
        return pts if extra <= 0 else np.repeat(pts[:1], count, axis=0)
    share = seg / seg.sum() * extra
    n = np.floor(share).astype(np.int64)
    rest = extra - int(n.sum())
    n[np.argsort(-(share - n), kind="stable")[:rest]] += 1
    out = [pts[:1]]
    for k in range(len(seg)):
        t = np.arange(1, n[k] + 1, dtype=np.float64)[:, None] / (n[k] + 1)
        out.extend((pts[k] + t * (pts[k + 1] - pts[k]), pts[k + 1 : k + 2]))
    return np.concatenate(out, axis=0)


def _segment(a: Sequence[float], b: Sequence[float], count: int) -> NDArray[np.float64]:
    """``count`` evenly spaced points from ``a`` to ``b`` (both included)."""
    t = np.linspace(0.0, 1.0, count)[:, None]
    return (1.0 - t) * np.asarray(a, dtype=np.float64) + t * np.asarray(b, dtype=np.float64)


def _length(points: NDArray[np.float64]) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def plan_leg(
    world: PlanningWorld,
    start: Sequence[float],
    goal: Sequence[float],
    config: PlannerConfig | None = None,
    *,
    label: str = "leg",
    stream: int = 0,
) -> LegPath:
    """Plan a collision-free path from ``start`` to ``goal``.

    Parameters
    ----------
    world : PlanningWorld
        What to keep clear of.
    start, goal : (3,) floats
        The leg's ends, m; both must be free.
    config : PlannerConfig, optional
        Planner, budget, seed, points; default ``PlannerConfig()``.
    label : str
        The leg's name in error messages (``"hoop 2, approach"``).
    stream : int
        Which of the seed's random streams to use (one per leg of a flight).

    Returns
    -------
    LegPath
        ``points_per_leg`` points from ``start`` to exactly ``goal``.

    Raises
    ------
    WorldError
        If ``start`` or ``goal`` is not free.
    UnreachableError
        If no exact path was found within ``budget_s`` ("hoop 2, approach: no path
        within 0.3 s").
    MissingExtraError
        If the straight segment is blocked and OMPL is not installed.
    """
    config = PlannerConfig() if config is None else config
    t0 = time.perf_counter()
    a, b = _point(start, f"{label}: start"), _point(goal, f"{label}: goal")
    for name, p in (("start", a), ("goal", b)):
        if not world.is_free(*p):
            raise WorldError(
                f"{label}: {name} ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) is not free "
                f"(clearance {world.clearance_m(*p):.3f} m)"
            )
    if config.direct and world.motion_free(a, b):
        points = _segment(a, b, config.points_per_leg)
        return LegPath(points, math.dist(a, b), time.perf_counter() - t0, True, True, "direct", 1)
    return _plan_ompl(load_ompl(), world, a, b, config, label=label, stream=stream, t0=t0)


def _planner(ompl: Ompl, si: Any, config: PlannerConfig) -> Any:
    og = ompl.geometric
    if config.planner == "bitstar":
        return og.BITstar(si)  # its default, k-nearest: r-disc BIT* was no faster here
    planner = og.InformedRRTstar(si) if config.planner == "informed" else og.RRTstar(si)
    planner.setKNearest(config.k_nearest)
    if config.range_m is not None:
        planner.setRange(config.range_m)
    return planner


def _plan_ompl(
    ompl: Ompl,
    world: PlanningWorld,
    a: tuple[float, float, float],
    b: tuple[float, float, float],
    config: PlannerConfig,
    *,
    label: str,
    stream: int,
    t0: float,
) -> LegPath:
    ou = ompl.util
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)  # OMPL informs on every solve; keep warnings
    try:
        reseed(ompl, leg_seed(config.seed, stream))  # before any sampler or planner exists
        return _solve(ompl, world, a, b, config, label=label, t0=t0)
    finally:
        ou.setLogLevel(level)


def _solve(
    ompl: Ompl,
    world: PlanningWorld,
    a: tuple[float, float, float],
    b: tuple[float, float, float],
    config: PlannerConfig,
    *,
    label: str,
    t0: float,
) -> LegPath:
    ob, og = ompl.base, ompl.geometric
    kernels = world._kernels  # the package's own hot path
    is_free, motion_free = kernels.is_free, kernels.motion_free
    checks = [0]

    def valid(s: Any) -> bool:
        checks[0] += 1
        return is_free(s[0], s[1], s[2])

    class Motion(ob.MotionValidator):  # type: ignore[misc, name-defined]
        def checkMotion(self, s: Any, t: Any) -> bool:
            checks[0] += 1
            return motion_free(s[0], s[1], s[2], t[0], t[1], t[2])

    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    inflate = world.inflate_m
    for k in range(3):
        bounds.setLow(k, world.bounds_min_m[k] + inflate)
        bounds.setHigh(k, world.bounds_max_m[k] - inflate)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    si = ss.getSpaceInformation()
    ss.setStateValidityChecker(valid)
    motion = Motion(si)  # a local: it must outlive every solve and simplify below
    si.setMotionValidator(motion)
    # OMPL's own discretisation (interpolation, any discrete check): half the margin.
    step = max(0.5 * world.margin_m, world.min_step_m)
    si.setStateValidityCheckingResolution(min(1.0, step / space.getMaximumExtent()))
    start, goal = space.allocState(), space.allocState()
    start[0:3] = list(a)
    goal[0:3] = list(b)
    ss.setStartAndGoalStates(start, goal, config.goal_tolerance_m)
    objective = ob.PathLengthOptimizationObjective(si)
    ss.setOptimizationObjective(objective)
    planner = _planner(ompl, si, config)
    ss.setPlanner(planner)
    ss.setup()

    deadline = t0 + config.budget_s
    cut = [False]

    limit = config.checks

    def stop() -> bool:
        if checks[0] >= limit and math.isfinite(planner.bestCost().value()):
            return True
        if time.perf_counter() >= deadline:
            cut[0] = True
            return True
        return False

    ss.solve(ob.PlannerTerminationCondition(stop))
    if not ss.haveExactSolutionPath():
        raise UnreachableError(f"{label}: no path within {config.budget_s:g} s")
    if config.simplify:
        until = checks[0] + config.simplify_checks
        simplify_deadline = time.perf_counter() + config.simplify_budget_s

        def stop_simplify() -> bool:
            if checks[0] >= until:
                return True
            if time.perf_counter() >= simplify_deadline:
                cut[0] = True
                return True
            return False

        ss.simplifySolution(ob.PlannerTerminationCondition(stop_simplify))
    vertices = [(s[0], s[1], s[2]) for s in ss.getSolutionPath().getStates()]
    vertices[0] = a
    if vertices[-1] != b:
        vertices.append(b)  # within goal_tolerance_m of the goal: end exactly on it
    if config.simplify:

        def free(p: Point, q: Point) -> bool:
            checks[0] += 1
            return motion_free(p[0], p[1], p[2], q[0], q[1], q[2])

        vertices = tighten(vertices, free, kernels.clearance, skin=2.0 * world.min_step_m)
    points = _resample(vertices, config.points_per_leg)
    return LegPath(
        points,
        _length(points),
        time.perf_counter() - t0,
        True,
        not cut[0],
        config.planner,
        checks[0],
    )
