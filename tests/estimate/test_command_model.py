"""The stick → horizontal acceleration model: the firmware's curve, delay, tilt lag, drag."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.estimate.command_model import CommandModel, CommandModelConfig, stick_tilt_rad
from navlab.sim.firmware import FirmwareParams, stick_to_tilt_rad

G = 9.80665
STILL = np.zeros(3)


def _settled(roll_us: int = 1500, pitch_us: int = 1500, yaw_rad: float = 0.0) -> CommandModel:
    model = CommandModel()
    model.command(0.0, roll_us=roll_us, pitch_us=pitch_us, yaw_rad=yaw_rad)
    return model


@pytest.mark.parametrize(
    ("rc_us", "deg"),
    [(1500, 0.0), (1525, 1.6), (1550, 3.2), (1600, 6.6), (1650, 11.4), (1700, 16.2)],
)
def test_stick_tilt_is_the_firmware_table(rc_us: int, deg: float) -> None:
    """The reference notes' table (pluto_and_msp.md §5.9), both signs."""
    c = CommandModelConfig()
    assert math.degrees(stick_tilt_rad(rc_us, c)) == pytest.approx(deg, abs=1e-9)
    assert math.degrees(stick_tilt_rad(3000 - rc_us, c)) == pytest.approx(-deg, abs=1e-9)


def test_stick_tilt_saturates_at_20_degrees() -> None:
    c = CommandModelConfig()
    for rc in (1725, 1800, 2000, 2500):
        assert stick_tilt_rad(rc, c) == pytest.approx(math.radians(20.0))
        assert stick_tilt_rad(3000 - rc, c) == pytest.approx(-math.radians(20.0))


def test_stick_tilt_agrees_with_the_simulated_firmware() -> None:
    """Written from the notes, it gives the simulator's setpoint for every stick value."""
    rc = np.arange(900, 2101)
    ours = np.array([stick_tilt_rad(int(r), CommandModelConfig()) for r in rc])
    np.testing.assert_allclose(ours, stick_to_tilt_rad(rc, FirmwareParams()), atol=1e-12)


def test_centred_sticks_give_no_acceleration() -> None:
    model = _settled()
    np.testing.assert_array_equal(model.acceleration(0.0, 1.0, STILL), np.zeros(3))
    np.testing.assert_array_equal(model.acceleration(2.0, 2.0, STILL), np.zeros(3))


def test_a_new_model_is_level() -> None:
    np.testing.assert_array_equal(CommandModel().acceleration(0.0, 0.5, STILL), np.zeros(3))


def test_pitch_forward_accelerates_along_the_heading() -> None:
    """Pitch 1600 (6.6°), settled: g·tan 6.6° ≈ 1.13 m/s² along the nose, none across."""
    want = G * math.tan(math.radians(6.6))
    a = _settled(pitch_us=1600).acceleration(2.0, 2.1, STILL)
    np.testing.assert_allclose(a, [want, 0.0, 0.0], atol=1e-9)
    a = _settled(pitch_us=1400).acceleration(2.0, 2.1, STILL)
    np.testing.assert_allclose(a, [-want, 0.0, 0.0], atol=1e-9)
    # nose along +y: forward is world +y
    a = _settled(pitch_us=1600, yaw_rad=0.5 * math.pi).acceleration(2.0, 2.1, STILL)
    np.testing.assert_allclose(a, [0.0, want, 0.0], atol=1e-9)


def test_roll_right_accelerates_to_the_right() -> None:
    """Roll > 1500 moves the drone to its right: −y for a nose along +x.

    The position controller's convention, ``roll = 1500 − left``.
    """
    want = G * math.tan(math.radians(6.6))
    a = _settled(roll_us=1600).acceleration(2.0, 2.1, STILL)
    np.testing.assert_allclose(a, [0.0, -want, 0.0], atol=1e-9)
    a = _settled(roll_us=1600, yaw_rad=0.5 * math.pi).acceleration(2.0, 2.1, STILL)
    np.testing.assert_allclose(a, [want, 0.0, 0.0], atol=1e-9)


