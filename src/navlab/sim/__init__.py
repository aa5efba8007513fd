"""The simulator: firmware-level drones, virtual Plutos that speak MSP, and their server."""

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
from navlab.vision.camera import (
    DEFAULT_HFOV_RAD,
    CameraModel,
    DistortionModel,
    default_coefficients,
    distort_points,
    pixel_rays,
    project_points,
    undistort_points,
    valid_radius,
)

__all__ = [
    "DEFAULT_BASE_PORT",
    "DEFAULT_HFOV_RAD",
    "WHYCON_RATIO",
    "BatteryParams",
    "CameraModel",
    "DiscMarker",
    "DistortionModel",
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
    "default_coefficients",
    "distort_points",
    "pixel_rays",
    "project_points",
    "rotation_from_normal",
    "sim_params_from_dict",
    "stick_to_tilt_rad",
    "undistort_points",
    "valid_radius",
]
