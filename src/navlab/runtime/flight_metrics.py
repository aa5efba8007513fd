"""How well a flight flew, from its :class:`~navlab.runtime.flight.FlightLog` and ground truth.

One definition of each figure, shared by the demos, the tests and the auto-tuner:

- *hold error*: true marker position minus setpoint, over frames in the FLY phase whose
  setpoint has not changed for ``settle_s`` (the first seconds after a step or after
  take-off belong to the step response, not to the hold);
- *localization error*: 3-D distance between the estimate and the truth, over airborne
  frames (FLY and HOLD phases);
- *steps*: every change of the setpoint during FLY, per axis that moved by at least
  ``min_step_m``, measured with :func:`~navlab.control.response.step_metrics`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from navlab.control.response import StepMetrics, rms, step_metrics
from navlab.runtime.flight import FlightLog

__all__ = ["FlightMetrics", "StepRecord", "flight_metrics", "hold_mask", "step_records"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One axis of one setpoint step.

    Attributes
    ----------
    axis : str
        ``x``, ``y`` or ``z``.
    t_s : float
        When the setpoint stepped, s.
    size_m : float
        Target minus previous setpoint, m.
    metrics : StepMetrics
    """

    axis: str
    t_s: float
    size_m: float
    metrics: StepMetrics

    def to_json(self) -> dict[str, Any]:
        """``{axis, rise_s, overshoot_pct, settle_s, sse_m, ...}`` (the ``steps`` contract)."""
        return {
            "axis": self.axis,
            **self.metrics.to_json(),
            "t_s": round(self.t_s, 3),
            "size_m": round(self.size_m, 3),
        }


@dataclass(frozen=True, slots=True)
class FlightMetrics:
    """Figures of one drone's flight.

    Attributes
    ----------
    hold_rms_xy_m, hold_rms_z_m : float
        RMS hold error, horizontal and vertical, m (NaN without a hold).
    loc_err_mean_m, loc_err_p95_m : float
        Mean and 95th percentile 3-D estimate error while airborne, m.
    loc_err_xy_mean_m, loc_err_z_mean_m : float
        The same split into horizontal and vertical, m.
    camera_err_mean_m : float
        Mean 3-D error of the raw camera positions (before the filter), m.
    steps : tuple of StepRecord
    hold_s : float
        Seconds of hold the RMS covers, s.
    """

    hold_rms_xy_m: float
    hold_rms_z_m: float
    loc_err_mean_m: float
    loc_err_p95_m: float
    loc_err_xy_mean_m: float
    loc_err_z_mean_m: float
    camera_err_mean_m: float
    steps: tuple[StepRecord, ...]
    hold_s: float


def hold_mask(
    t_s: FloatArray, setpoint_m: FloatArray, fly: NDArray[np.bool_], settle_s: float = 3.0
) -> NDArray[np.bool_]:
    """Frames that count as holding: flying with a setpoint unchanged for ``settle_s``.

    Parameters
    ----------
    t_s : ndarray of shape (F,)
        Frame times, s.
    setpoint_m : ndarray of shape (F, 3)
        Setpoints (NaN: none), m.
    fly : ndarray of shape (F,), bool
        Frames in the FLY phase.
    settle_s : float
        Seconds after a setpoint change that belong to the step response, s.
    """
    age = _setpoint_age(t_s, np.where(fly[:, None], setpoint_m, np.nan))
    out: NDArray[np.bool_] = fly & (np.nan_to_num(age, nan=-1.0) >= settle_s)
    return out


def _setpoint_age(t: FloatArray, sp: FloatArray) -> FloatArray:
    """Seconds since the setpoint last changed, per frame (NaN setpoint: NaN age)."""
    age = np.full(len(t), np.nan)
    since = None
    prev: FloatArray | None = None
    for k in range(len(t)):
        if not np.all(np.isfinite(sp[k])):
            since, prev = None, None
            continue
        if prev is None or np.any(np.abs(sp[k] - prev) > 1e-9):
            since = t[k]
            prev = sp[k]
        assert since is not None
        age[k] = t[k] - since
    return age


