r"""A plant model for one position loop, identified from flight data in turbulence.

The model is an integrator with a lag and a dead time, :math:`G(s) = K e^{-Ls}/(s(Ts+1))`,
driven by an unknown trim and by the air: in state space

.. math::

    \dot x = v, \qquad
    \dot v = \frac{K\,(u(t-L) + b) - v}{T} + d, \qquad
    \dot d = -\frac{d}{\tau_d} + w, \qquad
    y = x + n,

with ``d`` a band-limited (Ornstein–Uhlenbeck) disturbance acceleration, ``w`` and ``n``
white. :func:`fit_relay_model` estimates ``K, T, L, b``, ``τd`` and the ratio of the two
noise intensities by the *multi-step prediction-error method*: a steady-state Kalman
filter of the model follows the record, and the criterion is the sum of squared errors
of its predictions ``H`` seconds ahead. Fitting the free-run simulation instead (output
error) lets the turbulence, integrated twice into the position, pull the fit anywhere
(on the simulator's x axis it returned a 0.7 s "delay"); one-step-ahead prediction errors
weigh the highest frequencies and under-estimate the delay; a horizon of about a sixth of
the oscillation period weighs the band the controller acts in.

The data are closed-loop: over a horizon longer than the delay the prediction uses relay
outputs that already reacted to the disturbance after the prediction's start. That
correlation can bias the fit (a limit of multi-step criteria on closed-loop data); on the
simulator the fitted models reproduce the relay's own limit cycle within 10 % in period.

One evaluation of the criterion discretises the model (a 4×4 and a 6×6 matrix
exponential), solves the filter's Riccati equation by doubling and runs three linear
filters and a convolution over the record, in numpy (about 1.5 ms for 40 s at 120 Hz).
The fit refines one start, chosen by one evaluation from each of four, by trust-region
least squares with a forward-difference Jacobian (seven evaluations per iteration):
8–25 iterations, 0.1–0.5 s on an idle machine, on the tests' records and the
simulator's relay flights.

References
----------
.. [1] L. Ljung, *System Identification: Theory for the User*, 2nd ed., Prentice Hall,
   1999, ch. 7 (prediction-error methods) and §13.4 (closed-loop data).
.. [2] D. S. Shook, C. Mohtadi and S. L. Shah, "Identification for long-range predictive
   control", *IEE Proc. D* 138(1), 1991, 75–84 (multi-step prediction criteria).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.signal import lfilter, ss2tf

from navlab.control.autotune import RelayResult, _arrays

__all__ = ["PlantModel", "fit_relay_model", "simulate_plant"]

FloatArray = NDArray[np.float64]

_MAX_NFEV = 100  # criterion evaluations per start, besides the Jacobians' (6 each)


@dataclass(frozen=True, slots=True)
class PlantModel:
    r"""An integrator with a lag and a dead time, :math:`G(s) = K e^{-Ls} / (s (T s + 1))`.

    The shape of one position loop of a Pluto seen from the controller: a stick (µs) sets
    a tilt, hence an acceleration against drag (x, y), or the altitude hold's climb rate
    through its vertical-speed loop (z); the position integrates the velocity.

    Attributes
    ----------
    gain : float
        K: steady velocity per unit of output, measurement units/s per output unit.
    lag_s : float
        T: time constant of the velocity response, s.
    delay_s : float
        L: dead time (camera, link, attitude loop beyond the lag), s.
    rmse : float
        RMS residual of the fit, measurement units (for :func:`fit_relay_model`: of the
        predictions ``horizon_s`` ahead).
    disturbance_tau_s : float
        τd: correlation time of the disturbance acceleration, s (NaN: not identified).
    horizon_s : float
        Prediction horizon the model was fitted with, s (NaN: not fitted).
    """

    gain: float
    lag_s: float
    delay_s: float
    rmse: float
    disturbance_tau_s: float = math.nan
    horizon_s: float = math.nan

    def frequency_response(self, w_rad_s: float) -> complex:
        """G(jω) at angular frequency ``w_rad_s`` (rad/s)."""
        s = 1j * w_rad_s
        return complex(self.gain * np.exp(-self.delay_s * s) / (s * (self.lag_s * s + 1.0)))

    def ultimate(self) -> tuple[float, float] | None:
        """The model's ultimate point (Ku, Tu): where its phase reaches −180°.

        Solves ``atan(ωT) + ωL = π/2`` by bisection; Ku = 1/|G(jωu)|, Tu = 2π/ωu. None
        when the model never reaches −180° (no lag and no delay) or its gain is not
        positive.

        A relay's describing-function estimate 4d/(πa) assumes the loop filters the
        relay's square wave to its fundamental; with a dead time that dominates, the
        harmonics leak through and Ku comes out low (about 20 % on the Pluto's loops).
        The model fitted to the same record does not have that bias.
        """
        if not self.gain > 0.0 or (self.lag_s <= 0.0 and self.delay_s <= 0.0):
            return None

        def phase_gap(w: float) -> float:
            return math.atan(w * self.lag_s) + w * self.delay_s - 0.5 * math.pi

        lo, hi = 1e-9, 1.0
        while phase_gap(hi) < 0.0:
            hi *= 2.0
            if hi > 1e6:
                return None
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if phase_gap(mid) < 0.0:
                lo = mid
            else:
                hi = mid
        wu = 0.5 * (lo + hi)
        return 1.0 / abs(self.frequency_response(wu)), 2.0 * math.pi / wu


def simulate_plant(
    t_s: ArrayLike,
    u: ArrayLike,
    *,
    gain: float,
    lag_s: float,
    delay_s: float,
    bias: float = 0.0,
    y0: float = 0.0,
    v0: float = 0.0,
) -> FloatArray:
    """Response of :class:`PlantModel` to a sampled input, without disturbance.

    The delayed input ``u(t − L)`` is interpolated linearly between samples (so the
    response is smooth in L) and held over each sample interval; the lag and the
    integrator are then stepped exactly.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Sample times, s, increasing and evenly spaced.
    u : array_like of shape (T,)
        Input, output units.
    gain, lag_s, delay_s : float
        K, T (> 0), L (≥ 0) of the model.
    bias : float
        Constant added to the input (an unknown trim), output units.
    y0, v0 : float
        Initial output and its rate.

    Returns
    -------
    ndarray of shape (T,)
        The output at the sample times, measurement units.
    """
    t = np.asarray(t_s, dtype=np.float64).reshape(-1)
    uu = np.asarray(u, dtype=np.float64).reshape(-1)
    h = float(t[1] - t[0]) if t.size > 1 else 0.0
    target = gain * (np.interp(t - delay_s, t, uu) + bias)
    a = math.exp(-h / lag_s)
    # v[k+1] = a·v[k] + (1 − a)·target[k], v[0] = v0
    v_next, _ = lfilter([1.0 - a], [1.0, -a], target, zi=[a * v0])
    v = np.concatenate(([v0], v_next[:-1]))
    dy = target * h + (v - target) * lag_s * (1.0 - a)
    return np.concatenate(([y0], y0 + np.cumsum(dy[:-1])))


def _expm(m: FloatArray) -> FloatArray:
    """exp(M) of a small matrix: a degree-18 Taylor polynomial, scaled and squared.

    M is scaled by 2⁻ˢ to a 1-norm ≤ 1, where the truncation error is below
    1/19! ≈ 8e-18 relative, and the result squared s times. numpy products only: scipy's
    :func:`~scipy.linalg.expm` took up to 15 ms for a 4×4 matrix on a loaded 2-core
    machine (its OpenBLAS threads the small products), against 15 µs alone. Over the
    fit's bounds at 60–240 Hz the two agree to 1e-11 in A and 1e-7 in Q's smallest
    entries; where checked against a long-double or quadrature reference, this one was
    the closer (scipy's loses digits where T ≈ τd).

    Parameters
    ----------
    m : ndarray of shape (n, n)

    Returns
    -------
    ndarray of shape (n, n)
    """
    norm = float(np.max(np.sum(np.abs(m), axis=0)))
    squarings = max(0, math.ceil(math.log2(norm))) if norm > 0.0 else 0
    x = m / 2.0**squarings
    eye = np.eye(m.shape[0])
    e = eye + x / 18.0
    for k in range(17, 0, -1):  # Horner: I + x (I + x/2 (I + … (I + x/18)))
        e = eye + (x @ e) / k
    for _ in range(squarings):
        e = e @ e
    return e


def _discretise(
    gain: float, lag_s: float, tau_d_s: float, h: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A, B (zero-order hold) and Q (unit white intensity on d', Van Loan) of the model.

    Two exponentials (:func:`_expm`): of the 4×4 matrix of the state augmented with the
    held input for A and B, and of Van Loan's 6×6 block matrix for Q. B is computed for
    unit gain and scaled, so that K does not enter the matrix norm.

    Parameters
    ----------
    gain, lag_s, tau_d_s : float
        K, T (s) and τd (s) of the model.
    h : float
        Sample interval, s.

    Returns
    -------
    a : ndarray of shape (3, 3)
        State transition over one sample, states (x, v, d).
    b : ndarray of shape (3,)
        Response of the states to one output unit held over the sample.
    q : ndarray of shape (3, 3)
        Covariance of the states' response to unit white noise on d' over the sample.
    """
    ac = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / lag_s, 1.0], [0.0, 0.0, -1.0 / tau_d_s]])
    m = np.zeros((4, 4))
    m[:3, :3] = ac
    m[1, 3] = 1.0 / lag_s
    e = _expm(m * h)
    v = np.zeros((6, 6))
    v[:3, :3] = -ac
    v[2, 5] = 1.0  # G Gᵀ with G = e₃
    v[3:, 3:] = ac.T
    f = _expm(v * h)
    q = f[3:, 3:].T @ f[:3, 3:]
    return e[:3, :3], gain * e[:3, 3], 0.5 * (q + q.T)


