"""The paper's figures of a flight, from any source: a demo's log or a recording.

A :class:`FlightTrace` holds what the figures need, whoever measured it: the demos build
one from their :class:`~navlab.runtime.flight.FlightLog`, ``navlab report`` from an MCAP
recording (:mod:`navlab.apps.report`). :func:`flight_figures` draws the figure each demo
writes (``hold.png`` for a hover, ``steps.png`` for waypoints); :func:`report_figures`
adds the rest of the paper's set: the 2D trajectory, the latency breakdown and the hold
error histogram. One implementation, so a demo's figure and the report of its recording
are the same picture.

Without the simulator's truth (a real flight) the error is the estimate's: the figures
say so in their titles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from navlab.viz.figures import hold_figure, steps_figure

__all__ = [
    "FlightTrace",
    "flight_figures",
    "hold_histogram_figure",
    "latency_figure",
    "report_figures",
    "trajectory_figure",
]

FloatArray = NDArray[np.float64]

STEPS_TITLE = "Waypoint steps A → B → C → A: setpoint, true position and estimate per axis"


@dataclass(frozen=True, slots=True, eq=False)
class FlightTrace:
    """One flight, per frame (F frames, N drones).

    Attributes
    ----------
    kind : str
        The mission's kind ("hover", "waypoints", "path", ...).
    t_s : ndarray of shape (F,)
        Frame times, s.
    estimate_m, setpoint_m : ndarray of shape (F, N, 3)
        Estimates and setpoints (NaN: none), world frame, m.
    phase : ndarray of shape (F, N), object
        Mission phase names.
    hold : ndarray of shape (F, N), bool
        Frames that count as holding (flying, setpoint unchanged for ``settle_s``).
    truth_m : ndarray of shape (F, N, 3) or None
        The simulator's truth (None: a real flight), m.
    compute_ms : mapping of str to ndarray of shape (F,)
        Wall-clock time of each compute stage per frame, ms.
    capture_ms, link_ms : float or None
        Modelled capture latency and one-way link latency, ms.
    settle_s : float
        Seconds after a setpoint change left out of the hold, s.
    """

    kind: str
    t_s: FloatArray
    estimate_m: FloatArray
    setpoint_m: FloatArray
    phase: NDArray[np.object_]
    hold: NDArray[np.bool_]
    truth_m: FloatArray | None = None
    compute_ms: Mapping[str, FloatArray] = field(default_factory=dict)
    capture_ms: float | None = None
    link_ms: float | None = None
    settle_s: float = 3.0

    @property
    def n(self) -> int:
        """Number of drones."""
        return int(self.estimate_m.shape[1])

    def position(self, drone: int) -> tuple[FloatArray, str]:
        """The position the errors are taken from (the truth if known) and its name."""
        if self.truth_m is not None:
            return self.truth_m[:, drone], "true position"
        return self.estimate_m[:, drone], "estimate"


def flight_figures(trace: FlightTrace, drone: int = 0) -> dict[str, Figure]:
    """The demo's figure by file name: ``hold.png`` (a hover) or ``steps.png`` (otherwise).

    ``hold.png``: position minus setpoint over the hold frames (their RMS values are the
    demo's ``hold_rms_xy_m`` and ``hold_rms_z_m``). ``steps.png``: setpoint, position and
    estimate per axis, the firmware's take-off and landing shaded.
    """
    t = trace.t_s
    pos, name = trace.position(drone)
    sp = trace.setpoint_m[:, drone]
    phase = trace.phase[:, drone]
    if trace.kind == "hover":
        fig = hold_figure(
            t, pos - sp, trace.hold[:, drone], settle_s=trace.settle_s, error_label=name
        )
        return {"hold.png": fig}
    if trace.truth_m is None:
        title = "Setpoint and estimate per axis"
        return {"steps.png": steps_figure(t, pos, sp, phase=phase, title=title,
                                          position_label="estimate")}  # fmt: skip
    title = STEPS_TITLE if trace.kind == "waypoints" else STEPS_TITLE.replace(" A → B → C → A", "")
    fig = steps_figure(t, pos, sp, estimate_m=trace.estimate_m[:, drone], phase=phase, title=title)
    return {"steps.png": fig}


def trajectory_figure(trace: FlightTrace) -> Figure:
    """Every drone's path seen from above (x, y), with its setpoints."""
    fig = Figure(figsize=(7.0, 6.5), layout="constrained")
    ax = fig.subplots()
    for i in range(trace.n):
        pos, name = trace.position(i)
        flying = np.isin(trace.phase[:, i], ("takeoff", "fly", "land"))
        p = np.where(flying[:, None], pos, np.nan)
        ax.plot(p[:, 0], p[:, 1], color=f"C{i}", linewidth=1.0, label=f"drone {i} {name}")
        sp = trace.setpoint_m[:, i]
        ok = np.all(np.isfinite(sp), axis=1)
        if ok.any():
            ax.plot(sp[ok, 0], sp[ok, 1], "x", color=f"C{i}", markersize=8.0,
                    label=f"drone {i} setpoints")  # fmt: skip
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")
    fig.suptitle("Trajectory seen from above (world frame): take-off to landing")
    return fig


def latency_figure(trace: FlightTrace) -> Figure:
    """Median and 95th-percentile time of each stage from capture to the command's arrival."""
    names: list[str] = []
    med: list[float] = []
    p95: list[float] = []
    if trace.capture_ms is not None:
        names.append("capture (modelled)")
        med.append(trace.capture_ms)
        p95.append(trace.capture_ms)
    for stage, values in trace.compute_ms.items():
        v = np.asarray(values, dtype=np.float64)
        v = v[np.isfinite(v)]
        names.append(stage)
        med.append(float(np.median(v)) if v.size else 0.0)
        p95.append(float(np.percentile(v, 95)) if v.size else 0.0)
    if trace.link_ms is not None:
        names.append("link (one way)")
        med.append(trace.link_ms)
        p95.append(trace.link_ms)
    fig = Figure(figsize=(9.0, 4.5), layout="constrained")
    ax = fig.subplots()
    y = np.arange(len(names))
    ax.barh(y - 0.2, med, height=0.4, color="C0", label="median")
    ax.barh(y + 0.2, p95, height=0.4, color="C1", label="95th percentile")
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.set_xscale("symlog", linthresh=0.1)
    ax.set_xlabel("time (ms)")
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(loc="lower right")
    fig.suptitle(f"Latency from capture to command, per stage: total median {sum(med):.1f} ms")
    return fig


def hold_histogram_figure(trace: FlightTrace, drone: int = 0) -> Figure:
    """Histogram of the hold error per axis (hold frames only), mm."""
    pos, name = trace.position(drone)
    err = 1e3 * (pos - trace.setpoint_m[:, drone])[trace.hold[:, drone]]
    fig = Figure(figsize=(9.0, 4.5), layout="constrained")
    ax = fig.subplots()
    if err.size:
        lim = float(np.nanpercentile(np.abs(err), 99.5)) or 1.0
        bins = np.linspace(-lim, lim, 41).tolist()
        for k, axis in enumerate("xyz"):
            rms = float(np.sqrt(np.nanmean(err[:, k] ** 2)))
            ax.hist(err[:, k], bins=bins, histtype="step", color=f"C{k}", linewidth=1.2,
                    label=f"{axis} (RMS {rms:.1f} mm)")  # fmt: skip
        ax.legend(loc="upper right")
    ax.set_xlabel(f"{name} − setpoint (mm)")
    ax.set_ylabel("frames (count)")
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"Hold error of drone {drone}: {len(err)} frames holding a setpoint")
    return fig


def report_figures(trace: FlightTrace, drone: int = 0) -> dict[str, Figure]:
    """The demo's figure plus the trajectory, the latency breakdown and the hold histogram."""
    out = flight_figures(trace, drone)
    out["trajectory.png"] = trajectory_figure(trace)
    out["latency.png"] = latency_figure(trace)
    out["hold_histogram.png"] = hold_histogram_figure(trace, drone)
    return out
