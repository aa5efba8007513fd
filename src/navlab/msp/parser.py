"""Streaming MSP parser: bytes in any chunking → complete frames, never an exception.

The parser keeps a byte buffer. Each :meth:`Parser.feed` appends the new bytes and
extracts every complete frame. A candidate frame starts at a ``$``; an unknown
protocol or direction byte, a size above ``max_payload`` or a bad checksum drops
just that ``$`` and the search resumes one byte later, so a valid frame hidden
behind garbage (even garbage that looks like a header) is still found once its
bytes have arrived. :meth:`Parser.flush` gives up on an incomplete candidate at
the end of a stream (counted as truncated) and recovers what follows it.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from functools import reduce
from operator import xor
from typing import Final, cast

from navlab.msp.framing import JUMBO_SIZE, Direction, Frame, crc8_dvb_s2

__all__ = ["Parser", "ParserStats"]

_DOLLAR: Final = 0x24
_M: Final = 0x4D
_X: Final = 0x58
_DIRS: Final = {0x3C: "<", 0x3E: ">", 0x21: "!"}
_U16: Final = struct.Struct("<H")
_V2_HEAD: Final = struct.Struct("<BHH")


@dataclass(frozen=True, slots=True)
class ParserStats:
    """Counters of one parser since it was created (or reset).

    Attributes
    ----------
    frames : int
        Complete frames with a valid checksum.
    bytes_in : int
        Bytes fed in.
    garbage_bytes : int
        Bytes skipped while searching for a frame start.
    checksum_errors : int
        Frames whose checksum did not match.
    oversize : int
        Headers that announced a payload above ``max_payload``.
    truncated : int
        Incomplete frames abandoned by :meth:`Parser.flush`.
    """

    frames: int = 0
    bytes_in: int = 0
    garbage_bytes: int = 0
    checksum_errors: int = 0
    oversize: int = 0
    truncated: int = 0

    @property
    def bad_frames(self) -> int:
        """Frames rejected for checksum, size or truncation."""
        return self.checksum_errors + self.oversize + self.truncated


class Parser:
    """Incremental MSP v1/v2 parser.

    Parameters
    ----------
    max_payload : int, optional
        Largest payload accepted, bytes. Longer announced sizes are counted as
        ``oversize`` and skipped. MSP v1 non-jumbo frames (≤ 254 bytes) are always
        within the default.

    Examples
    --------
    >>> p = Parser()
    >>> p.feed(bytes.fromhex("ff 24 4d 3e 00"))
    []
    >>> p.feed(bytes.fromhex("c8 c8"))
    [Frame(cmd=200, payload=b'', direction='>', version=1, flag=0)]
    """

    __slots__ = (
        "_buf",
        "_bytes_in",
        "_checksum_errors",
        "_frames",
        "_garbage",
        "_oversize",
        "_truncated",
        "max_payload",
    )

    def __init__(self, *, max_payload: int = 4096) -> None:
        if max_payload < 0:
            raise ValueError(f"max_payload must be >= 0, got {max_payload}")
        self.max_payload = max_payload
        self._buf = bytearray()
        self._frames = 0
        self._bytes_in = 0
        self._garbage = 0
        self._checksum_errors = 0
        self._oversize = 0
        self._truncated = 0

    @property
    def stats(self) -> ParserStats:
        """A snapshot of the counters."""
        return ParserStats(
            frames=self._frames,
            bytes_in=self._bytes_in,
            garbage_bytes=self._garbage,
            checksum_errors=self._checksum_errors,
            oversize=self._oversize,
            truncated=self._truncated,
        )

    @property
    def pending(self) -> int:
        """Bytes buffered while waiting for the rest of a frame."""
        return len(self._buf)

    def feed(self, data: bytes | bytearray | memoryview) -> list[Frame]:
        """Add bytes from the stream; return the frames completed by them, in order."""
        self._bytes_in += len(data)
        self._buf += data
        frames: list[Frame] = []
        self._scan(frames, give_up=False)
        return frames

    def flush(self) -> list[Frame]:
        """End of stream: abandon incomplete frames (counted as truncated), keep the rest.

        Returns the frames found after the abandoned ones. The buffer is empty
        afterwards, so the parser can be reused for a new connection.
        """
        frames: list[Frame] = []
        self._scan(frames, give_up=True)
        self._garbage += len(self._buf)
        self._buf.clear()
        return frames

    def reset(self) -> None:
        """Drop buffered bytes without counting them (for example on a new connection)."""
        self._buf.clear()

    def _give_up_header(self) -> bool:
        """At end of stream, a header cut short counts as a truncated frame."""
        self._truncated += 1
        self._garbage += 1
        return True

    def _scan(self, out: list[Frame], *, give_up: bool) -> None:
        buf = self._buf
        n = len(buf)
        pos = 0
        max_payload = self.max_payload
        while True:
            start = buf.find(_DOLLAR, pos)
            if start < 0:
                self._garbage += n - pos
                pos = n
                break
            self._garbage += start - pos
            pos = start
            if n - pos < 3:
                if give_up:  # "$M"/"$X" cut short is a truncated frame; a lone "$" is garbage
                    if n - pos == 2 and buf[pos + 1] in (_M, _X):
                        self._truncated += 1
                    self._garbage += 1
                    pos += 1
                    continue
                break
            proto = buf[pos + 1]
            direction = _DIRS.get(buf[pos + 2])
            if direction is None or proto not in (_M, _X):
                self._garbage += 1
                pos += 1
                continue
            if proto == _M:
                if n - pos < 5:
                    if give_up and self._give_up_header():
                        pos += 1
                        continue
                    break
                size = buf[pos + 3]
                cmd = buf[pos + 4]
                body = pos + 5
                if size == JUMBO_SIZE:
                    if n - pos < 7:
                        if give_up and self._give_up_header():
                            pos += 1
                            continue
                        break
                    size = _U16.unpack_from(buf, pos + 5)[0]
                    body = pos + 7
                flag = 0
            else:
                if n - pos < 8:
                    if give_up and self._give_up_header():
                        pos += 1
                        continue
                    break
                flag, cmd, size = _V2_HEAD.unpack_from(buf, pos + 3)
                body = pos + 8
            if size > max_payload:
                self._oversize += 1
                self._garbage += 1
                pos += 1
                continue
            end = body + size
            if n <= end:
                if give_up:
                    self._truncated += 1
                    self._garbage += 1
                    pos += 1
                    continue
                break
            if proto == _M:
                check = reduce(xor, memoryview(buf)[pos + 3 : end], 0)
            else:
                check = crc8_dvb_s2(memoryview(buf)[pos + 3 : end])
            if check != buf[end]:
                self._checksum_errors += 1
                self._garbage += 1
                pos += 1
                continue
            out.append(
                Frame(
                    cmd,
                    bytes(buf[body:end]),
                    cast(Direction, direction),
                    1 if proto == _M else 2,
                    flag,
                )
            )
            self._frames += 1
            pos = end + 1
        del buf[:pos]