def _prior_covariance(a: FloatArray, q: FloatArray) -> FloatArray | None:
    """Steady-state prior covariance of the Kalman filter that measures the first state.

    The stabilising solution of ``P = A P Aᵀ − A P cᵀ (1 + c P cᵀ)⁻¹ c P Aᵀ + Q`` with
    ``c = e₁ᵀ`` (unit measurement noise), by the structure-preserving doubling algorithm
    [3]_: each step doubles the horizon of the Riccati recursion started from ``P = Q``,
    so the error falls quadratically (10 steps typically, 25 at most over the fit's
    bounds). It costs a few 3×3 products and one 3×6 solve per step; scipy's
    :func:`~scipy.linalg.solve_discrete_are` (a QZ decomposition, the same answer to
    ~1e-8) cost 0.6 ms, and 10 ms under load, in OpenBLAS's threaded triangular solves.

    Parameters
    ----------
    a : ndarray of shape (3, 3)
        State transition over one sample.
    q : ndarray of shape (3, 3)
        Process noise covariance over one sample, symmetric positive definite.

    Returns
    -------
    ndarray of shape (3, 3) or None
        P, in the squared units of the states; None if the iteration does not converge
        in 64 steps or overflows.

    References
    ----------
    .. [3] W.-W. Lin and S.-F. Xu, "Convergence analysis of structure-preserving doubling
       algorithms for Riccati-type matrix equations", *SIAM J. Matrix Anal. Appl.* 28(1),
       2006, 26–39.
    """
    # With W = I + G H: A ← A W⁻¹ A, G ← G + A W⁻¹ G Aᵀ, H ← H + Aᵀ H W⁻¹ A, from
    # A = aᵀ, G = cᵀc, H = Q (the filter's Riccati equation as the dual control one);
    # A → 0 and H → P.
    eye = np.eye(3)
    ak = a.T.copy()
    gk = np.zeros((3, 3))
    gk[0, 0] = 1.0
    hk = q.copy()
    for _ in range(64):
        try:
            sol = np.linalg.solve(eye + gk @ hk, np.hstack((ak, gk)))
        except np.linalg.LinAlgError:
            return None
        step = ak.T @ hk @ sol[:, :3]
        hk = np.asarray(hk + 0.5 * (step + step.T), dtype=np.float64)
        gk = gk + ak @ sol[:, 3:] @ ak.T
        ak = ak @ sol[:, :3]
        if not np.all(np.isfinite(hk)):
            return None
        if np.max(np.abs(step)) <= 1e-14 * np.max(np.abs(hk)):
            return hk
    return None


