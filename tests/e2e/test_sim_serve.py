"""End to end: DroneLink against `navlab sim serve` running as its own process."""

from __future__ import annotations

import contextlib
import signal
import socket
import subprocess
import sys
import time

import pytest

from navlab.msp import DroneLink, LinkConfig, PlutoCommand, RcCommand, Telemetry
from navlab.msp.messages import SetCommand, command_frame, rc_frame
from tests.conftest import free_port

pytestmark = pytest.mark.slow  # end to end, real time: `pytest -m "not slow"` skips


def _low(t: Telemetry) -> bool:
    return t.altitude_m is not None and t.altitude_m < 0.1


def _start_server(port: int, drones: int = 1) -> subprocess.Popen[bytes]:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "navlab",
            "sim",
            "serve",
            "--drones",
            str(drones),
            "--base-port",
            str(port),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        with (
            contextlib.suppress(OSError),
            socket.create_connection(("127.0.0.1", port), timeout=0.2),
        ):
            return proc
        if proc.poll() is not None:
            raise RuntimeError(f"navlab sim serve exited with {proc.returncode}")
        time.sleep(0.05)
    proc.kill()
    raise RuntimeError("navlab sim serve did not start listening")


def _stop(proc: subprocess.Popen[bytes]) -> int:
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=10.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


@pytest.fixture
def server_port() -> int:
    """A port for the server under test; the processes are stopped afterwards."""
    return free_port()


def test_link_survives_server_restart(server_port: int) -> None:
    """Arm, take off, stream, read telemetry; kill and restart the server; link resumes.

    After the restart it streams neutral sticks (a safe command), not the sticks of
    before, until the caller sets new ones.
    """
    proc = _start_server(server_port)
    try:
        config = LinkConfig(land_timeout_s=8.0, backoff_max_s=0.5)
        with DroneLink(f"127.0.0.1:{server_port}", config) as link:
            assert link.takeoff(wait=True, timeout_s=5.0)
            assert link.wait_for(lambda t: (t.altitude_m or 0.0) > 1.0, 8.0)
            link.set_rc(pitch=1560)
            assert link.wait_for(
                lambda t: t.rc is not None and t.rc.value.command().pitch == 1560, 2.0
            )

            assert _stop(proc) == 0  # Ctrl-C stops the server cleanly
            deadline = time.monotonic() + 5.0
            while link.connected and time.monotonic() < deadline:
                time.sleep(0.02)
            assert not link.connected

            lost_at = time.monotonic()
            proc = _start_server(server_port)  # the drone "reboots": on the floor, disarmed
            assert link.wait_for(lambda t: t.armed is False and _low(t), 10.0)
            assert link.health.reconnects >= 1
            # it resumes from a safe command (neutral, alt-hold), never the old sticks
            assert link.rc.pitch == 1500
            assert link.wait_for(
                lambda t: (
                    t.rc is not None and t.rc.t_s > lost_at and t.rc.value.command().pitch == 1500
                ),
                3.0,
            )
            link.set_rc(pitch=1560)  # fresh sticks from the caller reach the drone
            assert link.wait_for(
                lambda t: t.rc is not None and t.rc.value.command().pitch == 1560, 3.0
            )
            link.set_rc(pitch=1500)
            assert link.takeoff(wait=True, timeout_s=5.0)
            assert link.wait_for(lambda t: (t.altitude_m or 0.0) > 1.0, 8.0)
        # leaving the block landed the drone
        with DroneLink(f"127.0.0.1:{server_port}", LinkConfig(stream_rc=False)) as monitor:
            assert monitor.wait_for(lambda t: t.armed is False and _low(t), 5.0)
    finally:
        _stop(proc)


def test_drone_lands_by_itself_when_stream_stops(server_port: int) -> None:
    """A client that stops streaming mid-air: the firmware failsafe lands and disarms the drone."""
    proc = _start_server(server_port)
    try:
        with socket.create_connection(("127.0.0.1", server_port), timeout=2.0) as raw:
            neutral = rc_frame(RcCommand.armed_neutral())
            raw.sendall(rc_frame(RcCommand.disarmed()))
            time.sleep(0.1)
            raw.sendall(neutral + command_frame(SetCommand(PlutoCommand.TAKE_OFF)))
            for _ in range(150):  # 3 s of RC at 50 Hz, then silence
                raw.sendall(neutral)
                time.sleep(0.02)
            with DroneLink(f"127.0.0.1:{server_port}", LinkConfig(stream_rc=False)) as monitor:
                assert monitor.wait_for(
                    lambda t: t.armed is True and (t.altitude_m or 0.0) > 0.8, 2.0
                )
                t_stop = time.monotonic()
                assert monitor.wait_for(lambda t: t.armed is False, 10.0)
                assert _low(monitor.telemetry)
                assert time.monotonic() - t_stop > 0.5  # not before the failsafe delay
    finally:
        _stop(proc)
