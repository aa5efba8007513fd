"""Short recorded flights for the recording, replay and report tests (lockstep, seeded)."""

from __future__ import annotations

from pathlib import Path

from navlab.apps.flight_demo import paper_arena
from navlab.config import ArenaConfig
from navlab.missions import MissionSpec
from navlab.runtime.flight import FlightLog, fly_lockstep
from navlab.runtime.publish import FlightPublisher, PublishOptions
from navlab.viz.scene import scene_setup


def small_arena() -> ArenaConfig:
    """The paper's arena filmed at 30 fps: a few hundred frames for a short flight."""
    arena = paper_arena()
    cam = arena.cameras[0].model_copy(update={"fps": 30.0})
    return arena.model_copy(update={"cameras": (cam,)})


def record_hover(
    path: Path, *, frames: bool, seconds: float = 1.0, seed: int = 1, max_seconds: float = 8.0
) -> tuple[FlightLog, FlightPublisher]:
    """Fly a seeded hover in lockstep and record it at ``path``; the closed publisher."""
    arena = small_arena()
    pub = FlightPublisher(
        PublishOptions(raw_frames=frames, block=True),
        record=path,
        setup=scene_setup(arena, arena.camera_models()[0]),
        metadata={"command": "test", "seed": str(seed)},
    )
    mission = MissionSpec.hover((0.0, 0.0, 1.0), seconds=seconds)
    try:
        log = fly_lockstep(arena, [mission], seed=seed, observer=pub, max_seconds=max_seconds)
    finally:
        pub.close()
    return log, pub
