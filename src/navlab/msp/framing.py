"""MSP v1 and v2 framing: pure functions from (command, payload) to wire bytes.

Wire formats (all multi-byte fields little-endian):

MSP v1::

    '$' 'M' dir  size:u8  cmd:u8  payload[size]  xor(size, cmd, payload)

MSP v1 jumbo (payloads of 255 bytes or more)::

    '$' 'M' dir  0xFF  cmd:u8  size:u16  payload[size]  xor(0xFF, cmd, size, payload)

MSP v2::

    '$' 'X' dir  flag:u8  cmd:u16  size:u16  payload[size]  crc8_dvb_s2(flag..payload)

``dir`` is ``<`` (to the flight controller), ``>`` (reply) or ``!`` (error reply).

References
----------
.. [1] MultiWii serial protocol; Cleanflight/Betaflight ``msp_serial.c`` (jumbo
   frames and MSP v2). Pluto (Magis) firmware accepts v1 requests only.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import reduce
from operator import xor
from typing import Final, Literal

from navlab.msp.errors import MspEncodeError

__all__ = [
    "DIRECTIONS",
    "JUMBO_SIZE",
    "MAX_V1_CMD",
    "MAX_V2_CMD",
    "Direction",
    "Frame",
    "crc8_dvb_s2",
    "encode",
    "xor_checksum",
]

Direction = Literal["<", ">", "!"]
DIRECTIONS: Final = frozenset(b"<>!")

JUMBO_SIZE: Final = 255
"""v1 size byte that announces a jumbo frame (u16 size after the command)."""
MAX_V1_CMD: Final = 255
MAX_V2_CMD: Final = 0xFFFF
MAX_PAYLOAD: Final = 0xFFFF

_V1_HEAD: Final = struct.Struct("<3sBB")
_V1_JUMBO_HEAD: Final = struct.Struct("<3sBBH")
_V2_HEAD: Final = struct.Struct("<3sBHH")
_U16: Final = struct.Struct("<H")


def _crc8_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0xD5) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_CRC8_TABLE: Final = _crc8_table()


def crc8_dvb_s2(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-8/DVB-S2 (poly 0xD5, init 0, no reflection, no final xor) of ``data``.

    Parameters
    ----------
    data : bytes
        Bytes to checksum.
    crc : int, optional
        Running value, to continue a checksum over several pieces.

    Returns
    -------
    int
        The checksum, 0..255. ``crc8_dvb_s2(b"123456789") == 0xBC``.
    """
    table = _CRC8_TABLE
    for byte in data:
        crc = table[crc ^ byte]
    return crc


def xor_checksum(data: bytes | bytearray | memoryview, init: int = 0) -> int:
    """XOR of all bytes of ``data`` (the MSP v1 checksum), 0..255."""
    return reduce(xor, data, init)


@dataclass(frozen=True, slots=True)
class Frame:
    """One complete MSP frame, as parsed from a stream.

    Attributes
    ----------
    cmd : int
        Message id (0..255 for v1, 0..65535 for v2).
    payload : bytes
        Raw payload, firmware units.
    direction : str
        ``"<"`` request, ``">"`` reply, ``"!"`` error reply.
    version : int
        1 or 2.
    flag : int
        MSP v2 flag byte (0 for v1 frames).
    """

    cmd: int
    payload: bytes
    direction: Direction
    version: int = 1
    flag: int = 0

    def encode(self) -> bytes:
        """Wire bytes of this frame (inverse of parsing)."""
        return encode(
            self.cmd, self.payload, version=self.version, direction=self.direction, flag=self.flag
        )


def encode(
    cmd: int,
    payload: bytes = b"",
    *,
    version: int = 1,
    direction: str = "<",
    flag: int = 0,
) -> bytes:
    """Frame one MSP message.

    Parameters
    ----------
    cmd : int
        Message id: 0..255 for ``version=1``, 0..65535 for ``version=2``.
    payload : bytes, optional
        Payload in firmware units (see :mod:`navlab.msp.messages` to build one).
    version : {1, 2}, optional
        MSP v1 (``$M``; payloads of 255 bytes or more use a jumbo frame) or v2 (``$X``).
    direction : {"<", ">", "!"}, optional
        ``<`` for requests to the flight controller, ``>`` replies, ``!`` errors.
    flag : int, optional
        MSP v2 flag byte; must be 0 for v1.

    Returns
    -------
    bytes
        The complete frame.

    Raises
    ------
    MspEncodeError
        If ``cmd``, ``direction``, ``version``, ``flag`` or the payload length is invalid.

    Examples
    --------
    >>> encode(108).hex(" ")
    '24 4d 3c 00 6c 6c'
    >>> encode(100, version=2).hex(" ")
    '24 58 3c 00 64 00 00 00 8f'
    """
    if len(direction) != 1 or ord(direction) not in DIRECTIONS:
        raise MspEncodeError(f"MSP direction must be one of '<', '>', '!', got {direction!r}")
    size = len(payload)
    if size > MAX_PAYLOAD:
        raise MspEncodeError(f"MSP payload of {size} bytes exceeds {MAX_PAYLOAD}")
    if version == 1:
        if not 0 <= cmd <= MAX_V1_CMD:
            raise MspEncodeError(f"MSP v1 command id must be 0..255, got {cmd}")
        if flag:
            raise MspEncodeError("MSP v1 frames have no flag byte")
        dir_byte = direction.encode()
        if size < JUMBO_SIZE:
            head = _V1_HEAD.pack(b"$M" + dir_byte, size, cmd)
            check = xor_checksum(payload, size ^ cmd)
        else:
            head = _V1_JUMBO_HEAD.pack(b"$M" + dir_byte, JUMBO_SIZE, cmd, size)
            check = xor_checksum(payload, xor_checksum(head[3:]))
        return b"".join((head, payload, bytes((check,))))
    if version == 2:
        if not 0 <= cmd <= MAX_V2_CMD:
            raise MspEncodeError(f"MSP v2 command id must be 0..65535, got {cmd}")
        if not 0 <= flag <= 0xFF:
            raise MspEncodeError(f"MSP v2 flag must be 0..255, got {flag}")
        head = _V2_HEAD.pack(b"$X" + direction.encode(), flag, cmd, size)
        check = crc8_dvb_s2(payload, crc8_dvb_s2(head[3:]))
        return b"".join((head, payload, bytes((check,))))
    raise MspEncodeError(f"MSP version must be 1 or 2, got {version}")
