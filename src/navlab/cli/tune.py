"""``navlab tune``: auto-tune the position PIDs (relay + rules, or iterative)."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from navlab.cli._common import (
    JsonFlag,
    emit,
    ensure_kernels,
    err_console,
    progress,
    run,
    say,
    stop_on_signals,
)
from navlab.errors import InputError

__all__ = ["tune"]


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
    from navlab.apps.flight_demo import paper_arena
    from navlab.apps.tune import AXES, run_tune, save_gains
    from navlab.config import load_arena

    stop = stop_on_signals("landing and ending the tuning")

    def go() -> Any:
        if config is None and not sim:
            raise InputError(
                "drones.0.address: no arena file given; pass CONFIG with the drone's "
                "address, or use --sim"
            )
        arena = paper_arena() if config is None else load_arena(config)
        axes = AXES if axis == TuneAxis.all else (axis.value,)
        rules = None if rule == "all" else [r.strip() for r in rule.split(",") if r.strip()]
        if sim:
            ensure_kernels()
        with progress("tuning", enabled=True, clock="simulated" if sim else "") as tick:
            result = run_tune(
                arena, axes=axes, method=method.value, rules=rules, sim=sim, seed=seed, out=out,
                base_dir=None if config is None else config.parent, stop=stop, progress=tick,
                on_skip=lambda ax, r, why: say("tune", f"{ax}: rule {r} not flown: {why}"),
            )  # fmt: skip
        if save is not None:
            save_gains(save, result.best_gains())
            say("tune", f"wrote the best gains into {save} (control:)")
        if out is not None:
            say("tune", f"{len(result.figures)} figures in {out}")
        return result

    result = run(go)
    summary = result.to_json()
    if save is not None:
        summary["saved"] = str(save)
    if as_json:
        emit(summary)
    else:
        _print_tables(summary)
    if stop.is_set():  # interrupted: whatever was measured is shown, the exit says so
        raise typer.Exit(130)


def _print_tables(summary: dict[str, Any]) -> None:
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
        for rname, why in a.get("skipped", {}).items():
            table.add_row(rname, "-", "-", "-", f"not flown: {why}", "", "")
        err_console.print(table)
