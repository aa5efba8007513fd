"""The paper's iterative tuning: raise Kp, then shape the damping with Kd, then add Ki.

Singh et al. tuned each axis by repeated step experiments within user-given ranges:
start every gain at its minimum (the throttle's Kp at its maximum), raise Kp in 0.1
steps until the error falls under a threshold, then raise or lower Kd according to
whether the response is underdamped or overdamped, then raise Ki in 0.5 steps while a
steady-state error remains. :func:`iterative_tune` does exactly that around any
``evaluate(gains) -> StepMetrics`` (a flight, or a model in a test) with a bound on
the number of evaluations.

Units. The paper's 0.1 and 0.5 were steps of its slider units; in navlab's SI/µs units
(x, y ``kp`` ≈ 10³ µs/m, z ``kp`` ≈ 1 (m/s)/m) a fixed 0.1 means nothing, so each step
is a fraction of the gain's range (:class:`IterativeConfig`). The "error" of the Kp
phase and the "steady-state error" of the Ki phase are both
:attr:`~navlab.control.response.StepMetrics.sse_m`, the mean absolute error over the
end of the step window, with two thresholds. A z loop started at the top of its Kp
range walks *down* until the error is under the threshold (the only direction open).

References
----------
.. [1] A. Singh et al., "Vision-based indoor localization of nano drones in controlled
   environment with its applications" (the iterative PID tuning section).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from navlab.control.pid import PidGains
from navlab.control.response import StepMetrics

__all__ = ["GainRange", "IterativeConfig", "IterativeResult", "Trial", "iterative_tune"]


@dataclass(frozen=True, slots=True)
class GainRange:
    """The range the tuner may use for one gain.

    Attributes
    ----------
    low, high : float
        Bounds, ``0 <= low <= high``, the gain's units.
    """

    low: float
    high: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low >= 0):
            raise ValueError(f"GainRange bounds must be finite and >= 0, got {self!r}")
        if self.low > self.high:
            raise ValueError(f"GainRange.low ({self.low}) must not exceed high ({self.high})")

    def clip(self, value: float) -> float:
        """``value`` clipped into the range."""
        return min(max(value, self.low), self.high)

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the range (bounds included)."""
        return self.low - 1e-12 <= value <= self.high + 1e-12


@dataclass(frozen=True, slots=True)
class IterativeConfig:
    """Steps, thresholds and budget of :func:`iterative_tune`.

    Attributes
    ----------
    kp, ki, kd : GainRange
        The user's ranges.
    kp_from_top : bool
        Start Kp at the top of its range and walk down (the paper's throttle).
    kp_step_frac, kd_step_frac, ki_step_frac : float
        Step of each gain as a fraction of its range (paper: Kp 0.1, Ki 0.5 slider units).
    error_threshold_m : float
        Kp phase: stop once ``sse_m`` is at most this, m.
    overshoot_high_pct : float
        Above this overshoot the response is underdamped: raise Kd, %.
    overshoot_low_pct : float
        At or below this overshoot, with a rise slower than ``slow_rise_s``, the
        response is overdamped: lower Kd, %.
    slow_rise_s : float
        Rise time (10–90 %) above which a response without overshoot is overdamped, s.
    sse_threshold_m : float
        Ki phase: raise Ki while ``sse_m`` is above this, m.
    max_evaluations : int
        Evaluations (flights) allowed in total.
    """

    kp: GainRange
    ki: GainRange
    kd: GainRange
    kp_from_top: bool = False
    kp_step_frac: float = 0.05
    kd_step_frac: float = 0.1
    ki_step_frac: float = 0.125
    error_threshold_m: float = 0.05
    overshoot_high_pct: float = 10.0
    overshoot_low_pct: float = 1.0
    slow_rise_s: float = 2.0
    sse_threshold_m: float = 0.01
    max_evaluations: int = 25

    def __post_init__(self) -> None:
        for name in ("kp_step_frac", "kd_step_frac", "ki_step_frac"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"IterativeConfig.{name} must be in (0, 1], got {value}")
        if self.max_evaluations < 1:
            raise ValueError(
                f"IterativeConfig.max_evaluations must be >= 1, got {self.max_evaluations}"
            )


@dataclass(frozen=True, slots=True)
class Trial:
    """One evaluation: the gains flown and how the step went.

    Attributes
    ----------
    phase : str
        ``kp``, ``kd`` or ``ki``.
    gains : PidGains
    metrics : StepMetrics
    """

    phase: str
    gains: PidGains
    metrics: StepMetrics


@dataclass(frozen=True, slots=True)
class IterativeResult:
    """Outcome of :func:`iterative_tune`.

    Attributes
    ----------
    gains : PidGains
        The tuned gains (every gain inside its range).
    metrics : StepMetrics
        The response with those gains.
    converged : bool
        Each phase ended on its criterion (not on the budget); hitting a range end counts
        as ending (the range is the user's bound).
    reason : str
        Why it stopped.
    trials : tuple of Trial
        Every evaluation in order.
    """

    gains: PidGains
    metrics: StepMetrics
    converged: bool
    reason: str
    trials: tuple[Trial, ...] = field(repr=False)

    @property
    def evaluations(self) -> int:
        """Number of evaluations made."""
        return len(self.trials)


