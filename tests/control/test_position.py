"""Tests of the position controller: stick mapping, tilt limit, climb quantiser, modes."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navlab.control import (
    ControllerConfig,
    PidGains,
    PositionController,
    ThrottleMode,
)
from navlab.msp import HeadingMode, RcCommand

ZERO = np.zeros(3)


def p_only(kp_xy: float = 100.0, kp_z: float = 1.0, **kwargs: object) -> ControllerConfig:
    """A proportional-only config (exact stick values)."""
    xy = PidGains(kp=kp_xy, derivative_tau_s=0.0)
    z = PidGains(kp=kp_z, derivative_tau_s=0.0)
    return ControllerConfig(x=xy, y=xy, z=z, **kwargs)  # type: ignore[arg-type]


def world_demand_from_sticks(rc: RcCommand, yaw_rad: float) -> np.ndarray:
    """The world-frame stick demand the firmware acts on (the simulator's convention)."""
    forward = rc.pitch - 1500
    left = -(rc.roll - 1500)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([c * forward - s * left, s * forward + c * left])


@pytest.mark.parametrize(
    ("yaw", "pitch", "roll"),
    [
        (0.0, 1600, 1500),  # facing +x: forward
        (math.pi / 2, 1500, 1600),  # facing +y: world +x is to the right → roll right
        (math.pi, 1400, 1500),  # facing −x: backward
        (-math.pi / 2, 1500, 1400),  # facing −y: world +x is to the left
    ],
)
def test_world_x_demand_maps_through_yaw(yaw: float, pitch: int, roll: int) -> None:
    """A +x world error of 1 m at kp 100 µs/m gives 100 µs along world +x, whatever the yaw."""
    ctl = PositionController(p_only())
    out = ctl.update([1.0, 0.0, 1.0], [0.0, 0.0, 1.0], ZERO, yaw, 0.0)
    assert (out.rc.pitch, out.rc.roll) == (pitch, roll)
    np.testing.assert_allclose(out.u_world, [100.0, 0.0, 0.0])


def test_world_y_demand_at_zero_yaw_is_roll_left() -> None:
    """+y world is the drone's left at ψ = 0: roll below 1500."""
    ctl = PositionController(p_only())
    out = ctl.update([0.0, 0.5, 1.0], [0.0, 0.0, 1.0], ZERO, 0.0, 0.0)
    assert (out.rc.pitch, out.rc.roll) == (1500, 1450)


@settings(max_examples=80, deadline=None)
@given(
    yaw=st.floats(-4.0, 4.0),
    ex=st.floats(-1.5, 1.5),
    ey=st.floats(-1.5, 1.5),
)
def test_sticks_reproduce_the_world_demand(yaw: float, ex: float, ey: float) -> None:
    """Rotating the sticks back through ψ gives the world demand (to rounding)."""
    ctl = PositionController(p_only())
    out = ctl.update([ex, ey, 1.0], [0.0, 0.0, 1.0], ZERO, yaw, 0.0)
    np.testing.assert_allclose(world_demand_from_sticks(out.rc, yaw), out.u_world[:2], atol=1.0)


def test_tilt_vector_is_limited_and_keeps_direction() -> None:
    """A large diagonal error is cut to the tilt limit along the same direction."""
    ctl = PositionController(p_only(kp_xy=1000.0))
    out = ctl.update([3.0, 4.0, 1.0], [0.0, 0.0, 1.0], ZERO, 0.0, 0.0)
    assert np.hypot(*out.u_world[:2]) == pytest.approx(230.0)
    np.testing.assert_allclose(out.u_world[:2], [138.0, 184.0])
    assert (out.rc.pitch, out.rc.roll) == (1638, 1316)
    assert out.terms[0].saturated
    assert out.terms[1].saturated


def test_tilt_saturation_stops_xy_integrators() -> None:
    """While the tilt vector is limited, the x/y integrators do not wind up."""
    xy = PidGains(kp=200.0, ki=100.0, output_min=-230.0, output_max=230.0)
    config = ControllerConfig(x=xy, y=xy, z=PidGains(kp=1.0))
    ctl = PositionController(config)
    for k in range(500):
        ctl.update([1.0, 1.0, 1.0], [0.0, 0.0, 1.0], ZERO, 0.0, k / 100)
    assert ctl.pids[0].integral == pytest.approx(0.0, abs=1.0)
    assert ctl.pids[1].integral == pytest.approx(0.0, abs=1.0)


def test_velocity_drives_the_derivative_and_feedforward() -> None:
    """D acts on the given velocity; a feedforward velocity turns it into a velocity error."""
    xy = PidGains(kp=0.0, kd=200.0, derivative_tau_s=0.0)
    config = ControllerConfig(x=xy, y=xy, z=PidGains(kp=0.0))
    ctl = PositionController(config)
    out = ctl.update(ZERO, ZERO, [0.5, 0.0, 0.0], 0.0, 0.0)
    assert out.rc.pitch == 1400
    out = ctl.update(
        ZERO, ZERO, [0.5, 0.0, 0.0], 0.0, 0.01, feedforward_velocity_m_s=[0.5, 0.25, 0.0]
    )
    assert (out.rc.pitch, out.rc.roll) == (1500, 1450)


def climb_from_throttle(throttle: int, config: ControllerConfig) -> float:
    """The firmware's climb rate for a throttle stick (m/s); 0 inside the deadband."""
    offset = throttle - 1500
    return 0.0 if abs(offset) <= config.alt_deadband_us else offset * config.climb_per_us


@pytest.mark.parametrize("rate", [0.004, 0.03, -0.05, 0.09, -0.1])
def test_climb_quantiser_averages_to_the_requested_rate(rate: float) -> None:
    """Small demands pass the deadband as ±r_min pulses whose average is the demand."""
    config = p_only(kp_z=1.0)
    ctl = PositionController(config)
    dt, n = 1 / 120, 1200
    commanded = 0.0
    pulse_frames: list[int] = []
    run = 0
    for k in range(n):
        out = ctl.update([0.0, 0.0, 1.0 + rate], [0.0, 0.0, 1.0], ZERO, 0.0, k * dt)
        assert out.rc.throttle in {1500, 1541, 1459}
        commanded += climb_from_throttle(out.rc.throttle, config) * dt
        if out.rc.throttle != 1500:
            run += 1
        elif run:
            pulse_frames.append(run)
            run = 0
    wanted = rate * (n - 1) * dt
    assert commanded == pytest.approx(wanted, abs=2 * config.climb_min_m_s * config.climb_pulse_s)
    assert pulse_frames  # at least one complete pulse
    assert min(pulse_frames) * dt >= config.climb_pulse_s - 1e-9


def test_large_climb_demand_maps_linearly_and_clips() -> None:
    """|r| ≥ r_min: throttle 1500 + r/climb_per_us, clipped at the climb limit."""
    ctl = PositionController(p_only(kp_z=1.0))
    assert ctl.update([0, 0, 1.5], [0, 0, 1.0], ZERO, 0.0, 0.0).rc.throttle == 1700
    assert ctl.update([0, 0, 0.8], [0, 0, 1.0], ZERO, 0.0, 0.01).rc.throttle == 1420
    out = ctl.update([0, 0, 9.0], [0, 0, 1.0], ZERO, 0.0, 0.02)
    assert out.rc.throttle == 1820
    assert out.u_world[2] == pytest.approx(0.8)
    assert out.rc.aux3 == 1500


def test_minimum_climb_rate_is_one_microsecond_outside_the_deadband() -> None:
    """r_min = 41 µs · 0.0025 m/s/µs: a demand of exactly r_min leaves the band."""
    config = p_only(kp_z=1.0)
    assert config.climb_min_m_s == pytest.approx(0.1025)
    ctl = PositionController(config)
    assert ctl.update([0, 0, 1.1025], [0, 0, 1.0], ZERO, 0.0, 0.0).rc.throttle == 1541


def test_manual_mode_adds_pid_to_hover_estimate() -> None:
    """MANUAL: throttle = hover + kp·e (µs), alt hold off, clipped to 1000..2000."""
    xy = PidGains(kp=100.0)
    config = ControllerConfig(x=xy, y=xy, z=PidGains(kp=400.0), throttle_mode=ThrottleMode.MANUAL)
    ctl = PositionController(config)
    out = ctl.update([0, 0, 1.1], [0, 0, 1.0], ZERO, 0.0, 0.0)
    assert out.rc.throttle == 1590
    assert out.rc.aux3 == 1000
    assert out.u_world[2] == pytest.approx(40.0)
    out = ctl.update([0, 0, 3.0], [0, 0, 1.0], ZERO, 0.0, 0.01)
    assert out.rc.throttle == 2000
    assert out.u_world[2] == pytest.approx(450.0)


def test_manual_hover_adaptation_keeps_output_and_survives_reset() -> None:
    """The z integral moves into the hover estimate; the output is unchanged by the move."""
    xy = PidGains(kp=100.0)
    z = PidGains(kp=0.0, ki=100.0, output_min=-300.0, output_max=300.0)
    base = ControllerConfig(x=xy, y=xy, z=z, throttle_mode=ThrottleMode.MANUAL)
    adapt = replace(base, hover_adapt_per_s=0.5)
    plain, adapting = PositionController(base), PositionController(adapt)
    for k in range(300):
        a = plain.update([0, 0, 1.1], [0, 0, 1.0], ZERO, 0.0, k * 0.01)
        b = adapting.update([0, 0, 1.1], [0, 0, 1.0], ZERO, 0.0, k * 0.01)
        assert abs(a.rc.throttle - b.rc.throttle) <= 1
    assert adapting.hover_throttle_us > 1550.0 + 10.0
    adapting.reset(3.0)
    out = adapting.update([0, 0, 1.0], [0, 0, 1.0], ZERO, 0.0, 3.0)
    assert out.rc.throttle == round(adapting.hover_throttle_us)


def test_neutral_is_armed_centred_alt_hold() -> None:
    """neutral(): ARM on, sticks centred, alt hold on, the configured heading mode."""
    for mode in (ThrottleMode.ALT_HOLD, ThrottleMode.MANUAL):
        ctl = PositionController(
            replace(ControllerConfig.default(), throttle_mode=mode), heading=HeadingMode.HEADFREE
        )
        rc = ctl.neutral()
        assert rc == RcCommand.armed_neutral(alt_hold=True, heading=HeadingMode.HEADFREE)
        assert (rc.roll, rc.pitch, rc.throttle, rc.yaw) == (1500, 1500, 1500, 1500)
        assert rc.arm_switch
        assert rc.alt_hold


def test_frames_carry_arm_and_heading_switches() -> None:
    """Every output frame is armed, developer mode off, yaw centred, AUX1 = heading mode."""
    ctl = PositionController(ControllerConfig.default(), heading=HeadingMode.MAG_HOLD)
    rc = ctl.update([1, 2, 1], [0, 0, 1], ZERO, 0.3, 0.0).rc
    assert (rc.yaw, rc.aux1, rc.aux2, rc.aux4) == (1500, 1200, 1000, 1500)


@settings(max_examples=100, deadline=None)
@given(
    data=st.lists(
        st.tuples(
            st.floats(-20.0, 20.0), st.floats(-20.0, 20.0), st.floats(-20.0, 20.0),
            st.floats(-10.0, 10.0), st.floats(-10.0, 10.0), st.floats(-10.0, 10.0),
            st.floats(-7.0, 7.0), st.floats(0.0, 0.2),
        ),
        min_size=1,
        max_size=30,
    ),
    mode=st.sampled_from(list(ThrottleMode)),
)  # fmt: skip
def test_channels_are_integers_in_range(data: list[tuple[float, ...]], mode: ThrottleMode) -> None:
    """Any inputs give integer channels in 1000..2000 and sticks within the tilt limit."""
    ctl = PositionController(ControllerConfig.default(mode))
    t = 0.0
    for ex, ey, ez, vx, vy, vz, yaw, dt in data:
        t += dt
        rc = ctl.update([ex, ey, ez], ZERO, [vx, vy, vz], yaw, t).rc
        assert all(isinstance(c, int) and 1000 <= c <= 2000 for c in rc.channels)
        assert abs(rc.roll - 1500) <= 230
        assert abs(rc.pitch - 1500) <= 230


def test_reset_clears_or_keeps_integrators() -> None:
    """reset() zeroes the integrators; keep_integral=True keeps the learned trim."""
    ctl = PositionController(ControllerConfig.default())
    for k in range(200):
        ctl.update([0.02, -0.02, 1.0], [0.0, 0.0, 1.0], ZERO, 0.0, k / 120)
    trim = (ctl.pids[0].integral, ctl.pids[1].integral)
    assert trim[0] > 0.0 > trim[1]
    ctl.reset(10.0, keep_integral=True)
    assert (ctl.pids[0].integral, ctl.pids[1].integral) == pytest.approx(trim)
    ctl.reset()
    assert [p.integral for p in ctl.pids] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("tilt_limit_us", 0.0),
        ("tilt_limit_us", 600.0),
        ("climb_per_us", 0.0),
        ("alt_deadband_us", -1),
        ("alt_deadband_us", 40.0),
        ("throttle_mode", "turbo"),
        ("climb_limit_m_s", 0.05),
        ("climb_limit_m_s", 2.0),
        ("climb_pulse_s", -0.1),
        ("hover_throttle_us", 900.0),
        ("hover_adapt_per_s", -1.0),
    ],
)
def test_config_validation_names_the_field(field: str, value: object) -> None:
    """Bad config values raise ValueError naming the field."""
    with pytest.raises(ValueError, match=field):
        replace(ControllerConfig.default(), **{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"setpoint_m": [0.0, 0.0]}, "setpoint_m"),
        ({"position_m": [0.0, math.nan, 0.0]}, "position_m"),
        ({"velocity_m_s": np.zeros((3, 1))}, "velocity_m_s"),
        ({"feedforward_velocity_m_s": [1.0]}, "feedforward_velocity_m_s"),
        ({"yaw_rad": math.inf}, "yaw_rad"),
    ],
)
def test_update_validates_arguments(kwargs: dict[str, object], match: str) -> None:
    """Wrong shapes or non-finite values raise ValueError naming the argument."""
    args: dict[str, object] = {
        "setpoint_m": ZERO,
        "position_m": ZERO,
        "velocity_m_s": ZERO,
        "yaw_rad": 0.0,
        "t_s": 0.0,
    }
    args.update(kwargs)
    ctl = PositionController(ControllerConfig.default())
    with pytest.raises(ValueError, match=match):
        ctl.update(**args)  # type: ignore[arg-type]
