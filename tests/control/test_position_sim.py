"""Closed loop against the simulator with the default gains: hover hold, trim, a 1 m step.

Ground-truth state (no camera) at 120 Hz through the modelled Wi-Fi link (40 ± 10 ms
latency, 1 % loss) and the 45 Hz RC stream, with the simulator's default noise: a 1°
accelerometer level error that drifts an uncontrolled drone away (the integrators
must cancel it), baro noise and bias, and band-limited air turbulence. The step and
trim tests switch the turbulence off: at ≈ 2 cm RMS it would decide a 5 cm settling
band and blur a 0.1° trim, and they measure the controller, not the weather.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.control import ControllerConfig, PositionController
from navlab.msp import PlutoCommandStatus
from navlab.runtime.lockstep import SimTimeLink
from navlab.sim.firmware import stick_to_tilt_rad
from navlab.sim.params import LinkModelParams, SimParams
from navlab.sim.world import World, WorldSpec

CONTROL_HZ = 120.0
SETTLE_S = 5.0
HOVER_S = 15.0
STEP_S = 5.0
HOVER_M = np.array([0.0, 0.0, 1.0])
CALM = replace(
    SimParams(),
    drone=replace(SimParams().drone, turbulence_sigma_m_s2=0.0, turbulence_z_sigma_m_s2=0.0),
)


@dataclass(frozen=True, slots=True)
class Flight:
    """One closed-loop flight, sampled at the control rate from engaging the controller."""

    t_s: NDArray[np.float64]  # (T,), s
    pos_m: NDArray[np.float64]  # (T, 3) true positions, m
    setpoint_m: NDArray[np.float64]  # (T, 3), m
    rc: NDArray[np.int64]  # (T, 8) streamed channels, µs
    level_error_rad: NDArray[np.float64]  # (T, 2) roll, pitch level error (it random-walks)


def fly(seed: int, params: SimParams) -> Flight:
    """Take off, hover at HOVER_M, then step +1 m in x."""
    world = World(WorldSpec(), params, seed=seed)
    link = SimTimeLink(world, 0)
    tick = 0.005

    def run_until(t_end: float) -> None:
        while world.time_s < t_end - 1e-12:
            link.pump()
            world.run_until(min(world.time_s + tick, t_end))

    run_until(0.3)  # the firmware sees the disarmed stream first
    link.takeoff()
    run_until(0.5)
    while world.readout(0).command_status == PlutoCommandStatus.RUNNING and world.time_s < 8.0:
        run_until(world.time_s + 0.1)
    assert world.readout(0).command_status == PlutoCommandStatus.FINISHED

    ctl = PositionController(ControllerConfig.default())
    t0 = world.time_s
    n = round((SETTLE_S + HOVER_S + STEP_S) * CONTROL_HZ)
    times, positions, setpoints, frames, level = [], [], [], [], []
    for k in range(n):
        elapsed = world.time_s - t0
        setpoint = HOVER_M + (elapsed >= SETTLE_S + HOVER_S) * np.array([1.0, 0.0, 0.0])
        out = ctl.update(setpoint, world.fleet.pos[0], world.fleet.vel[0], 0.0, world.time_s)
        link.set_rc(out.rc)
        times.append(elapsed)
        positions.append(world.fleet.pos[0].copy())
        setpoints.append(setpoint)
        frames.append(out.rc.channels)
        level.append(world.fleet.true_tilt[0] - world.fleet.tilt[0])
        run_until(t0 + (k + 1) / CONTROL_HZ)
    assert not world.fleet.crashed[0]
    return Flight(
        np.array(times), np.array(positions), np.array(setpoints), np.array(frames), np.array(level)
    )


def hover_rms(flight: Flight) -> tuple[float, float]:
    """RMS horizontal and vertical error over the hover window, m."""
    m = (flight.t_s >= SETTLE_S) & (flight.t_s < SETTLE_S + HOVER_S)
    err = flight.pos_m[m] - flight.setpoint_m[m]
    rms_xy = math.sqrt(float(np.mean(err[:, 0] ** 2 + err[:, 1] ** 2)))
    return rms_xy, math.sqrt(float(np.mean(err[:, 2] ** 2)))


@pytest.fixture(scope="module", params=[0, 1, 2])
def flight(request: pytest.FixtureRequest) -> Flight:
    """One flight per seed with the default sim noise, turbulence included."""
    return fly(int(request.param), SimParams())


@pytest.fixture(scope="module", params=[0, 1])
def calm_flight(request: pytest.FixtureRequest) -> Flight:
    """One flight per seed without air turbulence (all other noise kept)."""
    return fly(int(request.param), CALM)


def test_hover_holds_the_setpoint(flight: Flight) -> None:
    """Over 15 s of hover in turbulence: RMS error under 3 cm horizontally, 1.5 cm vertically."""
    rms_xy, rms_z = hover_rms(flight)
    assert rms_xy < 0.03
    assert rms_z < 0.015


def test_hover_in_calm_air_is_millimetric(calm_flight: Flight) -> None:
    """Without turbulence the level error and link effects leave millimetres."""
    rms_xy, rms_z = hover_rms(calm_flight)
    assert rms_xy < 0.003
    assert rms_z < 0.015


def test_sticks_cancel_the_level_error(calm_flight: Flight) -> None:
    """In hover the mean commanded tilt cancels the accelerometer level error (integral's job)."""
    m = (calm_flight.t_s >= SETTLE_S) & (calm_flight.t_s < SETTLE_S + HOVER_S)
    firmware = SimParams().firmware
    roll_cmd = float(np.mean(stick_to_tilt_rad(calm_flight.rc[m, 0], firmware)))
    pitch_cmd = float(np.mean(stick_to_tilt_rad(calm_flight.rc[m, 1], firmware)))
    roll_err, pitch_err = np.mean(calm_flight.level_error_rad[m], axis=0)
    tol = math.radians(0.1)
    assert pitch_cmd == pytest.approx(-pitch_err, abs=tol)
    assert roll_cmd == pytest.approx(-roll_err, abs=tol)


def test_one_metre_step_settles_fast_without_much_overshoot(calm_flight: Flight) -> None:
    """+1 m in x: within 5 cm after at most 2.5 s, overshoot at most 10 %, y and z kept."""
    t_step = SETTLE_S + HOVER_S
    m = calm_flight.t_s >= t_step
    t = calm_flight.t_s[m] - t_step
    x = calm_flight.pos_m[m, 0] - (calm_flight.setpoint_m[m, 0] - 1.0)  # progress 0 → 1 m
    overshoot = max(0.0, float(x.max()) - 1.0)
    outside = np.flatnonzero(np.abs(x - 1.0) > 0.05)
    assert outside[-1] + 1 < len(t)
    settle = float(t[outside[-1] + 1])
    assert overshoot <= 0.10
    assert settle <= 2.5
    assert np.max(np.abs(calm_flight.pos_m[m, 1] - calm_flight.setpoint_m[m, 1])) < 0.03
    assert np.max(np.abs(calm_flight.pos_m[m, 2] - calm_flight.setpoint_m[m, 2])) < 0.05


def test_loop_tolerates_fifty_ms_more_latency() -> None:
    """Phase margin: with a 90 ms link (40 ms more than default) the hover stays stable."""
    slow = replace(SimParams(), link=LinkModelParams(latency_s=0.09))
    flight = fly(0, slow)
    rms_xy, _ = hover_rms(flight)
    assert rms_xy < 0.045
    t = flight.t_s >= SETTLE_S + HOVER_S
    assert float(np.max(flight.pos_m[t, 0])) < 1.15  # the step still overshoots < 15 %
