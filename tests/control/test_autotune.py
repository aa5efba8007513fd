"""Relay analysis, rule table, brute-force sweep and iterative tuner on models with known answers.

The plant is the integrator with lag and dead time of a Pluto position loop,
``G(s) = K e^{-Ls} / (s (T s + 1))``, whose ultimate point is known in closed form:
phase −180° where ``atan(ωT) + ωL = π/2``, and ``Ku = ω·sqrt(1 + ω²T²)/K``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.optimize import brentq

from navlab.control import (
    GainRange,
    IterativeConfig,
    Pid,
    PidGains,
    SweepPoint,
    TuningRule,
    iterative_tune,
    oscillation_growth,
    relay_analysis,
    rule_gains,
    ultimate_from_sweep,
)
from navlab.control.response import StepMetrics, step_metrics

K, T, L = 0.015, 1.5, 0.12  # an x axis: m/s per µs, s, s
H = 1.0 / 120.0
FloatArray = NDArray[np.float64]


def ultimate(k: float = K, lag: float = T, delay: float = L) -> tuple[float, float]:
    """Exact (Ku, Tu) of the model."""
    w = brentq(lambda w: math.atan(w * lag) + w * delay - math.pi / 2.0, 1e-6, 1e3)
    return w * math.hypot(1.0, w * lag) / k, 2.0 * math.pi / w


def loop(
    control: Callable[[float, float], float],
    seconds: float,
    *,
    bias: float = 0.0,
    accel: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Close ``control(t, error) -> u`` around the model (setpoint 0); returns t, error, u.

    ``accel`` (one value per step, m/s²) is a disturbance acceleration added to the velocity.
    """
    n = round(seconds / H)
    lag_n = round(L / H)
    a = math.exp(-H / T)
    y, v = 0.02, 0.0
    queue = [0.0] * lag_n
    ts, es, us = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        t = k * H
        e = -y
        u = control(t, e)
        ts[k], es[k], us[k] = t, e, u
        queue.append(u)
        ud = K * (queue.pop(0) + bias)
        y += ud * H + (v - ud) * T * (1.0 - a)
        v = ud + (v - ud) * a
        if accel is not None:
            v += accel[k] * H
    return ts, es, us


def relay(d: float, eps: float) -> Callable[[float, float], float]:
    """An ideal relay with hysteresis."""
    state = [1.0]

    def f(t: float, e: float) -> float:
        if state[0] > 0 and e < -eps:
            state[0] = -1.0
        elif state[0] < 0 and e > eps:
            state[0] = 1.0
        return d * state[0]

    return f


def test_relay_recovers_the_ultimate_point() -> None:
    """Ideal relay: Ku and Tu within 15 % (the describing function's first-harmonic error)."""
    ku, tu = ultimate()
    t, e, u = loop(relay(50.0, 0.0), 30.0)
    r = relay_analysis(t, e, u, cycles=5)
    assert r.cycles == 5
    assert r.relay_amplitude == pytest.approx(50.0)
    assert r.ku == pytest.approx(ku, rel=0.15)
    assert r.ku < ku  # first-harmonic approximation: an underestimate here
    assert r.tu_s == pytest.approx(tu, rel=0.15)
    assert r.wu_rad_s == pytest.approx(2 * math.pi / r.tu_s)


def test_hysteresis_correction_uses_sqrt_a2_minus_eps2() -> None:
    """With a small hysteresis ε (2 % of a) the gain is 4d/(π·sqrt(a² − ε²)), within 20 %."""
    ku, _ = ultimate()
    t, e, u = loop(relay(50.0, 0.003), 30.0)
    r = relay_analysis(t, e, u, hysteresis=0.003)
    assert r.ku == pytest.approx(4 * 50.0 / (math.pi * math.sqrt(r.amplitude**2 - 0.003**2)))
    assert r.ku == pytest.approx(ku, rel=0.20)  # measured −17 %: ε shifts the frequency


def test_relay_analysis_needs_enough_consistent_cycles() -> None:
    """Too short a record, or a hysteresis larger than the cycle: errors that say why."""
    t, e, u = loop(relay(50.0, 0.0), 3.0)
    with pytest.raises(ValueError, match="complete relay cycles"):
        relay_analysis(t, e, u, cycles=4)
    t, e, u = loop(relay(50.0, 0.0), 30.0)
    with pytest.raises(ValueError, match="within the hysteresis"):
        relay_analysis(t, e, u, hysteresis=1.0)
    with pytest.raises(ValueError, match="equal 1-D arrays"):
        relay_analysis(t, e[:-1], u)


RULE_TABLE = {
    TuningRule.P: (0.5, None, None),
    TuningRule.PI: (0.5, 1 / 1.25, None),
    TuningRule.PD: (0.8, None, 1 / 8),
    TuningRule.CLASSIC_PID: (0.6, 1 / 2, 1 / 8),
    TuningRule.PESSEN: (0.7, 1 / 2.5, 3 / 20),
    TuningRule.SOME_OVERSHOOT: (0.33, 1 / 2, 1 / 3),
    TuningRule.NO_OVERSHOOT: (0.2, 1 / 2, 1 / 3),
}


