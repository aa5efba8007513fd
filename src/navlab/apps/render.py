"""``navlab sim render``: one frame of an arena from the virtual overhead camera, with truth."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from navlab.config import ArenaConfig, DroneConfig, ReferenceMarkerConfig, RobotConfig
from navlab.course import HoopConfig, ObstacleConfig, TagConfig
from navlab.errors import InputError
from navlab.files import write_atomic
from navlab.sim.render import Renderer
from navlab.sim.world import World

__all__ = ["RenderResult", "demo_arena", "render_arena"]


def demo_arena() -> ArenaConfig:
    """The arena rendered when no config is given.

    Three drones hovering, the ground robot, a hoop with its tag, a pole, and four
    floor reference markers, under a 640×480 camera 3 m up (the paper's geometry).
    """
    return ArenaConfig(
        name="demo",
        drones=(
            DroneConfig(start_m=(0.0, 0.0, 1.0)),
            DroneConfig(start_m=(0.5, 0.3, 1.5), heading_deg=30.0),
            DroneConfig(start_m=(-0.6, -0.2, 0.8), heading_deg=-45.0),
        ),
        robot=RobotConfig(),
        hoops=(HoopConfig(centre_m=(1.0, -0.8, 1.0), yaw_deg=30.0, tag=TagConfig(id=3)),),
        obstacles=(ObstacleConfig(centre_m=(-1.0, 0.8), radius_m=0.05, height_m=1.2),),
        reference_markers=tuple(
            ReferenceMarkerConfig(position_m=p)
            for p in ((-1.2, -0.9), (1.2, -0.9), (1.2, 0.9), (-1.2, 0.9))
        ),
    )


@dataclass(frozen=True, slots=True)
class RenderResult:
    """Truth of a rendered frame (``to_json`` is the ``--json`` contract)."""

    image_path: Path | None
    markers: tuple[dict[str, Any], ...]
    camera: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict: ``markers`` with ``id``, ``center_px``, ``position_m``."""
        return {
            "image": None if self.image_path is None else str(self.image_path),
            "camera": self.camera,
            "markers": list(self.markers),
        }


def render_arena(
    config: ArenaConfig | None = None,
    *,
    out: Path | None = None,
    seed: int = 0,
    camera_index: int = 0,
    source: str = "arena",
) -> RenderResult:
    """Render the arena's first frame (drones at their start poses) from one camera.

    Raises
    ------
    InputError
        Bad camera index or an output file that cannot be written.
    """
    cfg = config or demo_arena()
    cameras = cfg.camera_models()
    if not 0 <= camera_index < len(cameras):
        raise InputError(f"--camera {camera_index}: the arena has {len(cameras)} camera(s)")
    camera = cameras[camera_index]
    world = World(cfg.world_spec(), cfg.sim_params(source), seed=seed)
    renderer = Renderer(camera, cfg.render_options(source))
    frame = renderer.render(world.scene(floor_seed=seed), np.random.default_rng(seed))
    path = None
    if out is not None:
        suffix = out.suffix.lower() or ".png"
        ok, data = cv2.imencode(suffix, frame.image)
        if not ok:
            raise InputError(f"--out {out}: cannot encode an image as {suffix!r}")
        path = write_atomic(out, data.tobytes())
    markers = tuple(
        {
            "id": t.id,
            "center_px": [round(float(v), 4) for v in t.center_px],
            "position_m": [round(float(v), 5) for v in t.position_m],
            "visible": bool(t.visible),
        }
        for t in frame.truth
    )
    info = {
        "width": camera.width,
        "height": camera.height,
        "fx": camera.fx,
        "fy": camera.fy,
        "cx": camera.cx,
        "cy": camera.cy,
        "distortion": camera.distortion.value,
        "coefficients": list(camera.coefficients),
    }
    return RenderResult(path, markers, info)
