"""The real-time runner against in-process virtual drones: Ctrl-C lands and disarms."""

from __future__ import annotations

import threading
from pathlib import Path

from navlab.config import load_arena
from navlab.missions import MissionSpec
from navlab.runtime.realtime import fly_realtime

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_stop_lands_and_disarms_every_drone() -> None:
    """Setting the stop event mid-hover (what Ctrl-C does) lands the drone, nothing left armed."""
    arena = load_arena(EXAMPLES / "sim.yaml")
    stop = threading.Event()
    timer = threading.Timer(5.0, stop.set)
    timer.start()
    try:
        result = fly_realtime(
            arena, [MissionSpec.hover(seconds=60.0)], sim=True, stop=stop, max_seconds=40.0
        )
    finally:
        timer.cancel()
    kinds = [str(e.kind) for _, e in result.events]
    assert "abort" in kinds
    mission = [k for k in kinds if k not in {"armed", "disarmed", "link_lost", "link_back"}]
    assert mission[-1] == "done"
    assert result.landed == (True,)
    assert result.link_lost == (False,)
    assert result.seconds < 20.0
    assert result.truth_m is not None
    assert result.truth_m[-1, 0, 2] < 0.1
