"""RcCommand: validation, presets, channel order, stick helpers and the RC frame fast path."""

from __future__ import annotations

import dataclasses
import re
from typing import Any, Final

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navlab.msp import HeadingMode, MspEncodeError, Parser, RcCommand, command_frame
from navlab.msp.messages import SetRawRc, decode, rc_frame
from navlab.msp.rc import RC_MAX, RC_MID, RC_MIN

SETTINGS = settings(max_examples=100, deadline=None, database=None, derandomize=True)

NAMES: Final = ("roll", "pitch", "throttle", "yaw", "aux1", "aux2", "aux3", "aux4")
channel = st.integers(RC_MIN, RC_MAX)
rc_commands = st.builds(RcCommand, *[channel] * 8)
presets = st.sampled_from((RcCommand.disarmed, RcCommand.arming, RcCommand.armed_neutral))
options = st.fixed_dictionaries(
    {
        "alt_hold": st.booleans(),
        "heading": st.sampled_from(HeadingMode),
        "developer": st.booleans(),
    }
)


# -- validation ------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("value", [RC_MIN - 1, RC_MAX + 1, 0, -1500, 65535])
def test_out_of_range_channel_is_rejected(name: str, value: int) -> None:
    """Any channel outside 1000..2000 µs raises MspEncodeError naming it."""
    match = re.escape(f"RC channel {name}={value} outside 1000..2000 µs")
    with pytest.raises(MspEncodeError, match=match):
        RcCommand(**{name: value})


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("value", [1500.0, 1500.5, "1500", None, True, False])
def test_non_int_channel_is_rejected(name: str, value: Any) -> None:
    """Floats, strings, None and bools are refused with MspEncodeError naming the channel."""
    match = re.escape(f"RC channel {name} must be an int, got {value!r}")
    with pytest.raises(MspEncodeError, match=match):
        RcCommand(**{name: value})


@pytest.mark.parametrize("value", [RC_MIN, RC_MID, RC_MAX])
def test_limits_are_accepted(value: int) -> None:
    """1000, 1500 and 2000 µs are valid on every channel."""
    rc = RcCommand(*[value] * 8)
    assert rc.channels == (value,) * 8


def test_int_subclasses_are_accepted() -> None:
    """An IntEnum such as HeadingMode is an int and is accepted as a channel value."""
    assert RcCommand(aux1=HeadingMode.MAG_HOLD).aux1 == 1200


def test_rc_command_is_frozen() -> None:
    """RcCommand is immutable."""
    rc = RcCommand()
    with pytest.raises(dataclasses.FrozenInstanceError):
        rc.roll = 1600  # type: ignore[misc]


# -- presets ---------------------------------------------------------------------------
def test_defaults_are_the_disarmed_frame() -> None:
    """The default RcCommand is the documented safe idle frame."""
    expected = (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1000)
    assert RcCommand().channels == expected
    assert RcCommand.disarmed().channels == expected


def test_preset_channel_values() -> None:
    """disarmed, arming and armed_neutral send the documented µs values."""
    assert RcCommand.disarmed().channels == (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1000)
    assert RcCommand.arming().channels == (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1500)
    assert RcCommand.armed_neutral().channels == (1500, 1500, 1500, 1500, 1800, 1000, 1500, 1500)
    manual = RcCommand.armed_neutral(alt_hold=False)
    assert manual.channels == (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1500)


@SETTINGS
@given(preset=presets, opts=options)
def test_preset_options(preset: Any, opts: dict[str, Any]) -> None:
    """alt_hold, heading and developer set AUX3, AUX1 and AUX2 in every preset."""
    rc = preset(**opts)
    assert rc.aux1 == opts["heading"].value
    assert rc.aux2 == (1500 if opts["developer"] else 1000)
    assert rc.aux3 == (1500 if opts["alt_hold"] else 1000)
    assert rc.alt_hold is opts["alt_hold"]
    assert (rc.roll, rc.pitch, rc.yaw) == (RC_MID, RC_MID, RC_MID)


@SETTINGS
@given(opts=options)
def test_arm_switch_and_throttle_per_preset(opts: dict[str, Any]) -> None:
    """Only arming presets set the ARM switch; throttle is low except armed_neutral in alt-hold."""
    disarmed = RcCommand.disarmed(**opts)
    arming = RcCommand.arming(**opts)
    neutral = RcCommand.armed_neutral(**opts)
    assert not disarmed.arm_switch
    assert disarmed.aux4 == 1000
    assert arming.arm_switch
    assert arming.aux4 == 1500
    assert neutral.arm_switch
    assert disarmed.throttle == arming.throttle == RC_MIN
    assert neutral.throttle == (RC_MID if opts["alt_hold"] else RC_MIN)
    assert dataclasses.replace(arming, aux4=1000) == disarmed


