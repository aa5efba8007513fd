"""Identity messages: which firmware, board and build the flight controller runs.

MSP_API_VERSION, MSP_FC_VARIANT, MSP_FC_VERSION, MSP_BOARD_INFO and MSP_BUILD_INFO.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar, Self

from navlab.msp.errors import MspEncodeError
from navlab.msp.ids import MspId
from navlab.msp.messages._base import Message, V, _ascii, _need, _u
from navlab.msp.variants import FirmwareVariant

__all__ = ["ApiVersion", "BoardInfo", "BuildInfo", "FcVariant", "FcVersion"]


@dataclass(frozen=True, slots=True)
class ApiVersion(Message):
    """MSP_API_VERSION: protocol version and API major.minor (Magis 0 / 2.0)."""

    ID: ClassVar[MspId] = MspId.API_VERSION
    protocol: int
    major: int
    minor: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 3, "API_VERSION", at_least=True)
        return cls(payload[0], payload[1], payload[2])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return bytes(
            (
                _u(self.protocol, 8, "protocol"),
                _u(self.major, 8, "major"),
                _u(self.minor, 8, "minor"),
            )
        )


@dataclass(frozen=True, slots=True)
class FcVariant(Message):
    """MSP_FC_VARIANT: firmware identifier (``MAGIS``, ``MAGIS V2``, ``BTFL``, ``INAV``)."""

    ID: ClassVar[MspId] = MspId.FC_VARIANT
    identifier: str

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        return cls(payload.decode("ascii", errors="replace"))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return _ascii(self.identifier, "identifier")

    @property
    def variant(self) -> FirmwareVariant:
        """The firmware family this identifier names."""
        return FirmwareVariant.from_identifier(self.identifier)


@dataclass(frozen=True, slots=True)
class FcVersion(Message):
    """MSP_FC_VERSION: firmware version major.minor.patch, and its text where sent.

    Magis and Betaflight up to 4.5 send three bytes. Betaflight's calendar versions
    (2025.12 on) send the year since 2000, the month, the patch level and then the
    version string as a length-prefixed text (``sbufWritePString``): ``25 12 2`` +
    ``"2025.12.2"``. Trailing bytes another firmware may add are ignored.
    """

    ID: ClassVar[MspId] = MspId.FC_VERSION
    major: int
    minor: int
    patch: int
    text: str | None = None

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 3, "FC_VERSION", at_least=True)
        text = None
        if len(payload) > 3:
            length = payload[3]
            raw = payload[4 : 4 + length]
            if length and len(raw) == length:
                text = raw.decode("ascii", errors="replace")
        return cls(payload[0], payload[1], payload[2], text)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        head = bytes(
            (_u(self.major, 8, "major"), _u(self.minor, 8, "minor"), _u(self.patch, 8, "patch"))
        )
        if self.text is None:
            return head
        body = _ascii(self.text, "text")
        return head + bytes((_u(len(body), 8, "text length"),)) + body

    def __str__(self) -> str:
        return self.text or f"{self.major}.{self.minor}.{self.patch}"


@dataclass(frozen=True, slots=True)
class BoardInfo(Message):
    """MSP_BOARD_INFO: board identifier and hardware revision.

    Magis sends ``u16 length`` + name + ``u16`` revision; Betaflight four name bytes,
    ``u16`` revision and more fields, kept raw in ``extra``.
    """

    ID: ClassVar[MspId] = MspId.BOARD_INFO
    identifier: str
    hardware_revision: int = 0
    extra: bytes = b""

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if variant.is_pluto:
            _need(payload, 4, "BOARD_INFO", at_least=True)
            (length,) = struct.unpack_from("<H", payload)
            _need(payload, 4 + length, "BOARD_INFO", at_least=True)
            name = payload[2 : 2 + length]
            (rev,) = struct.unpack_from("<H", payload, 2 + length)
            return cls(name.decode("ascii", errors="replace"), rev, payload[4 + length :])
        _need(payload, 6, "BOARD_INFO", at_least=True)
        (rev,) = struct.unpack_from("<H", payload, 4)
        return cls(payload[:4].decode("ascii", errors="replace"), rev, payload[6:])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        name = _ascii(self.identifier, "identifier")
        rev = struct.pack("<H", _u(self.hardware_revision, 16, "hardware_revision"))
        if variant.is_pluto:
            return struct.pack("<H", len(name)) + name + rev + self.extra
        if len(name) != 4:
            raise MspEncodeError(f"board identifier must be 4 characters, got {self.identifier!r}")
        return name + rev + self.extra


@dataclass(frozen=True, slots=True)
class BuildInfo(Message):
    """MSP_BUILD_INFO: build date (11 chars), time (8) and git revision (7)."""

    ID: ClassVar[MspId] = MspId.BUILD_INFO
    date: str
    time: str
    git: str

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 26, "BUILD_INFO", at_least=True)

        def text(raw: bytes) -> str:
            return raw.decode("ascii", errors="replace")

        return cls(text(payload[:11]), text(payload[11:19]), text(payload[19:26]))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        parts = [("date", self.date, 11), ("time", self.time, 8), ("git", self.git, 7)]
        return b"".join(_ascii(text, name)[:n].ljust(n, b"\x00") for name, text, n in parts)
