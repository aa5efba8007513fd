"""The simulator: firmware-level drones, the world, virtual Plutos (MSP), the camera renderer.

The camera models the renderer uses live in :mod:`navlab.vision.camera`.
"""

from navlab.sim.backend import DroneBackend, DroneReadout
from navlab.sim.firmware import FirmwareParams, stick_to_tilt_rad
from navlab.sim.fleet import Fleet
from navlab.sim.params import (
    BatteryParams,
    DroneParams,
    LinkModelParams,
    SensorParams,
    SimParams,
    sim_params_from_dict,
)
from navlab.sim.render import MarkerTruth, RenderedFrame, Renderer, RenderOptions
from navlab.sim.scene import (
    WHYCON_RATIO,
    DiscMarker,
    FloorParams,
    Hoop,
    MarkerKind,
    Scene,
    TexturedPatch,
    TextureFilter,
    aruco_patch,
    rotation_from_normal,
)
from navlab.sim.server import DEFAULT_BASE_PORT, PlutoServer, SteppedBackend
from navlab.sim.virtual_pluto import PlutoIdentity, VirtualPluto
from navlab.sim.world import World, WorldSpec

__all__ = [
    "DEFAULT_BASE_PORT",
    "WHYCON_RATIO",
    "BatteryParams",
    "DiscMarker",
    "DroneBackend",
    "DroneParams",
    "DroneReadout",
    "FirmwareParams",
    "Fleet",
    "FloorParams",
    "Hoop",
    "LinkModelParams",
    "MarkerKind",
    "MarkerTruth",
    "PlutoIdentity",
    "PlutoServer",
    "RenderOptions",
    "RenderedFrame",
    "Renderer",
    "Scene",
    "SensorParams",
    "SimParams",
    "SteppedBackend",
    "TextureFilter",
    "TexturedPatch",
    "VirtualPluto",
    "World",
    "WorldSpec",
    "aruco_patch",
    "rotation_from_normal",
    "sim_params_from_dict",
    "stick_to_tilt_rad",
]
