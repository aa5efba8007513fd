"""``navlab demo``: the paper's experiments against the built-in simulator."""

from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from navlab.cli._common import (
    JsonFlag,
    emit,
    err_console,
    progress,
    run,
)
from navlab.files import write_atomic

__all__ = ["demo"]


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
    from navlab.apps import run_drift_demo, run_flight_demo, run_link_demo
    from navlab.config import load_arena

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
            with progress(f"{kind} demo", enabled=not as_json) as tick:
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

    results = run(go)
    if as_json:
        emit(results if len(results) > 1 else next(iter(results.values())))
    if not all(r.get("ok", True) for r in results.values()):
        raise typer.Exit(1)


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