def flight_metrics(
    log: FlightLog,
    drone: int = 0,
    *,
    settle_s: float = 3.0,
    min_step_m: float = 0.2,
    band_m: float = 0.05,
) -> FlightMetrics:
    """The figures of drone ``drone`` in ``log``.

    Parameters
    ----------
    log : FlightLog
    drone : int
    settle_s : float
        Frames this long after a setpoint change count as hold, s.
    min_step_m : float
        Axis movements smaller than this are not steps, m.
    band_m : float
        Settling band of the step metrics, m.
    """
    t = log.t_s
    truth = log.truth_m[:, drone]
    est = log.estimate_m[:, drone]
    obs = log.observed_m[:, drone]
    sp = log.setpoint_m[:, drone]
    phase = log.phase[:, drone]
    fly = phase == "fly"
    airborne = fly | (phase == "hold")
    hold = hold_mask(t, sp, fly, settle_s)
    err = truth - sp
    hold_xy = rms(np.hypot(err[hold, 0], err[hold, 1])) if hold.any() else float("nan")
    hold_z = rms(err[hold, 2]) if hold.any() else float("nan")
    loc = np.linalg.norm(est - truth, axis=1)[airborne]
    loc_xy = np.hypot(*(est - truth)[airborne, :2].T)
    loc_z = np.abs(est - truth)[airborne, 2]
    seen = airborne & np.all(np.isfinite(obs), axis=1)
    cam = np.linalg.norm(obs - truth, axis=1)[seen]
    period = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return FlightMetrics(
        hold_rms_xy_m=hold_xy,
        hold_rms_z_m=hold_z,
        loc_err_mean_m=float(loc.mean()) if loc.size else float("nan"),
        loc_err_p95_m=float(np.percentile(loc, 95)) if loc.size else float("nan"),
        loc_err_xy_mean_m=float(loc_xy.mean()) if loc_xy.size else float("nan"),
        loc_err_z_mean_m=float(loc_z.mean()) if loc_z.size else float("nan"),
        camera_err_mean_m=float(cam.mean()) if cam.size else float("nan"),
        steps=step_records(t, truth, sp, fly, min_step_m=min_step_m, band_m=band_m),
        hold_s=float(hold.sum()) * period,
    )


def step_records(
    t_s: FloatArray,
    position_m: FloatArray,
    setpoint_m: FloatArray,
    fly: NDArray[np.bool_],
    *,
    min_step_m: float = 0.2,
    band_m: float = 0.05,
) -> tuple[StepRecord, ...]:
    """Every setpoint step during FLY, per axis that moved by at least ``min_step_m``.

    Each step runs until the next setpoint change or the end of the FLY phase.

    Parameters
    ----------
    t_s : ndarray of shape (F,)
        Frame times, s.
    position_m, setpoint_m : ndarray of shape (F, 3)
        Positions and setpoints, m.
    fly : ndarray of shape (F,), bool
        Frames in the FLY phase.
    min_step_m, band_m : float
        Smallest axis movement that is a step, and the settling band, m.
    """
    sp = setpoint_m
    idx = np.flatnonzero(fly)
    if idx.size < 2:
        return ()
    changes = [
        k for a, k in itertools.pairwise(idx) if k == a + 1 and np.any(np.abs(sp[k] - sp[a]) > 1e-9)
    ]
    out: list[StepRecord] = []
    for n, k in enumerate(changes):
        end = changes[n + 1] if n + 1 < len(changes) else idx[-1] + 1
        window = slice(k, end)
        w_fly = fly[window]
        stop = k + (int(np.argmin(w_fly)) if not w_fly.all() else end - k)
        window = slice(k, stop)
        if stop - k < 2:
            continue
        for axis in range(3):
            size = float(sp[k, axis] - sp[k - 1, axis])
            if abs(size) < min_step_m:
                continue
            m = step_metrics(
                t_s[window] - t_s[k],
                position_m[window, axis],
                start=float(sp[k - 1, axis]),
                target=float(sp[k, axis]),
                band=band_m,
            )
            out.append(StepRecord("xyz"[axis], float(t_s[k]), size, m))
    return tuple(out)