class _Predictor:
    """H-step-ahead predictions of the model's steady-state Kalman filter over a record."""

    def __init__(self, t: FloatArray, y: FloatArray, u: FloatArray, steps: int) -> None:
        self.t, self.y, self.u, self.steps = t, y, u, steps
        self.h = float(t[1] - t[0])
        self.v0 = float((y[min(3, y.size - 1)] - y[0]) / (self.h * min(3, y.size - 1)))
        self.fail = 1e3 * max(float(np.std(y)), 1e-9)  # error where the filter fails

    def errors(self, p: FloatArray) -> FloatArray:
        """y[k+H] − ŷ[k+H | k] for every k, or a large constant where the filter fails."""
        gain, lag, delay, bias = math.exp(p[0]), math.exp(p[1]), float(p[2]), float(p[3])
        ratio, tau_d = math.exp(p[4]), math.exp(p[5])
        n, hsteps = self.y.size, self.steps
        a, b, q = _discretise(gain, lag, tau_d, self.h)
        p_ss = _prior_covariance(a, ratio * q + 1e-12 * np.eye(3))
        if p_ss is None:
            return np.full(n - hsteps, self.fail)
        kf = p_ss[:, 0] / (1.0 + float(p_ss[0, 0]))
        c = np.array([[1.0, 0.0, 0.0]])
        # filtered state: x̂[k+1] = (I − kf c)(A x̂[k] + B u[k]) + kf y[k+1]
        m = np.eye(3) - np.outer(kf, c[0])
        af, bu = m @ a, m @ b
        ah = np.linalg.matrix_power(a, hsteps)
        c_h = ah[0:1, :]  # predicted position H steps on from the filtered state
        u_l = np.interp(self.t - delay, self.t, self.u) + bias
        y_next = np.concatenate((self.y[1:], self.y[-1:]))
        free = np.zeros(n)
        for inp, col in ((u_l, bu), (y_next, kf)):  # c_h·x̂[k] from the inputs before k
            num, den = ss2tf(af, col.reshape(3, 1), c_h, np.zeros((1, 1)))
            free += lfilter(num[0], den, inp)
        x0 = np.array([[self.y[0]], [self.v0], [0.0]])
        num, den = ss2tf(af, x0, c_h, np.zeros((1, 1)))  # c_h·af^k·x0, one step late
        impulse = np.zeros(n + 1)
        impulse[0] = 1.0
        free += lfilter(num[0], den, impulse)[1:]
        g = np.empty(hsteps)  # g[j] = (A^(H−1−j) B)[0]
        power = b.copy()
        for j in range(hsteps - 1, -1, -1):
            g[j] = power[0]
            power = a @ power
        forced = np.convolve(u_l, g[::-1], mode="valid")  # Σ_j g[j]·u_l[k+j]
        pred = free[: n - hsteps] + forced[: n - hsteps]
        return self.y[hsteps:] - pred


