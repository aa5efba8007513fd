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
from navlab.sim.server import DEFAULT_BASE_PORT, PlutoServer, SteppedBackend
from navlab.sim.virtual_pluto import PlutoIdentity, VirtualPluto

__all__ = [
    "DEFAULT_BASE_PORT",
    "BatteryParams",
    "DroneBackend",
    "DroneParams",
    "DroneReadout",
    "FirmwareParams",
    "Fleet",
    "LinkModelParams",
    "PlutoIdentity",
    "PlutoServer",
    "SensorParams",
    "SimParams",
    "SteppedBackend",
    "VirtualPluto",
    "sim_params_from_dict",
    "stick_to_tilt_rad",
]