def test_heading_modes() -> None:
    """HeadingMode values are the AUX1 µs the firmware expects."""
    assert [m.value for m in HeadingMode] == [1200, 1500, 1800]
    assert RcCommand.disarmed(heading=HeadingMode.HEADFREE).aux1 == 1500


@pytest.mark.parametrize(
    ("aux", "armed", "alt"),
    [(1000, False, False), (1299, False, False), (1300, True, True), (2000, True, True)],
)
def test_switch_thresholds(aux: int, armed: bool, alt: bool) -> None:
    """AUX3/AUX4 at or above 1300 µs select altitude hold / the ARM box."""
    rc = RcCommand(aux3=aux, aux4=aux)
    assert rc.arm_switch is armed
    assert rc.alt_hold is alt


# -- channels --------------------------------------------------------------------------
@SETTINGS
@given(rc=rc_commands)
def test_channels_round_trip(rc: RcCommand) -> None:
    """from_channels(rc.channels) == rc, and channels are in wire order."""
    assert RcCommand.from_channels(rc.channels) == rc
    assert RcCommand.from_channels(list(rc.channels)) == rc
    assert rc.channels == tuple(getattr(rc, name) for name in NAMES)


@SETTINGS
@given(values=st.lists(channel, max_size=8))
def test_from_channels_fills_missing_with_defaults(values: list[int]) -> None:
    """Missing trailing channels take the defaults."""
    rc = RcCommand.from_channels(values)
    assert rc.channels == (*values, *RcCommand().channels[len(values) :])


def test_from_channels_rejects_extra_and_invalid() -> None:
    """Nine channels, or a channel out of range, raise MspEncodeError."""
    with pytest.raises(MspEncodeError, match="RcCommand has 8 channels, got 9"):
        RcCommand.from_channels([1500] * 9)
    with pytest.raises(MspEncodeError, match=re.escape("RC channel yaw=2500 outside")):
        RcCommand.from_channels([1500, 1500, 1000, 2500])


# -- stick helpers ---------------------------------------------------------------------
@SETTINGS
@given(
    rc=rc_commands,
    sticks=st.fixed_dictionaries(
        {},
        optional={"roll": channel, "pitch": channel, "throttle": channel, "yaw": channel},
    ),
)
def test_with_sticks(rc: RcCommand, sticks: dict[str, int]) -> None:
    """with_sticks replaces only the given sticks and never the switches."""
    out = rc.with_sticks(**sticks)
    for name in NAMES:
        assert getattr(out, name) == sticks.get(name, getattr(rc, name))
    assert out.channels[4:] == rc.channels[4:]


def test_with_sticks_validates() -> None:
    """with_sticks builds a validated RcCommand."""
    with pytest.raises(MspEncodeError, match=re.escape("RC channel pitch=2001 outside")):
        RcCommand.armed_neutral().with_sticks(pitch=2001)
    assert RcCommand.armed_neutral().with_sticks(pitch=1600).pitch == 1600


@SETTINGS
@given(rc=rc_commands)
def test_neutral(rc: RcCommand) -> None:
    """neutral() centres roll/pitch/yaw, throttle 1500 only in alt-hold, switches kept."""
    out = rc.neutral()
    assert (out.roll, out.pitch, out.yaw) == (RC_MID, RC_MID, RC_MID)
    assert out.throttle == (RC_MID if rc.alt_hold else rc.throttle)
    assert out.channels[4:] == rc.channels[4:]
    assert out.neutral() == out


# -- the RC frame ----------------------------------------------------------------------
@SETTINGS
@given(rc=rc_commands)
def test_rc_frame_equals_command_frame(rc: RcCommand) -> None:
    """The rc_frame fast path gives the same bytes as command_frame(SetRawRc.of(rc))."""
    wire = rc_frame(rc)
    assert wire == command_frame(SetRawRc.of(rc))
    (frame,) = Parser().feed(wire)
    message = decode(frame.cmd, frame.payload)
    assert isinstance(message, SetRawRc)
    assert message.command() == rc


def test_rc_frame_docstring_example() -> None:
    """The example in rc_frame's docstring holds."""
    rc = RcCommand(throttle=1500, aux1=1200, aux3=1500, aux4=1200)
    assert rc_frame(rc).hex()[-6:] == "b004ea"
