"""MSP v1/v2 framing: reference byte vectors, jumbo layout, checksums, encode/parse round trip."""

from __future__ import annotations

import re
import struct
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navlab.msp import (
    Frame,
    MspEncodeError,
    MspId,
    Parser,
    PlutoCommand,
    RcCommand,
    command_frame,
    crc8_dvb_s2,
    encode,
    request_frame,
    xor_checksum,
)
from navlab.msp.framing import Direction
from navlab.msp.messages import SetCommand, SetRawRc, decode, rc_frame

SETTINGS = settings(max_examples=60, deadline=None, database=None, derandomize=True)

DIRECTIONS: tuple[Direction, ...] = ("<", ">", "!")

# The research note's vectors, byte for byte.
RAW_RC_NOTE = bytes.fromhex("24 4D 3C 10 C8 DC 05 DC 05 DC 05 DC 05 B0 04 E8 03 DC 05 B0 04 EA")
RAW_RC_ARMED_NOTE = RAW_RC_NOTE[:-3] + bytes.fromhex("DC 05 87")
TAKE_OFF_U16_NOTE = bytes.fromhex("24 4D 3C 02 D9 01 00 DA")
TAKE_OFF_U8_NOTE = bytes.fromhex("24 4D 3C 01 D9 01 D9")
V2_REQUEST_100_NOTE = bytes.fromhex("24 58 3C 00 64 00 00 00 8F")
ACK_200_NOTE = bytes.fromhex("24 4D 3E 00 C8 C8")


def ref_xor(data: bytes) -> int:
    """XOR of the bytes, written independently of the library."""
    out = 0
    for byte in data:
        out ^= byte
    return out


def ref_crc8_dvb_s2(data: bytes) -> int:
    """Bitwise CRC-8/DVB-S2 (poly 0xD5), written independently of the library's table."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0xD5) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


@st.composite
def frames(draw: st.DrawFn, max_payload: int = 600) -> Frame:
    """Any valid frame: v1 (short or jumbo) or v2, any direction."""
    version = draw(st.sampled_from((1, 2)))
    cmd = draw(st.integers(0, 0xFF if version == 1 else 0xFFFF))
    flag = draw(st.integers(0, 0xFF)) if version == 2 else 0
    payload = draw(
        st.one_of(
            st.binary(max_size=32),
            st.binary(min_size=250, max_size=max(250, max_payload)),
        )
    )
    return Frame(cmd, payload, draw(st.sampled_from(DIRECTIONS)), version, flag)


def parse_all(wire: bytes, *, max_payload: int = 0xFFFF) -> list[Frame]:
    """Frames a fresh parser finds in ``wire`` (fed at once, then flushed)."""
    parser = Parser(max_payload=max_payload)
    return parser.feed(wire) + parser.flush()


# -- reference vectors -----------------------------------------------------------------
def test_set_raw_rc_reference_vector() -> None:
    """SET_RAW_RC with sticks 1500 and AUX 1200/1000/1500/1200 matches the note byte for byte."""
    rc = RcCommand(throttle=1500, aux1=1200, aux2=1000, aux3=1500, aux4=1200)
    assert rc.channels == (1500, 1500, 1500, 1500, 1200, 1000, 1500, 1200)
    assert rc_frame(rc) == RAW_RC_NOTE
    assert command_frame(SetRawRc.of(rc)) == RAW_RC_NOTE
    assert encode(MspId.SET_RAW_RC, struct.pack("<8H", *rc.channels)) == RAW_RC_NOTE


def test_set_raw_rc_armed_reference_vector() -> None:
    """With AUX4=1500 (arm) the frame ends DC 05 DC 05 87: checksum 0x87."""
    rc = RcCommand(throttle=1500, aux1=1200, aux2=1000, aux3=1500, aux4=1500)
    wire = rc_frame(rc)
    assert wire == RAW_RC_ARMED_NOTE
    assert wire[-5:] == bytes.fromhex("DC 05 DC 05 87")
    assert wire[-1] == 0x87
    assert command_frame(SetRawRc.of(rc)) == wire


def test_set_command_take_off_reference_vectors() -> None:
    """SET_COMMAND take-off: u16 payload 24 4D 3C 02 D9 01 00 DA, u8 24 4D 3C 01 D9 01 D9."""
    assert command_frame(SetCommand(PlutoCommand.TAKE_OFF)) == TAKE_OFF_U16_NOTE
    assert encode(MspId.SET_COMMAND, b"\x01\x00") == TAKE_OFF_U16_NOTE
    assert encode(MspId.SET_COMMAND, b"\x01") == TAKE_OFF_U8_NOTE
    for wire in (TAKE_OFF_U16_NOTE, TAKE_OFF_U8_NOTE):
        (frame,) = parse_all(wire)
        assert decode(frame.cmd, frame.payload) == SetCommand(PlutoCommand.TAKE_OFF)


@pytest.mark.parametrize(
    ("msp_id", "expected"),
    [
        (MspId.ATTITUDE, "24 4D 3C 00 6C 6C"),
        (MspId.ALTITUDE, "24 4D 3C 00 6D 6D"),
        (MspId.ANALOG, "24 4D 3C 00 6E 6E"),
    ],
)
def test_request_reference_vectors(msp_id: MspId, expected: str) -> None:
    """Empty v1 requests for ATTITUDE, ALTITUDE and ANALOG match the note."""
    assert request_frame(msp_id) == bytes.fromhex(expected)
    assert request_frame(int(msp_id)) == bytes.fromhex(expected)
    assert encode(int(msp_id)) == bytes.fromhex(expected)


def test_v2_empty_request_reference_vector() -> None:
    """The MSP v2 empty request for cmd 100 is 24 58 3C 00 64 00 00 00 8F."""
    assert encode(100, version=2) == V2_REQUEST_100_NOTE
    assert crc8_dvb_s2(V2_REQUEST_100_NOTE[3:-1]) == 0x8F


def test_crc8_dvb_s2_check_value() -> None:
    """CRC-8/DVB-S2 of the standard check string b"123456789" is 0xBC."""
    assert crc8_dvb_s2(b"123456789") == 0xBC
    assert ref_crc8_dvb_s2(b"123456789") == 0xBC
    assert crc8_dvb_s2(b"") == 0


def test_ack_reply_parses() -> None:
    """The ack reply 24 4D 3E 00 C8 C8 parses to an empty reply frame for cmd 200."""
    assert parse_all(ACK_200_NOTE) == [Frame(cmd=200, payload=b"", direction=">", version=1)]
    assert Frame(cmd=200, payload=b"", direction=">").encode() == ACK_200_NOTE


def test_docstring_examples() -> None:
    """The examples in encode's docstring hold."""
    assert encode(108).hex(" ") == "24 4d 3c 00 6c 6c"
    assert encode(100, version=2).hex(" ") == "24 58 3c 00 64 00 00 00 8f"


