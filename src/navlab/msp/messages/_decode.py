"""Decoding by id and the request frames: the catalogue put to use.

:data:`CATALOGUE` (message class by id), :func:`decode` (unknown ids, and ids that mean
something else on this firmware, as :class:`RawMessage`), :func:`request_frame`,
:func:`rc_frame` (the RC stream's hot path) and :func:`command_frame`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Final

from navlab.msp.framing import encode
from navlab.msp.ids import MspId
from navlab.msp.messages._base import Message, V
from navlab.msp.messages._commands import (
    AccCalibration,
    EepromWrite,
    MagCalibration,
    SetCommand,
    SetRawRc,
)
from navlab.msp.messages._identity import ApiVersion, BoardInfo, BuildInfo, FcVariant, FcVersion
from navlab.msp.messages._settings import AccTrim, MaxAlt, SetAccTrim, SetMaxAlt
from navlab.msp.messages._status import CommandState, FlightStatus, Status
from navlab.msp.messages._telemetry import (
    Altitude,
    Analog,
    Attitude,
    Debug,
    Motor,
    RawImu,
    RcChannels,
)
from navlab.msp.rc import RcCommand
from navlab.msp.variants import FirmwareVariant

__all__ = ["CATALOGUE", "RawMessage", "command_frame", "decode", "rc_frame", "request_frame"]


@dataclass(frozen=True, slots=True)
class RawMessage:
    """A message navlab has no decoder for (or one whose id means something else here)."""

    cmd: int
    payload: bytes


_ALL: Final[tuple[type[Message], ...]] = (
    ApiVersion,
    FcVariant,
    FcVersion,
    BoardInfo,
    BuildInfo,
    Status,
    RawImu,
    Motor,
    RcChannels,
    Attitude,
    Altitude,
    Analog,
    MaxAlt,
    CommandState,
    SetRawRc,
    AccCalibration,
    MagCalibration,
    SetCommand,
    SetMaxAlt,
    SetAccTrim,
    AccTrim,
    EepromWrite,
    Debug,
    FlightStatus,
)
CATALOGUE: Final[dict[int, type[Message]]] = {int(cls.ID): cls for cls in _ALL}
"""Message class by id."""

_PLUTO_ONLY: Final = frozenset(
    {MspId.MAX_ALT, MspId.COMMAND, MspId.SET_COMMAND, MspId.SET_MAX_ALT, MspId.FLIGHT_STATUS}
)


def decode(cmd: int, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Message | RawMessage:
    """Decode one payload by id for this firmware variant.

    Ids that navlab does not know, or that mean something else on this variant
    (Pluto-only ids on Betaflight), come back as :class:`RawMessage`.

    Raises
    ------
    MspDecodeError
        If the payload does not match the layout of a known message.
    """
    cls = CATALOGUE.get(cmd)
    if cls is None or (cmd in _PLUTO_ONLY and variant not in (V.MAGIS, V.MAGIS_V2, V.UNKNOWN)):
        return RawMessage(cmd, bytes(payload))
    return cls.from_payload(bytes(payload), variant)


def request_frame(cmd: int | MspId) -> bytes:
    """The empty MSP v1 request that asks for message ``cmd``."""
    return encode(int(cmd))


_RC_FRAME: Final = struct.Struct("<3sBB8HB")


def rc_frame(rc: RcCommand) -> bytes:
    """The MSP_SET_RAW_RC request for ``rc``: the hot path of the RC stream.

    Same bytes as ``command_frame(SetRawRc.of(rc))``; the XOR of the payload bytes
    is computed on the eight u16 channels at once (low byte ⊕ high byte of their XOR).

    Examples
    --------
    >>> rc_frame(RcCommand(throttle=1500, aux1=1200, aux3=1500, aux4=1200)).hex()[-6:]
    'b004ea'
    """
    c = rc.channels
    x = c[0] ^ c[1] ^ c[2] ^ c[3] ^ c[4] ^ c[5] ^ c[6] ^ c[7]
    check = (x & 0xFF) ^ (x >> 8) ^ 16 ^ 200
    return _RC_FRAME.pack(b"$M<", 16, 200, *c, check)


def command_frame(message: Message, variant: FirmwareVariant = V.MAGIS) -> bytes:
    """The MSP v1 request frame carrying ``message`` to the flight controller."""
    return encode(int(message.ID), message.to_payload(variant))
