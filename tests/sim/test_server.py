"""PlutoServer: its threads keep serving the other clients on an error and say why they stop."""

from __future__ import annotations

import logging
import socket
import time

import pytest

from navlab.msp import DroneLink, LinkConfig
from navlab.sim import Fleet, PlutoServer
from navlab.sim.virtual_pluto import VirtualPluto


def test_a_failing_client_is_dropped_and_logged_the_others_keep_flying(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """Bytes that make the handler raise drop that client (logged); the server keeps serving."""
    fleet = Fleet([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
    original = VirtualPluto.handle

    def handle(self: VirtualPluto, data: bytes) -> bytes:
        if b"boom" in data:
            raise RuntimeError("handler bug")
        return original(self, data)

    monkeypatch.setattr(VirtualPluto, "handle", handle)
    with PlutoServer(fleet, base_port=0) as server, caplog.at_level(logging.ERROR):
        bad = socket.create_connection(("127.0.0.1", server.ports[0]))
        bad.sendall(b"boom")
        bad.settimeout(1.0)
        assert bad.recv(100) == b""  # dropped
        bad.close()
        with DroneLink(f"127.0.0.1:{server.ports[1]}", LinkConfig(disarm_hold_s=0.05)) as link:
            assert link.wait_for(lambda t: t.attitude is not None, 2.0)
        assert server.running
    assert "failed to handle bytes" in caplog.text
    assert "handler bug" in caplog.text


def test_a_dead_network_thread_says_why(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """An error in the network loop itself is logged, and ``running``/``stopped_why`` say so."""
    fleet = Fleet([(0.0, 0.0, 0.0)])
    server = PlutoServer(fleet, base_port=0)

    def accept(*_: object) -> None:
        raise OSError("accept exploded")

    monkeypatch.setattr(server, "_accept", accept)
    with caplog.at_level(logging.ERROR), server:
        socket.create_connection(("127.0.0.1", server.ports[0])).close()
        t0 = time.monotonic()
        while server.running and time.monotonic() - t0 < 2.0:
            time.sleep(0.01)
        assert not server.running
        assert server.stopped_why == "network thread failed: OSError: accept exploded"
    assert "network thread failed: OSError: accept exploded" in caplog.text
