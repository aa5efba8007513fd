"""Figures of merit of a closed loop: step-response metrics and hold error.

The paper judged its PIDs by rise time, overshoot, settling time and steady-state
error of 1 m step changes, and by how tightly a hover held; these functions compute
the same figures from logged samples, so the demos and the auto-tuner agree on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["StepMetrics", "rms", "step_metrics"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class StepMetrics:
    """How one step change was followed.

    Attributes
    ----------
    rise_s : float or None
        Time from the step until the response first crossed 90 % of the step
        (counted from its 10 % crossing), s; None if it never got there.
    overshoot_pct : float
        Largest excursion beyond the target, in % of the step size (0 if none).
    settle_s : float or None
        Time from the step until the response entered the band around the target
        for good (to the end of the window), s; None if it never settled.
    sse_m : float
        Mean absolute error over the last ``tail_s`` of the window, m.
    iae : float
        Integral of the absolute error over the window, m·s.
    """

    rise_s: float | None
    overshoot_pct: float
    settle_s: float | None
    sse_m: float
    iae: float

    def to_json(self) -> dict[str, float | None]:
        """JSON-ready figures (rounded)."""
        return {
            "rise_s": None if self.rise_s is None else round(self.rise_s, 3),
            "overshoot_pct": round(self.overshoot_pct, 2),
            "settle_s": None if self.settle_s is None else round(self.settle_s, 3),
            "sse_m": round(self.sse_m, 4),
            "iae": round(self.iae, 4),
        }


def step_metrics(
    t_s: ArrayLike,
    y: ArrayLike,
    *,
    start: float,
    target: float,
    band: float = 0.05,
    tail_s: float = 1.0,
) -> StepMetrics:
    """Metrics of one step response.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Sample times from the moment of the step (t = 0 is the step), s, increasing.
    y : array_like of shape (T,)
        The controlled variable, same units as ``start`` and ``target``.
    start, target : float
        Value before the step and the new setpoint.
    band : float
        Settling band half-width, absolute (5 cm for the paper's 1 m steps).
    tail_s : float
        Length of the final stretch averaged for the steady-state error, s.

    Raises
    ------
    ValueError
        Mismatched or empty arrays, or a zero-size step.
    """
    t = np.asarray(t_s, dtype=np.float64).reshape(-1)
    v = np.asarray(y, dtype=np.float64).reshape(-1)
    if t.shape != v.shape or t.size < 2:
        raise ValueError(
            f"t_s and y must be equal 1-D arrays of ≥ 2 samples, got {t.shape}, {v.shape}"
        )
    size = target - start
    if size == 0.0:
        raise ValueError("step_metrics needs start != target")
    progress = (v - start) / size  # 0 before, 1 on target
    above10 = np.flatnonzero(progress >= 0.1)
    above90 = np.flatnonzero(progress >= 0.9)
    rise = None
    if above10.size and above90.size:
        rise = float(t[above90[0]] - t[above10[0]])
    overshoot = max(0.0, float(np.max(progress)) - 1.0) * 100.0
    err = np.abs(v - target)
    outside = np.flatnonzero(err > band)
    if outside.size == 0:
        settle: float | None = 0.0
    elif outside[-1] + 1 < t.size:
        settle = float(t[outside[-1] + 1])
    else:
        settle = None
    tail = t >= t[-1] - tail_s
    sse = float(np.mean(err[tail]))
    iae = float(np.sum(0.5 * (err[1:] + err[:-1]) * np.diff(t)))
    return StepMetrics(rise, overshoot, settle, sse, iae)


def rms(values: ArrayLike) -> float:
    """Root mean square of the finite values (NaN if there are none).

    Parameters
    ----------
    values : array_like of any shape
        Errors (NaN entries are ignored).
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return float(np.sqrt(np.mean(v * v))) if v.size else math.nan
