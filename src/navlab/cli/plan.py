"""``navlab plan``: OMPL paths through an arena's hoops, three legs per hoop, drawn."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from navlab.cli._common import JsonFlag, emit, positive, run, say

__all__ = ["plan"]


def plan(
    arena: Annotated[Path, typer.Argument(help="Arena YAML with hoops: (and obstacles:, plan:).")],
    planner: Annotated[
        str | None,
        typer.Option("--planner", help="rrtstar (default), informed or bitstar."),
    ] = None,
    budget: Annotated[
        float | None,
        typer.Option(
            "--budget",
            help="Planning time cap per leg, s (default plan.budget_s).",
            callback=positive("--budget"),
        ),
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", help="Planner seed (same seed, same paths).")
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", help="Directory for plan_top.png and plan_side.png.")
    ] = Path("navlab-out/plan"),
    as_json: JsonFlag = False,
) -> None:
    """Plan paths through the arena's hoops in order (approach, through, away), with OMPL.

    Plans in the world model of the arena file (hoops as tori, obstacles, the plan:
    bounds, the drone as a sphere plus a margin) from the first drone's take-off point
    and back. Needs the plan extra: pip install "navlab[plan]". A leg with no path
    within the budget fails with exit code 1, naming the leg.
    """
    from navlab.apps.course import run_plan
    from navlab.config import load_arena

    result = run(
        lambda: run_plan(
            load_arena(arena),
            planner=planner,
            budget_s=budget,
            seed=seed,
            out=out,
            base_dir=arena.parent,
        )
    )
    if as_json:
        emit(result.to_json())
        return
    for leg in result.plan.legs:
        say(
            "plan",
            f"hoop {leg.hoop} {leg.leg:8s} {leg.path.length_m:5.2f} m in "
            f"{1000.0 * leg.path.plan_s:6.1f} ms ({len(leg.path.points_m)} points)",
        )
    say(
        "plan",
        f"{result.plan.length_m:.2f} m in {result.plan.plan_time_s:.2f} s; min clearance "
        f"{100.0 * result.plan.min_clearance_m:.1f} cm; figures in {out}",
    )
