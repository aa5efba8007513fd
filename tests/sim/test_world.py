"""The world: determinism, collisions, link loss, climb rate, the ground robot's deck."""

from __future__ import annotations

import numpy as np
import pytest

from navlab.msp.ids import PlutoCommand
from navlab.sim import SimParams
from navlab.sim.world import ClosedPath, RobotSpec, SpeedProfile, World, WorldSpec

NEUTRAL = (1500, 1500, 1500, 1500, 1800, 1000, 1500, 1500)
DISARMED = (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1000)
QUIET = SimParams().noise_free()


def _stream(
    world: World, channels: tuple[int, ...] | list[tuple[int, ...]], seconds: float
) -> None:
    """Stream RC at 45 Hz to every drone for ``seconds``."""
    per_drone = channels if isinstance(channels, list) else [channels] * world.n
    end = world.time_s + seconds
    while world.time_s < end - 1e-9:
        for i, ch in enumerate(per_drone):
            world.fleet.deliver_rc(i, ch, world.time_s)
        world.step(1.0 / 45.0)


def _take_off(world: World) -> None:
    _stream(world, DISARMED, 0.1)
    _stream(world, NEUTRAL, 0.05)
    for i in range(world.n):
        assert world.receive_command(i, PlutoCommand.TAKE_OFF)
    _stream(world, NEUTRAL, 4.0)


def test_same_seed_same_trajectory_bit_for_bit() -> None:
    """Two worlds with one seed give identical state arrays; another seed differs."""

    def run(seed: int) -> np.ndarray:
        world = World(WorldSpec(drone_starts_m=((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))), seed=seed)
        _take_off(world)
        _stream(world, (1600, 1450, 1550, 1500, 1800, 1000, 1500, 1500), 2.0)
        return world.fleet.fx.copy()

    a, b, c = run(3), run(3), run(4)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_climb_rate_matches_firmware_formula() -> None:
    """Throttle 1700 in alt-hold climbs at (1700 − 1500)/4 = 50 cm/s."""
    world = World(params=QUIET)
    _take_off(world)
    _stream(world, (1500, 1500, 1700, 1500, 1800, 1000, 1500, 1500), 2.5)
    assert world.fleet.vel[0, 2] == pytest.approx(0.5, abs=0.01)
    _stream(world, (1500, 1500, 1300, 1500, 1800, 1000, 1500, 1500), 2.5)
    assert world.fleet.vel[0, 2] == pytest.approx(-0.5, abs=0.01)


def test_deadband_holds_altitude() -> None:
    """Throttle inside ±40 µs holds the altitude (noise-free sensors)."""
    world = World(params=QUIET)
    _take_off(world)
    _stream(world, NEUTRAL, 3.0)
    z0 = world.fleet.pos[0, 2]
    _stream(world, (1500, 1500, 1530, 1500, 1800, 1000, 1500, 1500), 4.0)
    assert world.fleet.pos[0, 2] == pytest.approx(z0, abs=0.03)


def test_link_loss_lands_and_disarms() -> None:
    """A silent RC stream mid-air, as Magis handles it (FirmwareParams, ref. [2]).

    Channels hold 0.5 + 0.6 s, then the RX-fail throttle 1200 in altitude hold descends
    at 75 cm/s; the failsafe's LAND follows at 2.3 s; touchdown, then disarmed.
    """
    world = World(params=QUIET)
    _take_off(world)
    fw = world.params.firmware
    assert fw.land_speed_m_s == pytest.approx(0.75)
    assert fw.link_loss_land_s == pytest.approx(2.3)
    z0 = world.fleet.pos[0, 2]
    assert world.readout(0).armed
    world.step(1.0)  # still the last sticks: holding
    assert world.fleet.pos[0, 2] == pytest.approx(z0, abs=0.03)
    assert not world.readout(0).signal_loss
    world.step(1.2)  # RX-fail throttle from 1.1 s: descending at about 0.75 m/s
    assert world.fleet.pos[0, 2] < z0 - 0.5
    assert world.readout(0).command != PlutoCommand.LAND
    world.step(0.2)
    r = world.readout(0)
    assert r.signal_loss
    assert r.command == PlutoCommand.LAND
    world.step(1.6)  # 4 s after the link went silent: on the floor
    assert world.fleet.pos[0, 2] < 0.02
    world.step(3.0)
    assert not world.readout(0).armed
    assert world.fleet.pos[0, 2] == pytest.approx(0.0, abs=1e-9)


def test_drones_flying_into_each_other_crash() -> None:
    """Two drones flown head-on are marked crashed, disarm and fall."""
    world = World(
        WorldSpec(
            drone_starts_m=((-0.6, 0.0, 0.0), (0.6, 0.0, 0.0)), drone_headings_rad=(0.0, np.pi)
        ),
        params=QUIET,
    )
    _take_off(world)
    forward = (1500, 1650, 1500, 1500, 1800, 1000, 1500, 1500)
    _stream(world, forward, 3.0)
    assert world.fleet.crashed.all()
    assert not world.fleet.armed.any()
    _stream(world, forward, 1.0)
    assert (world.fleet.pos[:, 2] < 1e-6).all()


def test_drone_on_robot_deck_rides_along() -> None:
    """A drone landed on the moving robot's deck stands at deck height and moves with it."""
    robot = RobotSpec(
        path=ClosedPath.circle(1.0), speed=SpeedProfile.constant(0.2), deck_height_m=0.12
    )
    world = World(WorldSpec(drone_starts_m=((1.0, 0.0, 0.3),), robot=robot), params=QUIET)
    world.step(1.0)  # disarmed: falls onto the deck
    assert world.fleet.pos[0, 2] == pytest.approx(0.12, abs=1e-9)
    x0 = world.fleet.pos[0, :2].copy()
    world.step(0.5)
    assert np.linalg.norm(world.fleet.pos[0, :2] - x0) == pytest.approx(0.1, abs=0.01)


