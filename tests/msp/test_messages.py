"""The message catalogue: wire and value round trips per firmware variant, decode(), errors."""

from __future__ import annotations

import dataclasses
import math
import re
import struct
from typing import Any, Final

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navlab.msp import MspDecodeError, MspEncodeError, MspId, PlutoCommand, RcCommand, encode
from navlab.msp.messages import (
    CATALOGUE,
    FSI_ARMED,
    FSI_LOW_BATTERY,
    SENSOR_ACC,
    SENSOR_BARO,
    SENSOR_MAG,
    AccCalibration,
    AccTrim,
    Altitude,
    Analog,
    ApiVersion,
    Attitude,
    BoardInfo,
    BuildInfo,
    CommandState,
    Debug,
    EepromWrite,
    FcVariant,
    FcVersion,
    FlightStatus,
    MagCalibration,
    MaxAlt,
    Message,
    Motor,
    RawImu,
    RawMessage,
    RcChannels,
    SetAccTrim,
    SetCommand,
    SetMaxAlt,
    SetRawRc,
    Status,
    command_frame,
    decode,
    request_frame,
)
from navlab.msp.variants import FirmwareVariant

V = FirmwareVariant
SETTINGS = settings(max_examples=25, deadline=None, database=None, derandomize=True)

VARIANTS: Final = (V.MAGIS, V.MAGIS_V2, V.BETAFLIGHT, V.INAV)
PLUTO: Final = (V.MAGIS, V.MAGIS_V2)
NOT_PLUTO: Final = (V.BETAFLIGHT, V.INAV, V.CLEANFLIGHT)
PLUTO_ONLY_IDS: Final = (123, 124, 217, 218, 255)
PLUTO_ONLY: Final[frozenset[type[Message]]] = frozenset(
    {MaxAlt, SetMaxAlt, CommandState, FlightStatus, SetCommand}
)
EMPTY: Final = (AccCalibration, MagCalibration, EepromWrite)
DECIDEG: Final = math.pi / 1800.0
DEG: Final = math.pi / 180.0
EPS: Final = 1e-9

u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
i16 = st.integers(-0x8000, 0x7FFF)
i32 = st.integers(-(2**31), 2**31 - 1)


