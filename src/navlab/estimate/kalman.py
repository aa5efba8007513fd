"""Per-drone Kalman filter fusing camera fixes with the drone's own altitude.

State (7): ``[x, y, z, vx, vy, vz, b]`` in the world frame (m, m/s), with ``b`` the
bias of the telemetry altitude (m). Motion is constant velocity driven by white
acceleration (plus an optional known acceleration input); the bias is a random walk.
Two measurements:

- camera: ``z = p + v`` with the full 3×3 world-frame covariance of
  :class:`~navlab.estimate.measurement.CameraMeasurement` (long along the ray, thin
  across it), so a good height squeezes the point along its ray;
- altitude: ``z_alt = z + b + n``, relative to the take-off floor. The sensor noise
  ``n`` is band-limited (a first-order Gauss-Markov process); it is treated as white
  with the variance that carries the same information per sample,
  ``σ²(1 + ρ)/(1 − ρ)``, ``ρ = exp(−Δt/τ)`` for samples ``Δt`` apart.

Measurements older than the filter (telemetry is tens of ms stale) are applied at
the filter's time through the motion model: ``H F(−Δ)`` with the process noise of the
lag added to the measurement noise. This is the one-step out-of-sequence update of
Bar-Shalom (2002) without its cross-covariance term, which is small next to the
measurement noise for lags of a few frames.

:class:`EstimatorConfig` lives in ``_estimator_config``, re-exported from this module.

References
----------
.. [1] Y. Bar-Shalom, X. R. Li, T. Kirubarajan, *Estimation with Applications to
   Tracking and Navigation*, Wiley, 2001, §6.2 (white-noise acceleration model) and
   §5.2.3 (Joseph form).
.. [2] Y. Bar-Shalom, "Update with out-of-sequence measurements in tracking: exact
   solution", IEEE Trans. Aerospace and Electronic Systems 38(3), 2002.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.estimate._estimator_config import EstimatorConfig
from navlab.estimate._track_kernels import predict_positions as predict_positions_kernel
from navlab.estimate.measurement import CameraMeasurement, _finite, _vector3

__all__ = ["DroneEstimator", "DroneState", "EstimatorConfig", "predict_positions"]

FloatArray = NDArray[np.float64]

_N = 7
_BIAS = 6
_Q_POS = np.array([0, _N + 1, 2 * _N + 2])  # flat indices of the x, y, z diagonal


@dataclass(frozen=True, slots=True)
class DroneState:
    """Estimate of one drone at one time.

    Attributes
    ----------
    t_s : float
        Time of the estimate, s.
    position_m : ndarray of shape (3,)
        Marker position in the world frame, m.
    velocity_m_s : ndarray of shape (3,)
        Velocity in the world frame, m/s.
    position_sigma_m : ndarray of shape (3,)
        1σ of x, y, z (square roots of the covariance diagonal), m.
    altitude_bias_m : float
        Estimated bias of the telemetry altitude (telemetry − marker z), m.
    since_camera_s : float
        Time since the last accepted camera measurement, s; ``inf`` before the first.
        Grows while the marker is lost (the filter coasts).
    covariance : ndarray of shape (7, 7)
        Covariance of ``[x, y, z, vx, vy, vz, b]``, SI units (m², m²/s, m²/s²).
    """

    t_s: float
    position_m: FloatArray
    velocity_m_s: FloatArray
    position_sigma_m: FloatArray
    altitude_bias_m: float
    since_camera_s: float
    covariance: FloatArray


class DroneEstimator:
    """Constant-velocity Kalman filter for one drone (camera + altitude telemetry).

    Parameters
    ----------
    config : EstimatorConfig
        Noise model and options.
    initial_position_m : array_like of shape (3,)
        Starting marker position in the world frame (e.g. the configured start
        pad), m; velocity starts at zero and the bias at 0.
    t_s : float
        Time of that position, s.

    Notes
    -----
    Not thread-safe; one instance per drone, stepped by one thread. Each call costs a
    handful of 7×7 numpy operations (tens of microseconds).

    Examples
    --------
    >>> from navlab.estimate.measurement import camera_measurement
    >>> est = DroneEstimator(EstimatorConfig(), [0.0, 0.0, 1.0], t_s=0.0)
    >>> m = camera_measurement(0.01, [0.001, 0.0, 1.0], [0.0, 0.0, -1.0], 2.0, 0.02,
    ...                        bearing_sigma_rad=2e-4)
    >>> est.update_camera(m)
    True
    >>> round(est.state().since_camera_s, 3)
    0.0
    """

    def __init__(self, config: EstimatorConfig, initial_position_m: ArrayLike, t_s: float) -> None:
        if not isinstance(config, EstimatorConfig):
            raise ValueError(f"config must be an EstimatorConfig, got {type(config).__name__}")
        self._config = config
        qxy = config.accel_sigma_xy_m_s2**2
        qz = config.accel_sigma_z_m_s2**2
        q3 = np.zeros((_N, _N))
        q2 = np.zeros((_N, _N))
        q1 = np.zeros((_N, _N))
        for i, qa in enumerate((qxy, qxy, qz)):
            q3[i, i] = qa
            q2[i, i + 3] = q2[i + 3, i] = qa
            q1[i + 3, i + 3] = qa
        if config.use_altitude:
            q1[_BIAS, _BIAS] = config.altitude_bias_walk_m_sqrt_s**2
        # Q(dt) = [dt³/3, dt²/2, dt] @ _q_stack (continuous white acceleration, [1] §6.2).
        self._q_stack = np.stack([q3, q2, q1]).reshape(3, _N * _N)
        self._q_pos = self._q_stack[0, _Q_POS].copy()  # the dt³/3 coefficients of x, y, z
        self._F = np.eye(_N)
        self._eye = np.eye(_N)
        self._h_cam = np.zeros((3, _N))
        self._h_cam[:, :3] = np.eye(3)
        self._h_alt = np.zeros((1, _N))
        self._h_alt[0, 2] = self._h_alt[0, _BIAS] = 1.0
        self._alt_var = config.altitude_sigma_m**2
        self._x = np.zeros(_N)
        self._P = np.zeros((_N, _N))
        self._t = 0.0
        self._t_camera = -math.inf
        self._t_altitude = -math.inf
        self._alt_rejects = 0
        self._alt_seen = False
        self.reset(initial_position_m, t_s)

    @property
    def config(self) -> EstimatorConfig:
        """The configuration the filter was built with."""
        return self._config

    @property
    def t_s(self) -> float:
        """The filter's own time, s."""
        return self._t

    def reset(self, position_m: ArrayLike, t_s: float) -> None:
        """Restart from a known position at rest (e.g. after a long loss of the marker).

        Parameters
        ----------
        position_m : array_like of shape (3,)
            Marker position in the world frame, m.
        t_s : float
            Time of that position, s.

        Raises
        ------
        ValueError
            ``position_m`` is not a finite (3,) vector or ``t_s`` is not finite.
        """
        c = self._config
        p = _vector3("position_m", position_m)
        t = _finite("t_s", t_s)
        self._x[:] = 0.0
        self._x[:3] = p
        self._P[:] = 0.0
        self._P[[0, 1, 2], [0, 1, 2]] = c.initial_position_sigma_m**2
        self._P[[3, 4, 5], [3, 4, 5]] = c.initial_velocity_sigma_m_s**2
        self._P[_BIAS, _BIAS] = c.altitude_bias_sigma0_m**2
        self._t = t
        self._t_camera = -math.inf
        self._t_altitude = -math.inf
        self._alt_rejects = 0
        self._alt_seen = False

    # -- prediction ---------------------------------------------------------------

    def _q(self, dt: float) -> FloatArray:
        """Process noise accumulated over ``dt``, shape (7, 7)."""
        coef = np.array((dt * dt * dt / 3.0, 0.5 * dt * dt, dt))
        q: FloatArray = (coef @ self._q_stack).reshape(_N, _N)
        return q

    def _propagate(
        self, x: FloatArray, P: FloatArray, dt: float, accel: FloatArray | None
    ) -> tuple[FloatArray, FloatArray]:
        """``(F x + G a, F P Fᵀ + Q)`` over ``dt`` (new arrays; inputs untouched)."""
        F = self._F
        F[0, 3] = F[1, 4] = F[2, 5] = dt
        x_new = F @ x
        if accel is not None:
            x_new[:3] += (0.5 * dt * dt) * accel
            x_new[3:6] += dt * accel
        P_new = F @ P @ F.T
        P_new += self._q(dt)
        return x_new, P_new

    def predict(self, t_s: float, accel_m_s2: ArrayLike | None = None) -> None:
        """Advance the filter to ``t_s`` (no-op if ``t_s`` is not after the filter time).

        Parameters
        ----------
        t_s : float
            Target time, s.
        accel_m_s2 : array_like of shape (3,) or None
            Known world-frame acceleration held over the interval, m/s² (e.g. from
            the commanded tilt, ``g·tan θ``); None for none.

        Raises
        ------
        ValueError
            ``t_s`` not finite or ``accel_m_s2`` not a finite (3,) vector.
        """
        t = _finite("t_s", t_s)
        accel = None if accel_m_s2 is None else _vector3("accel_m_s2", accel_m_s2)
        if t > self._t:
            self._x, self._P = self._propagate(self._x, self._P, t - self._t, accel)
            self._t = t

    # -- updates --------------------------------------------------------------------

    def _update(self, lag: float, z: FloatArray, H: FloatArray, R: FloatArray) -> bool:
        """Gated Joseph-form update with ``z = H x(t − lag) + v``, ``v ~ N(0, R)``.

        ``H`` has shape (k, 7): the camera's ``[I 0 0]`` (k = 3) or the altitude row
        (k = 1).
        """
        x, P = self._x, self._P
        if lag > 0.0:
            # x(t − lag) = F(−lag)(x(t) − w): retrodict through the motion model and
            # count the lag's process noise w as measurement noise ([2], simplified).
            H = H.copy()
            H[:, 3:6] -= lag * H[:, :3]
            R = R + H @ self._q(lag) @ H.T
            PHt = P @ H.T
            S = H @ PHt + R
            y = z - H @ x
        elif H.shape[0] == 3:  # the camera, H = [I 0 0]
            PHt = P[:, :3]
            S = P[:3, :3] + R
            y = z - x[:3]
        else:
            PHt = P @ H.T
            S = H @ PHt + R
            y = z - H @ x
        S_inv = _inv3(S) if S.shape[0] == 3 else 1.0 / S
        if float(y @ S_inv @ y) > self._config.gate_chi2:
            return False
        K = PHt @ S_inv
        x += K @ y
        A = self._eye - K @ H
        P = A @ P @ A.T
        P += K @ R @ K.T
        self._P = 0.5 * (P + P.T)
        return True

    def update_camera(self, m: CameraMeasurement) -> bool:
        """Fuse one camera measurement.

        Predicts to ``m.t_s`` first if it is newer than the filter; an older one is
        applied at the filter time through the motion model (see the module notes).

        Parameters
        ----------
        m : CameraMeasurement
            World-frame position of shape (3,), m, and covariance of shape (3, 3), m².

        Returns
        -------
        bool
            True if applied; False if gated out (Mahalanobis distance² above
            ``gate_chi2``) or older than ``max_lag_s``.
        """
        self.predict(m.t_s)
        lag = self._t - m.t_s
        if lag > self._config.max_lag_s:
            return False
        R = m.covariance_m2
        s = self._config.range_sigma_scale
        if s != 1.0:
            if m.bearing_world is not None:
                b = m.bearing_world
                R = R + ((s * s - 1.0) * m.range_sigma_m**2) * np.outer(b, b)
            else:
                R = (s * s) * R
        if not self._update(lag, m.position_m, self._h_cam, R):
            return False
        self._t_camera = max(self._t_camera, m.t_s)
        return True

    def update_altitude(self, t_s: float, altitude_m: float) -> bool:
        """Fuse one telemetry altitude sample ``z_alt = z + b + n``.

        Parameters
        ----------
        t_s : float
            Time the sample was measured, s: the best estimate available, e.g. the
            receive time (``Sample.t_s``) minus the link latency. Newer than the
            filter: predicts to it; older: applied through the motion model.
        altitude_m : float
            Altitude relative to the take-off floor (``Telemetry.altitude_m``), m.

        Returns
        -------
        bool
            True if applied; False if ``use_altitude`` is off, the sample is not newer
            than the previous altitude sample (a repeat of the latest telemetry), it
            is older than ``max_lag_s``, or it was gated out.

        Raises
        ------
        ValueError
            ``t_s`` or ``altitude_m`` not finite.
        """
        t = _finite("t_s", t_s)
        alt = _finite("altitude_m", altitude_m)
        c = self._config
        if not c.use_altitude or t <= self._t_altitude or self._t - t > c.max_lag_s:
            return False
        dt = t - self._t_altitude
        self._t_altitude = t
        rho = math.exp(-dt / c.altitude_noise_tau_s) if c.altitude_noise_tau_s > 0.0 else 0.0
        if rho > 1.0 - 1e-9:
            return False  # a near-repeat of the previous sample carries no information
        var = self._alt_var * (1.0 + rho) / (1.0 - rho)
        self.predict(t)
        lag = self._t - t
        first = not self._alt_seen
        self._alt_seen = True
        if first and c.altitude_reseed_after > 0 and self._reseed_bias(lag, alt, var):
            return True
        z = np.array((alt,))
        R = np.array(((var,),))
        if self._update(lag, z, self._h_alt, R):
            self._alt_rejects = 0
            return True
        self._alt_rejects += 1
        if c.altitude_reseed_after and self._alt_rejects >= c.altitude_reseed_after:
            self._alt_rejects = 0
            return self._reseed_bias(lag, alt, var)
        return False

    def _reseed_bias(self, lag: float, altitude_m: float, var: float) -> bool:
        """Set the bias to ``altitude − z(t − lag)`` if the sample lies outside its gate.

        The new bias error is ``−e_z + n``: variance ``h P hᵀ + var`` and covariance
        ``−h P`` with the kinematic states (``h`` picks ``z − lag·vz``), so the joint
        covariance stays positive semi-definite.
        """
        h = np.zeros(_BIAS)
        h[2] = 1.0
        h[5] = -lag
        P = self._P
        hP = h @ P[:_BIAS, :_BIAS]
        b = altitude_m - float(h @ self._x[:_BIAS])
        s = float(hP @ h) + 2.0 * float(h @ P[:_BIAS, _BIAS]) + P[_BIAS, _BIAS] + var
        innovation = b - self._x[_BIAS]
        if innovation * innovation <= self._config.gate_chi2 * s:
            return False
        self._x[_BIAS] = b
        P[_BIAS, :_BIAS] = -hP
        P[:_BIAS, _BIAS] = -hP
        P[_BIAS, _BIAS] = float(hP @ h) + var
        return True

    # -- output ---------------------------------------------------------------------

    def _make_state(self, t: float, x: FloatArray, P: FloatArray) -> DroneState:
        return DroneState(
            t_s=t,
            position_m=x[:3].copy(),
            velocity_m_s=x[3:6].copy(),
            position_sigma_m=np.sqrt(P.diagonal()[:3]),
            altitude_bias_m=float(x[_BIAS]),
            since_camera_s=t - self._t_camera,
            covariance=P.copy(),
        )

    def state(self) -> DroneState:
        """The estimate at the filter's own time (a copy; the filter is unchanged).

        Returns
        -------
        DroneState
            Position and velocity of shape (3,), their σ and the covariance of shape
            (7, 7), SI units.
        """
        return self._make_state(self._t, self._x, self._P)

    def predicted(self, t_s: float, accel_m_s2: ArrayLike | None = None) -> DroneState:
        """The estimate extrapolated to ``t_s`` without changing the filter.

        For latency compensation: predict to the time the next command will act.
        A ``t_s`` not after the filter time gives the current state.

        Parameters
        ----------
        t_s : float
            Target time, s.
        accel_m_s2 : array_like of shape (3,) or None
            Known acceleration held over the interval, m/s².

        Returns
        -------
        DroneState
            The extrapolated estimate (uncertainty grown by the process noise).

        Raises
        ------
        ValueError
            ``t_s`` not finite or ``accel_m_s2`` not a finite (3,) vector.
        """
        t = _finite("t_s", t_s)
        accel = None if accel_m_s2 is None else _vector3("accel_m_s2", accel_m_s2)
        if t <= self._t:
            return self.state()
        x, P = self._propagate(self._x, self._P, t - self._t, accel)
        return self._make_state(t, x, P)


