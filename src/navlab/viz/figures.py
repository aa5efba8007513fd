"""Report figures like the paper's, as functions from data to a matplotlib Figure.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot, no
global state, no display needed: the Agg canvas) and written with :func:`save_figure`,
which writes to a temporary file and renames it so no half-written image is left behind.

Every figure follows the same rules: each line has a legend entry, each axis label ends
with its unit in parentheses, the title says what is plotted (what an "error" is the
difference of), and spans where the drone's firmware flies itself (its own take-off and
landing) are shaded. :func:`figure_spec` reads those texts back, for tests and for the
docs' figure manifest (``docs/make_figures.py``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from navlab.files import atomic_target

__all__ = [
    "FIRMWARE_PHASES",
    "drift_figure",
    "figure_spec",
    "formation_error_figure",
    "formation_top_figure",
    "gain_units",
    "hold_figure",
    "relay_figure",
    "save_figure",
    "steps_figure",
    "tune_step_figure",
]

FloatArray = NDArray[np.float64]

FIRMWARE_PHASES = ("takeoff", "land")
"""Mission phases in which the firmware's own take-off or land command moves the drone
vertically (the throttle stick is held centred; x and y stay under camera control)."""

_FIRMWARE_LABEL = "firmware take-off / land"


def gain_units(output_unit: str) -> tuple[str, str, str]:
    """Units of a position PID's (kp, ki, kd) whose output is in ``output_unit``.

    The controller's convention (:class:`~navlab.control.ControllerConfig`): the input is
    a position error in m, so kp is output per m, ki output per (m·s) and kd output per
    (m/s).

    Parameters
    ----------
    output_unit : str
        ``"µs"`` (stick demand: x, y, manual throttle) or ``"m/s"`` (altitude-hold climb).

    Returns
    -------
    kp, ki, kd : str
        E.g. ``("µs/m", "µs/(m·s)", "µs/(m/s)")``.
    """
    out = f"({output_unit})" if "/" in output_unit else output_unit
    return f"{out}/m", f"{out}/(m·s)", f"{out}/(m/s)"


def _spans(t: FloatArray, mask: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """Time spans (start, end) of the runs of True in ``mask``; a run ends at the next frame."""
    out: list[tuple[float, float]] = []
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        end = t[stop] if stop < len(t) else t[-1]
        out.append((float(t[start]), float(end)))
    return out


def _shade_firmware(
    axes: Sequence[Axes], t: FloatArray, phase: ArrayLike | None, label: str = _FIRMWARE_LABEL
) -> None:
    """Shade the firmware's own take-off and land on every panel; label it on each."""
    if phase is None:
        return
    firmware = np.isin(np.asarray(phase, dtype=str), FIRMWARE_PHASES)
    spans = _spans(t, firmware)
    for ax in axes:
        for n, (a, b) in enumerate(spans):
            ax.axvspan(
                a, b, color="0.85", alpha=0.6, linewidth=0.0, zorder=0,
                label=label if n == 0 else None,
            )  # fmt: skip


