"""``navlab sim serve``: virtual Plutos on loopback ports, simulated in real time."""

from __future__ import annotations

import threading
from collections.abc import Callable

from navlab.errors import InputError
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
) -> None:
    """Serve ``n`` simulated drones (the full world model) in real time until ``stop`` is set.

    Raises
    ------
    InputError
        ``n`` out of range or a port cannot be bound.
    """
    if not 1 <= n <= 100:
        raise InputError(f"--drones must be within 1..100, got {n}")
    if not 0 <= base_port <= 65535 - n:
        raise InputError(f"--base-port must be within 0..{65535 - n}, got {base_port}")
    starts = tuple((float(x), float(y), float(z)) for x, y, z in grid_positions(n))
    world = World(WorldSpec(drone_starts_m=starts), params, seed=seed)
    with PlutoServer(world, host=host, base_port=base_port) as server:
        if on_ready is not None:
            on_ready(server)
        stop.wait()
