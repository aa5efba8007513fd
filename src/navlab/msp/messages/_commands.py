"""Commands to the flight controller: RC channels, Pluto commands, calibration, EEPROM.

MSP_SET_RAW_RC, MSP_SET_COMMAND, MSP_ACC_CALIBRATION, MSP_MAG_CALIBRATION and
MSP_EEPROM_WRITE.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar, Self

from navlab.msp.errors import MspDecodeError
from navlab.msp.ids import MspId
from navlab.msp.messages._base import Message, V, _Empty, _u
from navlab.msp.rc import RcCommand
from navlab.msp.variants import FirmwareVariant

__all__ = ["AccCalibration", "EepromWrite", "MagCalibration", "SetCommand", "SetRawRc"]


@dataclass(frozen=True, slots=True)
class SetRawRc(Message):
    """MSP_SET_RAW_RC: RC channels in wire order (roll, pitch, throttle, yaw, AUX1..), µs."""

    ID: ClassVar[MspId] = MspId.SET_RAW_RC
    channels_us: tuple[int, ...]

    @classmethod
    def of(cls, rc: RcCommand) -> SetRawRc:
        """The frame that sends ``rc``."""
        return cls(rc.channels)

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) % 2:
            raise MspDecodeError(
                f"MSP_SET_RAW_RC payload must have an even length, got {len(payload)}"
            )
        return cls(struct.unpack(f"<{len(payload) // 2}H", payload))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack(
            f"<{len(self.channels_us)}H", *(_u(c, 16, "channel") for c in self.channels_us)
        )

    def command(self) -> RcCommand:
        """As an :class:`RcCommand` (raises if a channel is outside 1000..2000)."""
        return RcCommand.from_channels(self.channels_us)


@dataclass(frozen=True, slots=True)
class SetCommand(Message):
    """MSP_SET_COMMAND (Pluto): take-off, land or flip (:class:`~navlab.msp.ids.PlutoCommand`).

    Sent as a u16; the firmware uses the low byte. One-byte payloads are accepted.
    """

    ID: ClassVar[MspId] = MspId.SET_COMMAND
    command: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) not in (1, 2):
            raise MspDecodeError(
                f"MSP_SET_COMMAND payload must be 1 or 2 bytes, got {len(payload)}"
            )
        return cls(payload[0])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<H", _u(self.command, 8, "command"))


@dataclass(frozen=True, slots=True)
class AccCalibration(_Empty):
    """MSP_ACC_CALIBRATION: level the accelerometer (accepted only while disarmed)."""

    ID: ClassVar[MspId] = MspId.ACC_CALIBRATION


@dataclass(frozen=True, slots=True)
class MagCalibration(_Empty):
    """MSP_MAG_CALIBRATION: start a compass calibration (only while disarmed)."""

    ID: ClassVar[MspId] = MspId.MAG_CALIBRATION


@dataclass(frozen=True, slots=True)
class EepromWrite(_Empty):
    """MSP_EEPROM_WRITE: persist settings (refused while armed)."""

    ID: ClassVar[MspId] = MspId.EEPROM_WRITE
