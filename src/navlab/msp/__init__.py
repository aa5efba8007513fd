"""MSP: the MultiWii Serial Protocol codec, message catalogue and the drone link.

Layers, bottom up: :func:`encode` and :class:`Parser` (framing, v1 and v2),
:mod:`~navlab.msp.messages` (typed payloads, SI units), :class:`RcCommand`,
and :class:`DroneLink` (one drone over TCP: fixed-rate RC stream, telemetry,
reconnection, safe landing on close).
"""

from navlab.msp.errors import (
    LinkError,
    LinkUnreachableError,
    MspDecodeError,
    MspEncodeError,
    MspError,
)
from navlab.msp.framing import Frame, crc8_dvb_s2, encode, xor_checksum
from navlab.msp.ids import MspId, PlutoCommand, PlutoCommandStatus
from navlab.msp.link import DroneLink, LinkConfig
from navlab.msp.messages import CATALOGUE, RawMessage, command_frame, decode, request_frame
from navlab.msp.parser import Parser, ParserStats
from navlab.msp.rc import HeadingMode, RcCommand
from navlab.msp.telemetry import LinkHealth, Sample, Telemetry
from navlab.msp.transport import DroneAddress, TcpTransport, Transport, parse_address
from navlab.msp.variants import FirmwareVariant

__all__ = [
    "CATALOGUE",
    "DroneAddress",
    "DroneLink",
    "FirmwareVariant",
    "Frame",
    "HeadingMode",
    "LinkConfig",
    "LinkError",
    "LinkHealth",
    "LinkUnreachableError",
    "MspDecodeError",
    "MspEncodeError",
    "MspError",
    "MspId",
    "Parser",
    "ParserStats",
    "PlutoCommand",
    "PlutoCommandStatus",
    "RawMessage",
    "RcCommand",
    "Sample",
    "TcpTransport",
    "Telemetry",
    "Transport",
    "command_frame",
    "crc8_dvb_s2",
    "decode",
    "encode",
    "parse_address",
    "request_frame",
    "xor_checksum",
]
