"""Position control of one Pluto: three PIDs in the world frame, mapped to RC sticks.

x and y: each PID turns a world-frame position error (m) into a stick demand along
that world axis (µs); the demand vector is limited to ``tilt_limit_us`` (direction
kept, saturation fed back to both PIDs) and rotated into the body frame through the
heading ψ the firmware's sticks refer to::

    forward = ux·cos ψ + uy·sin ψ  → pitch = 1500 + forward   (pitch > 1500 moves +x body)
    left    = −ux·sin ψ + uy·cos ψ → roll  = 1500 − left      (roll > 1500 moves −y body)

z, altitude hold (AUX3 on): the PID turns the height error (m) into a climb-rate
demand r (m/s). The firmware climbs at ``(thr − 1500)·climb_per_us`` only outside a
``±alt_deadband_us`` band and holds the altitude its own baro estimate has when the
stick returns into the band, so the smallest rate it takes is
``r_min = (alt_deadband_us + 1)·climb_per_us`` (0.1025 m/s). Demands ``|r| ≥ r_min``
map linearly (clipped at ``climb_limit_m_s``); smaller ones go through an
error-feedback (sigma-delta) quantiser that emits ``±r_min`` pulses of at least
``climb_pulse_s`` whenever the wanted displacement ∫r dt, minus what was
commanded, exceeds one pulse, so small corrections get through on average.

z, manual throttle (AUX3 off): ``throttle = hover estimate + PID output`` (µs).

References
----------
.. [1] DronaAviation Magis/MagisV2 firmware, ``flight/altitudehold.cpp`` and
   ``io/rc_curves.cpp`` (facts in ``shared/reference/pluto_and_msp.md`` §5.6–5.7).
.. [2] R. Schreier and G. C. Temes, *Understanding Delta-Sigma Data Converters*,
   Wiley 2005, ch. 2 (first-order error-feedback quantiser).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.control.pid import Pid, PidGains, PidTerms
from navlab.msp.rc import RC_MAX, RC_MID, RC_MIN, HeadingMode, RcCommand

__all__ = ["ControlOutput", "ControllerConfig", "PositionController", "ThrottleMode"]

_AUX_ON = 1500
_AUX_OFF = 1000


class ThrottleMode(StrEnum):
    """What the throttle stick commands."""

    ALT_HOLD = "alt_hold"
    """Firmware altitude hold (AUX3 on): the stick is a climb-rate demand."""
    MANUAL = "manual"
    """Raw throttle (AUX3 off): the stick sets the motors."""


@dataclass(frozen=True, slots=True)
class ControllerConfig:
    """Gains and firmware facts of a :class:`PositionController`.

    Attributes
    ----------
    x, y : PidGains
        World x / y error (m) → stick demand along that world axis (µs): ``kp`` in µs/m,
        ``ki`` in µs/(m·s), ``kd`` in µs/(m/s). Their output range should be
        ``±tilt_limit_us``.
    z : PidGains
        ALT_HOLD: height error (m) → climb-rate demand (m/s), ``kp`` in 1/s; MANUAL:
        → throttle offset above the hover estimate (µs), ``kp`` in µs/m.
    tilt_limit_us : float
        Bound of the stick-demand vector and of ``|roll − 1500|``, ``|pitch − 1500|``,
        µs (the Pluto's tilt saturates at 20° near ±230 µs).
    throttle_mode : ThrottleMode
    climb_per_us : float
        Firmware climb rate per µs of throttle outside the deadband, m/s/µs (0.0025).
    alt_deadband_us : int
        Firmware altitude-hold deadband: ``|thr − 1500| ≤`` this holds, µs (40).
    climb_limit_m_s : float
        Largest climb-rate demand sent, m/s.
    climb_pulse_s : float
        Shortest quantiser pulse, s; keep it above the RC stream period (45 Hz →
        22 ms) so every pulse reaches the drone.
    hover_throttle_us : float
        MANUAL: initial hover-throttle estimate, µs.
    hover_adapt_per_s : float
        MANUAL: rate (1/s) at which the z integrator is moved into the hover estimate
        (output unchanged). The z ``ki`` learns the hover throttle; this only lets the
        learned value survive :meth:`PositionController.reset`. 0 = off.

    Raises
    ------
    ValueError
        A field out of range; the message names it.
    """

    x: PidGains
    y: PidGains
    z: PidGains
    tilt_limit_us: float = 230.0
    throttle_mode: ThrottleMode = ThrottleMode.ALT_HOLD
    climb_per_us: float = 0.0025
    alt_deadband_us: int = 40
    climb_limit_m_s: float = 0.8
    climb_pulse_s: float = 0.025
    hover_throttle_us: float = 1550.0
    hover_adapt_per_s: float = 0.0

    def __post_init__(self) -> None:
        name = "ControllerConfig"
        if not 0.0 < self.tilt_limit_us <= 500.0:
            raise ValueError(
                f"{name}.tilt_limit_us must be in (0, 500] µs, got {self.tilt_limit_us}"
            )
        try:
            ThrottleMode(self.throttle_mode)
        except ValueError:
            known = ", ".join(m.value for m in ThrottleMode)
            raise ValueError(
                f"{name}.throttle_mode must be one of {known}, got {self.throttle_mode!r}"
            ) from None
        if not (math.isfinite(self.climb_per_us) and self.climb_per_us > 0.0):
            raise ValueError(f"{name}.climb_per_us must be > 0 m/s/µs, got {self.climb_per_us}")
        if (
            not isinstance(self.alt_deadband_us, int)
            or isinstance(self.alt_deadband_us, bool)
            or not 0 <= self.alt_deadband_us < 499
        ):
            raise ValueError(
                f"{name}.alt_deadband_us must be an int in 0..498 µs, got {self.alt_deadband_us!r}"
            )
        top = (RC_MAX - RC_MID) * self.climb_per_us
        if not self.climb_min_m_s <= self.climb_limit_m_s <= top:
            raise ValueError(
                f"{name}.climb_limit_m_s must be in [{self.climb_min_m_s:g}, {top:g}] m/s "
                f"(one µs outside the deadband .. full stick), got {self.climb_limit_m_s}"
            )
        if not (math.isfinite(self.climb_pulse_s) and 0.0 <= self.climb_pulse_s <= 1.0):
            raise ValueError(f"{name}.climb_pulse_s must be in [0, 1] s, got {self.climb_pulse_s}")
        if not RC_MIN <= self.hover_throttle_us <= RC_MAX:
            raise ValueError(
                f"{name}.hover_throttle_us must be in {RC_MIN}..{RC_MAX} µs, "
                f"got {self.hover_throttle_us}"
            )
        if not (math.isfinite(self.hover_adapt_per_s) and self.hover_adapt_per_s >= 0.0):
            raise ValueError(
                f"{name}.hover_adapt_per_s must be >= 0 1/s, got {self.hover_adapt_per_s}"
            )

    @property
    def climb_min_m_s(self) -> float:
        """Smallest climb rate the firmware takes, ``(alt_deadband_us + 1)·climb_per_us``, m/s."""
        return (self.alt_deadband_us + 1) * self.climb_per_us

    @classmethod
    def default(cls, throttle_mode: ThrottleMode = ThrottleMode.ALT_HOLD) -> ControllerConfig:
        """Hand-tuned gains for a Pluto X, tuned in closed loop against the simulator.

        x, y: ``kp`` 1100 µs/m, ``ki`` 330 µs/(m·s), ``kd`` 575 µs/(m/s), derivative
        low-pass 10 ms (the velocity comes filtered from the estimator), output ±230 µs,
        ``integral_zone`` 0.1 m. The integrator learns the stick trim that cancels the
        drone's accelerometer level error (1° ≈ 15 µs); the zone (0.1 m × 1100 µs/m ≈
        7° of trim) keeps it out of large steps. ALT_HOLD z: ``kp`` 2.5 (m/s)/m, ``ki``
        0.5 (m/s)/(m·s), zone 0.1 m, ±0.8 m/s. MANUAL z: ``kp`` 500 µs/m, ``ki`` 250
        µs/(m·s), ``kd`` 250 µs/(m/s), zone 0.15 m (a hover estimate off by more than
        75 µs would never be learned), ±300 µs.

        Measured in the simulator (``tests/control/test_position_sim.py``: ground-truth
        state, default noise with air turbulence, 40 ± 10 ms link latency, 1 % loss,
        45 Hz RC, control at 120 Hz; seeds 0–5): hover RMS 2.2–2.9 cm horizontal (the
        turbulence dominates; 0.6 mm without it) and 0.7–0.8 cm vertical; a 1 m step in
        x (turbulence off) reaches 90 % in 1.5 s with < 1 % overshoot and stays within
        5 cm after 1.7 s. The x/y loops stay stable with 50 ms of extra delay (hover RMS
        ≈ 3 cm); higher gains hold tighter at nominal delay but fall apart there.

        Parameters
        ----------
        throttle_mode : ThrottleMode
            Which z loop to configure.
        """
        tilt = 230.0
        xy = PidGains(
            kp=1100.0,
            ki=330.0,
            kd=575.0,
            derivative_tau_s=0.01,
            output_min=-tilt,
            output_max=tilt,
            integral_zone=0.1,
        )
        if throttle_mode == ThrottleMode.ALT_HOLD:
            z = PidGains(kp=2.5, ki=0.5, output_min=-0.8, output_max=0.8, integral_zone=0.1)
        else:
            z = PidGains(
                kp=500.0,
                ki=250.0,
                kd=250.0,
                output_min=-300.0,
                output_max=300.0,
                integral_zone=0.15,
            )
        return cls(x=xy, y=xy, z=z, tilt_limit_us=tilt, throttle_mode=ThrottleMode(throttle_mode))


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One step of a :class:`PositionController`.

    Attributes
    ----------
    rc : RcCommand
        The frame to stream (integer µs, every channel in 1000..2000).
    u_world : ndarray of shape (3,)
        Demands after limiting: x, y stick demand along the world axes (µs) and z —
        the climb-rate demand (m/s, before quantising) in ALT_HOLD or the throttle
        offset above the hover estimate (µs) in MANUAL.
    terms : tuple of 3 PidTerms
        The x, y, z PID terms of this step.
    """

    rc: RcCommand
    u_world: NDArray[np.float64] = field(repr=False)
    terms: tuple[PidTerms, PidTerms, PidTerms]