def test_a_frame_acts_only_once_it_arrives() -> None:
    """Nothing before the frame's act time; a first-order rise after it."""
    model = CommandModel()
    model.command(0.1, roll_us=1500, pitch_us=1725, yaw_rad=0.0)
    np.testing.assert_array_equal(model.acceleration(0.0, 0.1, STILL), np.zeros(3))
    tau = CommandModelConfig().tau_att_s
    full = math.radians(20.0)
    # instantaneous tilt one time constant in: (1 − 1/e) of the step
    a = model.acceleration(0.1 + tau, 0.1 + tau, STILL)
    assert a[0] == pytest.approx(G * math.tan(full * (1.0 - math.exp(-1.0))), rel=1e-9)
    # the mean over the first τ: the mean tilt is full·(1 − (1 − e⁻¹)) = full/e
    a = model.acceleration(0.1, 0.1 + tau, STILL)
    assert a[0] == pytest.approx(G * math.tan(full / math.e), rel=1e-9)


def test_advance_does_not_change_the_prediction() -> None:
    """The state is the command history only: advancing keeps the same future."""
    model = CommandModel()
    for k in range(12):  # a stick ramp, 120 Hz frames acting 60 ms later
        model.command(k / 120 + 0.06, roll_us=1500 - 10 * k, pitch_us=1500 + 15 * k, yaw_rad=0.3)
    before = model.acceleration(0.05, 0.2, STILL)
    model.advance(0.05)
    assert model.t_s == pytest.approx(0.05)
    np.testing.assert_allclose(model.acceleration(0.05, 0.2, STILL), before, rtol=1e-12)


def test_acceleration_leaves_the_model_unchanged() -> None:
    model = _settled(pitch_us=1650)
    first = model.acceleration(0.0, 0.3, STILL)
    model.acceleration(0.1, 5.0, STILL)
    assert model.t_s == 0.0
    np.testing.assert_array_equal(model.acceleration(0.0, 0.3, STILL), first)


def test_drag_opposes_the_velocity() -> None:
    """Centred sticks at 1 m/s along x: −(b + c·1 m/s)·1 m/s = −0.75 m/s²."""
    a = _settled().acceleration(1.0, 1.1, np.array([1.0, 0.0, 0.3]))
    np.testing.assert_allclose(a, [-0.75, 0.0, 0.0], atol=1e-12)


def test_terminal_speed_at_full_tilt_is_about_3_m_s() -> None:
    """Thrust of 20° balances drag at ≈ 2.9 m/s (the notes' prototype: 2.91 m/s)."""
    model = _settled(pitch_us=1800)
    v = 2.91
    a = model.acceleration(5.0, 5.1, np.array([v, 0.0, 0.0]))
    assert abs(a[0]) < 0.02


def test_frames_out_of_order_act_in_order() -> None:
    """A frame dated before the previous one (the delay estimate shrank) acts after it."""
    model = CommandModel()
    model.command(0.2, roll_us=1500, pitch_us=1700, yaw_rad=0.0)
    model.command(0.1, roll_us=1500, pitch_us=1500, yaw_rad=0.0)  # moved to 0.2: replaces
    np.testing.assert_allclose(model.acceleration(3.0, 3.1, STILL), np.zeros(3), atol=1e-12)


def test_bad_input_is_refused() -> None:
    model = CommandModel()
    with pytest.raises(ValueError, match="finite"):
        model.command(math.nan, roll_us=1500, pitch_us=1500, yaw_rad=0.0)
    with pytest.raises(ValueError, match="velocity_m_s"):
        model.acceleration(0.0, 1.0, [0.0, 0.0])
    with pytest.raises(ValueError, match="tau_att_s"):
        CommandModelConfig(tau_att_s=-0.1)
    with pytest.raises(ValueError, match="rc_rate"):
        CommandModelConfig(rc_rate=300)
