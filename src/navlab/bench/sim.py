"""``navlab bench sim``: simulator throughput and render time.

``steps_per_s`` is measured on the fleet kernel with every drone armed and flying
and fed RC frames at 45 Hz through its mailbox, as a lockstep run does; the
target is 50 drones at ≥ 20× real time with a 2 ms step (≥ 10 000 steps/s).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navlab.msp.ids import PlutoCommand
from navlab.runtime.serve import grid_positions
from navlab.sim.fleet import Fleet
from navlab.sim.params import SimParams
from navlab.sim.render import bench_render

__all__ = ["SimBench", "bench_sim", "fleet_steps_per_s"]


@dataclass(frozen=True, slots=True)
class SimBench:
    """Results of :func:`bench_sim` (field names are a JSON contract).

    Attributes
    ----------
    steps_per_s : dict
        Physics steps per wall-clock second, by number of drones (``"1"``, ``"10"``, ``"50"``).
    realtime_factor : dict
        ``steps_per_s × dt``: how much faster than real time, by number of drones.
    render_ms : dict
        Median render time by resolution (``"640x480"``, ``"1280x720"``), 10 markers.
    dt_s : float
    repeats : int
    """

    steps_per_s: dict[str, float]
    realtime_factor: dict[str, float]
    render_ms: dict[str, float] = field(default_factory=dict)
    dt_s: float = 0.002
    repeats: int = 5

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "steps_per_s": self.steps_per_s,
            "realtime_factor": self.realtime_factor,
            "render_ms": self.render_ms,
            "dt_s": self.dt_s,
            "repeats": self.repeats,
        }


def _flying_fleet(n: int, params: SimParams) -> Fleet:
    fleet = Fleet(grid_positions(n, spacing_m=0.6), params, rng=np.random.default_rng(0))
    neutral = (1500, 1500, 1500, 1500, 1800, 1000, 1500, 1500)
    for i in range(n):
        fleet.receive_rc(i, (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1000))
    fleet.advance(5)
    for i in range(n):
        fleet.receive_rc(i, neutral)
    fleet.advance(2)
    for i in range(n):
        fleet.receive_command(i, PlutoCommand.TAKE_OFF)
    fleet.run_until(3.0)
    return fleet


def fleet_steps_per_s(n: int, *, sim_seconds: float = 4.0, repeats: int = 5) -> float:
    """Median physics steps per second for ``n`` flying drones fed RC at 45 Hz."""
    params = SimParams()
    fleet = _flying_fleet(n, params)
    steps_per_frame = round(1.0 / 45.0 / params.dt_s)
    frames = int(sim_seconds * 45.0)
    channels = (1500, 1520, 1500, 1500, 1800, 1000, 1500, 1500)
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(frames):
            now = fleet.time_s
            for i in range(n):
                fleet.deliver_rc(i, channels, now)
            fleet.advance(steps_per_frame)
        rates.append(frames * steps_per_frame / (time.perf_counter() - t0))
    return statistics.median(rates)


def bench_sim(*, repeats: int = 5, render: bool = True) -> SimBench:
    """Measure simulator throughput for 1, 10 and 50 drones (and render time)."""
    dt = SimParams().dt_s
    rates = {str(n): round(fleet_steps_per_s(n, repeats=repeats), 1) for n in (1, 10, 50)}
    factors = {k: round(v * dt, 2) for k, v in rates.items()}
    render_ms: dict[str, float] = {}
    if render:
        for width, height in ((640, 480), (1280, 720)):
            render_ms[f"{width}x{height}"] = round(
                bench_render(width, height, 10, repeats=max(repeats * 4, 20)), 3
            )
    return SimBench(rates, factors, render_ms, dt, repeats)