def _vec3(name: str, value: ArrayLike) -> tuple[float, float, float]:
    """``value`` as three Python floats (fast scalar arithmetic below), checked."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    a, b, c = arr.tolist()
    if not math.isfinite(a + b + c):
        raise ValueError(f"{name} must be finite, got {[a, b, c]}")
    return a, b, c


class PositionController:
    """Three PIDs (world x, y, z) → one RC frame per camera sample.

    Parameters
    ----------
    config : ControllerConfig
    heading : HeadingMode
        AUX1 heading mode streamed in every frame. It decides which yaw to pass to
        :meth:`update`: with ``HEADFREE`` (AUX1 1500, the e-Yantra default) the firmware
        turns the sticks by the heading change since arming, so pass the heading *at
        arming*; with ``FREE`` (AUX1 1800, navlab's default) or ``MAG_HOLD`` the sticks
        are body-relative, so pass the current (estimated or held) heading.

    Examples
    --------
    >>> ctl = PositionController(ControllerConfig.default())
    >>> out = ctl.update([1.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 0.0, 0.0)
    >>> out.rc.pitch > 1500, out.rc.roll
    (True, 1500)
    """

    def __init__(
        self, config: ControllerConfig, *, heading: HeadingMode = HeadingMode.FREE
    ) -> None:
        self._config = config
        self._heading = HeadingMode(heading)
        self._pids = (Pid(config.x), Pid(config.y), Pid(config.z))
        self._hover_us = float(config.hover_throttle_us)
        self._t_last: float | None = None
        # climb quantiser: owed displacement (m), level in force (-1, 0, +1), pulse start (s)
        self._owed_m = 0.0
        self._level = 0
        self._pulse_t0 = 0.0

    @property
    def config(self) -> ControllerConfig:
        """The configuration."""
        return self._config

    @property
    def heading(self) -> HeadingMode:
        """AUX1 heading mode streamed."""
        return self._heading

    @property
    def hover_throttle_us(self) -> float:
        """MANUAL: the current hover-throttle estimate, µs."""
        return self._hover_us

    @property
    def pids(self) -> tuple[Pid, Pid, Pid]:
        """The x, y, z loops (e.g. to change gains bumplessly with :meth:`Pid.set_gains`)."""
        return self._pids

    def update(
        self,
        setpoint_m: ArrayLike,
        position_m: ArrayLike,
        velocity_m_s: ArrayLike,
        yaw_rad: float,
        t_s: float,
        *,
        feedforward_velocity_m_s: ArrayLike | None = None,
    ) -> ControlOutput:
        """One control step.

        Parameters
        ----------
        setpoint_m : array_like of shape (3,)
            Wanted position, world frame, m.
        position_m : array_like of shape (3,)
            Estimated position, world frame, m.
        velocity_m_s : array_like of shape (3,)
            Estimated velocity, world frame, m/s: the D terms act on it (a Kalman
            velocity, not differenced positions).
        yaw_rad : float
            Heading the sticks refer to, rad, from world +x toward +y (see the class
            docstring for which heading to pass in each AUX1 mode).
        t_s : float
            Sample time, s.
        feedforward_velocity_m_s : array_like of shape (3,), optional
            Velocity of the setpoint, m/s. x, y (and z in MANUAL) add ``kd·v`` so the D
            term acts on the velocity error; z in ALT_HOLD adds ``v`` to the climb demand.

        Returns
        -------
        ControlOutput

        Raises
        ------
        ValueError
            An argument of the wrong shape or not finite.
        """
        cfg = self._config
        sp = _vec3("setpoint_m", setpoint_m)
        pos = _vec3("position_m", position_m)
        vel = _vec3("velocity_m_s", velocity_m_s)
        ffv = (
            (0.0, 0.0, 0.0)
            if feedforward_velocity_m_s is None
            else _vec3("feedforward_velocity_m_s", feedforward_velocity_m_s)
        )
        if not (math.isfinite(yaw_rad) and math.isfinite(t_s)):
            raise ValueError(f"yaw_rad and t_s must be finite, got {yaw_rad!r}, {t_s!r}")
        dt = 0.0 if self._t_last is None else max(t_s - self._t_last, 0.0)
        if self._t_last is None or t_s > self._t_last:
            self._t_last = t_s
        px, py, pz = self._pids

        # x, y: world stick demands, vector-limited, into the stick frame
        ux = px.update(sp[0], pos[0], t_s, measurement_rate=vel[0], feedforward=cfg.x.kd * ffv[0])
        uy = py.update(sp[1], pos[1], t_s, measurement_rate=vel[1], feedforward=cfg.y.kd * ffv[1])
        norm = math.hypot(ux, uy)
        if norm > cfg.tilt_limit_us:
            scale = cfg.tilt_limit_us / norm
            ux, uy = ux * scale, uy * scale
            px.track(ux)
            py.track(uy)
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        forward = c * ux + s * uy
        left = -s * ux + c * uy
        bound = min(math.floor(cfg.tilt_limit_us), RC_MAX - RC_MID)
        pitch = RC_MID + min(max(round(forward), -bound), bound)
        roll = RC_MID - min(max(round(left), -bound), bound)

        # z
        if cfg.throttle_mode == ThrottleMode.ALT_HOLD:
            r = pz.update(sp[2], pos[2], t_s, measurement_rate=vel[2], feedforward=ffv[2])
            uz = min(max(r, -cfg.climb_limit_m_s), cfg.climb_limit_m_s)
            if uz != r:
                pz.track(uz)
            throttle = self._climb_stick(uz, t_s, dt)
            aux3 = _AUX_ON
        else:
            uz = pz.update(
                sp[2], pos[2], t_s, measurement_rate=vel[2], feedforward=cfg.z.kd * ffv[2]
            )
            if cfg.hover_adapt_per_s > 0.0 and dt > 0.0:
                moved = pz.integral * -math.expm1(-cfg.hover_adapt_per_s * dt)
                pz.set_integral(pz.integral - moved)
                self._hover_us = min(max(self._hover_us + moved, RC_MIN), RC_MAX)
            wanted = self._hover_us + uz
            throttle = min(max(round(wanted), RC_MIN), RC_MAX)
            if throttle != round(wanted):
                uz = throttle - self._hover_us
                pz.track(uz)
            aux3 = _AUX_OFF

        rc = RcCommand(
            roll=roll,
            pitch=pitch,
            throttle=throttle,
            yaw=RC_MID,
            aux1=self._heading.value,
            aux2=_AUX_OFF,
            aux3=aux3,
            aux4=_AUX_ON,
        )
        return ControlOutput(
            rc=rc,
            u_world=np.array([ux, uy, uz]),
            terms=(px.terms, py.terms, pz.terms),
        )

    def _climb_stick(self, r: float, t_s: float, dt: float) -> int:
        """Throttle (µs) for climb demand ``r`` (m/s) in altitude hold; see the module docstring."""
        cfg = self._config
        r_min = cfg.climb_min_m_s
        if abs(r) >= r_min:
            self._owed_m = 0.0
            self._level = 0
            top = math.floor(cfg.climb_limit_m_s / cfg.climb_per_us + 1e-9)
            offset = min(round(abs(r) / cfg.climb_per_us), top)
            return RC_MID + (offset if r > 0.0 else -offset)
        # sigma-delta: wanted minus commanded displacement over the last interval
        self._owed_m += (r - self._level * r_min) * dt
        pulse = max(cfg.climb_pulse_s, dt)
        if self._level != 0:
            running = t_s - self._pulse_t0 < cfg.climb_pulse_s - 1e-9
            if not running and self._level * self._owed_m <= 0.0:
                self._level = 0
        if self._level == 0 and abs(self._owed_m) > r_min * pulse:
            self._level = 1 if self._owed_m > 0.0 else -1
            self._pulse_t0 = t_s
        # bounded residual: at most two pulses owed either way
        cap = 2.0 * r_min * pulse
        self._owed_m = min(max(self._owed_m, -cap), cap)
        return RC_MID + self._level * (cfg.alt_deadband_us + 1)

    def reset(self, t_s: float | None = None, *, keep_integral: bool = False) -> None:
        """Restart the loops (after a lost marker, a mode change, a new mission).

        Parameters
        ----------
        t_s : float, optional
            Time of the reset, s; the next update integrates from here.
        keep_integral : bool
            Keep the integrators (the learned stick trim that cancels the drone's level
            error, and the hover throttle) instead of zeroing them. The MANUAL hover
            estimate is always kept.
        """
        for pid in self._pids:
            kept = pid.integral
            pid.reset(t_s)
            if keep_integral:
                pid.set_integral(kept)
        self._t_last = t_s
        self._owed_m = 0.0
        self._level = 0
        self._pulse_t0 = 0.0

    def neutral(self) -> RcCommand:
        """Armed, centred sticks, altitude hold on: what a mission streams while the marker is lost.

        The firmware then holds its baro altitude (also when this controller flies MANUAL).
        """
        return RcCommand.armed_neutral(alt_hold=True, heading=self._heading)
