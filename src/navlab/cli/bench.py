"""``navlab bench``: speed and accuracy figures (medians over repeats)."""

from __future__ import annotations

from typing import Annotated, Any

import typer
from rich.table import Table

from navlab.cli._common import (
    JsonFlag,
    emit,
    err_console,
    run,
)

__all__ = ["app"]

app = typer.Typer(
    help="Measure speed and accuracy figures (medians over repeats).", no_args_is_help=True
)


@app.command("msp")
def bench_msp(
    as_json: JsonFlag = False,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Repeats (median).")] = 7,
) -> None:
    """Encode time of one SET_RAW_RC frame and parser throughput."""
    from navlab.bench import bench_msp as measure

    result = run(lambda: measure(repeats=repeats))
    if as_json:
        emit(result.to_json())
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


@app.command("sim")
def bench_sim(
    as_json: JsonFlag = False,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Repeats (median).")] = 5,
    no_render: Annotated[bool, typer.Option("--no-render", help="Skip the render timing.")] = False,
) -> None:
    """Simulator steps per second for 1, 10, 50 drones, and render time."""
    from navlab.bench.sim import bench_sim as measure

    result = run(lambda: measure(repeats=repeats, render=not no_render))
    if as_json:
        emit(result.to_json())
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


@app.command("accuracy")
def bench_accuracy(
    as_json: JsonFlag = False,
    frames: Annotated[int, typer.Option("--frames", min=1, help="Frames per case.")] = 40,
    seed: Annotated[int, typer.Option("--seed", help="Random seed.")] = 0,
) -> None:
    """Localization error against simulator truth, and range bias on a second renderer."""
    from navlab.bench.accuracy import bench_accuracy as measure

    result = run(lambda: measure(frames=frames, seed=seed))
    if as_json:
        emit(result)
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


@app.command("detect")
def bench_detect(
    as_json: JsonFlag = False,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Repeats (median).")] = 20,
) -> None:
    """WhyCon speed beside OpenCV ArUco and AprilTag (same frames), moving-sequence p99/max."""
    from navlab.bench.detect import bench_detect as measure

    result = run(lambda: measure(repeats=repeats))
    if as_json:
        emit(result)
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


@app.command("pipeline")
def bench_pipeline(
    as_json: JsonFlag = False,
    drones: Annotated[
        str, typer.Option("--drones", help="Drone counts, comma-separated (each 1..50).")
    ] = "1,3,10,30",
    seed: Annotated[int, typer.Option("--seed", help="Simulator seed.")] = 0,
) -> None:
    """Per-stage compute of the closed loop per frame with N drones (medians, ms)."""
    from navlab.bench.pipeline import PAPER_MS
    from navlab.bench.pipeline import bench_pipeline as measure
    from navlab.errors import InputError

    def go() -> Any:
        try:
            counts = [int(v) for v in drones.split(",") if v.strip()]
        except ValueError as err:
            raise InputError(f"--drones must be comma-separated integers, got {drones!r}") from err
        if not counts or not all(1 <= c <= 50 for c in counts):
            raise InputError(f"--drones: each count must be within 1..50, got {drones!r}")
        return measure(counts, seed=seed, progress=lambda m: err_console.print(f"bench: {m}"))

    result = run(go)
    if as_json:
        emit(result.to_json())
        return
    table = Table(title="Pipeline compute per frame (median, ms; lockstep, this machine)")
    for col in ("drones", "detect", "identify", "estimate", "control", "encode", "compute"):
        table.add_column(col)
    for n, row in result.drones.items():
        table.add_row(
            n,
            *(f"{row[k]:.3f}" for k in ("detect", "identify", "estimate", "control", "encode")),
            f"{row['compute_ms']:.3f}",
        )
    table.add_row(
        "paper (3)", "12", f"{PAPER_MS['identify']:g}", "", f"{PAPER_MS['control']:g}", "", ""
    )
    err_console.print(table)


@app.command("plan")
def bench_plan(
    as_json: JsonFlag = False,
    seeds: Annotated[int, typer.Option("--seeds", min=1, help="Seeds 0..N-1 (median).")] = 10,
    long_budget: Annotated[
        float, typer.Option("--long-budget", min=0.01, help="Reference run per leg, s.")
    ] = 5.0,
) -> None:
    """RRT*, Informed RRT* and BIT* through three hoops: time to a solution, to 5 %, lengths."""
    from navlab.bench.plan import bench_plan as measure

    def go() -> Any:
        return measure(
            seeds=seeds,
            long_budget_s=long_budget,
            progress=None if as_json else lambda m: err_console.print(f"bench: {m}"),
        )

    result = run(go)
    if as_json:
        emit(result.to_json())
        return
    table = Table(title=f"planning, three hoops (medians of {result.seeds} seeds, legs summed)")
    for col in ("planner", "first solution", "within 5 %", "length", "plan time"):
        table.add_column(col)
    for name, f in result.planners.items():
        reach = "-" if f.within_5pct_s is None else f"{f.within_5pct_s:.3f} s"
        first = "-" if f.first_solution_s is None else f"{f.first_solution_s:.3f} s"
        table.add_row(name, first, reach, f"{f.length_m:.3f} m", f"{f.plan_s:.3f} s")
    err_console.print(table)
    s = result.scene
    err_console.print(
        f"plan_hoops (rrtstar): plan time median {s['plan_time_s']['median']} s, max "
        f"{s['plan_time_s']['max']} s (target ≤ 1 s); length / long run median "
        f"{s['length_ratio']['median']}, max {s['length_ratio']['max']} (target ≤ 1.05); "
        f"min clearance {s['min_clearance_m']} m; every hoop passed: {s['through_inside']}"
    )


@app.command("live")
def bench_live(
    as_json: JsonFlag = False,
    frames: Annotated[int, typer.Option("--frames", min=1, help="Frames per repeat.")] = 240,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Repeats (interleaved).")] = 3,
) -> None:
    """What the live view and the recording add to the loop per frame (medians, p95)."""
    from navlab.apps.record import INSTALL_HINT, viz_available
    from navlab.errors import InputError

    def go() -> Any:
        if not viz_available():
            raise InputError(f"navlab bench live needs the live view extra: {INSTALL_HINT}")
        from navlab.bench.live import bench_live as measure

        return measure(
            frames=frames,
            repeats=repeats,
            progress=None if as_json else lambda m: err_console.print(f"bench: {m}"),
        )

    result = run(go)
    if as_json:
        emit(result.to_json())
        return
    table = Table(title=f"loop time per frame at {result.fps:g} fps ({result.frames} frames each)")
    for col in ("variant", "median", "p95", "added (median)", "added (p95)"):
        table.add_column(col)
    for name, row in result.loop_ms.items():
        added = result.cost_ms.get(name)
        table.add_row(
            name, f"{row['median']:.3f} ms", f"{row['p95']:.3f} ms",
            "" if added is None else f"{added['median']:+.3f} ms",
            "" if added is None else f"{added['p95']:+.3f} ms",
        )  # fmt: skip
    err_console.print(table)
    err_console.print(
        f"viewer subscribed: {result.subscribed} ({result.messages} messages); "
        f"steps dropped by the publisher: {result.dropped_steps}; target: live ≤ 0.2 ms"
    )
