"""The base of the message catalogue: :class:`Message` and the payload helpers.

Holds the unit constants (decidegrees and degrees in rad), the payload-size check, the
range-checked integer and ASCII encoders every message uses, and ``_Empty``, the base of
the messages without a payload.
"""

from __future__ import annotations

import math
from typing import ClassVar, Final, Self

from navlab.msp.errors import MspDecodeError, MspEncodeError
from navlab.msp.ids import MspId
from navlab.msp.variants import FirmwareVariant

__all__ = ["Message"]


_DECIDEG: Final = math.pi / 1800.0
_DEG: Final = math.pi / 180.0
V = FirmwareVariant


def _need(payload: bytes, size: int, name: str, *, at_least: bool = False) -> None:
    ok = len(payload) >= size if at_least else len(payload) == size
    if not ok:
        rule = "at least " if at_least else ""
        raise MspDecodeError(f"MSP_{name} payload must be {rule}{size} bytes, got {len(payload)}")


def _i16(value: float, name: str) -> int:
    iv = round(value)
    if not -32768 <= iv <= 32767:
        raise MspEncodeError(f"{name}={value} does not fit int16 on the wire")
    return iv


def _u(value: float, bits: int, name: str) -> int:
    iv = round(value)
    if not 0 <= iv < (1 << bits):
        raise MspEncodeError(f"{name}={value} does not fit u{bits} on the wire")
    return iv


def _ascii(text: str, name: str) -> bytes:
    try:
        return text.encode("ascii")
    except UnicodeEncodeError as err:
        raise MspEncodeError(f"{name}={text!r} is not ASCII, as MSP strings must be") from err


class Message:
    """Base of catalogue messages: an id and a payload codec."""

    __slots__ = ()
    ID: ClassVar[MspId]

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        """Decode a payload (raises :class:`MspDecodeError` on a bad layout)."""
        raise NotImplementedError

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        """Encode to the payload this firmware variant sends."""
        raise NotImplementedError


class _Empty(Message):
    __slots__ = ()

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 0, cls.ID.name)
        return cls()

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return b""