class _BudgetError(Exception):
    """The evaluation budget ran out."""


def _underdamped(m: StepMetrics, cfg: IterativeConfig) -> bool:
    return m.overshoot_pct > cfg.overshoot_high_pct or m.settle_s is None


def _overdamped(m: StepMetrics, cfg: IterativeConfig) -> bool:
    return m.overshoot_pct <= cfg.overshoot_low_pct and (
        m.rise_s is None or m.rise_s > cfg.slow_rise_s
    )


def iterative_tune(
    evaluate: Callable[[PidGains], StepMetrics],
    base: PidGains,
    config: IterativeConfig,
) -> IterativeResult:
    """Tune one axis by the paper's iterative procedure.

    1. ``kp`` from its start (bottom, or top with ``kp_from_top``), ``ki``, ``kd`` at
       their minimum; step ``kp`` toward the other end until ``sse_m`` is at most
       ``error_threshold_m``.
    2. ``kd``: while underdamped (overshoot above ``overshoot_high_pct`` or never settled)
       raise it one step; while overdamped lower it; stop when neither, at a range end, or
       when the direction reverses (keeping the better of the last two).
    3. ``ki``: while ``sse_m`` is above ``sse_threshold_m`` raise it one step; a step that
       makes the response underdamped is undone and ends the phase.

    Parameters
    ----------
    evaluate : callable
        Flies (or simulates) a step with the given gains and returns its metrics.
    base : PidGains
        Limits, filter, weight and integral zone kept on every trial.
    config : IterativeConfig

    Returns
    -------
    IterativeResult
    """
    cfg = config
    trials: list[Trial] = []

    def run(phase: str, kp: float, ki: float, kd: float) -> StepMetrics:
        if len(trials) >= cfg.max_evaluations:
            raise _BudgetError
        gains = replace(base, kp=cfg.kp.clip(kp), ki=cfg.ki.clip(ki), kd=cfg.kd.clip(kd))
        m = evaluate(gains)
        trials.append(Trial(phase, gains, m))
        return m

    kp_step = cfg.kp_step_frac * (cfg.kp.high - cfg.kp.low)
    kd_step = cfg.kd_step_frac * (cfg.kd.high - cfg.kd.low)
    ki_step = cfg.ki_step_frac * (cfg.ki.high - cfg.ki.low)
    kp = cfg.kp.high if cfg.kp_from_top else cfg.kp.low
    ki, kd = cfg.ki.low, cfg.kd.low
    best: tuple[float, float, float, StepMetrics] | None = None
    reason = ""
    try:
        # 1. Kp
        direction = -1.0 if cfg.kp_from_top else 1.0
        m = run("kp", kp, ki, kd)
        while m.sse_m > cfg.error_threshold_m:
            nxt = cfg.kp.clip(kp + direction * kp_step)
            if nxt == kp or kp_step == 0.0:
                break
            kp = nxt
            m = run("kp", kp, ki, kd)
        best = (kp, ki, kd, m)
        # 2. Kd by damping
        last_dir = 0.0
        while kd_step > 0.0:
            if _underdamped(m, cfg):
                step_dir = 1.0
            elif _overdamped(m, cfg):
                step_dir = -1.0
            else:
                break
            if last_dir and step_dir != last_dir:
                break  # reversed: the last two bracket the damping; keep the current
            nxt = cfg.kd.clip(kd + step_dir * kd_step)
            if nxt == kd:
                break
            kd, last_dir = nxt, step_dir
            m = run("kd", kp, ki, kd)
            best = (kp, ki, kd, m)
        # 3. Ki while a steady-state error remains
        while ki_step > 0.0 and m.sse_m > cfg.sse_threshold_m:
            nxt = cfg.ki.clip(ki + ki_step)
            if nxt == ki:
                break
            trial = run("ki", kp, nxt, kd)
            if _underdamped(trial, cfg) and not _underdamped(m, cfg):
                break  # this Ki costs the damping: keep the previous one
            ki, m = nxt, trial
            best = (kp, ki, kd, m)
        converged = True
        reason = "every phase met its criterion or reached its range end"
    except _BudgetError:
        converged = False
        reason = f"stopped after {cfg.max_evaluations} evaluations"
        if best is None:
            last = trials[-1]
            best = (last.gains.kp, last.gains.ki, last.gains.kd, last.metrics)
    kp, ki, kd, m = best
    gains = replace(base, kp=cfg.kp.clip(kp), ki=cfg.ki.clip(ki), kd=cfg.kd.clip(kd))
    return IterativeResult(gains, m, converged, reason, tuple(trials))
