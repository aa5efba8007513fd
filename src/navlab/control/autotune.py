r"""PID auto-tuning from a relay experiment: the ultimate point and the tuning rules.

A relay of amplitude ±d around the operating point drives one loop into a limit cycle
of amplitude a and period Tu (Åström–Hägglund). The describing function of the relay
gives the ultimate gain

.. math::

    K_u = \frac{4 d}{\pi a} \quad\text{(ideal relay)}, \qquad
    K_u = \frac{4 d}{\pi \sqrt{a^2 - \varepsilon^2}} \quad\text{(hysteresis } \varepsilon),

in the loop's units (stick µs per m for x/y, (m/s) per m for the altitude-hold climb
demand). :func:`relay_analysis` finds the cycles in sampled data; :func:`rule_gains`
turns (Ku, Tu) into PID gains with the Ziegler–Nichols family of rules
(:class:`TuningRule`, ``Ki = Kp/Ti``, ``Kd = Kp·Td``). The model fitted to the same record
is in :mod:`navlab.control.identify`, gains from it in :mod:`navlab.control.design`. For
validation, :func:`oscillation_growth` and :func:`ultimate_from_sweep` find (Ku, Tu) the
brute-force way, from P-only runs of rising gain. Nothing here flies: the experiments
are in :mod:`navlab.apps.tune`.

References
----------
.. [1] K. J. Åström and T. Hägglund, "Automatic tuning of simple regulators with
   specifications on phase and amplitude margins", *Automatica* 20(5), 1984, 645–651.
.. [2] J. G. Ziegler and N. B. Nichols, "Optimum settings for automatic controllers",
   *Trans. ASME* 64, 1942, 759–768; the Pessen and "some/no overshoot" variants as
   tabulated in ``shared/reference/ecosystem.md`` §4.4.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.control.pid import PidGains

__all__ = [
    "RelayResult",
    "SweepPoint",
    "TuningRule",
    "oscillation_growth",
    "relay_analysis",
    "rule_gains",
    "ultimate_from_sweep",
]

FloatArray = NDArray[np.float64]


class TuningRule(StrEnum):
    """Ultimate-gain tuning rules (Ziegler–Nichols family)."""

    P = "p"
    """P only: Kp = 0.5 Ku."""
    PI = "pi"
    """Kp = 0.5 Ku, Ti = Tu/1.25 (the issue's constants; classic tables: 0.45 Ku, Tu/1.2)."""
    PD = "pd"
    """Kp = 0.8 Ku, Td = Tu/8."""
    CLASSIC_PID = "classic_pid"
    """Kp = 0.6 Ku, Ti = Tu/2, Td = Tu/8."""
    PESSEN = "pessen"
    """Pessen integral rule: Kp = 0.7 Ku, Ti = Tu/2.5, Td = 3 Tu/20."""
    SOME_OVERSHOOT = "some_overshoot"
    """Kp = 0.33 Ku, Ti = Tu/2, Td = Tu/3."""
    NO_OVERSHOOT = "no_overshoot"
    """Kp = 0.2 Ku, Ti = Tu/2, Td = Tu/3."""


#: (Kp/Ku, Ti/Tu or None, Td/Tu or None) per rule.
_RULES: dict[TuningRule, tuple[float, float | None, float | None]] = {
    TuningRule.P: (0.5, None, None),
    TuningRule.PI: (0.5, 1.0 / 1.25, None),
    TuningRule.PD: (0.8, None, 1.0 / 8.0),
    TuningRule.CLASSIC_PID: (0.6, 0.5, 1.0 / 8.0),
    TuningRule.PESSEN: (0.7, 1.0 / 2.5, 3.0 / 20.0),
    TuningRule.SOME_OVERSHOOT: (0.33, 0.5, 1.0 / 3.0),
    TuningRule.NO_OVERSHOOT: (0.2, 0.5, 1.0 / 3.0),
}


def rule_gains(rule: TuningRule | str, ku: float, tu_s: float, base: PidGains) -> PidGains:
    """Gains of one tuning rule from the ultimate point.

    Parameters
    ----------
    rule : TuningRule or str
    ku : float
        Ultimate gain, the loop's output units per measurement unit (> 0).
    tu_s : float
        Ultimate period, s (> 0).
    base : PidGains
        The loop's current gains: the limits, derivative filter, setpoint weight and
        integral zone are kept, ``kp``, ``ki``, ``kd`` replaced.

    Returns
    -------
    PidGains
        ``kp = c·Ku``, ``ki = kp/Ti`` (0 without an I term), ``kd = kp·Td`` (0 without D).

    Raises
    ------
    ValueError
        An unknown rule or a non-positive ``ku`` / ``tu_s``.
    """
    try:
        which = TuningRule(rule)
    except ValueError:
        known = ", ".join(r.value for r in TuningRule)
        raise ValueError(f"unknown tuning rule {rule!r} (one of {known})") from None
    if not (math.isfinite(ku) and ku > 0.0 and math.isfinite(tu_s) and tu_s > 0.0):
        raise ValueError(f"rule_gains needs ku > 0 and tu_s > 0, got {ku!r}, {tu_s!r}")
    c, ti, td = _RULES[which]
    kp = c * ku
    ki = 0.0 if ti is None else kp / (ti * tu_s)
    kd = 0.0 if td is None else kp * td * tu_s
    return replace(base, kp=kp, ki=ki, kd=kd)


@dataclass(frozen=True, slots=True)
class RelayResult:
    """The limit cycle of a relay experiment and the ultimate point it implies.

    Attributes
    ----------
    ku : float
        Ultimate gain, output units per measurement unit.
    tu_s : float
        Ultimate period: mean time between same-direction relay switches, s.
    amplitude : float
        a: half the peak-to-peak error per cycle, averaged, measurement units.
    relay_amplitude : float
        d: half the peak-to-peak relay output, output units.
    hysteresis : float
        ε used by the relay, measurement units.
    bias : float
        Mean relay output over the cycles used (the trim it oscillated around).
    cycles : int
        Cycles used.
    period_spread : float
        (max − min)/mean of the periods used.
    amplitude_spread : float
        (max − min)/mean of the amplitudes used.
    t_start_s, t_end_s : float
        Span of the cycles used, s.
    """

    ku: float
    tu_s: float
    amplitude: float
    relay_amplitude: float
    hysteresis: float
    bias: float
    cycles: int
    period_spread: float
    amplitude_spread: float
    t_start_s: float
    t_end_s: float

    @property
    def wu_rad_s(self) -> float:
        """Ultimate frequency 2π/Tu, rad/s."""
        return 2.0 * math.pi / self.tu_s


def _arrays(name: str, *values: ArrayLike) -> list[FloatArray]:
    arrs = [np.asarray(v, dtype=np.float64).reshape(-1) for v in values]
    if any(a.shape != arrs[0].shape for a in arrs) or arrs[0].size < 3:
        shapes = ", ".join(str(a.shape) for a in arrs)
        raise ValueError(f"{name}: need equal 1-D arrays of ≥ 3 samples, got {shapes}")
    if not all(np.all(np.isfinite(a)) for a in arrs):
        raise ValueError(f"{name}: the samples must be finite")
    return arrs


def relay_analysis(
    t_s: ArrayLike,
    error: ArrayLike,
    output: ArrayLike,
    *,
    hysteresis: float = 0.0,
    cycles: int = 4,
    discard: int = 1,
    tolerance: float = 0.15,
) -> RelayResult:
    """Find consistent relay cycles in sampled data; Ku and Tu from the last ones.

    A cycle runs from one low-to-high switch of the relay output to the next. The first
    ``discard`` cycles (the transient into the limit cycle) are dropped; the last
    ``cycles`` complete cycles must agree in period and amplitude within ``tolerance``.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Sample times, s, increasing.
    error : array_like of shape (T,)
        Setpoint minus measurement as the relay saw it, measurement units.
    output : array_like of shape (T,)
        The relay's output (two levels, bias ± d), output units.
    hysteresis : float
        The relay's ε (it switches when the error crosses ±ε), measurement units.
    cycles : int
        Consistent cycles required (≥ 2; 4–5 is usual).
    discard : int
        Leading cycles ignored.
    tolerance : float
        Largest (max − min)/mean of the periods and of the amplitudes.

    Returns
    -------
    RelayResult
        ``ku = 4d/(π·sqrt(a² − ε²))`` (the ideal-relay ``4d/(πa)`` when ε = 0).

    Raises
    ------
    ValueError
        Bad arrays, too few cycles, or cycles that do not agree (the message says which).
    """
    t, e, u = _arrays("relay_analysis", t_s, error, output)
    if cycles < 2 or discard < 0:
        raise ValueError(f"relay_analysis: cycles must be ≥ 2 and discard ≥ 0, got {cycles}")
    if not (math.isfinite(hysteresis) and hysteresis >= 0.0):
        raise ValueError(f"relay_analysis: hysteresis must be >= 0, got {hysteresis}")
    mid = 0.5 * (float(u.max()) + float(u.min()))
    high = u > mid
    rising = np.flatnonzero(high[1:] & ~high[:-1]) + 1
    complete = len(rising) - 1
    if complete - discard < cycles:
        raise ValueError(
            f"relay_analysis: {max(complete - discard, 0)} complete relay cycles after "
            f"discarding {discard}, need {cycles}"
        )
    starts = rising[-cycles - 1 :]
    periods = np.diff(t[starts])
    amps = np.empty(cycles)
    ds = np.empty(cycles)
    for k in range(cycles):
        seg = slice(starts[k], starts[k + 1] + 1)
        amps[k] = 0.5 * (float(e[seg].max()) - float(e[seg].min()))
        ds[k] = 0.5 * (float(u[seg].max()) - float(u[seg].min()))
    p_spread = float((periods.max() - periods.min()) / periods.mean())
    a_spread = float((amps.max() - amps.min()) / amps.mean()) if amps.mean() > 0 else math.inf
    if p_spread > tolerance or a_spread > tolerance:
        raise ValueError(
            f"relay_analysis: the last {cycles} cycles disagree (period spread "
            f"{100 * p_spread:.0f} %, amplitude spread {100 * a_spread:.0f} %, "
            f"tolerance {100 * tolerance:.0f} %)"
        )
    a = float(amps.mean())
    d = float(ds.mean())
    if a <= hysteresis:
        raise ValueError(
            f"relay_analysis: oscillation amplitude {a:.4g} is within the hysteresis "
            f"{hysteresis:.4g}; lower the hysteresis or raise the relay amplitude"
        )
    ku = 4.0 * d / (math.pi * math.sqrt(a * a - hysteresis * hysteresis))
    span = slice(starts[0], starts[-1])
    return RelayResult(
        ku=ku,
        tu_s=float(periods.mean()),
        amplitude=a,
        relay_amplitude=d,
        hysteresis=hysteresis,
        bias=float(np.mean(u[span])),
        cycles=cycles,
        period_spread=p_spread,
        amplitude_spread=a_spread,
        t_start_s=float(t[starts[0]]),
        t_end_s=float(t[starts[-1]]),
    )


# -- brute force ---------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class SweepPoint:
    """One P-only run of a brute-force sweep.

    Attributes
    ----------
    kp : float
        The proportional gain flown, output units per measurement unit.
    growth : float
        Mean ratio of successive same-sign peaks of the error per cycle (< 1 decays,
        ≈ 1 sustained, > 1 grows); NaN if no oscillation was found.
    period_s : float
        Mean oscillation period, s (NaN if none).
    """

    kp: float
    growth: float
    period_s: float


def oscillation_growth(t_s: ArrayLike, error: ArrayLike, *, min_peak: float = 0.0) -> SweepPoint:
    """Growth per cycle and period of the oscillation in an error record (``kp`` set to NaN).

    The mean is removed; the signal is cut at its zero crossings into half-waves; each
    half-wave's extreme is a peak. Growth is the geometric mean of ``|peak[k+2]/peak[k]|``
    (same sign, one cycle apart); the period is twice the mean half-wave length.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Sample times, s.
    error : array_like of shape (T,)
        Setpoint minus measurement, measurement units.
    min_peak : float
        Half-waves whose peak is smaller than this are noise and merged away.

    Returns
    -------
    SweepPoint
    """
    t, e = _arrays("oscillation_growth", t_s, error)
    x = e - float(np.mean(e))
    sign = np.sign(x)
    sign[sign == 0] = 1.0
    cuts = np.flatnonzero(sign[1:] != sign[:-1]) + 1
    bounds = [0, *cuts.tolist(), x.size]
    peaks: list[float] = []
    times: list[float] = []
    for a, b in itertools.pairwise(bounds):
        seg = x[a:b]
        k = int(np.argmax(np.abs(seg)))
        peak = float(seg[k])
        if abs(peak) < min_peak:
            continue
        if peaks and math.copysign(1.0, peak) == math.copysign(1.0, peaks[-1]):
            if abs(peak) > abs(peaks[-1]):
                peaks[-1], times[-1] = peak, float(t[a + k])
            continue
        peaks.append(peak)
        times.append(float(t[a + k]))
    # drop the first and last half-waves: cut by the window, not by the dynamics
    peaks, times = peaks[1:-1], times[1:-1]
    if len(peaks) < 3:
        return SweepPoint(math.nan, math.nan, math.nan)
    p = np.abs(np.asarray(peaks))
    ratios = p[2:] / p[:-2]
    growth = float(np.exp(np.mean(np.log(ratios))))
    period = 2.0 * float(np.mean(np.diff(times)))
    return SweepPoint(math.nan, growth, period)


def ultimate_from_sweep(points: list[SweepPoint]) -> tuple[float, float]:
    """(Ku, Tu) from P-only runs of increasing gain: where the growth per cycle crosses 1.

    Interpolates log(growth) linearly in log(kp) between the last decaying run and the
    first sustained-or-growing one; Tu is interpolated the same way.

    Parameters
    ----------
    points : list of SweepPoint
        In increasing ``kp``.

    Raises
    ------
    ValueError
        No run grew, or none decayed before the first that did.
    """
    good = [p for p in points if math.isfinite(p.growth)]
    for lo, hi in itertools.pairwise(good):
        if lo.growth < 1.0 <= hi.growth:
            g0, g1 = math.log(lo.growth), math.log(hi.growth)
            f = -g0 / (g1 - g0) if g1 != g0 else 0.5
            ku = math.exp(math.log(lo.kp) + f * (math.log(hi.kp) - math.log(lo.kp)))
            tu = lo.period_s + f * (hi.period_s - lo.period_s)
            return ku, tu
    raise ValueError(
        "ultimate_from_sweep: no decaying run followed by a sustained one in "
        + ", ".join(f"kp {p.kp:g} → growth {p.growth:.2f}" for p in points)
    )
