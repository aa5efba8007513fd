"""The ``navlab`` command: parses arguments, calls one runtime function, maps errors to exit codes.

Exit codes: 0 success, 1 a run that failed its purpose, 2 bad input (arguments,
files, config, unreachable addresses). ``--json`` prints exactly one JSON object on
stdout; everything for humans goes to stderr.
"""

from __future__ import annotations

import contextlib
import json
import logging
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from enum import StrEnum
from pathlib import Path
from types import FrameType
from typing import Annotated, Any, NoReturn

import typer
from rich.console import Console
from rich.table import Table

from navlab import __version__
from navlab.errors import InputError, NavlabError
from navlab.files import write_atomic

__all__ = ["app", "main"]

err_console = Console(stderr=True)

app = typer.Typer(
    name="navlab",
    help="Localize and fly nano drones indoors from overhead cameras; simulator included.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
sim_app = typer.Typer(
    help="The simulator: virtual Plutos that speak MSP, camera frames.", no_args_is_help=True
)
drone_app = typer.Typer(
    help="Talk to one drone over MSP (HOST[:PORT], port 23 by default).", no_args_is_help=True
)
bench_app = typer.Typer(
    help="Measure speed and accuracy figures (medians over repeats).", no_args_is_help=True
)
app.add_typer(sim_app, name="sim")
app.add_typer(drone_app, name="drone")
app.add_typer(bench_app, name="bench")
markers_app = typer.Typer(help="Printable markers.", no_args_is_help=True)
calibrate_app = typer.Typer(
    help="Camera calibration: intrinsics, extrinsics, z correction.", no_args_is_help=True
)
app.add_typer(markers_app, name="markers")
app.add_typer(calibrate_app, name="calibrate")

JsonFlag = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]


def _fail(message: str, code: int) -> NoReturn:
    err_console.print(f"[bold red]error:[/] {message}", highlight=False)
    raise typer.Exit(code)


def _run(fn: Callable[[], Any]) -> Any:
    """Call ``fn``; navlab errors become one message and an exit code (2 input, 1 run)."""
    try:
        return fn()
    except InputError as err:
        _fail(str(err), 2)
    except NavlabError as err:
        _fail(str(err), 1)
    except KeyboardInterrupt:
        _fail("interrupted", 1)


def _emit(payload: dict[str, Any]) -> None:
    sys.stdout.write(json.dumps(payload, sort_keys=False) + "\n")
    sys.stdout.flush()


