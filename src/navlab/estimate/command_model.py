"""What the roll/pitch sticks sent to a Pluto make it do: a horizontal acceleration input.

While the camera has no fix, the per-drone filter coasts; a constant-velocity prediction
ignores the commands, so a controller closing its loop on it runs away. This model turns
the RC frames the loop streamed into the world-frame horizontal acceleration they cause,
for :meth:`~navlab.estimate.kalman.DroneEstimator.predict` and
:meth:`~navlab.estimate.kalman.DroneEstimator.predicted` (``accel_m_s2``).

The chain, with the firmware's facts (Magis/MagisV2 defaults):

1. a frame acts on the drone ``delay`` after it was computed (the loop's latency
   compensation horizon: capture, compute, RC writer, Wi-Fi);
2. angle mode: ``d = |rc − 1500|`` (capped at 500 µs) through Cleanflight's 6-point expo
   table (``rcRate8`` 90, ``rcExpo8`` 65: 0, 33, 81, 157, 275, 450, linear between the
   100 µs points) gives ``rcCommand``; the tilt setpoint is ``2·rcCommand`` decidegrees
   clamped to ``max_angle_inclination`` 20°, signed like ``rc − 1500`` (pitch > 1500
   forward, roll > 1500 right);
3. the tilt follows its setpoint to first order, ``τ_att`` 0.10 s;
4. tilt accelerates the drone in its body frame, ``forward = g·tan θ``,
   ``left = −g·tan φ``, turned into the world by the heading ``ψ`` the sticks were
   computed for (the same one the position controller used);
5. air drag opposes it, ``a −= b·v + c·|v|·v`` (``b`` 0.5 s⁻¹, ``c`` 0.25 m⁻¹:
   ≈ 3 m/s at 20°).

A loop takes the input only once the marker has been missing for ``coast_after_s``
(:class:`CommandModelConfig`): for a missed detection or two, constant velocity is the
better guess. And only while the drone is under position control: on neutral sticks
(a safety hold, the firmware's own take-off and landing) it moves with its trim and the
air, which the filter's velocity has measured and this model cannot see (drones leaving
the image at take-off were estimated worse with it; 50 drones came 0.245 m close).

Not modelled, because nothing on the ground knows them: the accelerometer's level
error (the controller's integrator carries its trim, ≈ 0.17 m/s² per degree), air
turbulence, downwash. The vertical axis is left to altitude hold (``a_z = 0``).

Nothing here imports :mod:`navlab.sim`; the numbers are the firmware's and the point-mass
model's of the reference notes.

References
----------
.. [1] DronaAviation Magis/MagisV2: ``io/rc_curves.cpp`` (``generatePitchRollCurve``),
   ``mw.cpp`` (``annexCode``), ``flight/pid.cpp`` (``pidRewrite``, angle mode),
   ``config/config.cpp`` (rcRate8 90, rcExpo8 65, max_angle_inclination 200); collected
   in ``shared/reference/pluto_and_msp.md`` §5.9 and ``sim_swarm_planning.md`` §5.1.
.. [2] ``shared/reference/sim_swarm_planning.md`` §5.2–5.3: the firmware-emulating
   point-mass model (first-order tilt, ``g·tan`` thrust, linear + quadratic drag) and its
   parameter table (τ_att 0.10 s, b 0.5 s⁻¹, c 0.25 m⁻¹).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CommandModel", "CommandModelConfig", "stick_tilt_rad"]

FloatArray = NDArray[np.float64]
_Segment = tuple[float, float, float, float, float, float, float]

_RC_MID = 1500
_MAX_PENDING = 256  # frames in flight at most (≈ 2 s at 120 fps): a stalled consumer is bounded


@dataclass(frozen=True, slots=True)
class CommandModelConfig:
    """Firmware and airframe facts of :class:`CommandModel` (Magis defaults, Pluto X).

    Attributes
    ----------
    rc_rate : int
        ``rcRate8``: scale of the roll/pitch expo table (90).
    rc_expo : int
        ``rcExpo8``: curvature of the roll/pitch expo table (65).
    max_tilt_rad : float
        ``max_angle_inclination``: tilt setpoint limit, rad (200 decidegrees = 20°).
    tau_att_s : float
        Time constant of the closed-loop tilt response, s (0.10; 0.05–0.20 in the notes).
    drag_linear_per_s : float
        Horizontal linear drag ``b``, 1/s (0.5).
    drag_quadratic_per_m : float
        Horizontal quadratic drag ``c``, 1/m (0.25).
    gravity_m_s2 : float
        Gravitational acceleration, m/s² (9.80665).
    coast_after_s : float
        How long the camera fix must have been missing before a coasting filter takes
        the input, s (0.05, 6 frames at 120 fps; must be > 0). A missed detection or two
        is better served by constant velocity: holding position, the sticks mostly
        cancel air and trim that the model cannot see, so the input alone would be
        their noise (measured: hover RMS 2.43 vs 2.35 cm with 10 % of detections
        missing). The model's own state follows every frame regardless.

    Raises
    ------
    ValueError
        A field out of range; the message names it.
    """

    rc_rate: int = 90
    rc_expo: int = 65
    max_tilt_rad: float = math.radians(20.0)
    tau_att_s: float = 0.10
    drag_linear_per_s: float = 0.5
    drag_quadratic_per_m: float = 0.25
    gravity_m_s2: float = 9.80665
    coast_after_s: float = 0.05

    def __post_init__(self) -> None:
        name = "CommandModelConfig"
        for f in ("rc_rate", "rc_expo"):
            v = getattr(self, f)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 255:
                raise ValueError(f"{name}.{f} must be an int in 0..255, got {v!r}")
        if not (math.isfinite(self.max_tilt_rad) and 0.0 < self.max_tilt_rad < 0.5 * math.pi):
            raise ValueError(
                f"{name}.max_tilt_rad must be in (0, π/2) rad, got {self.max_tilt_rad}"
            )
        if not (math.isfinite(self.tau_att_s) and self.tau_att_s >= 0.0):
            raise ValueError(f"{name}.tau_att_s must be >= 0 s, got {self.tau_att_s}")
        if not (math.isfinite(self.coast_after_s) and self.coast_after_s > 0.0):
            raise ValueError(f"{name}.coast_after_s must be > 0 s, got {self.coast_after_s}")
        for f in ("drag_linear_per_s", "drag_quadratic_per_m", "gravity_m_s2"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}.{f} must be finite and >= 0, got {v!r}")


def stick_tilt_rad(rc_us: int, config: CommandModelConfig) -> float:
    """The angle-mode tilt setpoint of one roll or pitch stick value.

    Parameters
    ----------
    rc_us : int
        Stick value, µs.
    config : CommandModelConfig
        Expo rates and the tilt limit.

    Returns
    -------
    float
        Tilt setpoint, rad: positive above 1500 µs (pitch forward, roll right), 0 at 1500,
        at most ``max_tilt_rad`` in magnitude (20° from ≈ ±225 µs with the defaults).
    """
    off = int(rc_us) - _RC_MID
    d = min(abs(off), 500)
    i = min(d // 100, 4)
    rate, expo = config.rc_rate, config.rc_expo

    def table(k: int) -> int:  # generatePitchRollCurve, integer arithmetic
        return (2500 + expo * (k * k - 25)) * k * rate // 2500

    lo, hi = table(i), table(i + 1)
    command = lo + (d - 100 * i) * (hi - lo) // 100
    decideg = min(2.0 * command, math.degrees(config.max_tilt_rad) * 10.0)
    return math.copysign(math.radians(decideg / 10.0), off) if off else 0.0


class CommandModel:
    """Open-loop horizontal acceleration of one drone from the RC frames sent to it.

    Holds the tilt the drone is believed to have (first-order response to the frames
    already acting) and the frames still on their way (sent, not yet acting). Its state
    depends only on the commands, never on the camera, so it is the same whether the
    marker is seen or not.

    Parameters
    ----------
    config : CommandModelConfig, optional
        Firmware and airframe facts (default: Magis defaults, Pluto X).
    t_s : float
        Start time, s; the drone is level with centred sticks.

    Notes
    -----
    Not thread-safe; one instance per drone. Each call walks the frames in flight (a
    handful: the latency over the frame period), a few microseconds each.

    Examples
    --------
    >>> model = CommandModel()
    >>> model.command(0.0, roll_us=1500, pitch_us=1600, yaw_rad=0.0)  # pitch forward
    >>> a = model.acceleration(1.0, 1.1, [0.0, 0.0, 0.0])  # long after: 6.6° of tilt
    >>> round(float(a[0]), 2), round(float(a[1]), 2), float(a[2])
    (1.13, 0.0, 0.0)
    """

    def __init__(self, config: CommandModelConfig | None = None, t_s: float = 0.0) -> None:
        self._config = config or CommandModelConfig()
        # frames not acting yet: (act time s, roll and pitch setpoints rad, heading rad)
        self._pending: deque[tuple[float, float, float, float]] = deque()
        self._t = 0.0
        self._tilt = (0.0, 0.0)  # roll, pitch at self._t, rad
        self._setpoint = (0.0, 0.0, 0.0)  # roll, pitch, heading of the frame acting, rad
        self.reset(t_s)

    @property
    def config(self) -> CommandModelConfig:
        """The configuration."""
        return self._config

    @property
    def t_s(self) -> float:
        """Time of the tilt state, s (frames acting later are still pending)."""
        return self._t

    def reset(self, t_s: float) -> None:
        """Forget every frame: the drone level, sticks centred, from ``t_s`` (s)."""
        if not math.isfinite(t_s):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        self._pending.clear()
        self._t = float(t_s)
        self._tilt = (0.0, 0.0)
        self._setpoint = (0.0, 0.0, 0.0)

    def command(self, t_act_s: float, *, roll_us: int, pitch_us: int, yaw_rad: float) -> None:
        """Record a frame that acts on the drone from ``t_act_s`` on.

        Parameters
        ----------
        t_act_s : float
            When the frame reaches the firmware: the time it was computed for plus the
            loop's delay to the drone, s. A time before an earlier frame's (the delay
            estimate shrank) is moved to that frame's time, so frames act in order.
        roll_us, pitch_us : int
            The roll and pitch sticks, µs.
        yaw_rad : float
            The heading the sticks refer to, rad, from world +x toward +y: the yaw the
            position controller turned its world demand with.

        Raises
        ------
        ValueError
            ``t_act_s`` or ``yaw_rad`` not finite.
        """
        if not (math.isfinite(t_act_s) and math.isfinite(yaw_rad)):
            raise ValueError(f"t_act_s and yaw_rad must be finite, got {t_act_s!r}, {yaw_rad!r}")
        t = max(float(t_act_s), self._pending[-1][0] if self._pending else self._t)
        c = self._config
        frame = (t, stick_tilt_rad(roll_us, c), stick_tilt_rad(pitch_us, c), float(yaw_rad))
        if self._pending and self._pending[-1][0] == t:
            self._pending[-1] = frame  # the later of two frames due together wins
        else:
            self._pending.append(frame)
        while len(self._pending) > _MAX_PENDING:
            self.advance(self._pending[1][0])

    def advance(self, t_s: float) -> None:
        """Move the tilt state to ``t_s`` (s), applying the frames due by then.

        A ``t_s`` not after :attr:`t_s` changes nothing.
        """
        if not t_s > self._t:
            return
        tau = self._config.tau_att_s
        for a, b, r, p, sr, sp, _ in self._segments(t_s):
            k = math.exp(-(b - a) / tau) if tau > 0.0 else 0.0
            self._tilt = (sr + (r - sr) * k, sp + (p - sp) * k)
        while self._pending and self._pending[0][0] <= t_s:
            _, r, p, yaw = self._pending.popleft()
            self._setpoint = (r, p, yaw)
        self._t = float(t_s)

    def _segments(self, t_end: float) -> list[_Segment]:
        """``(a, b, roll_a, pitch_a, roll_c, pitch_c, yaw)`` from :attr:`t_s` to ``t_end``.

        Piecewise-constant setpoints: over ``[a, b]`` the tilt starts at
        ``(roll_a, pitch_a)`` and relaxes toward ``(roll_c, pitch_c)``.
        """
        tau = self._config.tau_att_s
        roll, pitch = self._tilt
        sr, sp, yaw = self._setpoint
        t = self._t
        out: list[_Segment] = []
        for due, r, p, y in (*self._pending, (math.inf, 0.0, 0.0, 0.0)):
            end = min(due, t_end)
            if end > t:
                out.append((t, end, roll, pitch, sr, sp, yaw))
                k = math.exp(-(end - t) / tau) if tau > 0.0 else 0.0
                roll, pitch = sr + (roll - sr) * k, sp + (pitch - sp) * k
                t = end
            if due >= t_end:
                break
            sr, sp, yaw = r, p, y
        return out

    def _thrust(self, roll: float, pitch: float, yaw: float) -> tuple[float, float]:
        """World x, y acceleration of a tilt ``(roll, pitch)`` at heading ``yaw``, m/s²."""
        g = self._config.gravity_m_s2
        forward, left = g * math.tan(pitch), -g * math.tan(roll)
        c, s = math.cos(yaw), math.sin(yaw)
        return c * forward - s * left, s * forward + c * left

    def acceleration(self, t0_s: float, t1_s: float, velocity_m_s: ArrayLike) -> FloatArray:
        """Mean world-frame acceleration over ``[t0_s, t1_s]`` (the model is unchanged).

        The tilt is followed through every frame acting in the interval (frames already
        sent reach the drone during a latency-compensation horizon); drag is taken at
        ``velocity_m_s`` for the whole interval.

        Parameters
        ----------
        t0_s, t1_s : float
            The interval, s. Before :attr:`t_s` the current tilt is assumed.
        velocity_m_s : array_like of shape (3,)
            World-frame velocity (e.g. the filter's), m/s; only x, y are used.

        Returns
        -------
        ndarray of shape (3,)
            ``[a_x, a_y, 0]``, m/s²; for an empty interval (``t1_s <= t0_s``) the
            acceleration at ``t0_s``.

        Raises
        ------
        ValueError
            A time not finite, or ``velocity_m_s`` not a finite (3,) vector.
        """
        if not (math.isfinite(t0_s) and math.isfinite(t1_s)):
            raise ValueError(f"t0_s and t1_s must be finite, got {t0_s!r}, {t1_s!r}")
        v = np.asarray(velocity_m_s, dtype=np.float64)
        if v.shape != (3,) or not np.isfinite(v).all():
            raise ValueError(f"velocity_m_s must be a finite (3,) vector, got {v!r}")
        c = self._config
        tau = c.tau_att_s
        a = np.zeros(3)
        if t1_s <= t0_s:  # the tilt at t0: the end of the walk there
            roll, pitch = self._tilt
            yaw = self._setpoint[2]
            for s0, s1, r, p, sr, sp, y in self._segments(t0_s):
                k = math.exp(-(s1 - s0) / tau) if tau > 0.0 else 0.0
                roll, pitch, yaw = sr + (r - sr) * k, sp + (p - sp) * k, y
            a[0], a[1] = self._thrust(roll, pitch, yaw)
        else:
            ax = ay = 0.0
            if t0_s < self._t:  # the past: the current tilt held
                hx, hy = self._thrust(*self._tilt, self._setpoint[2])
                w = min(self._t, t1_s) - t0_s
                ax, ay = w * hx, w * hy
            for s0, s1, r, p, sr, sp, yaw in self._segments(t1_s):
                lo = max(s0, t0_s)
                d = s1 - lo
                if d <= 0.0:
                    continue
                if tau > 0.0:
                    k0 = math.exp(-(lo - s0) / tau)
                    m = k0 * -math.expm1(-d / tau) * tau / d  # mean of exp over [lo, s1]
                else:
                    m = 0.0
                fx, fy = self._thrust(sr + (r - sr) * m, sp + (p - sp) * m, yaw)
                ax += d * fx
                ay += d * fy
            a[0], a[1] = ax / (t1_s - t0_s), ay / (t1_s - t0_s)
        vx, vy = float(v[0]), float(v[1])
        drag = c.drag_linear_per_s + c.drag_quadratic_per_m * math.hypot(vx, vy)
        a[0] -= drag * vx
        a[1] -= drag * vy
        return a
