"""Vectorised emulation of the Pluto (Magis) flight-controller logic for N drones.

What the firmware does with the RC channels and commands it receives, in its own
terms, for every drone at once (arrays of shape ``(N,)`` or ``(N, 8)``):

* arming by the ARM box (AUX4 1300..2100) with throttle below 1100, only after the
  switch has been seen off once; disarm as soon as the box goes off;
* angle mode: roll/pitch stick → tilt setpoint through the expo curve
  (rcRate 90, rcExpo 65) capped at 20°; yaw stick → yaw rate;
* altitude hold (AUX3): a climb rate of (rc − 1500)/4 cm/s outside the ±40 µs
  deadband, clamped to −1.0…+1.2 m/s; inside it a P loop (0.78 s⁻¹) on the
  latched altitude, computed from the drone's *own* altitude estimate;
* manual throttle: rc 1100..2000 → motor fraction 0..1;
* MSP_SET_COMMAND take-off (arms if the box is on, climbs 1.2 m) and land
  (descends, disarms once stopped after 2 s, or after 30 s);
* link-loss failsafe: 0.5 s without SET_RAW_RC while armed → land.

References
----------
.. [1] DronaAviation/Magis and MagisV2: ``mw.cpp``, ``io/rc_curves.cpp``,
   ``io/rc_controls.cpp``, ``flight/altitudehold.cpp``, ``command/command.cpp``,
   ``rx/rx.cpp`` (facts collected in ``shared/reference/pluto_and_msp.md`` §5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from navlab.msp.ids import PlutoCommand, PlutoCommandStatus

__all__ = [
    "FirmwareOutput",
    "FirmwareParams",
    "FirmwareState",
    "pitch_roll_lookup",
    "stick_to_tilt_rad",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

RC_ROLL, RC_PITCH, RC_THROTTLE, RC_YAW, RC_AUX1, RC_AUX2, RC_AUX3, RC_AUX4 = range(8)


@dataclass(frozen=True, slots=True)
class FirmwareParams:
    """Flight-controller settings (Magis defaults).

    Attributes
    ----------
    rc_rate : int
        ``rcRate8`` (90): scale of the stick expo table.
    rc_expo : int
        ``rcExpo8`` (65): curvature of the stick expo table.
    max_tilt_rad : float
        ``max_angle_inclination`` 200 decidegrees = 20°.
    yaw_rate_per_us : float
        Yaw rate per µs of yaw stick, rad/s/µs (20/32 °/s per µs, unverified scaling).
    yaw_deadband_us : int
        Yaw stick deadband, µs.
    alt_deadband_us : int
        ``alt_hold_deadband`` 40 µs around 1500.
    climb_per_us : float
        Climb rate per µs of throttle outside the deadband, m/s/µs (1/4 cm/s).
    climb_min_m_s, climb_max_m_s : float
        Climb-rate clamp, m/s (−1.0, +1.2; MagisV2).
    alt_hold_gain : float
        P gain of the hold loop, 1/s (P8[PIDALT] 100 / 128 = 0.78).
    alt_hold_max_m_s : float
        Clamp of the hold loop's climb command, m/s.
    takeoff_height_m : float
        Climb of the take-off command above the arming altitude, m (120 cm).
    land_speed_m_s : float
        Descent rate during the land command, m/s (unverified).
    land_min_s, land_max_s : float
        Land disarms after ``land_min_s`` once the descent stops, or at ``land_max_s``.
    rx_timeout_s : float
        Time without SET_RAW_RC after which the receiver is lost (200 + 300 ms).
    mincheck_us : int
        Throttle below this counts as low (1100).
    arm_min_us, arm_max_us : int
        ARM box range on AUX4 (1300..2100).
    baro_min_us, baro_max_us : int
        Altitude-hold box range on AUX3.
    dev_min_us, dev_max_us : int
        Developer-mode range on AUX2.
    mag_max_us, headfree_max_us : int
        AUX1 below ``mag_max_us`` is MAG hold, up to ``headfree_max_us`` HEADFREE.
    """

    rc_rate: int = 90
    rc_expo: int = 65
    max_tilt_rad: float = float(np.deg2rad(20.0))
    yaw_rate_per_us: float = float(np.deg2rad(20.0 / 32.0))
    yaw_deadband_us: int = 5
    alt_deadband_us: int = 40
    climb_per_us: float = 0.0025
    climb_min_m_s: float = -1.0
    climb_max_m_s: float = 1.2
    alt_hold_gain: float = 100.0 / 128.0
    alt_hold_max_m_s: float = 3.0
    takeoff_height_m: float = 1.2
    land_speed_m_s: float = 0.4
    land_min_s: float = 2.0
    land_max_s: float = 30.0
    rx_timeout_s: float = 0.5
    mincheck_us: int = 1100
    arm_min_us: int = 1300
    arm_max_us: int = 2100
    baro_min_us: int = 1300
    baro_max_us: int = 2100
    dev_min_us: int = 1450
    dev_max_us: int = 1550
    mag_max_us: int = 1300
    headfree_max_us: int = 1700


def pitch_roll_lookup(rc_rate: int, rc_expo: int) -> IntArray:
    """Cleanflight's 6-point roll/pitch expo table (``generatePitchRollCurve``).

    ``lookup[i] = (2500 + expo·(i² − 25))·i·rate / 2500`` for i = 0..5, integer
    arithmetic; with rate 90, expo 65 it is (0, 33, 81, 157, 275, 450).

    Returns
    -------
    ndarray of shape (6,), int64
    """
    i = np.arange(6, dtype=np.int64)
    return (2500 + rc_expo * (i * i - 25)) * i * rc_rate // 2500


def stick_to_tilt_rad(
    rc_us: NDArray[np.integer] | NDArray[np.floating], params: FirmwareParams
) -> FloatArray:
    """Angle-mode tilt setpoint for roll/pitch stick values.

    Parameters
    ----------
    rc_us : ndarray of any shape
        Stick values, µs.
    params : FirmwareParams
        Rates and the tilt limit.

    Returns
    -------
    ndarray, same shape, float64
        Tilt setpoint, rad; positive for sticks above 1500 (roll right, pitch forward).
    """
    lookup = pitch_roll_lookup(params.rc_rate, params.rc_expo)
    offset = np.asarray(rc_us, dtype=np.int64) - 1500
    d = np.minimum(np.abs(offset), 500)
    idx = np.minimum(d // 100, 4)
    command = lookup[idx] + (d - idx * 100) * (lookup[idx + 1] - lookup[idx]) // 100
    decideg = np.minimum(2 * command, np.rad2deg(params.max_tilt_rad) * 10.0)
    tilt: FloatArray = np.sign(offset) * np.deg2rad(decideg / 10.0)
    return tilt


@dataclass(frozen=True, slots=True)
class FirmwareOutput:
    """Setpoints the firmware hands to its attitude and motor loops, one entry per drone.

    Attributes
    ----------
    armed : ndarray of shape (N,), bool
    roll_rad, pitch_rad : ndarray of shape (N,)
        Tilt setpoints, rad (roll > 0 right side down, pitch > 0 nose down).
    yaw_rate_rad_s : ndarray of shape (N,)
        Yaw-rate setpoint, rad/s (positive clockwise seen from above, as the stick).
    alt_mode : ndarray of shape (N,), bool
        True where the vertical axis follows ``climb_m_s``; False → ``throttle``.
    climb_m_s : ndarray of shape (N,)
        Commanded vertical speed, m/s (alt-hold, take-off, land).
    throttle : ndarray of shape (N,)
        Manual motor command, 0..1 of full thrust (0 while disarmed).
    """

    armed: BoolArray
    roll_rad: FloatArray
    pitch_rad: FloatArray
    yaw_rate_rad_s: FloatArray
    alt_mode: BoolArray
    climb_m_s: FloatArray
    throttle: FloatArray


class FirmwareState:
    """The flight-controller state of N drones, updated by RC frames, commands and time.

    Parameters
    ----------
    n : int
        Number of drones.
    params : FirmwareParams
        Settings shared by all drones.
    """

    def __init__(self, n: int, params: FirmwareParams) -> None:
        if n < 0:
            raise ValueError(f"number of drones must be >= 0, got {n}")
        self.n = n
        self.params = params
        self.rc = np.tile(
            np.array([1500, 1500, 1000, 1500, 1800, 1000, 1000, 1000], np.int64), (n, 1)
        )
        self.rc_deadline = np.full(n, -np.inf)
        self.rc_frames = np.zeros(n, np.int64)
        self.armed = np.zeros(n, bool)
        self.switch_seen_off = np.zeros(n, bool)
        self.throttle_stick_armed = np.zeros(n, bool)
        self.command = np.zeros(n, np.int64)
        self.command_status = np.zeros(n, np.int64)
        self.command_t0 = np.zeros(n)
        self.command_target_m = np.zeros(n)
        self.signal_loss = np.zeros(n, bool)
        self.crashed = np.zeros(n, bool)
        self.z_hold = np.zeros(n)
        self.in_deadband = np.zeros(n, bool)
        self.acc_trim_dd = np.zeros((n, 2), np.int64)

    # -- events -------------------------------------------------------------------------
    def receive_rc(self, i: int, channels: tuple[int, ...] | list[int], t: float) -> None:
        """A SET_RAW_RC frame for drone ``i`` at time ``t`` (s). Missing channels read 0."""
        row = np.zeros(8, np.int64)
        values = list(channels)[:8]
        row[: len(values)] = values
        self.rc[i] = row
        self.rc_deadline[i] = t + self.params.rx_timeout_s
        self.rc_frames[i] += 1

    def receive_command(self, i: int, code: int, t: float, z_est: float) -> bool:
        """MSP_SET_COMMAND for drone ``i``; returns False if the firmware ignores it."""
        if (
            self.command[i] == PlutoCommand.LAND
            and self.command_status[i] == PlutoCommandStatus.RUNNING
        ):
            return False
        if code == PlutoCommand.TAKE_OFF:
            if not self._arm_box(i) or self.crashed[i]:
                return False
            if not self.armed[i]:
                self.armed[i] = True
                self.switch_seen_off[i] = False
            self.throttle_stick_armed[i] = True
            self.command_target_m[i] = z_est + self.params.takeoff_height_m
        elif code == PlutoCommand.LAND:
            if not self.armed[i]:
                return False
        elif code != PlutoCommand.NONE:
            return False  # flips are not emulated
        self.command[i] = code
        self.command_status[i] = PlutoCommandStatus.RUNNING if code else PlutoCommandStatus.FINISHED
        self.command_t0[i] = t
        return True

    def disarm(self, mask: BoolArray) -> None:
        """Disarm the drones where ``mask`` is True (touchdown after land, crash)."""
        self.armed &= ~mask
        finishing = mask & (self.command == PlutoCommand.LAND)
        self.command_status[finishing] = PlutoCommandStatus.FINISHED
        self.command[mask] = PlutoCommand.NONE

    def _arm_box(self, i: int | slice = slice(None)) -> NDArray[np.bool_] | np.bool_:
        aux4 = self.rc[i, RC_AUX4]
        return (aux4 >= self.params.arm_min_us) & (aux4 <= self.params.arm_max_us)

    # -- modes --------------------------------------------------------------------------
    def alt_hold_box(self) -> BoolArray:
        """AUX3 in the BARO range, shape (N,)."""
        aux3 = self.rc[:, RC_AUX3]
        return (aux3 >= self.params.baro_min_us) & (aux3 <= self.params.baro_max_us)

    def developer_mode(self) -> BoolArray:
        """AUX2 in the developer-mode range, shape (N,)."""
        aux2 = self.rc[:, RC_AUX2]
        return (aux2 >= self.params.dev_min_us) & (aux2 <= self.params.dev_max_us)

    def mag_mode(self) -> BoolArray:
        """AUX1 selects MAG heading hold, shape (N,)."""
        return self.rc[:, RC_AUX1] <= self.params.mag_max_us

    def headfree_mode(self) -> BoolArray:
        """AUX1 selects HEADFREE, shape (N,)."""
        aux1 = self.rc[:, RC_AUX1]
        return (aux1 > self.params.mag_max_us) & (aux1 <= self.params.headfree_max_us)

    def rx_alive(self, t: float) -> BoolArray:
        """Whether a SET_RAW_RC frame arrived within the receiver timeout, shape (N,)."""
        return t <= self.rc_deadline

    # -- per loop -----------------------------------------------------------------------
    def update(
        self, t: float, z_est: FloatArray, vz_est: FloatArray, level: BoolArray
    ) -> FirmwareOutput:
        """Run one control pass for all drones at time ``t``.

        Parameters
        ----------
        t : float
            Simulation time, s.
        z_est, vz_est : ndarray of shape (N,)
            The firmware's own altitude (m) and vertical-speed (m/s) estimates.
        level : ndarray of shape (N,), bool
            Drones resting level (OK-to-arm condition).

        Returns
        -------
        FirmwareOutput
        """
        p = self.params
        alive = self.rx_alive(t)
        box = self._arm_box()
        low_throttle = self.rc[:, RC_THROTTLE] < p.mincheck_us

        # failsafe: armed drones that lose the RC stream land
        lost = ~alive & self.armed
        newly_lost = lost & ~self.signal_loss
        self.signal_loss = ~alive & (self.armed | self.signal_loss)
        start_land = newly_lost & (self.command != PlutoCommand.LAND)
        self.command[start_land] = PlutoCommand.LAND
        self.command_status[start_land] = PlutoCommandStatus.RUNNING
        self.command_t0[start_land] = t

        # switch arming / disarming (only with a live receiver)
        self.switch_seen_off |= alive & ~box
        disarm_now = alive & ~box & self.armed
        self.disarm(disarm_now)
        arm_now = (
            alive & box & ~self.armed & low_throttle & self.switch_seen_off & level & ~self.crashed
        )
        self.armed |= arm_now
        self.throttle_stick_armed[arm_now] = False
        self.switch_seen_off[arm_now] = False
        self.signal_loss[alive] = False

        armed = self.armed
        roll = np.where(armed, stick_to_tilt_rad(self.rc[:, RC_ROLL], p), 0.0)
        pitch = np.where(armed, stick_to_tilt_rad(self.rc[:, RC_PITCH], p), 0.0)
        yaw_off = self.rc[:, RC_YAW] - 1500
        yaw_off = np.where(np.abs(yaw_off) <= p.yaw_deadband_us, 0, yaw_off)
        yaw_rate = np.where(armed, yaw_off * p.yaw_rate_per_us, 0.0)

        # vertical axis
        thr = self.rc[:, RC_THROTTLE]
        self.throttle_stick_armed |= armed & (thr > 1500)
        offset = thr - 1500
        in_band = np.abs(offset) <= p.alt_deadband_us
        entering = in_band & ~self.in_deadband
        self.z_hold = np.where(entering | ~armed, z_est, self.z_hold)
        self.in_deadband = in_band
        climb_stick = np.clip(offset * p.climb_per_us, p.climb_min_m_s, p.climb_max_m_s)
        hold = np.clip(
            p.alt_hold_gain * (self.z_hold - z_est), -p.alt_hold_max_m_s, p.alt_hold_max_m_s
        )
        climb = np.where(in_band, hold, climb_stick)
        alt_mode = self.alt_hold_box() & armed
        climb = np.where(self.throttle_stick_armed, climb, p.climb_min_m_s)

        # commands override the vertical axis
        takeoff = (
            armed
            & (self.command == PlutoCommand.TAKE_OFF)
            & (self.command_status == PlutoCommandStatus.RUNNING)
        )
        to_err = self.command_target_m - z_est
        climb = np.where(
            takeoff, np.clip(p.alt_hold_gain * 2.0 * to_err, 0.2, p.climb_max_m_s), climb
        )
        done = takeoff & (to_err < 0.05)
        self.command_status[done] = PlutoCommandStatus.FINISHED
        self.z_hold[done] = self.command_target_m[done]
        self.in_deadband[done] = False
        landing = armed & (self.command == PlutoCommand.LAND)
        climb = np.where(landing, -p.land_speed_m_s, climb)
        alt_mode = alt_mode | takeoff | landing
        elapsed = t - self.command_t0
        stopped = landing & (elapsed > p.land_min_s) & (vz_est > -0.08)
        self.disarm(stopped | (landing & (elapsed > p.land_max_s)))

        manual = np.clip((thr - p.mincheck_us) / (2000.0 - p.mincheck_us), 0.0, 1.0)
        throttle = np.where(self.armed & ~alt_mode, manual, 0.0)
        return FirmwareOutput(
            armed=self.armed.copy(),
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rate_rad_s=yaw_rate,
            alt_mode=alt_mode & self.armed,
            climb_m_s=np.where(self.armed, climb, 0.0),
            throttle=throttle,
        )
