"""A slow, readable numpy reference of the firmware logic, to check the numba kernel against.

Kept in the tests (as rosbags keeps a reference serialiser): vectorised over drones with
plain numpy, no physics, written for clarity rather than speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from navlab.msp.ids import PlutoCommand, PlutoCommandStatus
from navlab.sim.firmware import FirmwareParams, stick_to_tilt_rad

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
RC_ROLL, RC_PITCH, RC_THROTTLE, RC_YAW, RC_AUX1, RC_AUX2, RC_AUX3, RC_AUX4 = range(8)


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
