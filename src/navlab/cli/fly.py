"""``navlab fly``: a mission in real time, on real drones or with ``--sim`` the virtual ones."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from navlab.cli._common import (
    JsonFlag,
    emit,
    ensure_kernels,
    err_console,
    event_line,
    event_phase,
    positive,
    progress,
    run,
    say,
    stop_on_signals,
)

if TYPE_CHECKING:
    from navlab.missions import MissionEvent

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
        float,
        typer.Option(
            "--max-seconds",
            help="Land after this long at the latest, s.",
            callback=positive("--max-seconds"),
        ),
    ] = 300.0,
    seed: Annotated[int, typer.Option("--seed", help="Simulator seed (--sim).")] = 0,
    as_json: JsonFlag = False,
) -> None:
    """Fly a mission in real time: real drones from the arena file, or with --sim the virtual ones.

    Events (armed, airborne, waypoints, landing, link lost/back) are printed as they
    happen. Ctrl-C lands every drone and disarms it.
    """
    from navlab.config import load_arena
    from navlab.missions import MissionSpec, load_mission
    from navlab.runtime.realtime import fly_realtime

    stop = stop_on_signals("landing every drone, then disarming")

    def go() -> Any:
        arena = load_arena(config)
        spec = MissionSpec.hover() if mission is None else load_mission(mission)
        starts = [d.start_m for d in arena.drones]
        missions = [spec.offset(s[0] - starts[0][0], s[1] - starts[0][1], 0.0) for s in starts]
        ensure_kernels()
        limit = min(seconds, spec.max_duration_s)
        expected = spec.expected_duration_s()
        where = "virtual drones (simulator, real time)" if sim else "real drones"
        say(
            "fly",
            f"{len(missions)} {where} from {config}, mission {spec.name!r}: about "
            f"{expected:.0f} s, landing after {limit:.0f} s at the latest; "
            "Ctrl-C lands",
        )
        with progress("flying", enabled=True, clock="") as tick:

            def on_event(i: int, e: MissionEvent) -> None:
                if err_console.is_terminal:  # the bar shows the phase; a log has the lines
                    tick(e.t_s, 0.0, event_phase(e))
                err_console.print(event_line(i, e), highlight=False)

            return fly_realtime(
                arena,
                missions,
                sim=sim,
                base_dir=config.parent,
                seed=seed,
                max_seconds=limit,
                stop=stop,
                progress=lambda t: tick(t, expected),
                on_event=on_event,
            )

    result = run(go)
    summary = result.to_json()
    if as_json:
        emit(summary)
    else:
        hold = summary["hold_rms_xy_m"]
        not_landed = [i for i, ok in enumerate(summary["landed"]) if not ok]
        landed = (
            "every drone landed and disarmed"
            if not not_landed
            else "NOT landed: drone " + ", ".join(map(str, not_landed))
        )
        say(
            "fly",
            f"{summary['frames']} frames in {summary['seconds']:.1f} s "
            f"({summary['dropped']} dropped); hold RMS "
            f"{'-' if hold is None else f'{100 * hold:.1f} cm'}; {landed}",
        )
    if not all(summary["landed"]) or any(summary["link_lost"]):
        raise typer.Exit(1)
