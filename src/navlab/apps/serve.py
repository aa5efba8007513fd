"""``navlab sim serve``: virtual Plutos on loopback ports, simulated in real time."""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable
from pathlib import Path

from navlab.errors import InputError, NavlabError
from navlab.files import write_atomic
from navlab.sim import PlutoServer, SimParams
from navlab.sim.fleet import grid_positions
from navlab.sim.world import World, WorldSpec

__all__ = ["serve_simulated_drones"]


def serve_simulated_drones(
    n: int,
    *,
    host: str = "127.0.0.1",
    base_port: int,
    stop: threading.Event,
    on_ready: Callable[[PlutoServer], None] | None = None,
    params: SimParams | None = None,
    seed: int = 0,
    say: Callable[[str], None] | None = None,
    ready_file: Path | None = None,
) -> None:
    """Serve ``n`` simulated drones (the full world model) in real time until ``stop`` is set.

    Parameters
    ----------
    say : callable, optional
        Receives one line per event: a client connected or left, a drone armed,
        took off (above 0.3 m), landed (below 0.1 m) or disarmed.
    ready_file : Path, optional
        Written (atomically) once every port listens: JSON ``{"pid", "drones": [{"index",
        "address"}]}``; removed when the server stops.

    Raises
    ------
    InputError
        ``n`` out of range, a port cannot be bound, or ``ready_file`` cannot be written.
    """
    if not 1 <= n <= 100:
        raise InputError(f"--drones must be within 1..100, got {n}")
    if not 0 <= base_port <= 65535 - n:
        raise InputError(f"--base-port must be within 0..{65535 - n}, got {base_port}")
    if ready_file is not None:
        if ready_file.is_dir():
            raise InputError(f"--ready-file {ready_file}: is a directory; name a file to write")
        try:
            ready_file.unlink(missing_ok=True)  # a stale file must not announce this server
        except OSError as err:
            raise InputError(f"--ready-file {ready_file}: cannot replace it: {err}") from err
    starts = tuple((float(x), float(y), float(z)) for x, y, z in grid_positions(n))
    world = World(WorldSpec(drone_starts_m=starts), params, seed=seed)

    def client(index: int, peer: str, connected: bool) -> None:
        if say is not None:
            say(f"drone {index}: client {peer} {'connected' if connected else 'left'}")

    server = PlutoServer(world, host=host, base_port=base_port, on_client=client)
    with server:
        if ready_file is not None:
            drones = [
                {"index": i, "address": f"tcp://{host}:{port}"}
                for i, port in enumerate(server.ports)
            ]
            try:
                write_atomic(ready_file, json.dumps({"pid": os.getpid(), "drones": drones}))
            except OSError as err:
                raise InputError(f"--ready-file {ready_file}: cannot write it: {err}") from err
        try:
            if on_ready is not None:
                on_ready(server)
            _watch(world, server, stop, say)
        finally:
            if ready_file is not None:
                ready_file.unlink(missing_ok=True)


def _watch(
    world: World, server: PlutoServer, stop: threading.Event, say: Callable[[str], None] | None
) -> None:
    """Report each drone's state changes (armed, airborne, landed, disarmed) until ``stop``.

    Raises
    ------
    NavlabError
        A server thread stopped (its reason is in the message and the log).
    """
    armed = [False] * world.n
    airborne = [False] * world.n
    while not stop.wait(0.1):
        if not server.running:
            raise NavlabError(f"the virtual Pluto server stopped: {server.stopped_why}")
        if say is None:
            continue
        with server.lock:
            readouts = [world.readout(i) for i in range(world.n)]
        for i, r in enumerate(readouts):
            if r.armed != armed[i]:
                armed[i] = r.armed
                say(f"drone {i}: {'armed' if r.armed else 'disarmed'}")
            up = r.altitude_m > (0.1 if airborne[i] else 0.3)  # hysteresis, m
            if up != airborne[i]:
                airborne[i] = up
                say(f"drone {i}: {'airborne' if up else 'landed'} ({r.altitude_m:.2f} m)")
