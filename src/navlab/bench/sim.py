"""``navlab bench sim``: simulator throughput and render time.

``steps_per_s`` is measured on the fleet kernel with every drone armed and flying
and fed RC frames at 45 Hz through its mailbox, as a lockstep run does; the
target is 50 drones at ≥ 20× real time with a 2 ms step (≥ 10 000 steps/s).
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navlab.bench.timing import median_time_s
from navlab.msp.ids import PlutoCommand
from navlab.sim.fleet import Fleet, grid_positions
from navlab.sim.params import SimParams
from navlab.sim.render import Renderer
from navlab.sim.scene import DiscMarker, Scene
from navlab.vision.camera import CameraModel

__all__ = ["SimBench", "bench_render", "bench_sim", "fleet_steps_per_s"]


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


def bench_render(
    width: int = 640, height: int = 480, n_markers: int = 10, repeats: int = 50
) -> float:
    """Median time to render one frame of ``n_markers`` 55 mm markers, ms.

    The camera is :meth:`CameraModel.overhead` at 3 m (95°, barrel distortion);
    markers fly 0–1 m above the floor (2–3 m below the camera) at 0.5 m/s, inside
    the central part of the view. Default :class:`RenderOptions` (noise, floor
    texture, lighting, vignetting, 8 ms motion blur, no JPEG). Warm-up renders (and
    numba compilation) are excluded.

    Parameters
    ----------
    width, height : int
        Image size, px.
    n_markers : int
        Number of markers.
    repeats : int
        Timed renders (>= 1).

    Returns
    -------
    float
        Median wall time of :meth:`Renderer.render`, ms.

    Raises
    ------
    ValueError
        If ``repeats`` or ``n_markers`` is out of range.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    if n_markers < 0:
        raise ValueError(f"n_markers must be >= 0, got {n_markers}")
    camera = CameraModel.overhead(3.0, width, height)
    renderer = Renderer(camera)
    rng = np.random.default_rng(1)
    half_w = 3.0 * math.tan(0.5 * 1.3) * 0.6
    half_h = half_w * height / width
    markers = []
    for i in range(n_markers):
        heading = rng.uniform(0.0, 2.0 * np.pi)
        markers.append(
            DiscMarker(
                id=i,
                position_m=np.array(
                    [rng.uniform(-half_w, half_w), rng.uniform(-half_h, half_h), rng.uniform(0, 1)]
                ),
                velocity_m_s=np.array([0.5 * math.cos(heading), 0.5 * math.sin(heading), 0.0]),
            )
        )
    scene = Scene(markers=tuple(markers))
    for _ in range(2):  # with median_time_s's own warm-up: three untimed renders
        renderer.render(scene, rng)
    return 1000.0 * median_time_s(lambda: renderer.render(scene, rng), number=1, repeats=repeats)
