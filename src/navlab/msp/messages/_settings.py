"""Stored settings, read and set: Pluto's altitude-hold ceiling and the accelerometer trims.

MSP_MAX_ALT / MSP_SET_MAX_ALT and MSP_ACC_TRIM / MSP_SET_ACC_TRIM; each setter has its
reader's payload.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar, Self

from navlab.msp.ids import MspId
from navlab.msp.messages._base import _DECIDEG, Message, V, _i16, _need, _u
from navlab.msp.variants import FirmwareVariant

__all__ = ["AccTrim", "MaxAlt", "SetAccTrim", "SetMaxAlt"]


@dataclass(frozen=True, slots=True)
class MaxAlt(Message):
    """MSP_MAX_ALT (Pluto): altitude-hold ceiling, m (wire u16 cm, unit unverified)."""

    ID: ClassVar[MspId] = MspId.MAX_ALT
    max_altitude_m: float

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 2, cls.ID.name)
        return cls(struct.unpack("<H", payload)[0] / 100.0)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<H", _u(self.max_altitude_m * 100.0, 16, "max_altitude_cm"))


@dataclass(frozen=True, slots=True)
class SetMaxAlt(MaxAlt):
    """MSP_SET_MAX_ALT (Pluto): set the altitude-hold ceiling, m."""

    ID: ClassVar[MspId] = MspId.SET_MAX_ALT


@dataclass(frozen=True, slots=True)
class AccTrim(Message):
    """MSP_ACC_TRIM: accelerometer level trims, rad (wire int16 0.1°, pitch then roll)."""

    ID: ClassVar[MspId] = MspId.ACC_TRIM
    pitch_rad: float
    roll_rad: float

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 4, cls.ID.name)
        pitch, roll = struct.unpack("<2h", payload)
        return cls(pitch * _DECIDEG, roll * _DECIDEG)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack(
            "<2h", _i16(self.pitch_rad / _DECIDEG, "pitch"), _i16(self.roll_rad / _DECIDEG, "roll")
        )


@dataclass(frozen=True, slots=True)
class SetAccTrim(AccTrim):
    """MSP_SET_ACC_TRIM: store level trims (persist with :class:`EepromWrite`)."""

    ID: ClassVar[MspId] = MspId.SET_ACC_TRIM