def _stop_on_signals() -> threading.Event:
    """An event set by Ctrl-C / SIGTERM, so long-running commands can finish cleanly."""
    stop = threading.Event()

    def handler(signum: int, frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def _version(value: bool) -> None:
    if value:
        typer.echo(f"navlab {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
    verbose: Annotated[
        bool, typer.Option("--verbose", "-v", help="Log progress to stderr.")
    ] = False,
) -> None:
    logging.basicConfig(
        level=logging.INFO if verbose else logging.WARNING,
        format="%(asctime)s %(name)s: %(message)s",
        stream=sys.stderr,
    )


# -- demo ---------------------------------------------------------------------------------
class DemoName(StrEnum):
    """Demos available in this version."""

    hover = "hover"
    waypoints = "waypoints"
    drift = "drift"
    link = "link"
    all = "all"


ConfigOption = Annotated[
    Path | None,
    typer.Option("--config", help="Arena YAML (drones, camera, sim:, control: gains, ...)."),
]


@app.command()
def demo(
    name: Annotated[
        DemoName,
        typer.Argument(help="Which demo; 'all' runs drift, hover and waypoints."),
    ] = DemoName.all,
    drones: Annotated[
        int, typer.Option("--drones", help="Number of drones (flight and link demos).")
    ] = 1,
    seconds: Annotated[
        float | None,
        typer.Option("--seconds", help="Length of the hover (default 20) or drift (10), s."),
    ] = None,
    seed: Annotated[int, typer.Option("--seed", help="Random seed (lockstep demos).")] = 0,
    config: ConfigOption = None,
    out: Annotated[
        Path, typer.Option("--out", help="Directory for figures, logs and metrics.json.")
    ] = Path("navlab-out"),
    as_json: JsonFlag = False,
) -> None:
    """Fly the paper's experiments against the built-in simulator (no hardware needed).

    hover: take off, hold 1 m for 20 s, land. waypoints: the A/B/C 1 m steps. drift:
    neutral sticks without external control. link: virtual Plutos over TCP.
    """
    from navlab.config import load_arena
    from navlab.runtime import run_drift_demo, run_flight_demo, run_link_demo

    def go() -> dict[str, Any]:
        arena = None if config is None else load_arena(config)
        results: dict[str, Any] = {}
        if name == DemoName.link:
            say = None if as_json else (lambda msg: err_console.print(f"[cyan]link demo:[/] {msg}"))
            link = run_link_demo(drones, progress=say)
            results["link"] = link.to_json()
            if not as_json:
                _print_link_table(link)
        if name in (DemoName.drift, DemoName.all):
            drift_s = 10.0 if seconds is None else seconds
            drift = run_drift_demo(seconds=drift_s, seed=seed, out=out / "drift")
            results["drift"] = drift.to_json()
            if not as_json:
                err_console.print(
                    f"[cyan]drift demo:[/] neutral sticks for {drift_s:g} s (seed {seed}): "
                    f"max drift {drift.max_drift_m:.2f} m, left 0.5 m after "
                    f"{'-' if drift.left_radius_s is None else f'{drift.left_radius_s:.1f} s'}; "
                    f"figure {drift.figure}"
                )
        for kind in ("hover", "waypoints"):
            if name not in (kind, DemoName.all):
                continue
            with _progress(f"{kind} demo", enabled=not as_json) as tick:
                flight = run_flight_demo(
                    kind,
                    seed=seed,
                    out=out / kind,
                    drones=drones,
                    arena=arena,
                    seconds=seconds if kind == "hover" else None,
                    progress=tick,
                )
            results[kind] = flight.to_json()
            if not as_json:
                _print_flight_table(kind, results[kind])
        write_atomic(out / "metrics.json", json.dumps(results, indent=2))
        return results

    results = _run(go)
    if as_json:
        _emit(results if len(results) > 1 else next(iter(results.values())))
    if not all(r.get("ok", True) for r in results.values()):
        raise typer.Exit(1)


@contextlib.contextmanager
def _progress(label: str, *, enabled: bool) -> Iterator[Callable[[float, float], None]]:
    """A rich progress bar over simulated (or wall-clock) seconds; a no-op when disabled."""
    if not enabled:
        yield lambda t, total: None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("[cyan]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:.1f}/{task.total:.0f} s"),
        TimeElapsedColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=1.0)
        last = [-1.0]

        def tick(t: float, total: float) -> None:
            if t - last[0] >= 0.25:
                last[0] = t
                bar.update(task, completed=min(t, total), total=total)

        yield tick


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


@app.command()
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

    stop = _stop_on_signals()

    def go() -> Any:
        arena = load_arena(config)
        spec = MissionSpec.hover() if mission is None else load_mission(mission)
        starts = [d.start_m for d in arena.drones]
        missions = [spec.offset(s[0] - starts[0][0], s[1] - starts[0][1], 0.0) for s in starts]
        with _progress("flying", enabled=not as_json) as tick:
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

    result = _run(go)
    summary = result.to_json()
    if as_json:
        _emit(summary)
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


# -- tune ---------------------------------------------------------------------------------
class TuneAxis(StrEnum):
    """Axes ``navlab tune`` can tune."""

    x = "x"
    y = "y"
    z = "z"
    all = "all"


class TuneMethod(StrEnum):
    """Tuning methods."""

    relay = "relay"
    iterative = "iterative"