def floats(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Finite floats in [lo, hi]."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def ascii_bytes(min_size: int = 0, max_size: int = 16) -> st.SearchStrategy[bytes]:
    """Bytes 0..127 (what ASCII text fields carry)."""
    return st.lists(st.integers(0, 0x7F), min_size=min_size, max_size=max_size).map(bytes)


def ascii_text(min_size: int = 0, max_size: int = 16) -> st.SearchStrategy[str]:
    """ASCII strings, NUL included."""
    return ascii_bytes(min_size, max_size).map(lambda b: b.decode("ascii"))


def packed(fmt: str, *parts: st.SearchStrategy[int]) -> st.SearchStrategy[bytes]:
    """``struct.pack(fmt, ...)`` of the drawn values."""
    return st.tuples(*parts).map(lambda values: struct.pack(fmt, *values))


def words(code: str, element: st.SearchStrategy[int]) -> st.SearchStrategy[bytes]:
    """A variable-length little-endian array of 16-bit words."""
    return st.lists(element, max_size=18).map(lambda v: struct.pack(f"<{len(v)}{code}", *v))


def betaflight_analog(
    centivolts: int, drawn: int, rssi: int, centiamps: int, *, legacy: int | None = None
) -> bytes:
    """MSP_ANALOG as Betaflight's msp.c writes it (legacy byte: (cV + 5) / 10, max 255)."""
    legacy = min((centivolts + 5) // 10, 255) if legacy is None else legacy
    return struct.pack("<BHHhH", legacy, drawn, rssi, centiamps, centivolts)


def wire(cls: type[Message], variant: FirmwareVariant) -> st.SearchStrategy[bytes] | None:
    """Payloads this firmware variant sends for ``cls`` (None: the message does not exist there)."""
    if cls in PLUTO_ONLY and not variant.is_pluto:
        return None
    if cls in EMPTY:
        return st.just(b"")
    if cls is ApiVersion:
        return packed("<3B", u8, u8, u8)
    if cls is FcVersion:  # three bytes, or (Betaflight 2025.12 on) + the version as text
        text = ascii_bytes(min_size=1, max_size=16).map(lambda b: bytes((len(b),)) + b)
        return st.tuples(packed("<3B", u8, u8, u8), st.one_of(st.just(b""), text)).map(b"".join)
    if cls is FcVariant:
        return ascii_bytes(max_size=8)
    if cls is BoardInfo:
        if variant.is_pluto:
            return st.tuples(ascii_bytes(max_size=24), u16, st.binary(max_size=8)).map(
                lambda t: struct.pack("<H", len(t[0])) + t[0] + struct.pack("<H", t[1]) + t[2]
            )
        return st.tuples(ascii_bytes(4, 4), u16, st.binary(max_size=8)).map(
            lambda t: t[0] + struct.pack("<H", t[1]) + t[2]
        )
    if cls is BuildInfo:
        return ascii_bytes(26, 26)
    if cls is Status:
        return st.tuples(packed("<HHHIB", u16, u16, u16, u32, u8), st.binary(max_size=12)).map(
            b"".join
        )
    if cls is RawImu:
        return packed("<9h", *[i16] * 9)
    if cls is Motor:
        return words("h", i16) if variant.is_pluto else words("H", u16)
    if cls in (RcChannels, SetRawRc):
        return words("H", u16)
    if cls is Debug:
        return words("h", i16)
    if cls is Attitude:
        return packed("<3h", i16, i16, i16)
    if cls is Altitude:
        return st.one_of(packed("<ih", i32, i16), packed("<ihi", i32, i16, i32))
    if cls is Analog:
        if variant is V.MAGIS_V2:
            return packed("<4HBB", u16, u16, u16, u16, u8, u8)
        if variant is V.BETAFLIGHT:
            # Centivolts ending in 5 are test_analog_betaflight_legacy_voltage_byte's business.
            centivolts = u16.map(lambda c: c - 1 if c % 10 == 5 else c)
            return st.tuples(centivolts, u16, u16, i16).map(lambda t: betaflight_analog(*t))
        return packed("<BHHh", u8, u16, u16, i16)  # Magis and INAV: 7 bytes
    if cls in (MaxAlt, SetMaxAlt, FlightStatus):
        return packed("<H", u16)
    if cls is CommandState:
        return packed("<HB", u16, u8)
    if cls in (AccTrim, SetAccTrim):
        return packed("<2h", i16, i16)
    if cls is SetCommand:
        return u8.map(lambda c: bytes((c, 0)))
    raise AssertionError(f"no wire strategy for {cls.__name__}")


def values(cls: type[Message], variant: FirmwareVariant) -> st.SearchStrategy[Any] | None:
    """Messages (field values) that fit this variant's wire layout of ``cls``."""
    if cls in PLUTO_ONLY and not variant.is_pluto:
        return None
    if cls in EMPTY:
        return st.just(cls())
    if cls is ApiVersion:
        return st.builds(cls, u8, u8, u8)
    if cls is FcVersion:
        return st.builds(cls, u8, u8, u8, st.none() | ascii_text(min_size=1, max_size=16))
    if cls is FcVariant:
        return st.builds(FcVariant, ascii_text(max_size=8))
    if cls is BoardInfo:
        name = ascii_text(max_size=24) if variant.is_pluto else ascii_text(4, 4)
        return st.builds(BoardInfo, name, u16, st.binary(max_size=8))
    if cls is BuildInfo:
        return st.builds(BuildInfo, ascii_text(11, 11), ascii_text(8, 8), ascii_text(7, 7))
    if cls is Status:
        extra = st.binary(max_size=8)
        if variant.is_pluto:
            return st.builds(Status, st.none(), u16, u16, u16, u32, u8, extra, st.just(variant))
        cycle = floats(0.0, 0.0655)
        return st.builds(Status, cycle, st.none(), u16, u16, u32, u8, extra, st.just(variant))
    if cls is RawImu:
        triple = st.tuples(i16, i16, i16)
        return st.builds(RawImu, triple, triple, triple)
    if cls is Motor:
        element = i16 if variant.is_pluto else u16
        return st.builds(Motor, st.lists(element, max_size=8).map(tuple))
    if cls is RcChannels:
        return st.builds(RcChannels, st.lists(u16, max_size=12).map(tuple), st.just(variant))
    if cls is SetRawRc:
        return st.builds(SetRawRc, st.lists(u16, max_size=12).map(tuple))
    if cls is Debug:
        return st.builds(Debug, st.lists(i16, max_size=8).map(tuple))
    if cls is Attitude:
        return st.builds(Attitude, floats(-math.pi, math.pi), floats(-1.5, 1.5), floats(0, 6.28))
    if cls is Altitude:
        metres = floats(-1e6, 1e6)
        return st.builds(Altitude, metres, floats(-300, 300), st.none() | metres)
    if cls is Analog:
        if variant is V.MAGIS_V2:
            return st.builds(
                Analog,
                voltage_v=floats(0, 65.5),
                drawn_mah=u16,
                current_a=floats(0, 65.5),
                remaining_mah=u16,
                state_of_charge=floats(0, 2.55),
                battery_warning=st.integers(0, 2),
            )
        top = 655.0 if variant is V.BETAFLIGHT else 25.5
        return st.builds(
            Analog,
            voltage_v=floats(0, top),
            drawn_mah=u16,
            rssi=st.integers(0, 1023),
            current_a=floats(-327.6, 327.6),
        )
    if cls in (MaxAlt, SetMaxAlt):
        return st.builds(cls, floats(0, 655.3))
    if cls is CommandState:
        return st.builds(CommandState, u16, u8)
    if cls is FlightStatus:
        return st.builds(FlightStatus, u16)
    if cls in (AccTrim, SetAccTrim):
        return st.builds(cls, floats(-0.5, 0.5), floats(-0.5, 0.5))
    if cls is SetCommand:
        return st.builds(SetCommand, u8)
    raise AssertionError(f"no value strategy for {cls.__name__}")


def tolerances(cls: type[Message], variant: FirmwareVariant) -> dict[str, float]:
    """Half the firmware resolution of each float field (others must match exactly)."""
    if cls is Status:
        return {"cycle_time_s": 0.5e-6}
    if cls is Attitude:
        return {"roll_rad": DECIDEG / 2, "pitch_rad": DECIDEG / 2, "heading_rad": DEG / 2}
    if cls is Altitude:
        return {"altitude_m": 0.005, "vario_m_s": 0.005, "baro_altitude_m": 0.005}
    if cls is Analog:
        volt = {V.MAGIS_V2: 0.0005, V.BETAFLIGHT: 0.005}.get(variant, 0.05)
        amp = 0.0005 if variant is V.MAGIS_V2 else 0.005
        return {"voltage_v": volt, "current_a": amp, "state_of_charge": 0.005}
    if cls in (MaxAlt, SetMaxAlt):
        return {"max_altitude_m": 0.005}
    if cls in (AccTrim, SetAccTrim):
        return {"pitch_rad": DECIDEG / 2, "roll_rad": DECIDEG / 2}
    return {}


CASES: Final = [
    pytest.param(cls, variant, id=f"{cls.__name__}-{variant.name}")
    for cls in CATALOGUE.values()
    for variant in VARIANTS
    if wire(cls, variant) is not None
]


def assert_matches(decoded: Any, original: Any, tol: dict[str, float]) -> None:
    """Field by field: floats within ``tol``, everything else equal."""
    assert type(decoded) is type(original)
    for field in dataclasses.fields(original):
        got, want = getattr(decoded, field.name), getattr(original, field.name)
        if field.name in tol and want is not None:
            assert got == pytest.approx(want, abs=tol[field.name] + EPS), field.name
        else:
            assert got == want, field.name


# -- the catalogue ---------------------------------------------------------------------
def test_catalogue_is_keyed_by_id() -> None:
    """Every catalogue entry is filed under its own id; every MspId but SET_MOTOR has one."""
    assert all(int(cls.ID) == cmd for cmd, cls in CATALOGUE.items())
    assert set(MspId) - {CATALOGUE[c].ID for c in CATALOGUE} == {MspId.SET_MOTOR}
    assert {cls.ID for cls in PLUTO_ONLY} == set(PLUTO_ONLY_IDS)


def test_every_message_has_round_trip_cases() -> None:
    """Each message is round-tripped on all four variants, or on both Pluto ones if Pluto-only."""
    for cls in CATALOGUE.values():
        covered = {variant for variant in VARIANTS if wire(cls, variant) is not None}
        assert covered == (set(PLUTO) if cls in PLUTO_ONLY else set(VARIANTS)), cls.__name__
        assert all(values(cls, v) is not None for v in covered), cls.__name__


@pytest.mark.parametrize(("cls", "variant"), CASES)
@SETTINGS
@given(data=st.data())
def test_wire_payload_round_trips(
    cls: type[Message], variant: FirmwareVariant, data: st.DataObject
) -> None:
    """A payload the firmware sends decodes and re-encodes to the same bytes; decode() agrees."""
    strategy = wire(cls, variant)
    assert strategy is not None
    payload = data.draw(strategy, label="payload")
    message = cls.from_payload(payload, variant)
    assert type(message) is cls
    assert message.to_payload(variant) == payload
    assert decode(int(cls.ID), payload, variant) == message
    assert command_frame(message, variant) == encode(int(cls.ID), payload)


@pytest.mark.parametrize(("cls", "variant"), CASES)
@SETTINGS
@given(data=st.data())
def test_value_round_trips(
    cls: type[Message], variant: FirmwareVariant, data: st.DataObject
) -> None:
    """A message encodes and decodes back to itself, floats up to the firmware resolution."""
    strategy = values(cls, variant)
    assert strategy is not None
    message = data.draw(strategy, label="message")
    decoded = cls.from_payload(message.to_payload(variant), variant)
    assert_matches(decoded, message, tolerances(cls, variant))


# -- decode() --------------------------------------------------------------------------
@pytest.mark.parametrize("cmd", [0, 6, 100, 103, 111, 150, 199, 214, 253])
@pytest.mark.parametrize("variant", list(FirmwareVariant))
def test_unknown_ids_decode_raw(cmd: int, variant: FirmwareVariant) -> None:
    """Ids without a decoder (including SET_MOTOR) come back as RawMessage, payload as bytes."""
    assert cmd not in CATALOGUE
    raw = decode(cmd, bytearray(b"\x01\x02\x03"), variant)  # type: ignore[arg-type]
    assert raw == RawMessage(cmd, b"\x01\x02\x03")
    assert isinstance(raw, RawMessage)
    assert type(raw.payload) is bytes


@pytest.mark.parametrize("cmd", PLUTO_ONLY_IDS)
@pytest.mark.parametrize("variant", NOT_PLUTO)
def test_pluto_only_ids_are_raw_elsewhere(cmd: int, variant: FirmwareVariant) -> None:
    """Ids 123, 124, 217, 218, 255 are RawMessage on Cleanflight-family firmware, any payload."""
    for payload in (b"", b"\x01", b"\x01\x02", bytes(range(20))):
        assert decode(cmd, payload, variant) == RawMessage(cmd, payload)


@pytest.mark.parametrize("cmd", PLUTO_ONLY_IDS)
@pytest.mark.parametrize("variant", [V.MAGIS, V.MAGIS_V2, V.UNKNOWN])
def test_pluto_only_ids_decode_on_pluto(cmd: int, variant: FirmwareVariant) -> None:
    """On Pluto firmware (and an unidentified one) the Pluto-only ids decode to their class."""
    payload = {
        123: b"\x10\x27",
        124: b"\x01\x00\x01",
        217: b"\x02",
        218: b"\x10\x27",
        255: b"\x00\x01",
    }
    message = decode(cmd, payload[cmd], variant)
    assert type(message) is CATALOGUE[cmd]


def test_decode_examples() -> None:
    """Hand-made payloads decode to the expected SI values."""
    assert decode(108, struct.pack("<3h", 450, -900, 90)) == Attitude(
        450 * DECIDEG, -900 * DECIDEG, 90 * DEG
    )
    assert decode(109, struct.pack("<ih", 123, -45)) == Altitude(1.23, -0.45)
    assert decode(109, struct.pack("<ihi", 123, -45, 130), V.INAV) == Altitude(1.23, -0.45, 1.30)
    assert decode(110, struct.pack("<BHHh", 37, 100, 900, 150)) == Analog(3.7, 100, 900, 1.5)
    assert decode(110, betaflight_analog(1234, 5, 6, -7), V.BETAFLIGHT) == Analog(
        12.34, 5, 6, -0.07
    )
    v2 = struct.pack("<4HBB", 3850, 1200, 300, 500, 62, 1)
    assert decode(110, v2, V.MAGIS_V2) == Analog(3.85, 300, None, 1.2, 500, 0.62, 1)
    assert decode(124, b"\x01\x00\x01") == CommandState(PlutoCommand.TAKE_OFF, 1)
    assert decode(217, b"\x02") == SetCommand(PlutoCommand.LAND)
    identifier = decode(2, b"BTFL")
    assert isinstance(identifier, FcVariant)
    assert identifier.variant is V.BETAFLIGHT


def test_analog_layout_selection() -> None:
    """Which MSP_ANALOG layout is read depends on the variant and the payload length."""
    legacy9 = struct.pack("<BHHhH", 37, 0, 0, 0, 412)
    v2 = struct.pack("<4HBB", 3850, 0, 0, 0, 0, 0)

    def volts(payload: bytes, variant: FirmwareVariant) -> float:
        message = decode(110, payload, variant)
        assert isinstance(message, Analog)
        return message.voltage_v

    assert volts(legacy9, V.MAGIS) == pytest.approx(3.7)
    assert volts(legacy9, V.UNKNOWN) == pytest.approx(4.12)
    assert volts(v2, V.UNKNOWN) == pytest.approx(3.85)
    assert volts(legacy9[:7], V.MAGIS_V2) == pytest.approx(3.7)
    assert volts(v2, V.MAGIS) == pytest.approx(1.0)  # Magis reads the low byte 0x0A as 0.1 V


def test_analog_betaflight_legacy_voltage_byte() -> None:
    """Betaflight's first MSP_ANALOG byte is (centivolts + 5) / 10, clamped to 255 (msp.c)."""
    wrong = []
    for centivolts in range(2600):
        message = Analog.from_payload(betaflight_analog(centivolts, 0, 0, 0), V.BETAFLIGHT)
        legacy = message.to_payload(V.BETAFLIGHT)[0]
        if legacy != min((centivolts + 5) // 10, 255):
            wrong.append((centivolts, legacy))
    assert wrong == [], f"{len(wrong)} voltages, e.g. {wrong[:5]} (centivolts, byte sent)"


def test_analog_magis_voltage_saturates() -> None:
    """The Magis 0.1 V byte saturates at 25.5 V like the firmware's constrain()."""
    assert Analog(30.0).to_payload(V.MAGIS)[0] == 255
    assert Analog(30.0).to_payload(V.BETAFLIGHT)[7:] == struct.pack("<H", 3000)


def test_set_command_accepts_one_byte_and_sends_two() -> None:
    """SET_COMMAND decodes 1- or 2-byte payloads and always sends a u16."""
    assert SetCommand.from_payload(b"\x01") == SetCommand.from_payload(b"\x01\x00")
    assert SetCommand(PlutoCommand.BACK_FLIP).to_payload() == b"\x03\x00"


def test_build_info_pads_and_truncates() -> None:
    """BUILD_INFO fields are NUL-padded or cut to 11, 8 and 7 characters."""
    payload = BuildInfo("Jan 1 2024", "12:00", "0123456789").to_payload()
    assert payload == b"Jan 1 2024\x0012:00\x00\x00\x000123456"
    assert BuildInfo.from_payload(payload + b"extra") == BuildInfo(
        "Jan 1 2024\x00", "12:00\x00\x00\x00", "0123456"
    )


def test_board_info_layouts() -> None:
    """Magis prefixes the board name with its length; Betaflight sends four characters."""
    assert BoardInfo("PLUTO", 2).to_payload(V.MAGIS) == b"\x05\x00PLUTO\x02\x00"
    assert BoardInfo("S405", 1, b"\x00").to_payload(V.BETAFLIGHT) == b"S405\x01\x00\x00"
    with pytest.raises(MspEncodeError, match="board identifier must be 4 characters, got 'PLUTO'"):
        BoardInfo("PLUTO").to_payload(V.BETAFLIGHT)


def test_fc_version_and_variant_helpers() -> None:
    """FcVersion prints as x.y.z; FcVariant names its firmware family."""
    assert str(FcVersion(4, 5, 1)) == "4.5.1"
    # Betaflight 2025.12's msp.c: year - 2000, month, patch, then sbufWritePString(version).
    betaflight = FcVersion.from_payload(bytes((25, 12, 2, 9)) + b"2025.12.2", V.BETAFLIGHT)
    assert betaflight == FcVersion(25, 12, 2, "2025.12.2")
    assert str(betaflight) == "2025.12.2"
    assert FcVariant("MAGIS V2").variant is V.MAGIS_V2
    assert FcVariant("INAV").variant is V.INAV
    assert FcVariant("XXXX").variant is V.UNKNOWN


@pytest.mark.parametrize(
    ("identifier", "variant"),
    [
        ("MAGIS", V.MAGIS),
        ("MAGIS V2", V.MAGIS_V2),
        ("magis v2\x00\x00", V.MAGIS_V2),
        ("MAGISV2", V.MAGIS_V2),
        ("MAGIS X", V.MAGIS),
        ("BTFL", V.BETAFLIGHT),
        ("INAV ", V.INAV),
        ("CLFL", V.CLEANFLIGHT),
        ("", V.UNKNOWN),
        ("ARDU", V.UNKNOWN),
        (None, V.UNKNOWN),
    ],
)
def test_variant_from_identifier(identifier: str | None, variant: FirmwareVariant) -> None:
    """FC_VARIANT strings map to firmware families, ignoring case and trailing NULs/spaces."""
    assert FirmwareVariant.from_identifier(identifier) is variant


def test_variant_properties() -> None:
    """Pluto firmware reports RC as R, P, T, Y; Cleanflight-family as R, P, Y, T."""
    assert [v for v in FirmwareVariant if v.is_pluto] == [V.MAGIS, V.MAGIS_V2]
    assert V.MAGIS.rc_order == ("roll", "pitch", "throttle", "yaw")
    assert V.INAV.rc_order == ("roll", "pitch", "yaw", "throttle")


def test_rc_channels_named_and_command() -> None:
    """MSP_RC channels are named in each firmware's order and clipped into an RcCommand."""
    eight = (1400, 1450, 1100, 1600, 1200, 1000, 1500, 1500)
    magis = RcChannels(eight, V.MAGIS)
    assert magis.named()["throttle"] == 1100
    assert magis.command() == RcCommand.from_channels(eight)
    flight = RcChannels(eight, V.BETAFLIGHT)
    assert flight.named()["throttle"] == 1600
    assert flight.command().channels == (1400, 1450, 1600, 1100, 1200, 1000, 1500, 1500)
    wide = RcChannels((900, 2100, 1000, 1500, 1500, 1500, 1500, 1500, 1700, 1800), V.MAGIS)
    assert list(wide.named())[-2:] == ["aux5", "aux6"]
    assert wide.command().channels[:2] == (1000, 2000)


def test_rc_channels_command_with_few_channels_keeps_names() -> None:
    """With three channels reported in Betaflight order (R, P, Y), the third one is yaw."""
    command = RcChannels((1400, 1450, 1600), V.BETAFLIGHT).command()
    assert (command.roll, command.pitch, command.yaw) == (1400, 1450, 1600)
    assert command.throttle == RcCommand().throttle


def test_set_raw_rc_and_rc_command() -> None:
    """SetRawRc.of(rc) carries rc's wire-order channels, and command() gives rc back."""
    rc = RcCommand.armed_neutral().with_sticks(roll=1600)
    assert SetRawRc.of(rc).channels_us == rc.channels
    assert SetRawRc.of(rc).command() == rc
    with pytest.raises(MspEncodeError, match=re.escape("RC channel roll=900 outside 1000..2000")):
        SetRawRc((900,)).command()


def test_status_boxes_magis() -> None:
    """Magis box bits follow its sensor-dependent box list; flight indicators are readable."""
    sensors = SENSOR_ACC | SENSOR_BARO | SENSOR_MAG
    # ARM 0, ANGLE 1, HORIZON 2, BARO 3, MAG 4, HEADFREE 5, HEADADJ 6
    status = Status(None, 1 << FSI_ARMED, 0, sensors, 0b0101011, variant=V.MAGIS)
    assert status.armed
    assert status.angle_mode is True
    assert status.alt_hold is True
    assert status.mag_hold is False
    assert status.headfree is True
    assert status.indicator(FSI_ARMED) is True
    assert status.indicator(FSI_LOW_BATTERY) is False
    no_baro = Status(None, 0, 0, SENSOR_ACC | SENSOR_MAG, 0b1000, variant=V.MAGIS)
    assert no_baro.alt_hold is None
    assert no_baro.mag_hold is True  # without BARO, MAG moves down to bit 3


def test_status_boxes_betaflight() -> None:
    """On Betaflight ARM is bit 0, ANGLE bit 1 with an accelerometer; no Magis indicators."""
    status = Status.from_payload(struct.pack("<HHHIB", 125, 0, SENSOR_ACC, 0b11, 0), V.BETAFLIGHT)
    assert status.cycle_time_s == pytest.approx(125e-6)
    assert status.armed
    assert status.angle_mode is True
    assert status.alt_hold is None
    assert status.indicator(FSI_ARMED) is None
    assert Status(None, None, 0, 0, 0b10, variant=V.INAV).angle_mode is None


def test_command_state_running() -> None:
    """A command is running only if it is not NONE and its status is RUNNING."""
    assert CommandState(PlutoCommand.TAKE_OFF, 1).running
    assert not CommandState(PlutoCommand.TAKE_OFF, 0).running
    assert not CommandState(PlutoCommand.NONE, 1).running


def test_request_and_command_frames() -> None:
    """request_frame() is the empty v1 request; command_frame() carries the variant's payload."""
    assert request_frame(MspId.STATUS) == encode(101)
    analog = Analog(12.3, 1, 2, 0.5)
    assert command_frame(analog, V.BETAFLIGHT) == encode(110, analog.to_payload(V.BETAFLIGHT))
    assert command_frame(EepromWrite()) == encode(250)


# -- errors ----------------------------------------------------------------------------
DECODE_ERRORS: Final = [
    (ApiVersion, b"\x00", V.MAGIS, "MSP_API_VERSION payload must be at least 3 bytes, got 1"),
    (FcVersion, b"\x01\x02", V.MAGIS, "MSP_FC_VERSION payload must be at least 3 bytes, got 2"),
    (BoardInfo, b"\x05\x00", V.MAGIS, "MSP_BOARD_INFO payload must be at least 4 bytes, got 2"),
    (BoardInfo, b"\x05\x00AB", V.MAGIS, "MSP_BOARD_INFO payload must be at least 9 bytes, got 4"),
    (
        BoardInfo,
        b"ABCD\x01",
        V.BETAFLIGHT,
        "MSP_BOARD_INFO payload must be at least 6 bytes, got 5",
    ),
    (BuildInfo, bytes(25), V.MAGIS, "MSP_BUILD_INFO payload must be at least 26 bytes, got 25"),
    (Status, bytes(10), V.MAGIS, "MSP_STATUS payload must be at least 11 bytes, got 10"),
    (RawImu, bytes(17), V.MAGIS, "MSP_RAW_IMU payload must be 18 bytes, got 17"),
    (Motor, bytes(3), V.MAGIS, "MSP_MOTOR payload must have an even length, got 3"),
    (RcChannels, bytes(15), V.BETAFLIGHT, "MSP_RC payload must have an even length, got 15"),
    (Attitude, bytes(5), V.MAGIS, "MSP_ATTITUDE payload must be 6 bytes, got 5"),
    (Altitude, bytes(8), V.INAV, "MSP_ALTITUDE payload must be 6 bytes, got 8"),
    (Analog, bytes(6), V.MAGIS, "MSP_ANALOG payload must be at least 7 bytes, got 6"),
    (Analog, bytes(6), V.MAGIS_V2, "MSP_ANALOG payload must be at least 7 bytes, got 6"),
    (MaxAlt, bytes(3), V.MAGIS, "MSP_MAX_ALT payload must be 2 bytes, got 3"),
    (SetMaxAlt, bytes(1), V.MAGIS, "MSP_SET_MAX_ALT payload must be 2 bytes, got 1"),
    (CommandState, bytes(2), V.MAGIS, "MSP_COMMAND payload must be 3 bytes, got 2"),
    (FlightStatus, bytes(1), V.MAGIS_V2, "MSP_FLIGHT_STATUS payload must be 2 bytes, got 1"),
    (AccTrim, bytes(3), V.MAGIS, "MSP_ACC_TRIM payload must be 4 bytes, got 3"),
    (SetAccTrim, bytes(5), V.MAGIS, "MSP_SET_ACC_TRIM payload must be 4 bytes, got 5"),
    (Debug, bytes(7), V.MAGIS, "MSP_DEBUG payload must have an even length, got 7"),
    (SetRawRc, bytes(15), V.MAGIS, "MSP_SET_RAW_RC payload must have an even length, got 15"),
    (SetCommand, b"", V.MAGIS, "MSP_SET_COMMAND payload must be 1 or 2 bytes, got 0"),
    (SetCommand, bytes(3), V.MAGIS, "MSP_SET_COMMAND payload must be 1 or 2 bytes, got 3"),
    (AccCalibration, b"\x00", V.MAGIS, "MSP_ACC_CALIBRATION payload must be 0 bytes, got 1"),
    (MagCalibration, b"\x00", V.MAGIS, "MSP_MAG_CALIBRATION payload must be 0 bytes, got 1"),
    (EepromWrite, b"\x00\x00", V.MAGIS, "MSP_EEPROM_WRITE payload must be 0 bytes, got 2"),
]


@pytest.mark.parametrize(
    ("cls", "payload", "variant", "match"),
    DECODE_ERRORS,
    ids=[f"{c.__name__}-{len(p)}-{v.name}" for c, p, v, _ in DECODE_ERRORS],
)
def test_wrong_length_raises_decode_error(
    cls: type[Message], payload: bytes, variant: FirmwareVariant, match: str
) -> None:
    """Payloads of the wrong length raise MspDecodeError naming the message and the lengths."""
    with pytest.raises(MspDecodeError, match=re.escape(match)):
        cls.from_payload(payload, variant)
    with pytest.raises(MspDecodeError, match=re.escape(match)):
        decode(int(cls.ID), payload, variant)


ENCODE_ERRORS: Final = [
    (ApiVersion(256, 0, 0), V.MAGIS, "protocol=256 does not fit u8"),
    (FcVersion(1, -1, 0), V.MAGIS, "minor=-1 does not fit u8"),
    (BoardInfo("PLUT", 0x10000), V.MAGIS, "hardware_revision=65536 does not fit u16"),
    (Status(None, 0x10000, 0, 0, 0), V.MAGIS, "indicators=65536 does not fit u16"),
    (Status(0.07, None, 0, 0, 0), V.BETAFLIGHT, "cycle_time_us=70000"),
    (Status(None, 0, 0, 0, 2**32), V.MAGIS, "box_flags=4294967296 does not fit u32"),
    (Status(None, 0, 0, 0, 0, 256), V.MAGIS, "profile=256 does not fit u8"),
    (RawImu((0, 0, 40000), (0, 0, 0), (0, 0, 0)), V.MAGIS, "imu=40000 does not fit int16"),
    (RcChannels((70000,)), V.MAGIS, "channel=70000 does not fit u16"),
    (SetRawRc((1500, -1)), V.MAGIS, "channel=-1 does not fit u16"),
    (Attitude(100.0, 0.0, 0.0), V.MAGIS, "roll=57295.7"),
    (Attitude(0.0, 0.0, -600.0), V.MAGIS, "heading=-34377.4"),
    (Altitude(3e7, 0.0), V.MAGIS, "altitude_m=30000000.0 does not fit int32 cm"),
    (Altitude(0.0, 400.0), V.MAGIS, "vario=40000.0 does not fit int16"),
    (Analog(-1.0), V.MAGIS, "voltage_dv=-10.0 does not fit u16"),
    (Analog(70.0), V.MAGIS_V2, "voltage_mv=70000.0 does not fit u16"),
    (Analog(3.7, current_a=400.0), V.MAGIS, "current_ca=40000.0 does not fit int16"),
    (Analog(3.7, current_a=-1.0), V.MAGIS_V2, "current_ma=-1000.0 does not fit u16"),
    (Analog(700.0), V.BETAFLIGHT, "voltage_cv=70000.0 does not fit u16"),
    (Analog(3.7, state_of_charge=3.0), V.MAGIS_V2, "state_of_charge=300.0 does not fit u8"),
    (MaxAlt(700.0), V.MAGIS, "max_altitude_cm=70000.0 does not fit u16"),
    (SetMaxAlt(-1.0), V.MAGIS, "max_altitude_cm=-100.0 does not fit u16"),
    (CommandState(1, 256), V.MAGIS, "status=256 does not fit u8"),
    (FlightStatus(0x10000), V.MAGIS, "bits=65536 does not fit u16"),
    (AccTrim(60.0, 0.0), V.MAGIS, "pitch=34377.4"),
    (SetAccTrim(0.0, -60.0), V.MAGIS, "roll=-34377.4"),
    (Debug((0, -40000)), V.MAGIS, "debug=-40000 does not fit int16"),
    (SetCommand(256), V.MAGIS, "command=256 does not fit u8"),
]


@pytest.mark.parametrize(
    ("message", "variant", "match"),
    ENCODE_ERRORS,
    ids=[f"{type(m).__name__}-{i}" for i, (m, _, _) in enumerate(ENCODE_ERRORS)],
)
def test_values_that_do_not_fit_raise_encode_error(
    message: Message, variant: FirmwareVariant, match: str
) -> None:
    """Values outside the wire field raise MspEncodeError naming the field."""
    with pytest.raises(MspEncodeError, match=re.escape(match)):
        message.to_payload(variant)
    with pytest.raises(MspEncodeError, match=re.escape(match)):
        command_frame(message, variant)


@pytest.mark.parametrize(
    ("message", "variant"),
    [
        (Motor((40000,)), V.MAGIS),
        (Motor((1500, -1)), V.BETAFLIGHT),
        (Motor((70000,)), V.INAV),
    ],
    ids=["int16-magis", "negative-betaflight", "u16-inav"],
)
def test_motor_values_that_do_not_fit_raise_encode_error(
    message: Message, variant: FirmwareVariant
) -> None:
    """MOTOR outputs outside the variant's int16/u16 raise MspEncodeError like other fields."""
    with pytest.raises(MspEncodeError, match="does not fit"):
        message.to_payload(variant)


def test_baro_altitude_that_does_not_fit_raises_encode_error() -> None:
    """An INAV barometric altitude beyond int32 cm raises MspEncodeError like altitude_m."""
    with pytest.raises(MspEncodeError, match="does not fit int32"):
        Altitude(0.0, 0.0, baro_altitude_m=3e7).to_payload(V.INAV)


@pytest.mark.parametrize(
    ("message", "variant", "match"),
    [
        (FcVariant("MAGİS"), V.MAGIS, "identifier"),
        (BoardInfo("PLUTØ"), V.MAGIS, "identifier"),
        (BoardInfo("S4Ø5"), V.BETAFLIGHT, "identifier"),
        (BuildInfo("Déc 1 2024", "12:00:00", "abcdef0"), V.MAGIS, "date"),
    ],
    ids=["fc-variant", "board-magis", "board-betaflight", "build-date"],
)
def test_non_ascii_text_raises_encode_error(
    message: Message, variant: FirmwareVariant, match: str
) -> None:
    """Text fields are ASCII on the wire; other characters raise MspEncodeError naming the field."""
    with pytest.raises(MspEncodeError, match=match):
        message.to_payload(variant)


def test_errors_are_value_errors() -> None:
    """Both MSP errors are ValueErrors, so generic callers can catch them."""
    assert issubclass(MspDecodeError, ValueError)
    assert issubclass(MspEncodeError, ValueError)