def _inv3(S: FloatArray) -> FloatArray:
    """Inverse of a 3×3 matrix by its adjugate (a few times faster than ``np.linalg.inv``)."""
    (a, b, c), (d, e, f), (g, h, i) = S.tolist()
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    r = 1.0 / (a * A + b * B + c * C)
    return np.array(
        (
            (A * r, (c * h - b * i) * r, (b * f - c * e) * r),
            (B * r, (a * i - c * g) * r, (c * d - a * f) * r),
            (C * r, (b * g - a * h) * r, (a * e - b * d) * r),
        )
    )


def predict_positions(
    estimators: Sequence[DroneEstimator], t_s: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """The position block of every filter predicted to ``t_s``, in one compiled pass.

    For identity gating: the same numbers as ``DroneEstimator.predicted(t_s)`` gives for
    position, without building a state per drone. No filter changes.

    Returns
    -------
    position_m : ndarray of shape (N, 3)
    covariance_m2 : ndarray of shape (N, 3, 3)
    since_camera_s : ndarray of shape (N,)
        Time since each filter's last camera update, at ``t_s``, s.
    altitude_bias_m, altitude_bias_var_m2 : ndarray of shape (N,)
    """
    xs = np.stack([e._x for e in estimators])
    ps = np.stack([e._P for e in estimators])
    times = np.array([(e._t, e._t_camera) for e in estimators])
    qdiag = np.stack([e._q_pos for e in estimators])
    pos, cov = predict_positions_kernel(xs, ps, t_s - times[:, 0], qdiag)
    since = t_s - times[:, 1]
    return pos, cov, since, xs[:, _BIAS].copy(), ps[:, _BIAS, _BIAS].copy()
