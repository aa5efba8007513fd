"""``navlab report``: the paper's figures from a recording, and the demos' from their logs.

Both go through one :class:`~navlab.viz.report.FlightTrace` and the same figure code
(:mod:`navlab.viz.report`), so ``navlab demo hover --record run.mcap`` followed by
``navlab report run.mcap`` draws the demo's ``hold.png`` again, from the file.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from navlab.errors import InputError
from navlab.runtime.flight import FlightLog
from navlab.runtime.flight_metrics import hold_mask
from navlab.runtime.pipeline import COMPUTE_STAGES, FlightConfig
from navlab.viz.figures import save_figure
from navlab.viz.report import FlightTrace, report_figures

__all__ = [
    "HOLD_SETTLE_S",
    "ReportResult",
    "trace_from_log",
    "trace_from_recording",
    "write_report",
]

HOLD_SETTLE_S = 3.0
"""Seconds after a setpoint change (or the take-off) left out of the hold, s: the
default of :func:`~navlab.runtime.flight_metrics.flight_metrics`, which the demos use."""

_FLYING = "fly"


def _holds(t: np.ndarray, sp: np.ndarray, phase: np.ndarray, settle_s: float) -> np.ndarray:
    return np.stack(
        [hold_mask(t, sp[:, i], phase[:, i] == _FLYING, settle_s) for i in range(sp.shape[1])],
        axis=1,
    ).reshape(len(t), sp.shape[1])


def trace_from_log(kind: str, log: FlightLog, settle_s: float = HOLD_SETTLE_S) -> FlightTrace:
    """The :class:`~navlab.viz.report.FlightTrace` of a lockstep flight's log."""
    compute = {s: 1e3 * log.compute_s[:, k] for k, s in enumerate(COMPUTE_STAGES)}
    lat = log.latency_ms()
    return FlightTrace(
        kind=kind,
        t_s=log.t_s,
        estimate_m=log.estimate_m,
        setpoint_m=log.setpoint_m,
        phase=log.phase,
        hold=_holds(log.t_s, log.setpoint_m, log.phase, settle_s),
        truth_m=log.truth_m,
        compute_ms=compute,
        capture_ms=lat["capture"],
        link_ms=lat["link"],
        settle_s=settle_s,
    )


def _array(rows: list[list[float | None] | None]) -> np.ndarray:
    return np.array(
        [[np.nan] * 3 if r is None else [np.nan if v is None else v for v in r] for r in rows],
        dtype=np.float64,
    ).reshape(-1, 3)


def trace_from_recording(path: str | Path, settle_s: float = HOLD_SETTLE_S) -> FlightTrace:
    """The :class:`~navlab.viz.report.FlightTrace` of a recording (cut short or whole).

    Raises
    ------
    InputError
        Not a navlab recording, or no frames in it.
    """
    from navlab.viz.recording import read_recording  # noqa: PLC0415 - the viz extra

    rec = read_recording(path)
    cfg = rec.attachment("flight_config.json")
    missions = rec.attachment("missions.json")
    if not isinstance(cfg, FlightConfig):
        raise InputError(f"{rec.path}: its flight_config.json is not a flight's")
    states = [list(rec.json(f"/drone{i}/state")) for i in range(cfg.n)]
    frames = min((len(s) for s in states), default=0)
    if frames == 0:
        raise InputError(f"{rec.path}: no frames recorded (the run ended before its first)")
    states = [s[:frames] for s in states]
    t = np.array([m["t_s"] for m in states[0]], dtype=np.float64)
    est = np.stack([_array([m["position_m"] for m in s]) for s in states], axis=1)
    sp = np.stack([_array([m["setpoint_m"] for m in s]) for s in states], axis=1)
    phase = np.array([[m["phase"] for m in s] for s in states], dtype=object).T
    truth = None
    if all("truth_m" in m for m in states[0]):
        truth = np.stack([_array([m.get("truth_m") for m in s]) for s in states], axis=1)
    latency = list(rec.json("/latency"))[:frames]
    compute = {s: np.array([m.get(f"{s}_ms", np.nan) for m in latency]) for s in COMPUTE_STAGES}
    kind = missions[0].kind if missions else "hover"
    return FlightTrace(
        kind=kind,
        t_s=t,
        estimate_m=est,
        setpoint_m=sp,
        phase=phase,
        hold=_holds(t, sp, phase, settle_s),
        truth_m=truth,
        compute_ms=compute,
        capture_ms=1e3 * cfg.capture_latency_s,
        link_ms=1e3 * cfg.link_latency_s,
        settle_s=settle_s,
    )


@dataclass(frozen=True, slots=True)
class ReportResult:
    """What ``navlab report`` wrote and measured.

    Attributes
    ----------
    figures : tuple of Path
    frames : int
    drones : int
    hold_rms_xy_m, hold_rms_z_m : list of (float or None)
        Per drone, over its hold frames (truth if recorded, else the estimate), m.
    truth : bool
        The errors are against the simulator's truth.
    """

    figures: tuple[Path, ...]
    frames: int
    drones: int
    hold_rms_xy_m: list[float | None]
    hold_rms_z_m: list[float | None]
    truth: bool

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` object."""
        return {
            "figures": [str(p) for p in self.figures],
            "frames": self.frames,
            "drones": self.drones,
            "hold_rms_xy_m": self.hold_rms_xy_m,
            "hold_rms_z_m": self.hold_rms_z_m,
            "truth": self.truth,
        }


def _rms(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return round(float(np.sqrt(np.mean(x**2))), 5) if x.size else None


def write_report(path: str | Path, out: Path) -> ReportResult:
    """Draw the report figures of a recording into ``out`` (per drone past the first).

    Raises
    ------
    InputError
        Not a navlab recording, or no frames in it.
    """
    trace = trace_from_recording(path)
    written: list[Path] = []
    xy: list[float | None] = []
    z: list[float | None] = []
    for i in range(trace.n):
        figs: dict[str, Figure] = report_figures(trace, drone=i)
        for name, fig in figs.items():
            if i > 0 and name in ("trajectory.png", "latency.png"):
                continue  # one for every drone
            stem = name if i == 0 else name.replace(".png", f"_drone{i}.png")
            written.append(save_figure(fig, out / stem))
        pos, _ = trace.position(i)
        err = (pos - trace.setpoint_m[:, i])[trace.hold[:, i]]
        xy.append(_rms(np.hypot(err[:, 0], err[:, 1])))
        z.append(_rms(err[:, 2]))
    return ReportResult(tuple(written), len(trace.t_s), trace.n, xy, z, trace.truth_m is not None)
