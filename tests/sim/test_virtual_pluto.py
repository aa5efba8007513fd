"""The virtual Pluto answers MSP byte for byte as Magis does."""

from __future__ import annotations

import struct

import pytest

from navlab.msp import Frame, MspId, Parser, RcCommand, encode
from navlab.msp.messages import (
    Analog,
    BoardInfo,
    FcVariant,
    SetCommand,
    Status,
    command_frame,
    rc_frame,
)
from navlab.msp.variants import FirmwareVariant
from navlab.sim import Fleet, VirtualPluto


def _exchange(pluto: VirtualPluto, data: bytes) -> list[Frame]:
    return Parser().feed(pluto.handle(data))


@pytest.fixture
def pluto() -> VirtualPluto:
    """A virtual Pluto for drone 1 of a two-drone fleet."""
    return VirtualPluto(Fleet([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), 1)


def test_identity_replies(pluto: VirtualPluto) -> None:
    """FC_VARIANT is the 5-byte 'MAGIS'; BOARD_INFO has Magis's length prefix."""
    (variant,) = _exchange(pluto, encode(MspId.FC_VARIANT))
    assert variant.direction == ">"
    assert variant.payload == b"MAGIS"
    assert FcVariant.from_payload(variant.payload).variant is FirmwareVariant.MAGIS
    (board,) = _exchange(pluto, encode(MspId.BOARD_INFO))
    assert board.payload[:2] == struct.pack("<H", 7)
    assert BoardInfo.from_payload(board.payload).identifier == "PRIMUSX"
    (api,) = _exchange(pluto, encode(MspId.API_VERSION))
    assert api.payload == bytes((0, 2, 0))


def test_set_commands_get_empty_acks(pluto: VirtualPluto) -> None:
    """SET_RAW_RC and SET_COMMAND are acknowledged with `$M> 00 cmd cmd`."""
    out = pluto.handle(rc_frame(RcCommand.disarmed()) + command_frame(SetCommand(0)))
    assert out == bytes.fromhex("24 4d 3e 00 c8 c8") + bytes.fromhex("24 4d 3e 00 d9 d9")


def test_unknown_id_gets_error_reply(pluto: VirtualPluto) -> None:
    """An id the firmware does not know is answered `$M! 00 cmd cmd`."""
    assert pluto.handle(encode(216, b"\x00" * 8)) == bytes.fromhex("24 4d 21 00 d8 d8")


def test_rc_reaches_only_its_drone(pluto: VirtualPluto) -> None:
    """Channels sent to drone 1 land in drone 1's firmware, not drone 0's."""
    rc = RcCommand.disarmed().with_sticks(pitch=1620)
    pluto.handle(rc_frame(rc))
    fleet = pluto.backend
    assert isinstance(fleet, Fleet)
    fleet.step()
    assert fleet.rc[1].tolist() == list(rc.channels)
    assert fleet.rc[0, 1] == 1500


def test_drops_v2_oversize_and_replies(pluto: VirtualPluto) -> None:
    """MSP v2 frames, payloads over 64 bytes and `>` frames are ignored silently."""
    assert pluto.handle(encode(101, version=2)) == b""
    assert pluto.handle(encode(200, bytes(66))) == b""
    assert pluto.handle(encode(101, direction=">")) == b""


def test_status_and_analog_layouts(pluto: VirtualPluto) -> None:
    """STATUS is 11 bytes with ACC|BARO|MAG; ANALOG is Magis's 7-byte layout."""
    (status,) = _exchange(pluto, encode(MspId.STATUS))
    assert len(status.payload) == 11
    decoded = Status.from_payload(status.payload, FirmwareVariant.MAGIS)
    assert decoded.sensors == 0b111
    assert not decoded.armed
    (analog,) = _exchange(pluto, encode(MspId.ANALOG))
    assert len(analog.payload) == 7
    assert 3.0 < Analog.from_payload(analog.payload).voltage_v <= 4.2


def test_eeprom_write_refused_while_armed() -> None:
    """EEPROM_WRITE is an error while armed and acknowledged when disarmed."""
    fleet = Fleet([[0.0, 0.0, 0.0]])
    pluto = VirtualPluto(fleet, 0)
    assert pluto.handle(encode(MspId.EEPROM_WRITE)) == bytes.fromhex("24 4d 3e 00 fa fa")
    pluto.handle(rc_frame(RcCommand.disarmed()))
    fleet.step()
    pluto.handle(rc_frame(RcCommand.arming()))
    fleet.step()
    assert fleet.readout(0).armed
    assert pluto.handle(encode(MspId.EEPROM_WRITE)) == bytes.fromhex("24 4d 21 00 fa fa")


def test_split_requests_are_reassembled(pluto: VirtualPluto) -> None:
    """A request split across reads is answered once complete."""
    frame = encode(MspId.ATTITUDE)
    assert pluto.handle(frame[:3]) == b""
    (reply,) = _exchange(pluto, frame[3:])
    assert reply.cmd == MspId.ATTITUDE
    assert len(reply.payload) == 6
