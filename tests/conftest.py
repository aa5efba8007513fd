"""Shared fixtures: a virtual Pluto server on free loopback ports."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator

import pytest

from navlab.sim import Fleet, PlutoServer
from navlab.sim.fleet import grid_positions


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@pytest.fixture
def served_fleet() -> Iterator[tuple[Fleet, PlutoServer]]:
    """Two simulated drones served in real time on free loopback ports."""
    fleet = Fleet(grid_positions(2, spacing_m=1.0))
    with PlutoServer(fleet, base_port=0) as server:
        yield fleet, server


@pytest.fixture
def silent_server() -> Iterator[int]:
    """A loopback server that accepts and optionally talks nonsense, never MSP."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(4)
    stop = threading.Event()
    conns: list[socket.socket] = []

    def serve() -> None:
        listener.settimeout(0.05)
        while not stop.is_set():
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            conn.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n")
            conns.append(conn)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    yield int(listener.getsockname()[1])
    stop.set()
    thread.join()
    for conn in conns:
        conn.close()
    listener.close()