# -- layouts ---------------------------------------------------------------------------
@SETTINGS
@given(
    cmd=st.integers(0, 0xFF),
    payload=st.binary(max_size=254),
    direction=st.sampled_from(DIRECTIONS),
)
def test_v1_layout(cmd: int, payload: bytes, direction: Direction) -> None:
    """Short v1 frames are $ M dir size cmd payload xor(size, cmd, payload)."""
    wire = encode(cmd, payload, direction=direction)
    assert wire[:3] == b"$M" + direction.encode()
    assert wire[3] == len(payload)
    assert wire[4] == cmd
    assert wire[5:-1] == payload
    assert wire[-1] == ref_xor(wire[3:-1])
    assert len(wire) == len(payload) + 6


@SETTINGS
@given(
    cmd=st.integers(0, 0xFF),
    payload=st.binary(min_size=255, max_size=1500),
    direction=st.sampled_from(DIRECTIONS),
)
def test_v1_jumbo_layout(cmd: int, payload: bytes, direction: Direction) -> None:
    """Payloads of 255+ bytes use $ M dir 0xFF cmd lenLo lenHi payload xor(0xFF..payload)."""
    wire = encode(cmd, payload, direction=direction)
    assert wire[:3] == b"$M" + direction.encode()
    assert wire[3] == 0xFF
    assert wire[4] == cmd
    assert wire[5] == len(payload) & 0xFF
    assert wire[6] == len(payload) >> 8
    assert wire[7:-1] == payload
    assert wire[-1] == ref_xor(bytes((0xFF, cmd, wire[5], wire[6])) + payload)
    assert len(wire) == len(payload) + 8


def test_jumbo_threshold() -> None:
    """254 payload bytes still fit a short frame; 255 switch to the jumbo layout."""
    short = encode(7, bytes(254))
    assert short[3] == 254
    assert len(short) == 260
    jumbo = encode(7, bytes(255))
    assert jumbo[3:7] == bytes((0xFF, 7, 0xFF, 0x00))
    assert len(jumbo) == 263


def test_largest_payload_round_trips() -> None:
    """A 65535-byte payload encodes (jumbo v1 and v2) and parses back."""
    payload = bytes(range(256)) * 255 + bytes(range(255))
    assert len(payload) == 0xFFFF
    for version in (1, 2):
        frame = Frame(3, payload, ">", version)
        assert parse_all(frame.encode()) == [frame]


@SETTINGS
@given(
    cmd=st.integers(0, 0xFFFF),
    flag=st.integers(0, 0xFF),
    payload=st.binary(max_size=600),
    direction=st.sampled_from(DIRECTIONS),
)
def test_v2_layout(cmd: int, flag: int, payload: bytes, direction: Direction) -> None:
    """v2 frames are $ X dir flag cmd:u16 size:u16 payload crc8_dvb_s2(flag..payload)."""
    wire = encode(cmd, payload, version=2, direction=direction, flag=flag)
    assert wire[:3] == b"$X" + direction.encode()
    assert wire[3] == flag
    assert struct.unpack_from("<HH", wire, 4) == (cmd, len(payload))
    assert wire[8:-1] == payload
    assert wire[-1] == ref_crc8_dvb_s2(wire[3:-1])
    assert len(wire) == len(payload) + 9


