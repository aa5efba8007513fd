"""The modelled Wi-Fi link in simulated time: latency, loss, real MSP bytes."""

from __future__ import annotations

from dataclasses import replace

from navlab.msp import LinkConfig, MspId, RcCommand
from navlab.msp.messages import rc_frame
from navlab.runtime.lockstep import SimTimeLink
from navlab.sim import LinkModelParams, SimParams
from navlab.sim.link_model import ModelledLink
from navlab.sim.world import World


def _world(latency: float = 0.05, jitter: float = 0.0, drop: float = 0.0) -> World:
    quiet = SimParams().noise_free()
    return World(params=replace(quiet, link=LinkModelParams(latency, jitter, drop)))


def test_rc_arrives_after_latency() -> None:
    """An RC frame reaches the firmware one latency after it was sent."""
    world = _world(latency=0.05)
    link = ModelledLink(world, 0)
    link.send(rc_frame(RcCommand.disarmed().with_sticks(pitch=1600)))
    world.step(0.04)
    assert world.fleet.rc[0, 1] == 1500
    world.step(0.02)
    assert world.fleet.rc[0, 1] == 1600


def test_replies_come_back_after_a_round_trip() -> None:
    """A telemetry request is answered after two one-way latencies."""
    world = _world(latency=0.03)
    client = SimTimeLink(world, 0, LinkConfig(telemetry=(MspId.ATTITUDE,), telemetry_per_cycle=1))
    client.pump()
    world.step(0.05)
    client.pump()
    before = client.telemetry.attitude
    assert before is None
    world.step(0.02)
    client.pump()
    after = client.telemetry.attitude
    assert after is not None
    rtt = client.session.rtt_s
    assert rtt is not None
    assert 0.06 - 1e-9 <= rtt <= 0.07 + 1e-9  # seen at the next pump after arrival


def test_loss_rate_is_modelled_and_last_frame_held() -> None:
    """With 30 % loss about 30 % of frames vanish; the firmware keeps the last one it got."""
    world = _world(latency=0.02, jitter=0.01, drop=0.3)
    client = SimTimeLink(world, 0, LinkConfig(telemetry_per_cycle=0, telemetry=()))
    client.set_rc(RcCommand.disarmed().with_sticks(roll=1550))
    for _ in range(400):
        client.pump()
        world.step(1.0 / 45.0)
    stats = client.link.stats
    assert 0.22 < stats.lost_up / stats.sent < 0.38
    assert world.fleet.rc[0, 0] == 1550


def test_takeoff_through_the_link() -> None:
    """The take-off command sent as MSP bytes through the link arms and lifts the drone."""
    world = _world(latency=0.04, jitter=0.01, drop=0.01)
    client = SimTimeLink(world, 0)
    for _ in range(20):
        client.pump()
        world.step(0.01)
    client.takeoff()
    for _ in range(400):
        client.pump()
        world.step(0.01)
    assert client.telemetry.armed is True
    assert client.telemetry.altitude_m is not None
    assert client.telemetry.altitude_m > 1.0