def _uniform(t: FloatArray, h: float, *values: FloatArray) -> list[FloatArray]:
    """The samples resampled on an even grid of spacing ``h``."""
    grid = t[0] + h * np.arange(int((t[-1] - t[0]) / h) + 1)
    return [grid, *(np.interp(grid, t, v) for v in values)]


def fit_relay_model(
    t_s: ArrayLike,
    measurement: ArrayLike,
    output: ArrayLike,
    *,
    relay: RelayResult | None = None,
    horizon_s: float | None = None,
) -> PlantModel:
    """Fit :class:`PlantModel` to a relay experiment (or any closed-loop record).

    Multi-step prediction-error method (module docstring): on the record's own (median)
    sample spacing, the steady-state Kalman filter of the model with a band-limited
    disturbance acceleration tracks it, and ``K, T, L``, the trim, ``τd`` and the noise
    ratio minimise the squared errors of its predictions ``horizon_s`` ahead. Starts come
    from the relay's ultimate point (phase −180° and gain 1/Ku at ωu) when ``relay`` is
    given. Of four starts (delay ×0.5 and ×1.5, lag ×1 and ×4 at the same acceleration
    gain K/T), the one whose predictions fit best is refined (trust-region least squares,
    forward-difference Jacobian, at most 100 evaluations of the criterion besides the six
    per Jacobian); the next ones, in the same order, only if it does not converge.

    Parameters
    ----------
    t_s : array_like of shape (T,)
        Sample times, s.
    measurement : array_like of shape (T,)
        The controlled variable (e.g. position), measurement units.
    output : array_like of shape (T,)
        The controller's output that drove it, output units.
    relay : RelayResult, optional
    horizon_s : float, optional
        Prediction horizon, s (default a sixth of the relay's period, or of 2 s without one).

    Returns
    -------
    PlantModel

    Raises
    ------
    ValueError
        Bad arrays, a record too short for the horizon, or a fit that fails.
    """
    t, y, u = _arrays("fit_relay_model", t_s, measurement, output)
    period = relay.tu_s if relay is not None else 2.0
    t, y, u = _uniform(t - t[0], float(np.median(np.diff(t))), y, u)
    h = float(t[1] - t[0])
    horizon = period / 6.0 if horizon_s is None else float(horizon_s)
    if not (math.isfinite(horizon) and horizon > 0.0):
        raise ValueError(f"fit_relay_model: horizon_s must be > 0, got {horizon_s!r}")
    steps = max(1, round(horizon / h))
    skip = round(max(1.0, period) / h)  # the filter's start-up
    if y.size < skip + steps + 20:
        raise ValueError(
            f"fit_relay_model: {t[-1]:.2f} s of data is too short for a {horizon:.2f} s horizon"
        )
    if relay is not None:
        w = relay.wu_rad_s
        lag0 = min(max(0.5 / w, 0.02), 10.0)
        delay0 = max(math.pi / 2.0 - math.atan(w * lag0), 0.01) / w
        gain0 = w * math.hypot(1.0, w * lag0) / relay.ku
        bias0 = -relay.bias
    else:
        lag0, delay0 = 0.3, 0.1
        gain0 = float(np.ptp(np.gradient(y, t))) / max(float(np.ptp(u)), 1e-9)
        bias0 = -float(np.mean(u))
    predictor = _Predictor(t, y, u, steps)
    scale = max(float(np.std(y)), 1e-9)
    du = max(float(np.ptp(u)), 1e-9)
    span = float(t[-1])
    lower = np.array([-30.0, math.log(1e-3), 0.0, -10.0 * du, -15.0, math.log(0.02)])
    upper = np.array([30.0, math.log(50.0), min(0.25 * span, 2.0), 10.0 * du, 30.0, math.log(10.0)])

    def residual(p: FloatArray) -> FloatArray:
        return predictor.errors(p)[skip:] / scale

    starts: list[FloatArray] = []
    for delay_start in (0.5 * delay0, 1.5 * delay0):
        for lag_start in (lag0, 4.0 * lag0):
            gain_start = gain0 * lag_start / lag0  # keep K/T, the acceleration per output
            x0 = np.array([
                math.log(max(gain_start, 1e-12)), math.log(lag_start), delay_start, bias0,
                math.log(1e3), math.log(0.3),
            ])  # fmt: skip
            starts.append(np.clip(x0, lower + 1e-9, upper - 1e-9))
    # Refine the start that predicts best first, the others only if it does not converge.
    # On the tests' records and the simulator's relay flights that start reached the best
    # minimum found from all four, or one within 0.1 % of its cost; the others reached the
    # same minimum or stalled at the bounds, there using up the default budget of 600.
    costs = [float(np.sum(residual(x0) ** 2)) for x0 in starts]
    best = None
    for i in np.argsort(costs, kind="stable"):
        try:
            sol = least_squares(
                residual,
                starts[i],
                bounds=(lower, upper),
                x_scale="jac",
                diff_step=1e-5,  # steps well above the filters' rounding (~1e-10 m)
                max_nfev=_MAX_NFEV,
            )
        except ValueError as err:  # pragma: no cover - scipy input checks
            raise ValueError(f"fit_relay_model: the fit failed: {err}") from err
        if sol.success:
            best = sol
            break
    if best is None:
        raise ValueError("fit_relay_model: the fit did not converge from any start")
    p = best.x
    return PlantModel(
        gain=math.exp(p[0]),
        lag_s=math.exp(p[1]),
        delay_s=float(p[2]),
        rmse=float(np.sqrt(np.mean((best.fun * scale) ** 2))),
        disturbance_tau_s=math.exp(p[5]),
        horizon_s=steps * h,
    )
