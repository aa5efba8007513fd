"""``navlab bench plan``: RRT*, Informed RRT* and BIT* on the legs of a hoop flight.

The legs are those :func:`~navlab.plan.plan_hoops` plans (the approaches around the
obstacles; legs whose straight segment is free are skipped, as ``plan_hoops`` returns
them unplanned), each with the random stream ``plan_hoops`` gives it. Per planner and
seed, summed over the legs:

``first_solution_s``
    time to a first exact solution (the search stops at once; no simplification);
``within_5pct_s``
    time to a path within 5 % of the leg's reference length, with the simplification
    ``plan_leg`` applies: the search runs to 250, 500, 1000, … checks (each run a
    prefix of the next, the seed being fixed) until the result is within 5 %; the time
    is that run's. None when no run up to ``ladder[-1]`` checks gets there;
``length_m``, ``plan_s``
    length and time with the default :class:`~navlab.plan.PlannerConfig`.

The reference of a leg is the shortest of the three planners' long runs
(``long_budget_s`` each, simplified). Figures are medians over the seeds. ``scene`` is
``plan_hoops`` itself with the default configuration: total plan time, length over the
reference, smallest clearance, and whether every through leg crossed inside its hoop.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from navlab.plan import (
    LegSpec,
    PlannerConfig,
    PlannerName,
    PlanningWorld,
    hoop_legs,
    opening_offsets_m,
    plan_hoops,
    plan_leg,
    three_hoops,
)

__all__ = ["LADDER", "PlanBench", "PlannerFigures", "bench_plan", "run_plan_bench"]

LADDER = (250, 500, 1000, 2000, 4000, 8000, 16000, 32000)
"""Check counts tried, in turn, for the time to within 5 % of the reference."""

PLANNERS: tuple[PlannerName, ...] = ("rrtstar", "informed", "bitstar")


@dataclass(frozen=True, slots=True)
class PlannerFigures:
    """One planner's medians over the seeds, summed over the legs (s, m; None: never)."""

    first_solution_s: float | None
    within_5pct_s: float | None
    length_m: float
    plan_s: float
    within_5pct_legs: int
    legs_run: int

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {
            "first_solution_s": _r(self.first_solution_s),
            "within_5pct_s": _r(self.within_5pct_s),
            "length_m": _r(self.length_m),
            "plan_s": _r(self.plan_s),
            "within_5pct_legs": self.within_5pct_legs,
            "legs_run": self.legs_run,
        }


@dataclass(frozen=True, slots=True)
class PlanBench:
    """Results of :func:`run_plan_bench` (field names are a JSON contract).

    Attributes
    ----------
    legs : tuple of str
        The benchmarked legs (``"hoop 2, approach"``).
    reference_m : tuple of float
        Each leg's reference length (best long run), m.
    planners : dict
        :class:`PlannerFigures` by planner name.
    scene : dict
        ``plan_hoops`` with the default configuration, over the seeds:
        ``plan_time_s`` and ``length_ratio`` (to the reference) as ``{median, max}``,
        ``min_clearance_m`` (the smallest), ``through_inside`` (every through leg crossed
        its hoop's plane inside the opening, on every seed).
    seeds : int
    long_budget_s : float
    """

    legs: tuple[str, ...]
    reference_m: tuple[float, ...]
    planners: dict[str, PlannerFigures]
    scene: dict[str, Any]
    seeds: int
    long_budget_s: float

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {
            "legs": list(self.legs),
            "reference_m": [_r(v) for v in self.reference_m],
            "planners": {k: v.to_json() for k, v in self.planners.items()},
            "scene": self.scene,
            "seeds": self.seeds,
            "long_budget_s": self.long_budget_s,
        }