@app.command()
def tune(
    config: Annotated[
        Path | None, typer.Argument(help="Arena YAML (default: the paper's arena, --sim).")
    ] = None,
    axis: Annotated[TuneAxis, typer.Option("--axis", help="Axis to tune.")] = TuneAxis.all,
    method: Annotated[
        TuneMethod, typer.Option("--method", help="Relay (ZN rules + model) or iterative.")
    ] = TuneMethod.relay,
    rule: Annotated[
        str,
        typer.Option(
            "--rule",
            help="Relay rules to fly, comma-separated (p, pi, pd, classic_pid, pessen, "
            "some_overshoot, no_overshoot, simc, h2, h2_robust) or all.",
        ),
    ] = "all",
    sim: Annotated[bool, typer.Option("--sim", help="Fly the lockstep simulator.")] = False,
    seed: Annotated[int, typer.Option("--seed", help="Simulator seed.")] = 0,
    out: Annotated[
        Path | None, typer.Option("--out", help="Directory for the step and relay figures.")
    ] = None,
    save: Annotated[
        Path | None,
        typer.Option("--save", help="Write the best gains into this config's control:."),
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Auto-tune the position PIDs: relay experiment + rule table, or the iterative tuner.

    Each rule is flown as a step (1 m in x/y, 0.5 m in z) beside the shipped defaults.
    """
    from navlab.config import load_arena
    from navlab.runtime.flight_demo import paper_arena
    from navlab.runtime.tune import AXES, run_tune, save_gains

    stop = _stop_on_signals()

    def go() -> Any:
        if config is None and not sim:
            raise InputError(
                "drones.0.address: no arena file given; pass CONFIG with the drone's "
                "address, or use --sim"
            )
        arena = paper_arena() if config is None else load_arena(config)
        axes = AXES if axis == TuneAxis.all else (axis.value,)
        rules = None if rule == "all" else [r.strip() for r in rule.split(",") if r.strip()]
        with _progress("tuning", enabled=not as_json) as tick:
            result = run_tune(
                arena, axes=axes, method=method.value, rules=rules, sim=sim, seed=seed, out=out,
                base_dir=None if config is None else config.parent, stop=stop, progress=tick,
            )  # fmt: skip
        if save is not None:
            save_gains(save, result.best_gains())
        return result

    result = _run(go)
    summary = result.to_json()
    if save is not None:
        summary["saved"] = str(save)
    if as_json:
        _emit(summary)
        return
    for name, a in summary["axes"].items():
        title = f"{name}: Ku {a['ku']}, Tu {a['tu_s']} s" if a["ku"] is not None else name
        table = Table(title=f"tune {title} (best: {a['best']})")
        for col in ("rule", "kp", "ki", "kd", "hold RMS", "overshoot", "settle"):
            table.add_column(col)
        for rname, r in [*a["rules"].items(), ("default", a["default"])]:
            hold = "-" if r["hold_rms_m"] is None else f"{100 * r['hold_rms_m']:.2f} cm"
            settle = "-" if r["settle_s"] is None else f"{r['settle_s']:.2f} s"
            over = "-" if r["overshoot_pct"] is None else f"{r['overshoot_pct']:.0f} %"
            table.add_row(
                rname, f"{r['kp']:.4g}", f"{r['ki']:.4g}", f"{r['kd']:.4g}", hold, over, settle
            )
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


# -- sim ----------------------------------------------------------------------------------
@sim_app.command("serve")
def sim_serve(
    drones: Annotated[int, typer.Option("--drones", help="Number of virtual drones.")] = 1,
    host: Annotated[
        str, typer.Option("--host", help="Interface to bind (loopback by default).")
    ] = "127.0.0.1",
    base_port: Annotated[
        int, typer.Option("--base-port", help="Drone i listens on BASE_PORT + i.")
    ] = 2323,
) -> None:
    """Serve virtual Plutos on TCP until Ctrl-C; each speaks MSP like a real one on port 23."""
    from navlab.runtime import serve_simulated_drones

    stop = _stop_on_signals()

    def ready(server: Any) -> None:
        table = Table(title=f"{drones} virtual Pluto(s), simulated in real time; Ctrl-C stops")
        table.add_column("drone")
        table.add_column("address")
        for i, port in enumerate(server.ports):
            table.add_row(str(i), f"tcp://{host}:{port}")
        err_console.print(table)

    _run(
        lambda: serve_simulated_drones(
            drones, host=host, base_port=base_port, stop=stop, on_ready=ready
        )
    )
    err_console.print("stopped")


@sim_app.command("render")
def sim_render(
    config: Annotated[
        Path | None, typer.Option("--config", help="Arena YAML (default: a demo arena).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", help="Image to write (PNG, JPEG...).")
    ] = Path("frame.png"),
    seed: Annotated[int, typer.Option("--seed", help="Random seed (noise, floor).")] = 0,
    camera: Annotated[int, typer.Option("--camera", help="Which camera of the arena.")] = 0,
    as_json: JsonFlag = False,
) -> None:
    """Render one frame from the virtual overhead camera and print its ground truth."""
    from navlab.config import load_arena
    from navlab.runtime.render_frame import render_arena

    def go() -> Any:
        arena = None if config is None else load_arena(config)
        return render_arena(
            arena, out=out, seed=seed, camera_index=camera, source=str(config or "demo arena")
        )

    result = _run(go)
    if as_json:
        _emit(result.to_json())
        return
    table = Table(
        title=f"rendered {result.camera['width']}×{result.camera['height']} → {result.image_path}"
    )
    for col in ("id", "center px", "position m", "visible"):
        table.add_column(col)
    for m in result.markers:
        u, v = m["center_px"]
        table.add_row(
            str(m["id"]),
            f"{u:.2f}, {v:.2f}",
            ", ".join(f"{x:.3f}" for x in m["position_m"]),
            str(m["visible"]),
        )
    err_console.print(table)


# -- drone --------------------------------------------------------------------------------
Address = Annotated[
    str, typer.Argument(help="HOST[:PORT] or tcp://HOST:PORT (port 23 by default).")
]
Timeout = Annotated[float, typer.Option("--timeout", help="Connection and reply timeout, s.")]
Seconds = Annotated[
    float | None, typer.Option("--seconds", help="How long to hold (default: until Ctrl-C).")
]


@drone_app.command("status")
def drone_status(address: Address, as_json: JsonFlag = False, timeout: Timeout = 2.0) -> None:
    """Firmware, armed state, modes, battery, attitude and altitude (sends no RC)."""
    from navlab.runtime import drone_status as read_status

    status = _run(lambda: read_status(address, timeout_s=timeout))
    if as_json:
        _emit(status.to_json())
        return
    table = Table(title=f"drone at {status.address}", show_header=False)
    for key, value in status.to_json().items():
        table.add_row(key, _fmt(value))
    err_console.print(table)


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.3f}"
    if isinstance(value, dict):
        return ", ".join(f"{k}={v}" for k, v in value.items())
    return str(value)


@drone_app.command("arm")
def drone_arm(address: Address, seconds: Seconds = None, timeout: Timeout = 2.0) -> None:
    """Arm on the ground (throttle low), hold until Ctrl-C or --seconds, then disarm."""
    from navlab.runtime import hold_armed

    stop = _stop_on_signals()
    if not _run(lambda: hold_armed(address, seconds=seconds, stop=stop, timeout_s=timeout)):
        _fail(f"drone at {address} did not arm (is it level, on the ground, battery ok?)", 1)


@drone_app.command("disarm")
def drone_disarm(address: Address, timeout: Timeout = 2.0) -> None:
    """Disarm now (motors stop: only on the ground!)."""
    from navlab.runtime.drone_ops import disarm_drone

    if not _run(lambda: disarm_drone(address, timeout_s=timeout)):
        _fail(f"drone at {address} did not report disarmed", 1)


@drone_app.command("takeoff")
def drone_takeoff(address: Address, seconds: Seconds = None, timeout: Timeout = 2.0) -> None:
    """Take off (Pluto command), hover in altitude hold until Ctrl-C or --seconds, then land."""
    from navlab.runtime import takeoff_and_hover

    stop = _stop_on_signals()
    if not _run(lambda: takeoff_and_hover(address, seconds=seconds, stop=stop, timeout_s=timeout)):
        _fail(f"drone at {address} did not take off", 1)


@drone_app.command("land")
def drone_land(address: Address, timeout: Timeout = 2.0) -> None:
    """Land a flying drone (without disarming it first) and wait until it disarms."""
    from navlab.runtime import land_drone

    if not _run(lambda: land_drone(address, timeout_s=timeout)):
        _fail(f"drone at {address} did not report disarmed after landing", 1)


# -- detect -------------------------------------------------------------------------------
@app.command()
def detect(
    source: Annotated[
        str, typer.Argument(help="Camera index or /dev/videoN, video, image, folder or glob.")
    ],
    calib: Annotated[
        Path | None, typer.Option("--calib", help="ROS camera_info YAML: adds position_m.")
    ] = None,
    outer: Annotated[
        float, typer.Option("--outer", help="Outer diameter of the markers, m.")
    ] = 0.122,
    inner: Annotated[float, typer.Option("--inner", help="Inner (white) diameter, m.")] = 0.050,
    bits: Annotated[
        int, typer.Option("--bits", help="WhyCode bits to decode ids (0: plain WhyCon).")
    ] = 0,
    frames: Annotated[
        int | None, typer.Option("--frames", help="Stop after this many frames.")
    ] = None,
    annotate: Annotated[
        Path | None, typer.Option("--annotate", help="Write the last frame, annotated.")
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Detect WhyCon markers in frames; with --calib, also their 3D position in the camera frame."""
    from navlab.runtime.detect import run_detect

    def go() -> Any:
        return run_detect(
            source,
            calib=calib,
            outer_m=outer,
            inner_m=inner,
            identity_bits=bits,
            max_frames=frames,
            annotate_path=annotate,
        )

    result = _run(go)
    if as_json:
        _emit(result.to_json())
        return
    for frame in result.frames:
        err_console.print(
            f"frame {frame['seq']} t={frame['t']:.3f} s: {len(frame['markers'])} marker(s)"
        )
        for m in frame["markers"]:
            pos = (
                ""
                if m["position_m"] is None
                else "  at " + ", ".join(f"{v:.3f}" for v in m["position_m"]) + " m"
            )
            ident = "" if m["id"] is None else f"  id {m['id']}"
            err_console.print(
                f"  ({m['center_px'][0]:.2f}, {m['center_px'][1]:.2f}) px{ident}{pos}"
            )


# -- markers and calibration ------------------------------------------------------------
@markers_app.command("make")
def markers_make(
    output: Annotated[Path, typer.Option("-o", "--output", help="FILE.pdf or FILE.png")],
    outer: Annotated[float, typer.Option("--outer", help="Outer diameter of the ring, m.")] = 0.122,
    inner: Annotated[
        float, typer.Option("--inner", help="Diameter of the white centre, m.")
    ] = 0.050,
    marker_id: Annotated[
        int | None, typer.Option("--id", help="WhyCode identity (needs --bits).")
    ] = None,
    bits: Annotated[int | None, typer.Option("--bits", help="WhyCode bits (2..16).")] = None,
    dpi: Annotated[int, typer.Option("--dpi", min=72, max=2400, help="PNG resolution.")] = 600,
) -> None:
    """Write a printable WhyCon (or WhyCode) marker at true size: print at 100 %."""
    from navlab.vision.printing import save_marker
    from navlab.vision.whycode import whycode_texture

    def go() -> Path:
        texture = None
        if (marker_id is None) != (bits is None):
            raise InputError("--id and --bits go together (a WhyCode marker needs both)")
        if marker_id is not None and bits is not None:
            texture = whycode_texture(marker_id, bits, 1024, paper_scale=1.0)
        caption = (
            None
            if texture is None
            else f"WhyCode id {marker_id} ({bits} bits), outer {outer * 1000:.0f} mm"
        )
        return save_marker(
            output, outer_m=outer, inner_m=inner, code_texture=texture, caption=caption, dpi=dpi
        )

    path = _run(go)
    err_console.print(f"wrote {path}: print it at 100 % (actual size) and check the 50 mm bar")


def _board(board: str) -> tuple[int, int]:
    try:
        cols_text, rows_text = board.lower().split("x")
        cols, rows = int(cols_text), int(rows_text)
    except ValueError:
        raise InputError(
            f"--board must be COLSxROWS (inner corners), e.g. 9x6; got {board!r}"
        ) from None
    if cols < 2 or rows < 2:
        raise InputError(f"--board {board}: need at least 2x2")
    return cols, rows


@calibrate_app.command("intrinsics")
def calibrate_intrinsics_cmd(
    source: Annotated[str, typer.Argument(help="Images (file, folder, glob) or a video file.")],
    board: Annotated[
        str, typer.Option("--board", help="COLSxROWS inner corners (ChArUco: squares).")
    ],
    square: Annotated[float, typer.Option("--square", help="Square side, m.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="camera.yaml (ROS camera_info)")],
    fisheye: Annotated[bool, typer.Option("--fisheye", help="Fit the equidistant model.")] = False,
    charuco: Annotated[
        bool, typer.Option("--charuco", help="The board is a ChArUco board.")
    ] = False,
    name: Annotated[str, typer.Option("--name", help="camera_name in the file.")] = "navlab_camera",
    as_json: JsonFlag = False,
) -> None:
    """Calibrate intrinsics from checkerboard or ChArUco views; write ROS camera_info YAML."""
    from navlab.vision.calibration import (
        BoardKind,
        BoardSpec,
        calibrate_intrinsics,
        write_camera_info,
    )
    from navlab.vision.sources import open_source

    def go() -> dict[str, Any]:
        cols, rows = _board(board)
        if not square > 0.0:
            raise InputError(f"--square must be positive, got {square}")
        spec = BoardSpec(
            cols, rows, square, BoardKind.CHARUCO if charuco else BoardKind.CHECKERBOARD
        )
        with contextlib.closing(open_source(source)) as frames:
            result = calibrate_intrinsics((f.image for f in frames), spec, fisheye=fisheye)
        write_camera_info(result.camera, output, name=name)
        cam = result.camera
        return {
            "output": str(output),
            "rms_px": round(result.rms_px, 4),
            "views_used": result.views_used,
            "views_rejected": result.views_rejected,
            "fx": cam.fx,
            "fy": cam.fy,
            "cx": cam.cx,
            "cy": cam.cy,
            "distortion_model": cam.distortion.value,
            "coefficients": list(cam.coefficients),
        }

    summary = _run(go)
    if as_json:
        _emit(summary)
    else:
        err_console.print(
            f"wrote {summary['output']}: fx {summary['fx']:.1f} fy {summary['fy']:.1f} px, "
            f"rms {summary['rms_px']:.3f} px over {summary['views_used']} views"
        )


@calibrate_app.command("extrinsics")
def calibrate_extrinsics_cmd(
    source: Annotated[str, typer.Argument(help="Frames showing the reference markers.")],
    calib: Annotated[Path, typer.Option("--calib", help="camera_info YAML (intrinsics).")],
    markers: Annotated[
        Path, typer.Option("--markers", help="YAML: reference_markers with position_m.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Where to write world_T_camera.")],
    outer: Annotated[
        float, typer.Option("--outer", help="Reference marker outer diameter, m.")
    ] = 0.122,
    inner: Annotated[
        float, typer.Option("--inner", help="Reference marker inner diameter, m.")
    ] = 0.050,
    frames: Annotated[int, typer.Option("--frames", min=1, help="Frames to average.")] = 20,
    as_json: JsonFlag = False,
) -> None:
    """world_T_camera from ≥ 3 (best 4+) floor markers at measured positions (rigid 3D fit)."""
    from navlab.runtime.calibrate import calibrate_extrinsics

    result = _run(
        lambda: calibrate_extrinsics(
            source, calib, markers, output, outer_m=outer, inner_m=inner, frames=frames
        )
    )
    if as_json:
        _emit(result)
    else:
        err_console.print(f"wrote {output}: residual {result['residual_rms_m'] * 1e3:.1f} mm rms")


@calibrate_app.command("zfit")
def calibrate_zfit_cmd(
    source: Annotated[str, typer.Argument(help="Frames of a marker moved at constant height.")],
    calib: Annotated[Path, typer.Option("--calib", help="camera_info YAML (intrinsics).")],
    height: Annotated[
        float, typer.Option("--height", help="The marker's true height above the floor, m.")
    ],
    output: Annotated[Path, typer.Option("-o", "--output", help="Where to write the correction.")],
    extrinsics: Annotated[
        Path | None, typer.Option("--extrinsics", help="world_T_camera file.")
    ] = None,
    outer: Annotated[float, typer.Option("--outer", help="Marker outer diameter, m.")] = 0.122,
    inner: Annotated[float, typer.Option("--inner", help="Marker inner diameter, m.")] = 0.050,
    as_json: JsonFlag = False,
) -> None:
    """Fit the paper's z correction surface across the field (and report what it still gains)."""
    from navlab.runtime.calibrate import fit_z_correction

    result = _run(
        lambda: fit_z_correction(
            source, calib, extrinsics, height, output, outer_m=outer, inner_m=inner
        )
    )
    if as_json:
        _emit(result)
    else:
        err_console.print(
            f"wrote {output}: mean |z error| {result['z_mean_abs_before_m'] * 1e3:.1f} mm → "
            f"{result['z_mean_abs_after_m'] * 1e3:.1f} mm over {result['readings']} readings"
        )


# -- bench --------------------------------------------------------------------------------
@bench_app.command("msp")
def bench_msp(
    as_json: JsonFlag = False,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Repeats (median).")] = 7,
) -> None:
    """Encode time of one SET_RAW_RC frame and parser throughput."""
    from navlab.bench import bench_msp as run

    result = _run(lambda: run(repeats=repeats))
    if as_json:
        _emit(result.to_json())
        return
    table = Table(title="MSP codec (median over repeats)")
    table.add_column("figure")
    table.add_column("value")
    table.add_column("target")
    table.add_row(
        "encode SET_RAW_RC", f"{result.encode_us:.2f} µs", "≤ 10 µs (paper: 190 ms/packet)"
    )
    table.add_row("parse telemetry", f"{result.parse_mb_s:.2f} MB/s", "≥ 2 MB/s")
    table.add_row("parse with 10% garbage", f"{result.parse_garbage_mb_s:.2f} MB/s", "")
    err_console.print(table)


@bench_app.command("sim")
def bench_sim(
    as_json: JsonFlag = False,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Repeats (median).")] = 5,
    no_render: Annotated[bool, typer.Option("--no-render", help="Skip the render timing.")] = False,
) -> None:
    """Simulator steps per second for 1, 10, 50 drones, and render time."""
    from navlab.bench.sim import bench_sim as run

    result = _run(lambda: run(repeats=repeats, render=not no_render))
    if as_json:
        _emit(result.to_json())
        return
    table = Table(title=f"simulator (dt {result.dt_s * 1e3:g} ms, median of {result.repeats})")
    table.add_column("figure")
    table.add_column("value")
    table.add_column("target")
    for n, rate in result.steps_per_s.items():
        target = "≥ 20× real time" if n == "50" else ""
        table.add_row(
            f"{n} drones",
            f"{rate:,.0f} steps/s ({result.realtime_factor[n]:.0f}× real time)",
            target,
        )
    for res, ms in result.render_ms.items():
        table.add_row(
            f"render {res}, 10 markers", f"{ms:.2f} ms", "≤ 5 ms" if res == "640x480" else "≤ 10 ms"
        )
    err_console.print(table)


@bench_app.command("accuracy")
def bench_accuracy(
    as_json: JsonFlag = False,
    frames: Annotated[int, typer.Option("--frames", min=1, help="Frames per case.")] = 40,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
) -> None:
    """Localization error against simulator truth, and range bias on a second renderer."""
    from navlab.bench.accuracy import bench_accuracy as run

    result = _run(lambda: run(frames=frames, seed=seed))
    if as_json:
        _emit(result)
        return
    table = Table(
        title="localization error (640×480, 95° lens, markers 0.5–2.5 m below the camera)"
    )
    for col in ("markers", "detected", "mean xy mm", "mean z mm", "p95 xy mm", "at 2 m: xy / z mm"):
        table.add_column(col)
    for name, case in result["cases"].items():
        a, b = case["all"], case["at_2m"]
        at2 = (
            f"{b['mean_m']['horizontal'] * 1e3:.1f} / {b['mean_m']['z'] * 1e3:.1f}"
            if b["n"]
            else "-"
        )
        table.add_row(
            name, f"{case['detected_pct']:.1f} %", f"{a['mean_m']['horizontal'] * 1e3:.1f}",
            f"{a['mean_m']['z'] * 1e3:.1f}", f"{a['p95_m']['horizontal'] * 1e3:.1f}",
            at2,
        )  # fmt: skip
    err_console.print(table)
    second = Table(
        title="second renderer (ray-cast, plumb_bob, fx 380 px): 55 mm markers at 1–2.5 m"
    )
    for col in ("lens blur σ", "detected", "range bias", "mean |depth| mm", "p95 |depth| mm"):
        second.add_column(col)
    for blur, case in result["raycast"].items():
        if "range_bias_pct" not in case:
            second.add_row(f"{blur} px", f"{case['detected_pct']:.1f} %", "-", "-", "-")
            continue
        second.add_row(
            f"{blur} px", f"{case['detected_pct']:.1f} %", f"{case['range_bias_pct']:+.3f} %",
            f"{case['depth_mean_m'] * 1e3:.1f}", f"{case['depth_p95_m'] * 1e3:.1f}",
        )  # fmt: skip
    err_console.print(second)
    z = result["zfit"]
    if "z_mean_abs_before_m" in z:
        err_console.print(
            "z correction surface (paper): mean |z error| "
            f"{z['z_mean_abs_before_m'] * 1e3:.1f} mm → "
            f"{z['z_mean_abs_after_m'] * 1e3:.1f} mm on held-out readings"
        )


@bench_app.command("detect")
def bench_detect(
    as_json: JsonFlag = False,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Repeats (median).")] = 20,
) -> None:
    """WhyCon speed beside OpenCV ArUco and AprilTag (same frames), moving-sequence p99/max."""
    from navlab.bench.detect import bench_detect as run

    result = _run(lambda: run(repeats=repeats))
    if as_json:
        _emit(result)
        return
    load = ", ".join(f"{v:.2f}" for v in result["load_avg"])
    table = Table(title=f"marker detection, median of {result['repeats']} (ms), load {load}")
    for col in (
        "frame",
        "markers",
        "WhyCon track",
        "WhyCon full",
        "WhyCon steady",
        "WhyCon cold",
        "ArUco",
        "AprilTag",
        "ArUco / full",
        "ArUco / steady",
    ):
        table.add_column(col)
    for c in result["cases"]:
        april = "-" if c["apriltag_ms"] is None else f"{c['apriltag_ms']:.2f}"
        table.add_row(
            f"{c['width']}x{c['height']}", str(c["markers"]), f"{c['whycon_track_ms']:.3f}",
            f"{c['whycon_full_ms']:.3f}", f"{c['whycon_steady_ms']:.3f}",
            f"{c['whycon_cold_ms']:.2f}", f"{c['aruco_ms']:.2f}", april,
            f"{c['aruco_ratio_full']}×", f"{c['aruco_ratio_steady']}×",
        )  # fmt: skip
    err_console.print(table)
    for c in result["cases"]:
        if c["whycon_p99_ms"] is None:
            continue
        reacquire = ", ".join(f"{k}: {v}" for k, v in c["reacquire_frames"].items())
        err_console.print(
            f"moving sequence {c['width']}x{c['height']}, {c['markers']} markers: per frame "
            f"p50 {c['whycon_p50_ms']:.3f}, p99 {c['whycon_p99_ms']:.3f}, "
            f"max {c['whycon_max_ms']:.3f} ms; frames to re-acquire a marker hidden for "
            f"1, 5, 30 frames: {reacquire}"
        )


def main() -> None:
    """Entry point of the ``navlab`` console script."""
    app()


if __name__ == "__main__":
    main()
