"""The interface between a virtual Pluto's MSP endpoint and the simulated drone behind it.

:class:`~navlab.sim.virtual_pluto.VirtualPluto` speaks the wire protocol and calls a
:class:`DroneBackend` for drone ``index``; any simulator that implements it (the
fleet of :mod:`navlab.sim.fleet`, a richer world) can be served over MSP unchanged.
Values cross this boundary in SI units; the MSP layer converts them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

__all__ = ["DroneBackend", "DroneReadout"]


@dataclass(frozen=True, slots=True)
class DroneReadout:
    """What the firmware of one drone knows and reports, SI units.

    Attributes
    ----------
    armed : bool
    alt_hold, mag_hold, headfree, developer : bool
        Active flight modes (angle mode is always on).
    roll_rad, pitch_rad : float
        Attitude estimate, rad (roll > 0 right side down, pitch > 0 nose down).
    heading_rad : float
        Compass heading, rad, clockwise from north, 0..2π.
    altitude_m : float
        The firmware's altitude estimate, m.
    vario_m_s : float
        The firmware's vertical-speed estimate, m/s.
    battery_v : float
        Battery voltage, V.
    drawn_mah : float
        Charge drawn since power-on, mAh.
    rc : tuple of int
        Last received channels, wire order, µs.
    command, command_status : int
        Current MSP_SET_COMMAND code and its status.
    signal_loss, crashed, low_battery, ok_to_arm : bool
        Flight-status flags.
    acc_trim : tuple of int
        Accelerometer trims (pitch, roll), decidegrees (firmware units, as stored).
    cycle_time_us : int
        Control loop period, µs.
    """

    armed: bool
    alt_hold: bool
    mag_hold: bool
    headfree: bool
    developer: bool
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    altitude_m: float
    vario_m_s: float
    battery_v: float
    drawn_mah: float
    rc: tuple[int, ...]
    command: int
    command_status: int
    signal_loss: bool
    crashed: bool
    low_battery: bool
    ok_to_arm: bool
    acc_trim: tuple[int, int]
    cycle_time_us: int = 3500


class DroneBackend(Protocol):
    """A simulated set of drones that virtual Plutos can serve (index 0..n-1)."""

    @property
    def n(self) -> int:
        """Number of drones."""
        ...

    @property
    def time_s(self) -> float:
        """Simulation time, s."""
        ...

    def receive_rc(self, index: int, channels: tuple[int, ...]) -> None:
        """Deliver a SET_RAW_RC frame to drone ``index`` now."""
        ...

    def receive_command(self, index: int, code: int) -> bool:
        """Deliver MSP_SET_COMMAND; False if the firmware ignored it."""
        ...

    def calibrate_acc(self, index: int) -> bool:
        """MSP_ACC_CALIBRATION; only accepted while disarmed."""
        ...

    def set_acc_trim(self, index: int, pitch_dd: int, roll_dd: int) -> None:
        """MSP_SET_ACC_TRIM, decidegrees."""
        ...

    def readout(self, index: int) -> DroneReadout:
        """What drone ``index`` reports over MSP now."""
        ...
