"""Report figures like the paper's, as functions from data to a matplotlib Figure.

Figures are built with :class:`matplotlib.figure.Figure` directly (no pyplot, no
global state, no display needed) and written with :func:`save_figure`, which writes
to a temporary file and renames it so no half-written image is left behind.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from navlab.files import atomic_target

__all__ = [
    "drift_figure",
    "hold_figure",
    "relay_figure",
    "save_figure",
    "steps_figure",
    "tune_step_figure",
]


def drift_figure(
    t_s: NDArray[np.float64],
    error_m: NDArray[np.float64],
    *,
    radius_m: float = 0.5,
    title: str = "Internal control only: drift with neutral sticks in altitude hold",
) -> Figure:
    """Position error against time for a drone left without external control.

    Parameters
    ----------
    t_s : ndarray of shape (T,)
        Time since take-off completed, s.
    error_m : ndarray of shape (T, 3)
        Position minus the take-off hover point, world frame, m.
    radius_m : float
        Radius drawn as the "left the spot" threshold, m.
    """
    t = np.asarray(t_s, dtype=np.float64)
    err = np.asarray(error_m, dtype=np.float64).reshape(-1, 3)
    horizontal = np.hypot(err[:, 0], err[:, 1])
    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for k, name in enumerate("xyz"):
        ax.plot(t, err[:, k], label=f"{name} error", linewidth=1.2)
    ax.plot(t, horizontal, label="horizontal distance", color="black", linewidth=2.0)
    ax.axhline(radius_m, color="tab:red", linestyle="--", linewidth=1.0, label=f"{radius_m:g} m")
    ax.set_xlabel("time since take-off (s)")
    ax.set_ylabel("error (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return fig


def hold_figure(
    t_s: NDArray[np.float64],
    error_m: NDArray[np.float64],
    *,
    title: str = "Position hold with external control: error against time",
) -> Figure:
    """Per-axis position error of a hover, one panel per axis (the paper's hold figure).

    Parameters
    ----------
    t_s : ndarray of shape (T,)
        Time, s.
    error_m : ndarray of shape (T, 3)
        True position minus setpoint, world frame, m (NaN where there is no setpoint).
    """
    t = np.asarray(t_s, dtype=np.float64)
    err = np.asarray(error_m, dtype=np.float64).reshape(-1, 3)
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, "xyz", strict=True)):
        ax.plot(t, 100.0 * err[:, k], linewidth=1.0, color=f"C{k}")
        ax.axhline(0.0, color="black", linewidth=0.8)
        ax.set_ylabel(f"{name} error (cm)")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title)
    return fig


def steps_figure(
    t_s: NDArray[np.float64],
    position_m: NDArray[np.float64],
    setpoint_m: NDArray[np.float64],
    *,
    estimate_m: NDArray[np.float64] | None = None,
    title: str = "Waypoint steps: position and setpoint per axis",
) -> Figure:
    """Position against setpoint per axis through a waypoint mission (the paper's A/B/C steps).

    Parameters
    ----------
    t_s : ndarray of shape (T,)
        Time, s.
    position_m, setpoint_m : ndarray of shape (T, 3)
        True position and setpoint, world frame, m (NaN setpoint: none).
    estimate_m : ndarray of shape (T, 3), optional
        The estimator's position, drawn thin.
    """
    t = np.asarray(t_s, dtype=np.float64)
    pos = np.asarray(position_m, dtype=np.float64).reshape(-1, 3)
    sp = np.asarray(setpoint_m, dtype=np.float64).reshape(-1, 3)
    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes, "xyz", strict=True)):
        ax.plot(t, sp[:, k], color="black", linestyle="--", linewidth=1.0, label="setpoint")
        ax.plot(t, pos[:, k], color=f"C{k}", linewidth=1.4, label="true position")
        if estimate_m is not None:
            est = np.asarray(estimate_m, dtype=np.float64).reshape(-1, 3)
            ax.plot(t, est[:, k], color="grey", linewidth=0.7, label="estimate")
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title)
    return fig


def relay_figure(
    t_s: NDArray[np.float64],
    error_m: NDArray[np.float64],
    output: NDArray[np.float64],
    *,
    ku: float,
    tu_s: float,
    hysteresis: float,
    axis: str,
) -> Figure:
    """A relay experiment: the error's limit cycle over the relay's square wave.

    Parameters
    ----------
    t_s : ndarray of shape (T,)
        Time, s.
    error_m : ndarray of shape (T,)
        Setpoint minus position on the tuned axis, m.
    output : ndarray of shape (T,)
        Relay output (µs, or m/s of climb demand for z).
    ku, tu_s : float
        The identified ultimate gain and period (shown in the title).
    hysteresis : float
        The relay's ε, m (drawn as a band).
    axis : str
    """
    t = np.asarray(t_s, dtype=np.float64)
    fig = Figure(figsize=(8.0, 5.0), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(t, 100.0 * np.asarray(error_m), color="C0", linewidth=1.2)
    top.axhspan(-100.0 * hysteresis, 100.0 * hysteresis, color="grey", alpha=0.25, label="±ε")
    top.set_ylabel(f"{axis} error (cm)")
    top.legend(loc="upper right", fontsize="small")
    top.grid(True, alpha=0.3)
    bottom.step(t, np.asarray(output), where="post", color="C3", linewidth=1.2)
    bottom.set_ylabel("relay output (m/s)" if axis == "z" else "relay output (µs)")
    bottom.set_xlabel("time (s)")
    bottom.grid(True, alpha=0.3)
    top.set_title(f"Relay on {axis}: Ku = {ku:.4g}, Tu = {tu_s:.3g} s")
    return fig


def tune_step_figure(
    t_s: NDArray[np.float64],
    position_m: NDArray[np.float64],
    setpoint_m: NDArray[np.float64],
    output_t_s: NDArray[np.float64],
    output: NDArray[np.float64],
    *,
    axis: int,
    title: str,
) -> Figure:
    """A tuning step flight in four panels: x, y, z against their setpoints, and the demand.

    Parameters
    ----------
    t_s : ndarray of shape (T,)
        Time, s.
    position_m, setpoint_m : ndarray of shape (T, 3)
        Position and setpoint, world frame, m (NaN setpoint: none).
    output_t_s : ndarray of shape (U,)
        Times of the control steps, s.
    output : ndarray of shape (U,)
        The tuned axis's demand (µs, or m/s of climb for z).
    axis : int
        The tuned axis (0, 1, 2), drawn bold.
    title : str
    """
    t = np.asarray(t_s, dtype=np.float64)
    pos = np.asarray(position_m, dtype=np.float64).reshape(-1, 3)
    sp = np.asarray(setpoint_m, dtype=np.float64).reshape(-1, 3)
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    for k, (ax, name) in enumerate(zip(axes[:3], "xyz", strict=True)):
        ax.plot(t, sp[:, k], color="black", linestyle="--", linewidth=1.0, label="setpoint")
        ax.plot(t, pos[:, k], color=f"C{k}", linewidth=2.0 if k == axis else 1.0, label=name)
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize="small")
    axes[3].plot(np.asarray(output_t_s), np.asarray(output), color="C3", linewidth=1.0)
    axes[3].set_ylabel("z demand (m/s)" if axis == 2 else f"{'xyz'[axis]} demand (µs)")
    axes[3].set_xlabel("time (s)")
    axes[3].grid(True, alpha=0.3)
    axes[0].set_title(title)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) atomically; returns the path."""
    target = Path(path)
    with atomic_target(target) as tmp:
        fig.savefig(tmp, dpi=dpi, format=target.suffix.lstrip(".") or "png")
    return target
