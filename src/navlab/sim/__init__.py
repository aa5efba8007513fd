"""The simulator: firmware-level drones, virtual Plutos that speak MSP, and their server."""

from navlab.sim.backend import DroneBackend, DroneReadout
from navlab.sim.dynamics import DroneParams, VehicleState
from navlab.sim.firmware import FirmwareOutput, FirmwareParams, FirmwareState, stick_to_tilt_rad
from navlab.sim.fleet import BatteryParams, Fleet, FleetParams
from navlab.sim.server import DEFAULT_BASE_PORT, PlutoServer, SteppedBackend
from navlab.sim.virtual_pluto import PlutoIdentity, VirtualPluto

__all__ = [
    "DEFAULT_BASE_PORT",
    "BatteryParams",
    "DroneBackend",
    "DroneParams",
    "DroneReadout",
    "FirmwareOutput",
    "FirmwareParams",
    "FirmwareState",
    "Fleet",
    "FleetParams",
    "PlutoIdentity",
    "PlutoServer",
    "SteppedBackend",
    "VehicleState",
    "VirtualPluto",
    "stick_to_tilt_rad",
]
