"""``navlab fly``: a mission in real time, on real drones or with ``--sim`` the virtual ones."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from navlab.cli._common import (
    JsonFlag,
    LiveImageHzOption,
    LiveOption,
    RecordFormatOption,
    RecordFramesFlag,
    RecordOption,
    emit,
    ensure_kernels,
    err_console,
    event_line,
    event_phase,
    positive,
    progress,
    record_choice,
    run,
    say,
)
from navlab.cli._interrupts import flight_interrupts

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
    camera_stall: Annotated[
        float | None,
        typer.Option(
            "--sim-camera-stall",
            help="With --sim: the simulated camera hangs after this many seconds (rehearse "
            "a camera that stops delivering frames).",
            callback=positive("--sim-camera-stall"),
        ),
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", help="Directory of the run's recording (see --record).")
    ] = Path("navlab-out"),
    record: RecordOption = None,
    no_record: Annotated[
        bool, typer.Option("--no-record", help="Do not record (default: OUT/flight-*.mcap).")
    ] = False,
    record_frames: RecordFramesFlag = False,
    record_format: RecordFormatOption = "mcap",
    live: LiveOption = None,
    live_image_hz: LiveImageHzOption = 10.0,
    as_json: JsonFlag = False,
) -> None:
    """Fly a mission in real time: real drones from the arena file, or with --sim the virtual ones.

    Events (armed, airborne, waypoints, landing, link lost/back, camera stalled) are
    printed as they happen. Ctrl-C lands every drone and disarms it; a second Ctrl-C,
    the e key or SIGUSR1 cuts every motor at once (emergency stop). An interrupted
    flight exits with code 130. Every flight is recorded (MCAP, into --out unless
    --record or --no-record says otherwise); --live serves it to Foxglove as it flies.
    """
    from navlab.errors import InputError
    from navlab.runtime.realtime import fly_realtime

    if camera_stall is not None and not sim:
        run(lambda: _refuse(InputError("--sim-camera-stall: only with --sim")))
    if no_record and record is not None:
        run(lambda: _refuse(InputError("--no-record: not with --record")))
    with flight_interrupts("landing every drone, then disarming") as irq:

        def go() -> Any:
            arena, missions, limit, expected = _plan(config, mission, seconds, sim, seed)
            publisher = _publisher(
                arena,
                config,
                out,
                record,
                no_record,
                record_frames,
                record_format,
                live,
                seed,
                live_image_hz,
            )
            try:
                return _fly(arena, missions, limit, expected, publisher)
            finally:
                if publisher is not None:
                    publisher.close()
                    path = getattr(publisher, "record_path", None)
                    if path is not None:
                        say("fly", f"recorded {path}")

        def _fly(arena: Any, missions: Any, limit: float, expected: float, publisher: Any) -> Any:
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
                    stop=irq.stop,
                    emergency=irq.emergency,
                    progress=lambda t: tick(t, expected),
                    on_event=on_event,
                    sim_camera_stall_s=camera_stall,
                    observer=publisher,
                ), publisher

        result, publisher = run(go)
    summary = result.to_json()
    summary["recording"] = None
    if publisher is not None:
        path = getattr(publisher, "record_path", None)
        summary["recording"] = None if path is None else str(Path(path).resolve())
        summary["recording_dropped_steps"] = publisher.dropped_steps
    _report(summary, as_json=as_json)


def _refuse(err: Exception) -> None:
    raise err


def _publisher(
    arena: Any,
    config: Path,
    out: Path,
    record: Path | None,
    no_record: bool,
    frames: bool,
    record_format: str,
    live: str | None,
    seed: int,
    live_image_hz: float,
) -> Any:
    """The flight's recorder and live view; by default a new recording in ``out``."""
    import sys

    from navlab.apps.record import INSTALL_HINT, default_recording, open_publisher, viz_available

    explicit = record is not None
    if record is None and not no_record:
        if viz_available() or record_format == "ros2":
            suffix = "" if record_format == "mcap" else "-ros2"
            record = default_recording(out, "flight")
            if suffix:
                record = record.with_name(record.stem + suffix)
        else:
            say("fly", f"not recording: the recording needs {INSTALL_HINT} (or pass --no-record)")
    if not explicit and frames and record is None:
        from navlab.errors import InputError

        raise InputError("--record-frames: nothing is recorded (--no-record)")
    choice = record_choice(
        record, live, frames=frames, record_format=record_format, live_image_hz=live_image_hz
    )
    return open_publisher(
        choice,
        arena=arena,
        command=" ".join(["navlab", *sys.argv[1:]]),
        seed=seed,
        lockstep=False,
        arena_file=config,
    )