@pytest.mark.parametrize("rule", list(TuningRule))
def test_rule_table_constants(rule: TuningRule) -> None:
    """Each rule gives Kp = c·Ku, Ki = Kp/Ti, Kd = Kp·Td; limits and filter are kept."""
    base = PidGains(kp=1.0, derivative_tau_s=0.01, output_min=-230, output_max=230)
    g = rule_gains(rule, 400.0, 2.0, base)
    c, ti, td = RULE_TABLE[rule]
    assert g.kp == pytest.approx(c * 400.0)
    assert g.ki == pytest.approx(0.0 if ti is None else g.kp / (ti * 2.0))
    assert g.kd == pytest.approx(0.0 if td is None else g.kp * td * 2.0)
    assert (g.output_min, g.output_max, g.derivative_tau_s) == (-230, 230, 0.01)


def test_rule_gains_rejects_bad_input() -> None:
    """Unknown rule names and non-positive Ku are errors naming the problem."""
    base = PidGains(kp=1.0)
    with pytest.raises(ValueError, match="unknown tuning rule 'zn'"):
        rule_gains("zn", 1.0, 1.0, base)
    with pytest.raises(ValueError, match="ku > 0"):
        rule_gains("pd", 0.0, 1.0, base)


def test_sweep_finds_the_ultimate_gain() -> None:
    """Brute force on the model: P-only runs of rising gain bracket Ku; Tu from the period."""
    ku, tu = ultimate()
    points = []
    for kp in ku * np.array([0.7, 0.85, 0.95, 1.05, 1.2]):

        def p_only(t: float, e: float, kp: float = kp) -> float:
            return kp * e

        t, e, _ = loop(p_only, 20.0)
        p = oscillation_growth(t[120:], e[120:])
        points.append(SweepPoint(float(kp), p.growth, p.period_s))
    assert points[0].growth < 1.0 < points[-1].growth
    ku_s, tu_s = ultimate_from_sweep(points)
    assert ku_s == pytest.approx(ku, rel=0.03)
    assert tu_s == pytest.approx(tu, rel=0.03)
    with pytest.raises(ValueError, match="no decaying run"):
        ultimate_from_sweep(points[-1:])


def _step_eval(calls: list[PidGains]) -> Callable[[PidGains], StepMetrics]:
    """A 1 m step on the model with a 1° trim bias, flown by the gains (8 s at 120 Hz)."""

    def evaluate(gains: PidGains) -> StepMetrics:
        calls.append(gains)
        pid = Pid(gains)
        t, e, _ = loop(lambda t, e: pid.update(1.0, -e, t), 10.0, bias=15.0)
        return step_metrics(t, -e, start=0.02, target=1.0, band=0.05)

    return evaluate


def test_iterative_tuner_converges_within_its_ranges() -> None:
    """The paper's procedure on the model: converges in range, settles, little overshoot."""
    calls: list[PidGains] = []
    cfg = IterativeConfig(
        kp=GainRange(100.0, 1500.0), ki=GainRange(0.0, 400.0), kd=GainRange(0.0, 800.0),
        error_threshold_m=0.03,
    )  # fmt: skip
    base = PidGains(kp=1.0, output_min=-230.0, output_max=230.0, integral_zone=0.1)
    res = iterative_tune(_step_eval(calls), base, cfg)
    assert res.converged, res.reason
    assert res.evaluations == len(calls) <= cfg.max_evaluations
    for trial in res.trials:
        assert cfg.kp.contains(trial.gains.kp)
        assert cfg.ki.contains(trial.gains.ki)
        assert cfg.kd.contains(trial.gains.kd)
    assert res.trials[0].phase == "kp"
    assert res.trials[0].gains.kp == 100.0  # from the bottom of the range
    assert res.metrics.settle_s is not None
    assert res.metrics.overshoot_pct <= cfg.overshoot_high_pct
    assert res.gains.kd > 0.0  # the damping phase acted


def test_iterative_tuner_respects_its_budget_and_starts_throttle_from_the_top() -> None:
    """max_evaluations bounds the flights; kp_from_top starts at the range's maximum."""
    calls: list[PidGains] = []
    cfg = IterativeConfig(
        kp=GainRange(100.0, 1500.0), ki=GainRange(0.0, 400.0), kd=GainRange(0.0, 800.0),
        kp_from_top=True, max_evaluations=3,
    )  # fmt: skip
    res = iterative_tune(_step_eval(calls), PidGains(kp=1.0), cfg)
    assert len(calls) <= 3
    assert res.trials[0].gains.kp == 1500.0
    assert cfg.kp.contains(res.gains.kp)
