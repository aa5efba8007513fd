"""The ground robot as a second kind of track: a vehicle moving on the floor, on its line.

A drone is a free body in 3-D (:mod:`navlab.estimate.kalman`); the landing platform is a
ground vehicle whose marker lies on a known plane (its deck) and, when the printed line
it follows is configured, whose position is a point of that line. :class:`PlatformTracker`
estimates it from its marker in every frame where the camera sees it and predicts it
from its motion model while a drone hides it (the last second of a landing).

Two motion models, one filter interface:

- **On its line** (``line`` given): the state is ``[s, v, a, d]``: arc length along the
  line (m), speed along it (m/s, negative: driving backwards), acceleration along it
  (m/s², driven by white jerk noise) and the lateral offset from the line (m, a slow
  random walk: a line follower wobbles about its line). The measurement is the
  marker's floor position ``p(s) + d·n(s)`` (``n`` the left normal), an extended
  Kalman filter linearised at the predicted ``s``; the projection never jumps to
  another branch where a figure-8 crosses itself.
- **Free on the floor** (no line): the state is ``[x, y, vx, vy, ax, ay]``, constant
  acceleration with white jerk noise, a linear Kalman filter.

The marker's floor position is measured by intersecting its bearing with the deck's
plane (:func:`locate_on_plane`): no range from the marker's apparent size, so blur and
a partly hidden ring do not bias it. The apparent size still tells the platform's
marker from the drones' (:meth:`PlatformTracker.claim`).

Units: m, s, rad; positions in the world frame (z up).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from navlab.lines import ClosedPath, LineGeometry

__all__ = [
    "PlatformConfig",
    "PlatformState",
    "PlatformTracker",
    "locate_on_plane",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PlatformConfig:
    """What the tracker knows of the platform and how it expects it to move.

    Attributes
    ----------
    marker_outer_m : float
        Outer diameter of the platform's marker, m.
    marker_height_m : float
        Height of the marker's plane above the floor (deck height), m.
    line : ClosedPath or None
        The printed line the robot follows (None: free planar motion).
    marker_offset_m : float
        The marker ahead of the deck's centre along the robot's heading, m (negative:
        behind); only with a line. The state, and :class:`PlatformState`, are of the
        deck's centre; the heading is the line's direction: its points run the way the
        robot drives (reverse them for a robot driving the other way).
    jerk_sigma_m_s3 : float
        White jerk noise density of the motion model, m/s³/√Hz: how fast the
        robot's acceleration may change.
    lateral_sigma_m_s : float
        Random walk of the offset from the line, m/√s.
    lateral_limit_m : float
        Largest believable offset from the line, m: beyond it the filter restarts.
    size_tolerance : float
        A detection is the platform's marker when its apparent diameter, placed on
        the deck's plane, is within this fraction of ``marker_outer_m``.
    gate_probability : float
        Innovations beyond this χ² quantile are rejected (0.999).
    restart_after : int
        Consecutive rejected observations after which the filter restarts.
    """

    marker_outer_m: float = 0.122
    marker_height_m: float = 0.121
    line: ClosedPath | None = None
    marker_offset_m: float = 0.0
    jerk_sigma_m_s3: float = 0.1
    lateral_sigma_m_s: float = 0.01
    lateral_limit_m: float = 0.15
    size_tolerance: float = 0.25
    gate_probability: float = 0.999
    restart_after: int = 5

    def __post_init__(self) -> None:
        for name in ("marker_outer_m", "jerk_sigma_m_s3", "lateral_limit_m", "size_tolerance"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.line is None and self.marker_offset_m != 0.0:
            raise ValueError(
                "marker_offset_m needs the line: without it the robot's heading is unknown"
            )
        if not 0.0 < self.gate_probability < 1.0:
            raise ValueError(f"gate_probability must be in (0, 1), got {self.gate_probability}")


@dataclass(frozen=True, slots=True, eq=False)
class PlatformState:
    """The platform's estimate at one time.

    Attributes
    ----------
    t_s : float
        Time of the estimate, s.
    position_m : ndarray of shape (3,)
        The deck's centre, world frame, m; z is the marker's plane.
    velocity_m_s : ndarray of shape (3,)
        Velocity, m/s (z = 0).
    covariance_m2 : ndarray of shape (2, 2)
        Covariance of the floor position, m².
    since_seen_s : float
        Time since its marker was last used, s.
    s_m : float or None
        Arc length along the line (None: no line).
    """

    t_s: float
    position_m: FloatArray
    velocity_m_s: FloatArray
    covariance_m2: FloatArray
    since_seen_s: float
    s_m: float | None = None

    @property
    def sigma_m(self) -> float:
        """1σ of the floor position along its worst direction, m."""
        return math.sqrt(max(float(np.linalg.eigvalsh(self.covariance_m2)[-1]), 0.0))


def locate_on_plane(
    camera_position_m: FloatArray, bearing_world: FloatArray, plane_z_m: float
) -> tuple[FloatArray, float] | None:
    """Where a camera ray meets the horizontal plane ``z = plane_z_m``.

    Parameters
    ----------
    camera_position_m : ndarray of shape (3,)
        Optical centre, world frame, m.
    bearing_world : ndarray of shape (3,)
        Unit direction of the ray, world frame.
    plane_z_m : float
        Height of the plane, m.

    Returns
    -------
    (point, distance) or None
        The point (shape (3,), m) and its distance along the ray (m); None when the ray
        does not reach the plane in front of the camera.
    """
    dz = float(bearing_world[2])
    if abs(dz) < 1e-9:
        return None
    lam = (plane_z_m - float(camera_position_m[2])) / dz
    if lam <= 0.0:
        return None
    point: FloatArray = camera_position_m + lam * bearing_world
    return point, lam


class PlatformTracker:
    """Estimates the landing platform from its marker (see the module notes).

    Parameters
    ----------
    config : PlatformConfig
    """

    def __init__(self, config: PlatformConfig) -> None:
        self.config = config
        self._line: LineGeometry | None = None if config.line is None else config.line.geometry()
        self._x: FloatArray | None = None
        self._p: FloatArray | None = None
        self._t = 0.0
        self._seen_t = -math.inf
        self._rejected = 0

    @property
    def initialised(self) -> bool:
        """Whether the platform was ever seen."""
        return self._x is not None

    def reset(self) -> None:
        """Forget the platform (it will start again at its next observation)."""
        self._x = None
        self._p = None
        self._rejected = 0

    # -- model -----------------------------------------------------------------------
    def _transition(self, dt: float) -> tuple[FloatArray, FloatArray]:
        """State transition matrix and process noise over ``dt``."""
        q = self.config.jerk_sigma_m_s3**2
        f3 = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        q3 = q * np.array(
            [
                [dt**5 / 20.0, dt**4 / 8.0, dt**3 / 6.0],
                [dt**4 / 8.0, dt**3 / 3.0, dt**2 / 2.0],
                [dt**3 / 6.0, dt**2 / 2.0, dt],
            ]
        )
        if self._line is not None:
            f = np.eye(4)
            f[:3, :3] = f3
            qm = np.zeros((4, 4))
            qm[:3, :3] = q3
            qm[3, 3] = self.config.lateral_sigma_m_s**2 * dt
            return f, qm
        f = np.kron(f3, np.eye(2))
        qm = np.kron(q3, np.eye(2))
        return f, qm

    def _observe(
        self, x: FloatArray, offset_m: float | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Predicted floor position of the marker h(x) (2,) and its Jacobian H (2, n).

        ``offset_m`` (default: the marker's) of 0 gives the deck's centre.
        """
        off = self.config.marker_offset_m if offset_m is None else offset_m
        line = self._line
        if line is None:
            h = np.zeros((2, 6))
            h[0, 0] = h[1, 1] = 1.0
            return x[:2].copy(), h
        s, d = float(x[0]), float(x[3])
        t = line.tangent(s)
        n = np.array([-t[1], t[0]])
        eps = 0.01
        dt_ds = (line.tangent(s + eps) - line.tangent(s - eps)) / (2.0 * eps)
        dn_ds = np.array([-dt_ds[1], dt_ds[0]])
        jac = np.zeros((2, 4))
        jac[:, 0] = t + d * dn_ds + off * dt_ds
        jac[:, 3] = n
        return line.position(s) + d * n + off * t, jac

    def _predict(self, t_s: float) -> tuple[FloatArray, FloatArray]:
        assert self._x is not None
        assert self._p is not None
        dt = max(t_s - self._t, 0.0)
        if dt == 0.0:
            return self._x, self._p
        f, q = self._transition(dt)
        return f @ self._x, f @ self._p @ f.T + q

    def _state(self, t_s: float, x: FloatArray, p: FloatArray) -> PlatformState:
        z = self.config.marker_height_m
        pos, jac = self._observe(x, 0.0)
        cov = jac @ p @ jac.T
        line = self._line
        if line is None:
            vel = x[2:4]
            s_m = None
        else:
            vel = float(x[1]) * line.tangent(float(x[0]))
            s_m = line.wrap(float(x[0]))
        return PlatformState(
            t_s=t_s,
            position_m=np.array([pos[0], pos[1], z]),
            velocity_m_s=np.array([vel[0], vel[1], 0.0]),
            covariance_m2=cov,
            since_seen_s=t_s - self._seen_t,
            s_m=s_m,
        )

    # -- interface -------------------------------------------------------------------
    def predicted(self, t_s: float) -> PlatformState | None:
        """The estimate predicted to ``t_s`` without changing the filter (None: never seen)."""
        if self._x is None:
            return None
        x, p = self._predict(t_s)
        return self._state(t_s, x, p)

    def predict(self, t_s: float) -> PlatformState | None:
        """Advance the filter to ``t_s`` without a measurement (None: never seen)."""
        if self._x is None:
            return None
        self._x, self._p = self._predict(t_s)
        self._t = max(self._t, t_s)
        return self._state(t_s, self._x, self._p)

    def update(self, t_s: float, xy_m: FloatArray, covariance_m2: FloatArray) -> bool:
        """Fuse a floor position of the marker at ``t_s``; False if the gate rejected it.

        Parameters
        ----------
        t_s : float
            Capture time, s.
        xy_m : ndarray of shape (2,)
            The marker on the deck's plane, world frame, m.
        covariance_m2 : ndarray of shape (2, 2)
            Its covariance, m².
        """
        z = np.asarray(xy_m, dtype=np.float64)[:2]
        r = np.asarray(covariance_m2, dtype=np.float64)
        if self._x is None:
            self._start(t_s, z, r)
            return True
        x, p = self._predict(t_s)
        h, jac = self._observe(x)
        innov = z - h
        s = jac @ p @ jac.T + r
        d2 = float(innov @ np.linalg.solve(s, innov))
        gate = -2.0 * math.log(1.0 - self.config.gate_probability)
        if d2 > gate:
            self._rejected += 1
            self._x, self._p, self._t = x, p, max(self._t, t_s)
            if self._rejected >= self.config.restart_after:
                self._start(t_s, z, r, near_s_m=float(x[0]))
                return True
            return False
        k = p @ jac.T @ np.linalg.inv(s)
        x = x + k @ innov
        ikh = np.eye(len(x)) - k @ jac
        p = ikh @ p @ ikh.T + k @ r @ k.T
        if self._line is not None:
            x[0] = self._line.wrap(float(x[0]))
            if abs(float(x[3])) > self.config.lateral_limit_m:
                self._start(t_s, z, r, near_s_m=float(x[0]))
                return True
        self._x, self._p = x, p
        self._t = max(self._t, t_s)
        self._seen_t = t_s
        self._rejected = 0
        return True

    def _start(
        self, t_s: float, z: FloatArray, r: FloatArray, *, near_s_m: float | None = None
    ) -> None:
        """(Re)start at the observation ``z``; a restart stays on the branch near ``near_s_m``."""
        var_v, var_a = 0.5**2, 0.3**2
        if self._line is not None:
            s, _ = self._line.project(z, near_s_m=near_s_m, window_m=0.5)
            x = np.array([s - self.config.marker_offset_m, 0.0, 0.0, 0.0])
            for _ in range(4):  # solve h(s, d) = z: the marker is off the curve on a bend
                h, jac = self._observe(x)
                step = np.linalg.lstsq(jac[:, [0, 3]], z - h, rcond=None)[0]
                x[0] += step[0]
                x[3] += step[1]
            x[0] = self._line.wrap(float(x[0]))
            var_s = float(np.trace(r)) / 2.0
            p = np.diag([var_s, var_v, var_a, var_s])
        else:
            x = np.array([z[0], z[1], 0.0, 0.0, 0.0, 0.0])
            p = np.zeros((6, 6))
            p[:2, :2] = r
            p[2, 2] = p[3, 3] = var_v
            p[4, 4] = p[5, 5] = var_a
        self._x, self._p = x, p
        self._t = t_s
        self._seen_t = t_s
        self._rejected = 0

    def claim(
        self,
        t_s: float,
        candidates_m: Sequence[tuple[FloatArray, float, FloatArray]],
    ) -> int | None:
        """Which observation is the platform's marker (None: not seen in this frame).

        Parameters
        ----------
        t_s : float
            Capture time, s.
        candidates_m : sequence of (xy, diameter, covariance)
            Every located marker of the frame as seen on the deck's plane: its floor
            position (shape (2,), m), the outer diameter it would have there (m) and
            the position's covariance (2, 2), m².

        Returns
        -------
        int or None
            Index of the marker whose size matches and that the motion model explains
            best (Mahalanobis distance to the prediction); before the first sighting,
            the best size match. Whether it is believed is :meth:`update`'s gate.
        """
        tol = self.config.size_tolerance
        size_ok = [
            k
            for k, (_, dia, _) in enumerate(candidates_m)
            if abs(dia / self.config.marker_outer_m - 1.0) <= tol
        ]
        if not size_ok:
            return None
        if self._x is None:
            return min(
                size_ok,
                key=lambda k: abs(candidates_m[k][1] / self.config.marker_outer_m - 1.0),
            )
        x, p = self._predict(t_s)
        marker, jac = self._observe(x)
        cov_marker = jac @ p @ jac.T
        best, best_d2 = None, math.inf
        for k in size_ok:
            xy, _, cov = candidates_m[k]
            innov = np.asarray(xy)[:2] - marker
            d2 = float(innov @ np.linalg.solve(cov_marker + cov, innov))
            if d2 < best_d2:
                best, best_d2 = k, d2
        return best
