"""``navlab fly``: a mission in real time, on real drones or with ``--sim`` the virtual ones."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from navlab.cli._common import (
    JsonFlag,
    emit,
    err_console,
    progress,
    run,
    stop_on_signals,
)

__all__ = ["fly"]


def fly(
    config: Annotated[Path, typer.Argument(help="Arena YAML (drones, camera, gains).")],
    mission: Annotated[
        Path | None, typer.Option("--mission", help="Mission YAML (default: hover 20 s at 1 m).")
    ] = None,
    sim: Annotated[
        bool, typer.Option("--sim", help="Fly the arena's virtual drones over TCP in real time.")
    ] = False,
    seconds: Annotated[
        float, typer.Option("--max-seconds", help="Land after this long at the latest, s.")
    ] = 300.0,
    seed: Annotated[int, typer.Option("--seed", help="Simulator seed (--sim).")] = 0,
    as_json: JsonFlag = False,
) -> None:
    """Fly a mission in real time: real drones from the arena file, or with --sim the virtual ones.

    Ctrl-C lands every drone and disarms it.
    """
    from navlab.config import load_arena
    from navlab.missions import MissionSpec, load_mission
    from navlab.runtime.realtime import fly_realtime

    stop = stop_on_signals()

    def go() -> Any:
        arena = load_arena(config)
        spec = MissionSpec.hover() if mission is None else load_mission(mission)
        starts = [d.start_m for d in arena.drones]
        missions = [spec.offset(s[0] - starts[0][0], s[1] - starts[0][1], 0.0) for s in starts]
        with progress("flying", enabled=not as_json) as tick:
            total = spec.max_duration_s
            return fly_realtime(
                arena,
                missions,
                sim=sim,
                base_dir=config.parent,
                seed=seed,
                max_seconds=min(seconds, total),
                stop=stop,
                progress=lambda t: tick(t, total),
            )

    result = run(go)
    summary = result.to_json()
    if as_json:
        emit(summary)
    else:
        hold = summary["hold_rms_xy_m"]
        err_console.print(
            f"[cyan]fly:[/] {summary['frames']} frames in {summary['seconds']:.1f} s "
            f"({summary['dropped']} dropped); hold RMS "
            f"{'-' if hold is None else f'{100 * hold:.1f} cm'}; landed {summary['landed']}"
        )
        for e in summary["events"]:
            err_console.print(f"  {e['t_s']:7.2f} s  drone {e['drone']}  {e['kind']} {e['detail']}")
    if not all(summary["landed"]) or any(summary["link_lost"]):
        raise typer.Exit(1)
