"""``navlab demo``: the paper's experiments against the built-in simulator."""

from __future__ import annotations

import json
import time
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import typer
from rich.table import Table

from navlab.cli._common import (
    JsonFlag,
    LiveImageHzOption,
    LiveOption,
    Progress,
    RecordFormatOption,
    RecordFramesFlag,
    RecordOption,
    emit,
    ensure_kernels,
    err_console,
    event_phase,
    positive,
    progress,
    record_choice,
    run,
    say,
)
from navlab.files import write_atomic

if TYPE_CHECKING:
    from navlab.missions import MissionEvent

__all__ = ["demo"]


class DemoName(StrEnum):
    """Demos available in this version."""

    hover = "hover"
    waypoints = "waypoints"
    drift = "drift"
    link = "link"
    formation = "formation"
    landing = "landing"
    hoops = "hoops"
    all = "all"


ConfigOption = Annotated[
    Path | None,
    typer.Option("--config", help="Arena YAML (drones, camera, sim:, control: gains, ...)."),
]


def demo(
    name: Annotated[
        DemoName,
        typer.Argument(help="Which demo; 'all' runs drift, hover and waypoints."),
    ] = DemoName.all,
    drones: Annotated[
        int | None,
        typer.Option(
            "--drones",
            min=1,
            help="Number of drones (flight and link demos: 1; formation: the pattern's own).",
        ),
    ] = None,
    seconds: Annotated[
        float | None,
        typer.Option(
            "--seconds",
            help="Length of the hover (default 20) or drift (10), s.",
            callback=positive("--seconds"),
        ),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed (lockstep demos).")] = 0,
    pattern: Annotated[
        str | None,
        typer.Option(
            "--pattern",
            help="Formation: rotation (the paper's 3 drones, default), circle, square, "
            "line, grid, v or crossing.",
        ),
    ] = None,
    dropout: Annotated[
        float | None,
        typer.Option(
            "--dropout",
            help="Formation: probability that a marker is hidden in a frame (0..0.5), to "
            "stress the identities.",
        ),
    ] = None,
    trials: Annotated[
        int | None,
        typer.Option("--trials", help="Landing: number of trials (default 10)."),
    ] = None,
    speed: Annotated[
        float | None,
        typer.Option("--speed", help="Landing: a constant robot speed, m/s (the paper's case)."),
    ] = None,
    speed_range: Annotated[
        str | None,
        typer.Option(
            "--speed-range",
            help="Landing: A,B m/s; each trial's speed varies within it (default 0.1,0.3).",
        ),
    ] = None,
    path: Annotated[
        str | None,
        typer.Option(
            "--path",
            help="Landing: circle, ellipse or figure8 (default: ellipse, figure8 in turn).",
        ),
    ] = None,
    hoops: Annotated[
        int | None,
        typer.Option("--hoops", help="Hoops: number of hoops on the course (1..5, default 3)."),
    ] = None,
    planner: Annotated[
        str | None,
        typer.Option(
            "--planner", help="Hoops: OMPL planner rrtstar (default), informed or bitstar."
        ),
    ] = None,
    config: ConfigOption = None,
    out: Annotated[
        Path, typer.Option("--out", help="Directory for figures, logs and metrics.json.")
    ] = Path("navlab-out"),
    record: RecordOption = None,
    record_frames: RecordFramesFlag = False,
    record_format: RecordFormatOption = "mcap",
    live: LiveOption = None,
    live_image_hz: LiveImageHzOption = 10.0,
    as_json: JsonFlag = False,
) -> None:
    """Fly the paper's experiments against the built-in simulator (no hardware needed).

    hover: take off, hold 1 m for 20 s, land. waypoints: the A/B/C 1 m steps. drift:
    neutral sticks without external control. link: virtual Plutos over TCP. formation:
    many drones in a pattern (--pattern, --drones), identities counted against the
    truth beside the paper's nearest-position method. landing: land on a ground robot
    driving its line (--trials, --speed | --speed-range, --path). hoops: ArUco-located
    hoops, OMPL RRT* paths through them, flown and judged (--hoops, --planner). Writes
    OUT/metrics.json and, per demo, OUT/<demo>/ with figures and the flight log.
    --record FILE writes the flight's MCAP recording and --live [HOST:]PORT shows it in
    Foxglove as it flies, paced to real time (hover, waypoints, formation, hoops).
    """
    from navlab.apps import run_drift_demo, run_flight_demo, run_formation_demo, run_link_demo
    from navlab.config import load_arena
    from navlab.errors import InputError

    started = time.perf_counter()
    written: list[Path] = []
    drones_given = drones is not None
    n_drones = drones or 1

    def go() -> dict[str, Any]:
        if name != DemoName.formation:
            for flag, value in (("--pattern", pattern), ("--dropout", dropout)):
                if value is not None:
                    raise InputError(f"{flag} is for `navlab demo formation`, not {name.value}")
        landing_flags = (
            ("--trials", trials), ("--speed", speed), ("--speed-range", speed_range),
            ("--path", path),
        )  # fmt: skip
        if name != DemoName.landing:
            for flag, value in landing_flags:
                if value is not None:
                    raise InputError(f"{flag} is for `navlab demo landing`, not {name.value}")
        if name != DemoName.hoops:
            for flag, value in (("--hoops", hoops), ("--planner", planner)):
                if value is not None:
                    raise InputError(f"{flag} is for `navlab demo hoops`, not {name.value}")
        arena = None if config is None else load_arena(config)
        choice = record_choice(
            record,
            live,
            frames=record_frames,
            record_format=record_format,
            live_image_hz=live_image_hz,
        )
        recordable = (DemoName.hover, DemoName.waypoints, DemoName.formation, DemoName.hoops)
        if choice.wanted and name not in recordable:
            flag = "--record" if record is not None else "--live"
            raise InputError(
                f"{flag}: one flight at a time: demo hover, waypoints, formation or hoops, "
                f"not {name.value}"
            )
        rec = choice if choice.wanted else None
        results: dict[str, Any] = {}
        if name == DemoName.hoops:
            from navlab.apps.hoops_demo import run_hoops_demo

            ensure_kernels()
            with progress("hoops demo", enabled=True) as tick:
                course = run_hoops_demo(
                    hoops=3 if hoops is None else hoops,
                    seed=seed,
                    planner=planner or "rrtstar",
                    arena=arena,
                    out=out / "hoops",
                    progress=tick,
                    record=rec,
                )
            results["hoops"] = course.to_json()
            written.extend(course.figures)
            if not as_json:
                _print_hoops_table(results["hoops"])
        if name == DemoName.landing:
            from navlab.apps.landing_demo import PATHS, run_landing_demo

            if speed is not None and speed_range is not None:
                raise InputError("give --speed or --speed-range, not both")
            bounds = (0.1, 0.3)
            if speed_range is not None:
                try:
                    a, b = (float(v) for v in speed_range.split(","))
                except ValueError:
                    raise InputError(
                        f"--speed-range: expected A,B in m/s (e.g. 0.1,0.3), got {speed_range!r}"
                    ) from None
                bounds = (a, b)
            if path is not None and path not in PATHS:
                raise InputError(f"--path must be one of {', '.join(PATHS)}, got {path!r}")
            ensure_kernels()
            with progress("landing demo", enabled=True, clock="trials") as tick:
                landing = run_landing_demo(
                    trials=10 if trials is None else trials,
                    speed=speed,
                    speed_range=bounds,
                    path=path,
                    seed=seed,
                    out=out / "landing",
                    base=arena,
                    progress=lambda k, n: tick(float(k), float(n), f"trial {k}/{n}"),
                )
            results["landing"] = landing.to_json()
            written.extend(landing.figures)
            if not as_json:
                _print_landing_table(results["landing"])
        if name == DemoName.link:
            link = run_link_demo(n_drones, progress=lambda msg: say("link demo", msg))
            results["link"] = link.to_json()
            if not as_json:
                _print_link_table(link)
        if name == DemoName.formation:
            ensure_kernels()
            with progress("formation demo", enabled=True) as tick:

                def on_formation_event(i: int, e: MissionEvent, tick: Progress = tick) -> None:
                    tick(e.t_s, 0.0, event_phase(e))

                formation = run_formation_demo(
                    pattern or "rotation",
                    drones=drones if drones_given else None,
                    seconds=seconds,
                    seed=seed,
                    dropout=dropout or 0.0,
                    out=out / "formation",
                    arena=arena,
                    progress=tick,
                    on_event=on_formation_event,
                    record=rec,
                )
            results["formation"] = formation.to_json()
            written.extend(formation.figures)
            if formation.log_path is not None:
                written.append(formation.log_path)
            if not as_json:
                _print_formation_table(results["formation"])
        if name in (DemoName.drift, DemoName.all):
            drift_s = 10.0 if seconds is None else seconds
            say("drift demo", f"neutral sticks for {drift_s:g} s, no external control")
            drift = run_drift_demo(seconds=drift_s, seed=seed, out=out / "drift")
            results["drift"] = drift.to_json()
            if drift.figure is not None:
                written.append(drift.figure)
            say(
                "drift demo",
                f"max drift {drift.max_drift_m:.2f} m, left 0.5 m after "
                f"{'-' if drift.left_radius_s is None else f'{drift.left_radius_s:.1f} s'}",
            )
        kinds: list[Literal["hover", "waypoints"]] = [
            k for k in ("hover", "waypoints") if name in (k, DemoName.all)
        ]
        if kinds:
            ensure_kernels()
        for kind in kinds:
            with progress(f"{kind} demo", enabled=True) as tick:

                def on_event(i: int, e: MissionEvent, tick: Progress = tick) -> None:
                    tick(e.t_s, 0.0, event_phase(e))

                flight = run_flight_demo(
                    kind,
                    seed=seed,
                    out=out / kind,
                    drones=n_drones,
                    arena=arena,
                    seconds=seconds if kind == "hover" else None,
                    progress=tick,
                    on_event=on_event,
                    record=rec,
                )
            results[kind] = flight.to_json()
            written.extend(flight.figures)
            if flight.log_path is not None:
                written.append(flight.log_path)
            if not as_json:
                _print_flight_table(kind, results[kind])
        if record is not None:
            written.append(record)
        metrics = write_atomic(out / "metrics.json", json.dumps(results, indent=2))
        written.append(metrics)
        return results

    results = run(go)
    folders = sorted({str(p.parent) for p in written})
    say("demo", f"wrote {len(written)} files in {', '.join(folders)} (metrics.json in {out})")
    say("demo", f"total wall time {time.perf_counter() - started:.0f} s")
    if as_json:
        emit(results if len(results) > 1 else next(iter(results.values())))
    if not all(r.get("ok", True) for r in results.values()):
        raise typer.Exit(1)


def _print_landing_table(r: dict[str, Any]) -> None:
    def cm(v: float | None) -> str:
        return "-" if v is None else f"{100.0 * v:.1f} cm"

    say(
        "landing",
        f"{r['trials']} trials: success {100.0 * r['success_rate']:.0f} %, touchdown error "
        f"mean {cm(r['touchdown_err_mean_m'])}, p95 {cm(r['touchdown_err_p95_m'])}, "
        f"time to land {r['time_to_land_s']} s (median), aborts {r['aborts']}, "
        f"crashes {r['crashes']}",
    )


def _print_hoops_table(r: dict[str, Any]) -> None:
    say(
        "hoops",
        f"{r['hoops_passed']} of {r['hoops']} hoops passed, {r['collisions']} collisions, "
        f"min clearance {100.0 * r['min_clearance_m']:.1f} cm; planned in "
        f"{r['plan_time_s']:.2f} s (paper: up to 180 s), path {r['path_len_m']:.2f} m "
        f"({r['path_len_ratio']:.3f} of the long-budget plan); hoops located within "
        f"{100.0 * r['hoop_pose_err_m']:.1f} cm and {r['hoop_pose_err_deg']:.1f}°; flight "
        f"{r['flight_time_s']:.1f} s",
    )


def _print_formation_table(r: dict[str, Any]) -> None:
    def cm(v: float | None) -> str:
        return "-" if v is None else f"{100.0 * v:.1f} cm"

    say(
        "formation",
        f"{r['pattern']} with {r['drones']} drones: identity swaps {r['id_swaps']} (paper's "
        f"nearest position on the same frames: {r['baseline_id_swaps']}), formation RMS "
        f"{cm(r['formation_rms_m'])}, min separation {cm(r['min_separation_m'])}, "
        f"collisions {r['collisions']}, lost {len(r['lost_drones'])}, identify "
        f"{r['latency_ms']['identify']:.3f} ms per frame",
    )


def _print_flight_table(kind: str, r: dict[str, Any]) -> None:
    def cm(v: float | None) -> str:
        return "-" if v is None else f"{100 * v:.1f} cm"

    table = Table(title=f"{kind} demo (seed {r['seed']}, {r['seconds']:.0f} s simulated)")
    table.add_column("figure")
    table.add_column("navlab", justify="right")
    table.add_column("paper", justify="right")
    table.add_row("hold RMS horizontal", cm(r["hold_rms_xy_m"]), "~9 cm")
    table.add_row("hold RMS vertical", cm(r["hold_rms_z_m"]), "-")
    table.add_row(
        "localization (mean / p95)",
        f"{cm(r['loc_err_mean_m'])} / {cm(r['loc_err_p95_m'])}",
        "3.1 cm",
    )
    lat = r["latency_ms"]
    table.add_row("latency frame → drone", f"{lat['total']:.0f} ms", "341 ms")
    compute = sum(lat[s] for s in ("detect", "identify", "estimate", "control", "encode"))
    table.add_row("compute per frame", f"{compute:.2f} ms", "12 + 27 + 100 ms")
    for step in r.get("steps", []):
        settle = "-" if step["settle_s"] is None else f"{step['settle_s']:.2f} s"
        table.add_row(
            f"step {step['size_m']:+.1f} m {step['axis']}: settle / overshoot",
            f"{settle} / {step['overshoot_pct']:.0f} %",
            "",
        )
    table.add_row("result", "ok" if r["ok"] else "[red]failed[/]", "")
    err_console.print(table)


def _print_link_table(result: Any) -> None:
    table = Table(
        title=f"link demo: {len(result.drones)} virtual Plutos over TCP ({result.seconds:.1f} s)"
    )
    for col in (
        "port",
        "armed",
        "max alt m",
        "moved m",
        "pitch µs",
        "landed",
        "sent",
        "recv",
        "bad",
        "rtt ms",
    ):
        table.add_column(col)
    for d in result.drones:
        table.add_row(
            str(d.port), str(d.armed), f"{d.max_altitude_m:.2f}", f"{d.moved_m:.2f}",
            str(d.commanded_pitch_us), str(d.landed), str(d.frames_sent), str(d.frames_received),
            str(d.bad_frames), "-" if d.rtt_ms is None else f"{d.rtt_ms:.2f}",
        )  # fmt: skip
    err_console.print(table)
