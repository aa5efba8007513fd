r"""PID gains from an identified :class:`~navlab.control.identify.PlantModel`.

Two designs on the model ``K e^{-Ls}/(s(Ts+1))``:

* :func:`simc_gains`: Skogestad's SIMC rules, closed-form, from K, T and L only.
* :func:`h2_gains`: the proportional and derivative gains that minimise the variance of
  the position under the identified disturbance (a band-limited acceleration of
  correlation time τd) subject to a bound on the peak sensitivity
  :math:`M_s = \max_\omega |1/(1 + G C)|` (a robustness margin: ``Ms ≤ 2`` guarantees a
  gain margin of at least 2 and a phase margin of at least 29°), with the integral time
  three of the model's ultimate periods so the integrator learns the trim without eating
  the phase margin. Closed-loop stability is checked with the Nyquist criterion on the
  exact delayed loop, not assumed.

:func:`loop_margins` reports ``Ms`` and stability of any gains on a model (the shipped
defaults' ``Ms`` on the simulator's x axis is 2.2).

References
----------
.. [1] S. Skogestad, "Simple analytic rules for model reduction and PID controller
   tuning", *J. Process Control* 13(4), 2003, 291–309 (SIMC).
.. [2] K. J. Åström and T. Hägglund, *Advanced PID Control*, ISA, 2006, ch. 4 and 7
   (the Ms constraint; load-disturbance design).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from navlab.control.identify import PlantModel
from navlab.control.pid import PidGains

__all__ = ["LoopMargins", "h2_gains", "loop_margins", "simc_gains"]

FloatArray = NDArray[np.float64]

DEFAULT_MS = 2.0
"""Default bound on the peak sensitivity of :func:`h2_gains`."""

DEFAULT_DISTURBANCE_TAU_S = 0.3
"""τd used when the model has none identified, s."""

INTEGRAL_PERIODS = 3.0
"""Default integral time of :func:`h2_gains` in ultimate periods: Ti = 3 Tu costs the
loop 3° of phase at the ultimate frequency (Ti = Tu: 9°). The variance criterion has no
use for an integrator (the gusts have no steady part); it is there to learn the trim,
an accelerometer level error that wanders over minutes."""


def simc_gains(model: PlantModel, base: PidGains, *, tau_c_s: float | None = None) -> PidGains:
    r"""PID gains from a :class:`PlantModel` by Skogestad's SIMC rules.

    Integrating process with lag, ``k e^{-θs}/(s(τ₂s+1))``: series-form
    ``Kc = 1/(k(τc+θ))``, ``τI = 4(τc+θ)``, ``τD = τ₂``. When the lag is long
    (``τ₂ ≥ 4(τc+θ)``) the process is treated as a double integrator ``k'' = k/τ₂``:
    ``Kc = 1/(4k''(τc+θ)²)``, ``τI = τD = 4(τc+θ)``. The series PID
    ``Kc(1 + 1/(τI s))(1 + τD s)`` becomes the parallel gains ``kp = Kc(1 + τD/τI)``,
    ``ki = Kc/τI``, ``kd = Kc·τD``.

    Parameters
    ----------
    model : PlantModel
    base : PidGains
        Limits, filter, weight and integral zone to keep.
    tau_c_s : float, optional
        Desired closed-loop time constant, s (default θ, SIMC's "tight but robust"
        choice; never below 10 ms).

    Returns
    -------
    PidGains
    """
    theta = model.delay_s
    tau_c = max(theta if tau_c_s is None else tau_c_s, 0.01)
    horizon = tau_c + theta
    if model.lag_s >= 4.0 * horizon:
        k2 = model.gain / model.lag_s
        kc = 1.0 / (4.0 * k2 * horizon * horizon)
        tau_i = tau_d = 4.0 * horizon
    else:
        kc = 1.0 / (model.gain * horizon)
        tau_i = 4.0 * horizon
        tau_d = model.lag_s
    return replace(base, kp=kc * (1.0 + tau_d / tau_i), ki=kc / tau_i, kd=kc * tau_d)


@dataclass(frozen=True, slots=True)
class LoopMargins:
    """Robustness of one PID on one model.

    Attributes
    ----------
    stable : bool
        The closed loop is stable (Nyquist criterion on the delayed loop).
    ms : float
        Peak sensitivity max |1/(1 + G C)| over the frequency grid (inf if unstable).
    variance : float
        Position variance relative to the disturbance's (inf if unstable):
        ``∫ |S·Pd|² Φ dω / π`` with ``Pd = T/(s(Ts+1))`` the disturbance's path to the
        position and ``Φ = 1/(1 + (ωτd)²)`` its spectrum normalised to the low-frequency
        level (only ratios between gains matter), s⁴ × m² per (m/s²)².
    """

    stable: bool
    ms: float
    variance: float


def _loop(
    model: PlantModel, pid: tuple[float, float, float], tau_f: float, w: FloatArray
) -> NDArray[np.complex128]:
    """L(jω) = G(jω)·C(jω) on the frequencies ``w`` (rad/s)."""
    kp, ki, kd = pid
    s = (1j * w).astype(np.complex128)
    g = model.gain * np.exp(-model.delay_s * s) / (s * (model.lag_s * s + 1.0))
    out: NDArray[np.complex128] = g * (kp + ki / s + kd * s / (tau_f * s + 1.0))
    return out


_PER_DECADE = 400


def _grid(model: PlantModel, pid: tuple[float, float, float], tau_f: float) -> FloatArray | None:
    """Frequencies from where L(jω) has its low-frequency form to where it has rolled off.

    Low end: ≤ 1 % of the plant's and the integral's corner frequencies and |L| ≥ 100, so
    arg(1 + L) starts at its ω → 0⁺ limit. High end: |L| ≤ 0.5 beyond the delay's scale,
    so the delay's spinning phase can no longer encircle −1. None if |L| does not roll
    off (no lag and no derivative filter): such a loop is not stable with a dead time.
    """
    kp, ki, _ = pid
    corner = 1.0 / max(model.lag_s, model.delay_s, 0.01)
    if ki != 0.0 and kp != 0.0:
        corner = min(corner, abs(ki / kp))
    lo = 0.01 * corner
    for _ in range(20):
        if abs(_loop(model, pid, tau_f, np.array([lo]))[0]) >= 100.0:
            break
        lo *= 0.1
    hi = 300.0 / max(model.delay_s, 0.01)
    for _ in range(6):
        if abs(_loop(model, pid, tau_f, np.array([hi]))[0]) <= 0.5:
            break
        hi *= 10.0
    else:
        return None
    decades = math.log10(hi / lo)
    return np.logspace(math.log10(lo), math.log10(hi), max(int(decades * _PER_DECADE), 200))


def _margins(
    model: PlantModel, pid: tuple[float, float, float], tau_f: float, tau_d: float
) -> LoopMargins:
    w = _grid(model, pid, tau_f)
    if w is None:
        return LoopMargins(False, math.inf, math.inf)
    f = 1.0 + _loop(model, pid, tau_f, w)
    # Nyquist: no open-loop poles in the right half plane; the loop has n poles at the
    # origin (the plant's integrator, the PID's). Stable iff arg(1 + L(jω)) turns by
    # n·π/2 from ω = 0⁺ to ∞ (each closed-loop pole on the right takes π off).
    n = 2 if pid[1] != 0.0 else 1
    turn = float(np.diff(np.unwrap(np.angle(f))).sum())
    if abs(turn - n * 0.5 * math.pi) > 0.5:
        return LoopMargins(False, math.inf, math.inf)
    sens = 1.0 / f
    s = 1j * w
    pd = model.lag_s / (s * (model.lag_s * s + 1.0))
    phi = 1.0 / (1.0 + (w * tau_d) ** 2)
    var = float(np.trapezoid(np.abs(sens * pd) ** 2 * phi, w)) / math.pi
    return LoopMargins(True, float(np.max(np.abs(sens))), var)


def loop_margins(
    model: PlantModel, gains: PidGains, *, tau_d_s: float | None = None
) -> LoopMargins:
    """Stability, peak sensitivity and disturbance variance of ``gains`` on ``model``.

    Parameters
    ----------
    model : PlantModel
    gains : PidGains
        ``kp``, ``ki``, ``kd`` and ``derivative_tau_s`` are used.
    tau_d_s : float, optional
        Disturbance correlation time, s (default the model's, or 0.3 s).
    """
    tau_d = _tau_d(model, tau_d_s)
    pid = (gains.kp, gains.ki, gains.kd)
    return _margins(model, pid, gains.derivative_tau_s, tau_d)


def _tau_d(model: PlantModel, tau_d_s: float | None) -> float:
    if tau_d_s is not None:
        return float(tau_d_s)
    if math.isfinite(model.disturbance_tau_s) and model.disturbance_tau_s > 0.0:
        return model.disturbance_tau_s
    return DEFAULT_DISTURBANCE_TAU_S


def h2_gains(
    model: PlantModel,
    base: PidGains,
    *,
    ms_max: float = DEFAULT_MS,
    integral_time_s: float | None = None,
    tau_d_s: float | None = None,
) -> PidGains:
    """PID gains minimising the position variance under the model's disturbance, Ms ≤ bound.

    ``kp`` and ``kd`` are optimised (Nelder–Mead in log space, from the best point of a
    coarse grid around the SIMC gains that meets the bound); ``ki = kp/Ti`` with
    ``Ti = integral_time_s`` (default :data:`INTEGRAL_PERIODS` × the model's ultimate
    period, so the integrator learns the trim without using up the phase margin). The
    result is stable and meets ``Ms ≤ ms_max`` on the model within 1 % (the optimum lies
    on the bound, reached by a penalty).

    The cost has no measurement-noise or actuator term: the derivative gain rises until
    the Ms bound stops it (on the simulator's x about the hand-tuned defaults' 575
    µs/(m/s), so the high-frequency gain ``kd/derivative_tau_s`` is theirs too).

    Parameters
    ----------
    model : PlantModel
    base : PidGains
        Limits, derivative filter (``derivative_tau_s`` is part of the loop designed),
        weight and integral zone to keep.
    ms_max : float
        Bound on the peak sensitivity (> 1; 1.4 robust … 2 aggressive).
    integral_time_s : float, optional
        Ti, s (> 0).
    tau_d_s : float, optional
        Disturbance correlation time, s (default the model's, or 0.3 s).

    Returns
    -------
    PidGains

    Raises
    ------
    ValueError
        ``ms_max`` ≤ 1, a model without an ultimate point, or no stable start.
    """
    if not (math.isfinite(ms_max) and ms_max > 1.0):
        raise ValueError(f"h2_gains: ms_max must be > 1, got {ms_max!r}")
    ultimate = model.ultimate()
    if ultimate is None:
        raise ValueError(
            "h2_gains: the model's phase never reaches −180° (no dead time, or a gain ≤ 0)"
        )
    ti = INTEGRAL_PERIODS * ultimate[1] if integral_time_s is None else integral_time_s
    if not (math.isfinite(ti) and ti > 0.0):
        raise ValueError(f"h2_gains: integral_time_s must be > 0, got {integral_time_s!r}")
    tau_f, tau_d = base.derivative_tau_s, _tau_d(model, tau_d_s)

    def margins(q: FloatArray) -> LoopMargins:
        kp, kd = math.exp(q[0]), math.exp(q[1])
        return _margins(model, (kp, kp / ti, kd), tau_f, tau_d)

    # start: the lowest-variance point meeting the bound on a coarse grid around SIMC
    # (scaled down, with less or more derivative: low Ms needs phase lead, not only less gain)
    start = simc_gains(model, base)
    top = np.log([start.kp, max(start.kd, 1e-3 * start.kp)])
    q0: FloatArray | None = None
    v0 = math.inf
    for k in range(30):
        for lead in (0.5, 1.0, 2.0):
            q = top + np.array([-k * math.log(1.25), math.log(lead) - k * math.log(1.25)])
            m = margins(q)
            if m.stable and m.ms <= ms_max and m.variance < v0:
                q0, v0 = q, m.variance
    if q0 is None:
        raise ValueError(f"h2_gains: no stable start meets Ms ≤ {ms_max:g} on this model")

    def cost(q: FloatArray) -> float:
        m = margins(q)
        if not m.stable:
            return 1e9
        penalty = 1e3 * (m.ms - ms_max) ** 2 if m.ms > ms_max else 0.0
        return math.log(m.variance) + penalty

    sol = minimize(cost, q0, method="Nelder-Mead",
                   options={"xatol": 1e-4, "fatol": 1e-7, "maxiter": 2000})  # fmt: skip
    found = margins(sol.x)
    q = sol.x if found.stable and found.ms <= ms_max * 1.01 else q0
    kp, kd = math.exp(q[0]), math.exp(q[1])
    return replace(base, kp=kp, ki=kp / ti, kd=kd)