def _r(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else round(value, 4)


def _median(values: Sequence[float]) -> float | None:
    m = statistics.median(values)
    return m if math.isfinite(m) else None


def _planned_legs(
    world: PlanningWorld,
    start: Sequence[float],
    order: Sequence[int],
    end_m: Sequence[float] | None,
) -> list[tuple[int, LegSpec]]:
    specs = hoop_legs(world, start, order, end_m=end_m)
    return [(k, s) for k, s in enumerate(specs) if not world.motion_free(s.start_m, s.goal_m)]


def run_plan_bench(
    world: PlanningWorld,
    start: Sequence[float],
    order: Sequence[int],
    *,
    end_m: Sequence[float] | None = None,
    seeds: Sequence[int] = tuple(range(10)),
    planners: Sequence[PlannerName] = PLANNERS,
    long_budget_s: float = 5.0,
    ladder: Sequence[int] = LADDER,
    cap_s: float = 3.0,
    progress: Callable[[str], None] | None = None,
) -> PlanBench:
    """Measure the planners on the legs of a flight through ``order`` (hoop ids).

    Parameters
    ----------
    world, start, order, end_m
        The flight, as for :func:`~navlab.plan.plan_hoops`.
    seeds : sequence of int
        Seeds to take medians over.
    planners : sequence of {"rrtstar", "informed", "bitstar"}
    long_budget_s : float
        Budget of each reference run per leg and planner, s.
    ladder : sequence of int
        Check counts tried in turn for ``within_5pct_s``.
    cap_s : float
        Wall-clock cap of every timed run but the reference ones, s.
    progress : callable, optional
        Called with a short message before each planner.

    Returns
    -------
    PlanBench
    """
    say = progress or (lambda _m: None)
    legs = _planned_legs(world, start, order, end_m)
    base = PlannerConfig(direct=False, budget_s=cap_s)
    say(f"reference: {len(legs)} legs × {len(planners)} planners × {long_budget_s:g} s")
    reference = []
    for k, spec in legs:
        lengths = [
            plan_leg(
                world,
                spec.start_m,
                spec.goal_m,
                replace(base, planner=p, budget_s=long_budget_s, max_checks=2**62),
                label=spec.label,
                stream=k,
            ).length_m
            for p in planners
        ]
        reference.append(min(lengths))
    figures: dict[str, PlannerFigures] = {}
    for p in planners:
        say(p)
        firsts, reached_s, lengths, times = [], [], [], []
        reached = 0
        for seed in seeds:
            cfg = replace(base, planner=p, seed=seed)
            first = reach = length = spent = 0.0
            for (k, spec), ref in zip(legs, reference, strict=True):
                run = _leg_runner(world, spec, k)
                first += run(replace(cfg, max_checks=1, simplify=False)).plan_s
                leg_reach = math.inf
                for n in ladder:
                    leg = run(replace(cfg, max_checks=n))
                    if leg.length_m <= 1.05 * ref:
                        leg_reach = leg.plan_s
                        reached += 1
                        break
                    if leg.plan_s >= cap_s:
                        break
                reach += leg_reach
                default = run(replace(PlannerConfig(planner=p, seed=seed), direct=False))
                length += default.length_m
                spent += default.plan_s
            firsts.append(first)
            reached_s.append(reach)
            lengths.append(length)
            times.append(spent)
        figures[p] = PlannerFigures(
            first_solution_s=_median(firsts),
            within_5pct_s=_median(reached_s),
            length_m=statistics.median(lengths),
            plan_s=statistics.median(times),
            within_5pct_legs=reached,
            legs_run=len(legs) * len(seeds),
        )
    say("plan_hoops")
    scene = _scene_figures(
        world, start, order, end_m=end_m, seeds=seeds, legs=legs, reference=reference
    )
    return PlanBench(
        tuple(s.label for _, s in legs),
        tuple(reference),
        figures,
        scene,
        len(seeds),
        long_budget_s,
    )


def _leg_runner(world: PlanningWorld, spec: LegSpec, stream: int) -> Callable[..., Any]:
    def run(config: PlannerConfig) -> Any:
        return plan_leg(world, spec.start_m, spec.goal_m, config, label=spec.label, stream=stream)

    return run


def _scene_figures(
    world: PlanningWorld,
    start: Sequence[float],
    order: Sequence[int],
    *,
    end_m: Sequence[float] | None,
    seeds: Sequence[int],
    legs: list[tuple[int, LegSpec]],
    reference: list[float],
) -> dict[str, Any]:
    planned = {k for k, _ in legs}
    specs = hoop_legs(world, start, order, end_m=end_m)
    straight = sum(math.dist(s.start_m, s.goal_m) for k, s in enumerate(specs) if k not in planned)
    best = straight + sum(reference)
    times, ratios, clearances = [], [], []
    inside = True
    for seed in seeds:
        plan = plan_hoops(world, start, order, PlannerConfig(seed=seed), end_m=end_m)
        times.append(plan.plan_time_s)
        ratios.append(plan.length_m / best)
        clearances.append(plan.min_clearance_m)
        for leg in plan.legs:
            if leg.leg == "through":
                hoop = world.hoop(leg.hoop)
                offsets = opening_offsets_m(leg.path.points_m, hoop)
                limit = hoop.inner_radius_m - world.drone_radius_m
                inside = inside and len(offsets) == 1 and offsets[0] < limit
    return {
        "plan_time_s": {"median": _r(statistics.median(times)), "max": _r(max(times))},
        "length_ratio": {"median": _r(statistics.median(ratios)), "max": _r(max(ratios))},
        "min_clearance_m": _r(min(clearances)),
        "through_inside": inside,
    }


def bench_plan(
    *,
    seeds: int = 10,
    long_budget_s: float = 5.0,
    progress: Callable[[str], None] | None = None,
) -> PlanBench:
    """:func:`run_plan_bench` on :func:`~navlab.plan.three_hoops` with seeds ``0..seeds-1``."""
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    scene = three_hoops()
    return run_plan_bench(
        scene.world,
        scene.start_m,
        scene.order,
        end_m=scene.end_m,
        seeds=tuple(range(seeds)),
        long_budget_s=long_budget_s,
        progress=progress,
    )
