"""The real-time loop over a lossy, jittery Wi-Fi: a hover through the fault proxy.

The simulated world is served on loopback, each drone is reached through a
:class:`~tests.faults.proxy.FaultProxy`, and ``fly_realtime`` flies it as hardware
(``sim=False``), with the simulated camera as its frame source. The same hover is
flown on a clean path first, side by side in one test, so the comparison holds on a
loaded machine.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest

from navlab.config import load_arena
from navlab.missions import MissionEvent, MissionSpec
from navlab.runtime.flight import flight_config
from navlab.runtime.realtime import RealtimeResult, SimulatedCamera, fly_realtime
from navlab.sim.render import Renderer
from navlab.sim.server import PlutoServer
from navlab.sim.world import World
from tests.faults.proxy import FaultProxy

pytestmark = pytest.mark.slow  # real time, about 80 s

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _hover(seconds: float, *, drop: float, jitter_s: float, seed: int) -> RealtimeResult:
    arena = load_arena(EXAMPLES / "sim.yaml")
    world = World(arena.world_spec(), arena.sim_params(), seed=seed)
    with contextlib.ExitStack() as stack:
        server = stack.enter_context(PlutoServer(world, base_port=0))
        proxy = stack.enter_context(FaultProxy(("127.0.0.1", server.ports[0]), seed=seed))

        def faults_once_holding(_: int, event: MissionEvent) -> None:
            if event.kind == "reached":  # the faults start with the hold
                proxy.drop = drop
                proxy.jitter_s = jitter_s

        drones = [arena.drones[0].model_copy(update={"address": proxy.address})]
        real = arena.model_copy(update={"drones": drones})
        cfg = flight_config(arena, exposure_s=arena.render_options().exposure_s)
        camera = SimulatedCamera(
            world, server.lock, Renderer(cfg.camera, arena.render_options()), seed=seed
        )
        return fly_realtime(
            real,
            [MissionSpec.hover(seconds=seconds)],
            sim=False,
            source=camera,
            max_seconds=seconds + 30.0,
            on_event=faults_once_holding,
        )


def test_hover_through_thirty_percent_loss_and_200_ms_jitter() -> None:
    """30 s of 30 % frame loss holds within 2× clean; with 0–200 ms jitter too, it lands.

    Loss alone holds: the link sends 45 RC frames/s, so 30 % loss still leaves ~31/s, far
    above the firmware's failsafe; liveness needs 0.5 s without any reply, which at
    ~90 requests/s does not happen; the loop runs on the camera.

    Jitter is different: TCP delivers in order, so 0–200 ms per frame makes the sticks
    ~165 ms late (half the measured round trip); the position loop, tuned for ~60 ms,
    then holds 5–6× worse (measured 11–13 cm against 2 cm). The safety rule
    ``link_latency_max_s`` (0.1 s for 2 s) lands the drone instead: safely, disarmed,
    with the reason.
    """
    clean = _hover(20.0, drop=0.0, jitter_s=0.0, seed=3)
    lossy = _hover(30.0, drop=0.3, jitter_s=0.0, seed=3)
    clean_xy, _ = clean.hold_rms_m()
    lossy_xy, _ = lossy.hold_rms_m()
    assert np.isfinite(clean_xy)
    assert lossy.land_reason == ("mission complete",), "it landed for safety instead"
    assert lossy_xy <= 2.0 * clean_xy, (lossy_xy, clean_xy)
    assert "link_lost" not in [e.kind for _, e in lossy.events]

    jittery = _hover(30.0, drop=0.3, jitter_s=0.2, seed=3)
    assert jittery.landed == (True,)
    reason = jittery.land_reason[0]
    assert reason is not None
    assert reason.startswith("command link too slow: ")
    land = next(e for _, e in jittery.events if e.kind == "land")
    reached = next(e for _, e in jittery.events if e.kind == "reached")
    assert land.t_s - reached.t_s < 8.0  # the probes show it in ~1 s, then 2 s net of debounce
