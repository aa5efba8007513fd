"""DroneLink against in-process virtual Plutos on loopback TCP."""

from __future__ import annotations

import time

import pytest

from navlab.msp import (
    DroneLink,
    FirmwareVariant,
    LinkConfig,
    LinkError,
    LinkUnreachableError,
    MspId,
)
from navlab.msp.messages import Attitude
from navlab.sim import Fleet, PlutoIdentity, PlutoServer
from navlab.sim.fleet import grid_positions
from tests.conftest import free_port

FAST = LinkConfig(land_timeout_s=8.0, disarm_hold_s=0.1)


def _address(server: PlutoServer, i: int = 0) -> str:
    return f"127.0.0.1:{server.ports[i]}"


def test_identifies_and_reads_telemetry(served_fleet: tuple[Fleet, PlutoServer]) -> None:
    """The link identifies Magis and fills every telemetry sample within a second."""
    _, server = served_fleet
    with DroneLink(_address(server), FAST) as link:
        assert link.variant is FirmwareVariant.MAGIS
        assert link.fc_variant == "MAGIS"
        assert link.wait_for(
            lambda t: None not in (t.attitude, t.altitude, t.analog, t.rc, t.status), 2.0
        )
        tel = link.telemetry
        assert tel.armed is False
        assert tel.battery_v is not None
        assert 3.0 < tel.battery_v <= 4.2
        assert isinstance(link.query(MspId.ATTITUDE), Attitude)
        health = link.health
        assert health.connected
        assert health.bad_frames == 0
        assert health.rtt_s is not None
        assert health.rtt_s < 0.5


def test_arm_disarm(served_fleet: tuple[Fleet, PlutoServer]) -> None:
    """arm() and disarm() are confirmed by MSP_STATUS."""
    fleet, server = served_fleet
    with DroneLink(_address(server), FAST) as link:
        assert link.arm()
        with server.lock:
            assert fleet.readout(0).armed
        assert link.disarm()
        with server.lock:
            assert not fleet.readout(0).armed


def test_takeoff_and_close_lands_and_disarms(served_fleet: tuple[Fleet, PlutoServer]) -> None:
    """Take-off climbs to about 1.2 m; closing the link brings the drone down disarmed."""
    fleet, server = served_fleet
    with DroneLink(_address(server), FAST) as link:
        assert link.takeoff(wait=True)
        assert link.wait_for(lambda t: (t.altitude_m or 0.0) > 1.0, 6.0)
    with server.lock:
        assert not fleet.readout(0).armed
        assert fleet.pos[0, 2] < 0.05


def test_exception_in_block_still_lands(served_fleet: tuple[Fleet, PlutoServer]) -> None:
    """An exception inside the with block lands and disarms the drone, then propagates."""
    fleet, server = served_fleet

    def fly_and_fail() -> None:
        with DroneLink(_address(server), FAST) as link:
            link.takeoff(wait=True)
            link.wait_for(lambda t: (t.altitude_m or 0.0) > 0.8, 6.0)
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        fly_and_fail()
    with server.lock:
        assert not fleet.readout(0).armed
        assert fleet.pos[0, 2] < 0.05


def test_stream_rate_is_about_45_hz(served_fleet: tuple[Fleet, PlutoServer]) -> None:
    """The writer streams SET_RAW_RC at the configured rate."""
    fleet, server = served_fleet
    with DroneLink(_address(server), FAST) as link:
        link.wait_for(lambda t: t.status is not None, 2.0)
        with server.lock:
            before = int(fleet.rc_frames[0])
        time.sleep(1.0)
        with server.lock:
            count = int(fleet.rc_frames[0]) - before
    assert 38 <= count <= 52


def test_ten_links_each_drone_gets_its_own_commands() -> None:
    """Ten links in one process: every drone receives the pitch meant for it."""
    fleet = Fleet(grid_positions(10))
    with PlutoServer(fleet, base_port=0) as server:
        links = [DroneLink(_address(server, i), FAST).open() for i in range(10)]
        try:
            for i, link in enumerate(links):
                link.set_rc(pitch=1500 + 10 * i, roll=1500 - 10 * i)
            time.sleep(0.3)
            with server.lock:
                pitches = fleet.rc[:, 1].tolist()
                rolls = fleet.rc[:, 0].tolist()
        finally:
            for link in links:
                link.close()
    assert pitches == [1500 + 10 * i for i in range(10)]
    assert rolls == [1500 - 10 * i for i in range(10)]


def test_monitor_never_commands(served_fleet: tuple[Fleet, PlutoServer]) -> None:
    """A read-only link (stream_rc=False) sends no RC and refuses commands."""
    fleet, server = served_fleet
    with DroneLink(_address(server), LinkConfig(stream_rc=False)) as link:
        assert link.wait_for(lambda t: t.attitude is not None, 2.0)
        with pytest.raises(LinkError, match="read-only monitor"):
            link.set_rc(pitch=1600)
    with server.lock:
        assert int(fleet.rc_frames[0]) == 0


def test_takeoff_needs_pluto_firmware() -> None:
    """On Betaflight-family firmware take-off is refused with a clear error."""
    fleet = Fleet([[0.0, 0.0, 0.0]])
    identity = PlutoIdentity(variant=FirmwareVariant.BETAFLIGHT)
    with (
        PlutoServer(fleet, base_port=0, identity=identity) as server,
        DroneLink(_address(server), FAST) as link,
    ):
        assert link.variant is FirmwareVariant.BETAFLIGHT
        with pytest.raises(LinkError, match="no take-off command"):
            link.takeoff()


def test_refused_port_is_unreachable() -> None:
    """Nothing listening: LinkUnreachableError names the address."""
    port = free_port()
    with pytest.raises(LinkUnreachableError, match=f"refused by tcp://127.0.0.1:{port}"):
        DroneLink(f"127.0.0.1:{port}", LinkConfig(connect_timeout_s=1.0)).open()


def test_non_msp_device_is_unreachable(silent_server: int) -> None:
    """A device that does not answer MSP fails within the identify timeout."""
    config = LinkConfig(identify_timeout_s=0.5)
    t0 = time.monotonic()
    with pytest.raises(LinkUnreachableError, match=r"no MSP reply within 0\.5 s"):
        DroneLink(f"127.0.0.1:{silent_server}", config).open()
    assert time.monotonic() - t0 < 3.0


def test_config_refuses_over_budget() -> None:
    """A stream that would exceed the firmware's command budget is rejected."""
    with pytest.raises(ValueError, match="above the budget"):
        LinkConfig(rate_hz=100.0, telemetry_per_cycle=2)
    with pytest.raises(ValueError, match="rate_hz must be within"):
        LinkConfig(rate_hz=2.0)


def test_bad_address() -> None:
    """Malformed addresses are rejected before any connection attempt."""
    with pytest.raises(LinkUnreachableError, match="scheme 'udp'"):
        DroneLink("udp://1.2.3.4:23")
    with pytest.raises(LinkUnreachableError, match="bad drone address"):
        DroneLink("127.0.0.1:notaport")