def _legend(ax: Axes) -> None:
    """A legend to the right of the panel, so it never hides data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize="small")


def _time_axis(ax: Axes, t: FloatArray, label: str = "time (s)") -> None:
    ax.set_xlabel(label)
    if len(t) > 1 and t[-1] > t[0]:
        ax.set_xlim(float(t[0]), float(t[-1]))


def _rms(values: FloatArray) -> float:
    v = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(v * v))) if v.size else math.nan


def drift_figure(
    t_s: ArrayLike,
    error_m: ArrayLike,
    *,
    radius_m: float = 0.5,
    title: str | None = None,
) -> Figure:
    """Position drift against time for a drone left without external control.

    The title says when the horizontal distance first exceeded ``radius_m`` (or that it
    never did).

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Time since the firmware's take-off finished, s.
    error_m : array_like of shape (T, 3)
        True position minus the position where the take-off finished, world frame, m.
    radius_m : float
        Radius drawn as the "left the spot" threshold, m.
    title : str, optional
        Replaces the first line of the title.
    """
    t = np.asarray(t_s, dtype=np.float64)
    err = np.asarray(error_m, dtype=np.float64).reshape(-1, 3)
    horizontal = np.hypot(err[:, 0], err[:, 1])
    outside = np.flatnonzero(horizontal > radius_m)
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for k, name in enumerate("xyz"):
        ax.plot(t, err[:, k], label=name, linewidth=1.2, color=f"C{k}")
    ax.plot(t, horizontal, label="horizontal ‖(x, y)‖", color="black", linewidth=2.0)
    ax.axhline(
        radius_m, color="tab:red", linestyle="--", linewidth=1.0, label=f"{radius_m:g} m radius"
    )
    _time_axis(ax, t, "time since take-off finished (s)")
    ax.set_ylabel("true position − take-off end point (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    head = title or "Internal control only: neutral sticks in altitude hold, no external control"
    if outside.size:
        when = f"left the {radius_m:g} m radius after {t[outside[0]]:.2f} s"
    else:
        when = f"stayed within {radius_m:g} m for {t[-1] if len(t) else 0.0:.1f} s"
    peak = float(horizontal.max()) if horizontal.size else 0.0
    what = "drift = true position − where the take-off ended"
    fig.suptitle(f"{head}\n{what}; {when}, max {peak:.2f} m")
    return fig


def hold_figure(
    t_s: ArrayLike,
    error_m: ArrayLike,
    hold: ArrayLike,
    *,
    settle_s: float = 3.0,
    title: str = "Position hold with external control (camera, Wi-Fi, PID)",
    error_label: str = "true position",
) -> Figure:
    """Per-axis hold error over the hold window only, one panel per axis.

    The x range is the hold window (first to last frame of ``hold``); frames outside
    ``hold`` (take-off, the first ``settle_s`` after it, landing, marker loss) are not
    drawn. The title gives the RMS errors the metrics report (``hold_rms_xy_m``: RMS of
    the horizontal distance; ``hold_rms_z_m``).

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Frame times, s.
    error_m : array_like of shape (T, 3)
        True position minus setpoint, world frame, m (NaN: no setpoint).
    hold : array_like of shape (T,), bool
        Frames that count as holding (:func:`~navlab.runtime.flight_metrics.hold_mask`).
    settle_s : float
        The seconds after a setpoint change that ``hold`` leaves out, s (for the title).
    title : str
        First line of the title.
    error_label : str
        What the error is taken from ("true position", or "estimate" without truth).
    """
    t = np.asarray(t_s, dtype=np.float64)
    err = np.asarray(error_m, dtype=np.float64).reshape(-1, 3)
    mask = np.asarray(hold, dtype=bool).reshape(-1)
    shown = np.where(mask[:, None], err, np.nan)
    rms_xy = _rms(np.hypot(shown[:, 0], shown[:, 1]))
    rms_z = _rms(shown[:, 2])
    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, "xyz", strict=True)):
        cm = 100.0 * shown[:, k]
        ax.axhline(0.0, color="black", linewidth=0.8, label="setpoint")
        ax.plot(t, cm, linewidth=1.0, color=f"C{k}", label=f"{name} error (RMS {_rms(cm):.2f} cm)")
        ax.set_ylabel(f"{name} error (cm)")
        ax.grid(True, alpha=0.3)
        _legend(ax)
    axes[-1].set_xlabel("time (s)")
    if mask.any():
        axes[-1].set_xlim(float(t[mask][0]), float(t[mask][-1]))
        window = f"{t[mask][-1] - t[mask][0]:.1f} s hold window"
    else:
        window = "no hold window"
    fig.suptitle(
        f"{title}\nerror = {error_label} − setpoint, over the {window} (flying, setpoint "
        f"held ≥ {settle_s:g} s)\nRMS: horizontal {100.0 * rms_xy:.2f} cm, "
        f"vertical {100.0 * rms_z:.2f} cm"
    )
    return fig


def steps_figure(
    t_s: ArrayLike,
    position_m: ArrayLike,
    setpoint_m: ArrayLike,
    *,
    estimate_m: ArrayLike | None = None,
    phase: ArrayLike | None = None,
    title: str = "Waypoint steps: setpoint, true position and estimate per axis",
    position_label: str = "true position",
) -> Figure:
    """Position against setpoint per axis through a waypoint mission (the paper's A/B/C steps).

    The truth is drawn thin and the estimate dashed on top of it; with ``estimate_m`` a
    fourth panel shows estimate − truth in mm, where the two differ visibly.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Time, s.
    position_m, setpoint_m : array_like of shape (T, 3)
        True position and setpoint, world frame, m (NaN setpoint: none).
    estimate_m : array_like of shape (T, 3), optional
        The estimator's position, m.
    phase : array_like of shape (T,), optional
        Mission phase per frame; the firmware's take-off and land are shaded.
    title : str
    position_label : str
        Legend of ``position_m`` ("estimate" when there is no truth).
    """
    t = np.asarray(t_s, dtype=np.float64)
    pos = np.asarray(position_m, dtype=np.float64).reshape(-1, 3)
    sp = np.asarray(setpoint_m, dtype=np.float64).reshape(-1, 3)
    est = None if estimate_m is None else np.asarray(estimate_m, dtype=np.float64).reshape(-1, 3)
    rows = 3 if est is None else 4
    fig = Figure(figsize=(10.0, 2.2 * rows + 0.6), layout="constrained")
    axes = list(fig.subplots(rows, 1, sharex=True))
    _shade_firmware(axes, t, phase)
    for k, (ax, name) in enumerate(zip(axes, "xyz", strict=False)):
        ax.plot(t, sp[:, k], color="black", linewidth=1.0, label="setpoint", zorder=2)
        ax.plot(t, pos[:, k], color=f"C{k}", linewidth=1.0, label=position_label, zorder=3)
        if est is not None:
            ax.plot(
                t, est[:, k], color="black", linestyle=(0, (3, 3)), linewidth=1.2,
                label="estimate", zorder=4,
            )  # fmt: skip
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
        _legend(ax)
    if est is not None:
        ax = axes[3]
        for k, name in enumerate("xyz"):
            ax.plot(t, 1e3 * (est[:, k] - pos[:, k]), color=f"C{k}", linewidth=0.8, label=name)
        ax.axhline(0.0, color="black", linewidth=0.8, label="no error")
        ax.set_ylabel("estimate − truth (mm)")
        ax.grid(True, alpha=0.3)
        _legend(ax)
    _time_axis(axes[-1], t)
    fig.suptitle(title)
    return fig


def relay_figure(
    t_s: ArrayLike,
    error_m: ArrayLike,
    output: ArrayLike,
    *,
    ku: float,
    tu_s: float,
    hysteresis: float,
    axis: str,
    source: str = "model",
    ku_describing: float | None = None,
    tu_describing_s: float | None = None,
    output_unit: str = "µs",
    cycles_s: tuple[float, float] | None = None,
) -> Figure:
    """A relay experiment: the error's limit cycle over the relay's square wave.

    The title gives the ultimate point the tuning rules used (``ku``, ``tu_s``) and where
    it came from; the relay's own describing-function estimate, if given, follows it.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Time, s.
    error_m : array_like of shape (T,)
        Setpoint minus the position the controller saw (the estimate) on the tuned axis, m.
    output : array_like of shape (T,)
        Relay output (trim ± d), in ``output_unit``.
    ku, tu_s : float
        The ultimate gain (``output_unit`` per m) and period (s) the rules used.
    hysteresis : float
        The relay's ε, m (drawn as a band).
    axis : str
        ``x``, ``y`` or ``z``.
    source : str
        Where ``ku`` comes from: ``"model"`` (the fitted model's −180° crossing) or
        ``"relay"`` (the describing function).
    ku_describing, tu_describing_s : float, optional
        The relay's describing-function estimate, for comparison.
    output_unit : str
        ``"µs"`` (stick) or ``"m/s"`` (altitude-hold climb demand).
    cycles_s : tuple of float, optional
        (start, end) of the cycles the describing-function analysis used, s (shaded).
    """
    t = np.asarray(t_s, dtype=np.float64)
    kp_unit = gain_units(output_unit)[0]
    fig = Figure(figsize=(10.0, 5.5), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    if cycles_s is not None:
        for ax in (top, bottom):
            ax.axvspan(*cycles_s, color="tab:green", alpha=0.08, linewidth=0.0,
                       label="cycles of the describing function")  # fmt: skip
    top.axhspan(-100.0 * hysteresis, 100.0 * hysteresis, color="grey", alpha=0.3, label="±ε")
    top.plot(t, 100.0 * np.asarray(error_m), color="C0", linewidth=1.0,
             label=f"{axis} error = setpoint − estimate")  # fmt: skip
    top.set_ylabel(f"{axis} error (cm)")
    _legend(top)
    top.grid(True, alpha=0.3)
    kind = "climb-rate demand" if output_unit == "m/s" else "stick demand"
    bottom.step(t, np.asarray(output), where="post", color="C3", linewidth=1.0,
                label=f"relay output: trim ± d ({kind})")  # fmt: skip
    bottom.set_ylabel(f"relay output ({output_unit})")
    _legend(bottom)
    bottom.grid(True, alpha=0.3)
    _time_axis(bottom, t)
    origin = "fitted model's −180° crossing" if source == "model" else "describing function"
    head = (
        f"Relay on {axis}: Ku = {ku:.4g} {kp_unit}, Tu = {tu_s:.3g} s (the rules' input: {origin})"
    )
    if ku_describing is not None and source == "model":
        tail = "" if tu_describing_s is None else f", Tu = {tu_describing_s:.3g} s"
        head += f"\nrelay's describing function alone: Ku = {ku_describing:.4g} {kp_unit}{tail}"
    fig.suptitle(head)
    return fig


def tune_step_figure(
    t_s: ArrayLike,
    position_m: ArrayLike,
    setpoint_m: ArrayLike,
    output_t_s: ArrayLike,
    output: ArrayLike,
    *,
    axis: int,
    title: str,
    phase: ArrayLike | None = None,
    output_unit: str = "µs",
    measured: str = "true position",
) -> Figure:
    """A tuning step flight in four panels: x, y, z against their setpoints, and the demand.

    The firmware's own take-off and land are shaded. While they run the throttle stick is
    held centred, so a z demand computed then is not in force and is not drawn; x and y
    stay under the camera's control and are drawn throughout.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Frame times, s.
    position_m, setpoint_m : array_like of shape (T, 3)
        Position and setpoint, world frame, m (NaN setpoint: none).
    output_t_s : array_like of shape (U,)
        Times of the control steps, s.
    output : array_like of shape (U,)
        The tuned axis's PID output, in ``output_unit``.
    axis : int
        The tuned axis (0, 1, 2), drawn bold.
    title : str
    phase : array_like of shape (T,), optional
        Mission phase per frame.
    output_unit : str
        ``"µs"`` (stick) or ``"m/s"`` (altitude-hold climb demand).
    measured : str
        What ``position_m`` is: ``"true position"`` (simulator) or ``"estimate"``.
    """
    t = np.asarray(t_s, dtype=np.float64)
    pos = np.asarray(position_m, dtype=np.float64).reshape(-1, 3)
    sp = np.asarray(setpoint_m, dtype=np.float64).reshape(-1, 3)
    ut = np.asarray(output_t_s, dtype=np.float64)
    u = np.asarray(output, dtype=np.float64).copy()
    name = "xyz"[axis]
    fig = Figure(figsize=(10.0, 8.5), layout="constrained")
    axes = list(fig.subplots(4, 1, sharex=True))
    _shade_firmware(axes[:3], t, phase)
    not_in_force = ": z demand not in force" if axis == 2 else ""
    _shade_firmware(axes[3:], t, phase, _FIRMWARE_LABEL + not_in_force)
    for k, (ax, n) in enumerate(zip(axes[:3], "xyz", strict=True)):
        ax.plot(t, sp[:, k], color="black", linestyle="--", linewidth=1.0, label=f"{n} setpoint")
        ax.plot(t, pos[:, k], color=f"C{k}", linewidth=2.0 if k == axis else 1.0,
                label=f"{n} {measured}")  # fmt: skip
        ax.set_ylabel(f"{n} (m)")
        ax.grid(True, alpha=0.3)
        _legend(ax)
    if phase is not None and axis == 2 and len(t) and len(ut):
        frame = np.clip(np.searchsorted(t, ut, side="right") - 1, 0, len(t) - 1)
        u[np.isin(np.asarray(phase, dtype=str)[frame], FIRMWARE_PHASES)] = np.nan
    kind = "climb-rate demand" if output_unit == "m/s" else "stick demand"
    axes[3].plot(ut, u, color="C3", linewidth=1.0, label=f"{name} {kind} (PID output)")
    axes[3].set_ylabel(f"{name} demand ({output_unit})")
    axes[3].grid(True, alpha=0.3)
    _legend(axes[3])
    _time_axis(axes[3], t)
    fig.suptitle(title)
    return fig


def formation_top_figure(truth_m: ArrayLike, setpoint_m: ArrayLike, *, title: str) -> Figure:
    """Top view of every drone's true path with its setpoints (x right, y up, metres).

    Parameters
    ----------
    truth_m, setpoint_m : array_like of shape (T, N, 3)
        True marker positions and mission setpoints (NaN: none), world frame, m.
    title : str
    """
    truth = np.asarray(truth_m, dtype=np.float64)
    sp = np.asarray(setpoint_m, dtype=np.float64)
    n = truth.shape[1]
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax = fig.subplots()
    for i in range(n):
        color = f"C{i % 10}"
        ax.plot(sp[:, i, 0], sp[:, i, 1], color=color, linewidth=0.8, linestyle=":")
        ax.plot(truth[:, i, 0], truth[:, i, 1], color=color, linewidth=1.0)
        ax.plot(truth[0, i, 0], truth[0, i, 1], marker="o", color=color, markersize=4)
    ax.plot([], [], color="black", linewidth=1.0, label="true path")
    ax.plot([], [], color="black", linewidth=0.8, linestyle=":", label="setpoints")
    ax.plot([], [], color="black", marker="o", linestyle="", markersize=4, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("top view")
    _legend(ax)
    fig.suptitle(title)
    return fig


def formation_error_figure(
    t_s: ArrayLike, error_m: ArrayLike, window: ArrayLike, *, title: str
) -> Figure:
    """Each drone's distance from its slot against time, over the formation window.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Frame times, s.
    error_m : array_like of shape (T, N, 3)
        True position minus setpoint, m.
    window : array_like of shape (T,), bool
        Frames in formation (``formation_rms_m`` is their RMS).
    title : str
    """
    t = np.asarray(t_s, dtype=np.float64)
    err = np.asarray(error_m, dtype=np.float64)
    mask = np.asarray(window, dtype=bool)
    dist = np.where(mask[:, None], np.linalg.norm(err, axis=2), np.nan)
    fig = Figure(figsize=(10.0, 5.0), layout="constrained")
    ax = fig.subplots()
    for i in range(err.shape[1]):
        ax.plot(t, 100.0 * dist[:, i], linewidth=0.8, color=f"C{i % 10}")
    rms = _rms(dist[mask].reshape(-1)) if mask.any() else math.nan
    ax.set_ylabel("distance from slot (cm)")
    ax.set_title(f"every drone; RMS {100.0 * rms:.2f} cm")
    _time_axis(ax, t)
    fig.suptitle(title)
    return fig


def figure_spec(fig: Figure) -> dict[str, Any]:
    """What a figure says, as JSON-ready text: its title and, per panel, labels and legend.

    Parameters
    ----------
    fig : Figure

    Returns
    -------
    dict
        ``{"title": str, "axes": [{"title", "xlabel", "ylabel", "xlim", "legend"}, ...]}``;
        ``xlim`` rounded to 0.01, ``legend`` the entries' texts in order.
    """
    panels = []
    for ax in fig.axes:
        legend = ax.get_legend()
        panels.append(
            {
                "title": ax.get_title(),
                "xlabel": ax.get_xlabel(),
                "ylabel": ax.get_ylabel(),
                "xlim": [round(float(v), 2) for v in ax.get_xlim()],
                "legend": [] if legend is None else [x.get_text() for x in legend.get_texts()],
            }
        )
    return {"title": fig.get_suptitle(), "axes": panels}


def landing_top_figure(
    drone_xy_m: ArrayLike,
    platform_xy_m: ArrayLike,
    *,
    estimate_xy_m: ArrayLike | None = None,
    touchdown_xy_m: ArrayLike | None = None,
    title: str = "Landing on the moving robot: top view",
) -> Figure:
    """Top view of the drone's and the platform's paths (the paper's Fig. 10 style).

    Parameters
    ----------
    drone_xy_m : array_like of shape (T, 2)
        The drone's true path, m.
    platform_xy_m : array_like of shape (T, 2)
        The deck centre's true path, m.
    estimate_xy_m : array_like of shape (T, 2), optional
        The loop's estimate of the platform (NaN where none), m.
    touchdown_xy_m : array_like of shape (2,), optional
        Where the drone came to rest, m.
    title : str
    """
    d = np.asarray(drone_xy_m, dtype=np.float64).reshape(-1, 2)
    p = np.asarray(platform_xy_m, dtype=np.float64).reshape(-1, 2)
    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(p[:, 0], p[:, 1], color="C1", linewidth=2.0, alpha=0.6, label="robot (truth)")
    if estimate_xy_m is not None:
        e = np.asarray(estimate_xy_m, dtype=np.float64).reshape(-1, 2)
        ax.plot(
            e[:, 0], e[:, 1], color="C3", linewidth=0.8, linestyle="--", label="robot (estimate)"
        )
    ax.plot(d[:, 0], d[:, 1], color="C0", linewidth=1.0, label="drone (truth)")
    if len(d):
        ax.plot(*d[0], marker="o", color="C0", linestyle="none", label="drone start")
    if touchdown_xy_m is not None:
        ax.plot(*np.asarray(touchdown_xy_m), marker="x", markersize=10, color="black",
                linestyle="none", label="touchdown")  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    _legend(ax)
    fig.suptitle(title)
    return fig


def landing_profile_figure(
    t_s: ArrayLike,
    height_m: ArrayLike,
    error_m: ArrayLike,
    *,
    seen: ArrayLike | None = None,
    touchdown_s: float | None = None,
    title: str = "Landing on the moving robot: height and horizontal error",
) -> Figure:
    """Height above the deck and horizontal error to the deck centre against time.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Frame times, s.
    height_m : array_like of shape (T,)
        The drone's feet above the deck (truth), m.
    error_m : array_like of shape (T,)
        Horizontal distance drone − deck centre (truth), m.
    seen : array_like of shape (T,), bool, optional
        Frames where the camera found the robot's marker (the rest: hidden by the drone).
    touchdown_s : float, optional
        Time of the touchdown, s.
    title : str
    """
    t = np.asarray(t_s, dtype=np.float64)
    fig = Figure(figsize=(10.0, 6.0), layout="constrained")
    ax_h, ax_e = fig.subplots(2, 1, sharex=True)
    ax_h.plot(t, 100.0 * np.asarray(height_m), color="C0", linewidth=1.0)
    ax_h.set_ylabel("height above deck (cm)")
    ax_e.plot(t, 100.0 * np.asarray(error_m), color="C2", linewidth=1.0)
    ax_e.set_ylabel("horizontal error (cm)")
    ax_e.set_xlabel("time (s)")
    if seen is not None:
        hidden = ~np.asarray(seen, dtype=bool)
        for ax in (ax_h, ax_e):
            lo, hi = ax.get_ylim()
            ax.fill_between(t, lo, hi, where=hidden, color="grey", alpha=0.2, step="mid",
                            label="robot's marker hidden")  # fmt: skip
            ax.set_ylim(lo, hi)
    for ax in (ax_h, ax_e):
        if touchdown_s is not None:
            ax.axvline(touchdown_s, color="black", linewidth=0.8, label="touchdown")
        ax.grid(True, alpha=0.3)
        _legend(ax)
    fig.suptitle(title)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) atomically; returns the path."""
    target = Path(path)
    with atomic_target(target) as tmp:
        fig.savefig(tmp, dpi=dpi, format=target.suffix.lstrip(".") or "png")
    return target