# -- checksums -------------------------------------------------------------------------
@SETTINGS
@given(data=st.binary(max_size=300))
def test_checksums_match_reference(data: bytes) -> None:
    """The table CRC and the XOR match bitwise reference implementations."""
    assert crc8_dvb_s2(data) == ref_crc8_dvb_s2(data)
    assert xor_checksum(data) == ref_xor(data)
    assert crc8_dvb_s2(bytearray(data)) == crc8_dvb_s2(memoryview(data)) == crc8_dvb_s2(data)


@SETTINGS
@given(head=st.binary(max_size=100), tail=st.binary(max_size=100))
def test_checksums_continue_over_pieces(head: bytes, tail: bytes) -> None:
    """A running checksum over two pieces equals the checksum of their concatenation."""
    assert crc8_dvb_s2(tail, crc8_dvb_s2(head)) == crc8_dvb_s2(head + tail)
    assert xor_checksum(tail, xor_checksum(head)) == xor_checksum(head + tail)


# -- round trip ------------------------------------------------------------------------
@SETTINGS
@given(frame=frames())
def test_encode_then_parse_round_trips(frame: Frame) -> None:
    """Any cmd/payload/version/direction/flag encodes and parses back to an equal Frame."""
    wire = encode(
        frame.cmd, frame.payload, version=frame.version, direction=frame.direction, flag=frame.flag
    )
    assert frame.encode() == wire
    assert parse_all(wire) == [frame]
    assert parse_all(wire, max_payload=len(frame.payload)) == [frame]


@SETTINGS
@given(frame=frames(), payload_type=st.sampled_from((bytes, bytearray, memoryview)))
def test_encode_accepts_buffer_payloads(frame: Frame, payload_type: type[Any]) -> None:
    """Payloads given as bytearray or memoryview encode like bytes."""
    wire = encode(
        frame.cmd,
        payload_type(frame.payload),
        version=frame.version,
        direction=frame.direction,
        flag=frame.flag,
    )
    assert wire == frame.encode()


@SETTINGS
@given(frame=frames())
def test_parsed_frame_encodes_back(frame: Frame) -> None:
    """Frame.encode() is the inverse of parsing: parse(wire)[0].encode() == wire."""
    wire = frame.encode()
    (parsed,) = parse_all(wire)
    assert parsed.encode() == wire
    assert isinstance(parsed.payload, bytes)


def test_frame_defaults_and_immutability() -> None:
    """Frame defaults to v1 with flag 0 and cannot be modified."""
    frame = Frame(1, b"", "<")
    assert (frame.version, frame.flag) == (1, 0)
    with pytest.raises(AttributeError):
        frame.cmd = 2  # type: ignore[misc]


# -- invalid input ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cmd": 256}, "MSP v1 command id must be 0..255, got 256"),
        ({"cmd": -1}, "MSP v1 command id must be 0..255, got -1"),
        ({"cmd": 0x10000, "version": 2}, "MSP v2 command id must be 0..65535, got 65536"),
        ({"cmd": -1, "version": 2}, "MSP v2 command id must be 0..65535, got -1"),
        ({"cmd": 1, "flag": 1}, "MSP v1 frames have no flag byte"),
        ({"cmd": 1, "version": 2, "flag": 256}, "MSP v2 flag must be 0..255, got 256"),
        ({"cmd": 1, "version": 2, "flag": -1}, "MSP v2 flag must be 0..255, got -1"),
        ({"cmd": 1, "direction": "x"}, "MSP direction must be one of '<', '>', '!', got 'x'"),
        ({"cmd": 1, "direction": ""}, "MSP direction must be one of '<', '>', '!', got ''"),
        ({"cmd": 1, "direction": "<>"}, "MSP direction must be one of '<', '>', '!', got '<>'"),
        ({"cmd": 1, "version": 3}, "MSP version must be 1 or 2, got 3"),
        ({"cmd": 1, "version": 0}, "MSP version must be 1 or 2, got 0"),
        ({"cmd": 1, "payload": bytes(0x10000)}, "MSP payload of 65536 bytes exceeds 65535"),
        (
            {"cmd": 1, "payload": bytes(0x10000), "version": 2},
            "MSP payload of 65536 bytes exceeds 65535",
        ),
    ],
)
def test_encode_rejects_invalid_arguments(kwargs: dict[str, Any], match: str) -> None:
    """Bad ids, flags, directions, versions and oversized payloads raise MspEncodeError."""
    with pytest.raises(MspEncodeError, match=re.escape(match)):
        encode(**kwargs)


def test_encode_error_is_a_value_error() -> None:
    """MspEncodeError is a ValueError, so generic callers can catch it."""
    with pytest.raises(ValueError, match="MSP v1 command id"):
        encode(300)
