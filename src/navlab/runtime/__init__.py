"""Runtimes: the operations the command line runs, wired from the domain packages."""

from navlab.runtime.drift_demo import DriftResult, run_drift_demo
from navlab.runtime.drone_ops import (
    DroneStatus,
    drone_status,
    hold_armed,
    land_drone,
    takeoff_and_hover,
)
from navlab.runtime.flight_demo import FlightDemoResult, run_flight_demo
from navlab.runtime.link_demo import LinkDemoResult, run_link_demo
from navlab.runtime.serve import serve_simulated_drones

__all__ = [
    "DriftResult",
    "DroneStatus",
    "FlightDemoResult",
    "LinkDemoResult",
    "drone_status",
    "hold_armed",
    "land_drone",
    "run_drift_demo",
    "run_flight_demo",
    "run_link_demo",
    "serve_simulated_drones",
    "takeoff_and_hover",
]