def _plan(
    config: Path, mission: Path | None, seconds: float, sim: bool, seed: int = 0
) -> tuple[Any, list[Any], float, float]:
    """The arena, one mission per drone, the time limit and the expected duration (s)."""
    from navlab.config import load_arena
    from navlab.errors import InputError
    from navlab.missions import (
        CourseMission,
        FormationError,
        FormationSpec,
        MissionSpec,
        load_flight,
    )

    arena = load_arena(config)
    if mission is None and arena.mission is not None:
        mission = config.parent / arena.mission
    spec = MissionSpec.hover() if mission is None else load_flight(mission)
    starts = [d.start_m for d in arena.drones]
    if isinstance(spec, CourseMission):
        from navlab.apps.course import plan_course_mission

        ensure_kernels()
        course = plan_course_mission(arena, spec, sim=sim, base_dir=config.parent, seed=seed)
        say(
            "fly",
            f"located {len(course.survey.located)} tags in {course.survey.frames} frames; "
            f"planned {len(course.plan.legs)} legs through {len(arena.hoops)} hoops: "
            f"{course.plan.length_m:.2f} m in {course.plan.plan_time_s:.2f} s",
        )
        spec = course.mission
    if isinstance(spec, FormationSpec):
        safety = arena.safety_config(str(config))
        try:
            plan = spec.plan(
                starts, bounds_min_m=safety.bounds_min_m, bounds_max_m=safety.bounds_max_m
            )
        except FormationError as err:
            raise InputError(
                f"{mission}: the {spec.pattern} formation with the {len(starts)} drones of "
                f"{config}: {err}"
            ) from err
        missions = plan.missions()
        expected = plan.duration_s + 8.0
        limit = min(seconds, missions[0].max_duration_s)
    else:
        if spec.kind == "landing" and arena.robot is None:
            raise InputError(
                f"{mission}: a landing mission needs a robot to land on: {config} has no "
                "robot: section (see examples/landing.yaml)"
            )
        if spec.kind == "landing" and len(starts) > 1:
            raise InputError(
                f"{mission}: one drone lands on the robot; {config} has {len(starts)} drones"
            )
        missions = [spec.offset(s[0] - starts[0][0], s[1] - starts[0][1], 0.0) for s in starts]
        limit = min(seconds, spec.max_duration_s)
        expected = spec.expected_duration_s()
    ensure_kernels()
    where = "virtual drones (simulator, real time)" if sim else "real drones"
    say(
        "fly",
        f"{len(missions)} {where} from {config}, mission {spec.name!r}: about "
        f"{expected:.0f} s, landing after {limit:.0f} s at the latest; Ctrl-C lands, "
        "Ctrl-C again or e cuts the motors",
    )
    return arena, missions, limit, expected


def _report(summary: dict[str, Any], *, as_json: bool) -> None:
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
    if summary["emergency"] or summary["interrupted"]:
        if not as_json:
            why = "emergency stop: motors cut" if summary["emergency"] else "interrupted"
            say("fly", f"{why} (exit code 130)")
        raise typer.Exit(130)
    if not all(summary["landed"]) or any(summary["link_lost"]):
        raise typer.Exit(1)
    cut_short = [
        (i, why)
        for i, (ok, why) in enumerate(
            zip(summary["completed"], summary["land_reason"], strict=True)
        )
        if not ok and why != "time"
    ]
    if cut_short:  # a safety landing: the flight did not do what it was asked
        if not as_json:
            for i, why in cut_short:
                say("fly", f"drone {i}: mission cut short ({why or 'not flown'})")
        raise typer.Exit(1)