def test_neutral_sticks_drift_with_level_error() -> None:
    """With the default 1° level error the drone drifts away from where it took off."""
    world = World(seed=1)
    _take_off(world)
    start = world.fleet.pos[0, :2].copy()
    _stream(world, NEUTRAL, 5.0)
    assert np.linalg.norm(world.fleet.pos[0, :2] - start) > 0.3


def test_closed_path_wraps() -> None:
    """Arc-length poses on a closed path wrap around its length."""
    path = ClosedPath.circle(1.0, n=360)
    assert path.length_m == pytest.approx(2 * np.pi, rel=1e-3)
    x, y, heading = path.pose_at(path.length_m / 4)
    assert (x, y) == pytest.approx((0.0, 1.0), abs=1e-2)
    assert np.cos(heading) == pytest.approx(-1.0, abs=1e-3)
    assert path.pose_at(path.length_m + 0.1)[:2] == pytest.approx(path.pose_at(0.1)[:2])


def test_downwash_pushes_the_lower_drone_down() -> None:
    """A drone hovering 0.4 m under another sinks below its twin that has open sky above."""
    starts = ((0.0, 0.0, 0.0), (0.0, 0.15, 0.0), (2.0, 0.0, 0.0))
    world = World(WorldSpec(drone_starts_m=starts), params=QUIET)
    _take_off(world)
    # drone 1 climbs 0.4 m above drone 0; drone 2 is the reference far away
    climb = (1500, 1500, 1700, 1500, 1800, 1000, 1500, 1500)
    _stream(world, [NEUTRAL, NEUTRAL, NEUTRAL], 0.1)
    _stream(world, [NEUTRAL, climb, NEUTRAL], 0.8)
    _stream(world, NEUTRAL, 0.5)
    dz = world.fleet.pos[1, 2] - world.fleet.pos[0, 2]
    assert dz > 0.3
    assert world.fleet.pos[0, 2] < world.fleet.pos[2, 2] - 0.01


def test_battery_sags_over_a_flight() -> None:
    """The battery voltage falls as charge is drawn in flight."""
    world = World(params=QUIET)
    _take_off(world)
    v0 = world.readout(0).battery_v
    _stream(world, NEUTRAL, 60.0)
    r = world.readout(0)
    assert r.battery_v < v0 - 0.05
    assert r.drawn_mah > 60.0 * 5.0 / 3.6 * 0.9


def test_manual_throttle_hovers_near_mid_stick() -> None:
    """Without alt-hold, about 1/(T/W) of full thrust holds the drone up (motor lag included)."""
    manual_arm = (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1500)
    world = World(WorldSpec(drone_starts_m=((0.0, 0.0, 0.0),)), params=QUIET)
    _stream(world, (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1000), 0.1)
    _stream(world, manual_arm, 0.1)
    assert world.readout(0).armed
    _stream(world, (1500, 1500, 1650, 1500, 1800, 1000, 1000, 1500), 0.6)
    assert world.fleet.pos[0, 2] > 0.2  # above hover throttle it climbs
    _stream(world, (1500, 1500, 1400, 1500, 1800, 1000, 1000, 1500), 1.5)
    assert world.fleet.vel[0, 2] < 0.0  # below hover throttle it sinks


@pytest.mark.timeout(10)
def test_run_until_a_hair_ahead_terminates() -> None:
    """A target a picosecond past the current time must not spin (it hung long flights)."""
    world = World(WorldSpec(), SimParams(), seed=0)
    world.run_until(39.2)
    for eps in (1.0e-12, 1.5e-12, 1.9e-12):  # within the tolerance: already there
        assert world.run_until(world.time_s + eps) == 0
    assert world.time_s == pytest.approx(39.2, abs=1e-9)
    assert world.run_until(world.time_s + 1e-9) == 1  # beyond it: the next physics step


def test_speed_profiles() -> None:
    from navlab.sim.world import SpeedProfile

    varying = SpeedProfile("varying", min_m_s=0.1, max_m_s=0.3, period_s=8.0)
    speeds = [varying.speed_at(t) for t in np.linspace(0, 8, 81)]
    assert min(speeds) == pytest.approx(0.1, abs=1e-3)
    assert max(speeds) == pytest.approx(0.3, abs=1e-3)
    stop = SpeedProfile("stop_and_go", speed_m_s=0.2, period_s=6.0, stop_s=2.0, ramp_s=0.5)
    assert stop.speed_at(2.0) == pytest.approx(0.2)
    assert stop.speed_at(5.0) == 0.0
    assert 0.0 < stop.speed_at(0.25) < 0.2
    with pytest.raises(ValueError, match="min_m_s"):
        SpeedProfile("varying", min_m_s=0.3, max_m_s=0.1)


def test_drone_body_hides_the_robot_marker_below_it() -> None:
    from navlab.sim.scene import TexturedPatch

    spec = WorldSpec(drone_body_m=0.12, robot=RobotSpec())
    world = World(spec)
    bodies = [
        p for p in world.scene().patches if isinstance(p, TexturedPatch) and p.name == "drone body"
    ]
    assert len(bodies) == 1
    assert bodies[0].size_m == (0.12, 0.12)
    assert World(WorldSpec()).scene().patches == ()
