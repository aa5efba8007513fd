"""Flight-controller state messages: armed state, active modes, flight indicators.

MSP_STATUS with the bit numbers of its sensor field (``SENSOR_*``) and of Magis's flight
indicators (``FSI_*``), and Pluto's MSP_COMMAND (the running take-off/land/flip command)
and MSP_FLIGHT_STATUS.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar, Final, Self

from navlab.msp.ids import MspId, PlutoCommand, PlutoCommandStatus
from navlab.msp.messages._base import Message, V, _need, _u
from navlab.msp.variants import FirmwareVariant

__all__ = ["CommandState", "FlightStatus", "Status"]


_STATUS: Final = struct.Struct("<HHHIB")
SENSOR_ACC, SENSOR_BARO, SENSOR_MAG = 1, 2, 4
FSI_CRASH, FSI_LOW_BATTERY, FSI_LOW_BATTERY_IN_FLIGHT, FSI_SIGNAL_LOSS = 2, 3, 4, 5
FSI_NOT_OK_TO_ARM, FSI_OK_TO_ARM, FSI_ARMED = 6, 7, 8


def _magis_box_bits(sensors: int) -> dict[str, int]:
    """STATUS flag bit of each box for a Magis build with these sensors (mspInit order)."""
    order = ["ARM"]
    if sensors & SENSOR_ACC:
        order += ["ANGLE", "HORIZON"]
    if sensors & SENSOR_BARO:
        order.append("BARO")
    if sensors & SENSOR_MAG:
        order += ["MAG", "HEADFREE", "HEADADJ"]
    return {name: bit for bit, name in enumerate(order)}


@dataclass(frozen=True, slots=True)
class Status(Message):
    """MSP_STATUS: armed state, active modes, sensors.

    Attributes
    ----------
    cycle_time_s : float or None
        Control-loop period, s (Betaflight, INAV; Magis sends flight indicators instead).
    indicators : int or None
        Magis flight-indicator bit field (crash, low battery, signal loss, OK to arm,
        armed), bit numbers ``FSI_*``.
    i2c_errors : int
    sensors : int
        Bit field: 1 ACC, 2 BARO, 4 MAG, 8 GPS, 16 sonar/rangefinder.
    box_flags : int
        Active boxes, one bit per box of the firmware's own box list.
    profile : int
    extra : bytes
        Trailing Betaflight fields, kept raw.
    variant : FirmwareVariant
        Which firmware sent it (decides the meaning of the bits).
    """

    ID: ClassVar[MspId] = MspId.STATUS
    cycle_time_s: float | None
    indicators: int | None
    i2c_errors: int
    sensors: int
    box_flags: int
    profile: int = 0
    extra: bytes = b""
    variant: FirmwareVariant = V.MAGIS

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 11, "STATUS", at_least=True)
        word0, i2c, sensors, flags, profile = _STATUS.unpack_from(payload)
        if variant.is_pluto:
            return cls(None, word0, i2c, sensors, flags, profile, payload[11:], variant)
        return cls(word0 * 1e-6, None, i2c, sensors, flags, profile, payload[11:], variant)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        if variant.is_pluto:
            word0 = _u(self.indicators or 0, 16, "indicators")
        else:
            word0 = _u((self.cycle_time_s or 0.0) * 1e6, 16, "cycle_time_us")
        return (
            _STATUS.pack(
                word0,
                _u(self.i2c_errors, 16, "i2c_errors"),
                _u(self.sensors, 16, "sensors"),
                _u(self.box_flags, 32, "box_flags"),
                _u(self.profile, 8, "profile"),
            )
            + self.extra
        )

    def _box(self, name: str) -> bool | None:
        if self.variant.is_pluto:
            bit = _magis_box_bits(self.sensors).get(name)
        elif name == "ARM":
            bit = 0
        elif name in ("ANGLE", "HORIZON") and self.sensors & SENSOR_ACC:
            bit = 1 if name == "ANGLE" else 2
        else:
            bit = None
        return None if bit is None else bool(self.box_flags >> bit & 1)

    @property
    def armed(self) -> bool:
        """The motors are armed."""
        return bool(self._box("ARM"))

    @property
    def angle_mode(self) -> bool | None:
        """Self-levelling angle mode is active (None if the bit layout is unknown)."""
        return self._box("ANGLE")

    @property
    def alt_hold(self) -> bool | None:
        """Altitude hold (BARO box) is active; None where the firmware has no such box."""
        return self._box("BARO")

    @property
    def mag_hold(self) -> bool | None:
        """Magnetic heading hold is active."""
        return self._box("MAG")

    @property
    def headfree(self) -> bool | None:
        """Headfree mode is active."""
        return self._box("HEADFREE")

    def indicator(self, bit: int) -> bool | None:
        """One Magis flight indicator (``FSI_*`` bit), None on other firmware."""
        return None if self.indicators is None else bool(self.indicators >> bit & 1)


@dataclass(frozen=True, slots=True)
class CommandState(Message):
    """MSP_COMMAND (Pluto): the running take-off/land/flip command and its status."""

    ID: ClassVar[MspId] = MspId.COMMAND
    command: int
    status: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 3, "COMMAND")
        command, status = struct.unpack("<HB", payload)
        return cls(command, status)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<HB", _u(self.command, 16, "command"), _u(self.status, 8, "status"))

    @property
    def running(self) -> bool:
        """A command is in progress."""
        return self.command != PlutoCommand.NONE and self.status == PlutoCommandStatus.RUNNING


@dataclass(frozen=True, slots=True)
class FlightStatus(Message):
    """MSP_FLIGHT_STATUS (Pluto): one-hot code of the highest-priority flight state."""

    ID: ClassVar[MspId] = MspId.FLIGHT_STATUS
    bits: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 2, "FLIGHT_STATUS")
        return cls(struct.unpack("<H", payload)[0])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<H", _u(self.bits, 16, "bits"))
