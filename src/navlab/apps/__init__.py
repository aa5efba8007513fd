"""Applications: one module per command's operation, wired from the loop and the domain packages."""

from navlab.apps.drift_demo import DriftResult, run_drift_demo
from navlab.apps.drone_ops import (
    DroneStatus,
    drone_status,
    hold_armed,
    land_drone,
    takeoff_and_hover,
)
from navlab.apps.flight_demo import FlightDemoResult, run_flight_demo
from navlab.apps.formation_demo import FormationDemoResult, run_formation_demo
from navlab.apps.link_demo import LinkDemoResult, run_link_demo
from navlab.apps.serve import serve_simulated_drones

__all__ = [
    "DriftResult",
    "DroneStatus",
    "FlightDemoResult",
    "FormationDemoResult",
    "LinkDemoResult",
    "drone_status",
    "hold_armed",
    "land_drone",
    "run_drift_demo",
    "run_flight_demo",
    "run_formation_demo",
    "run_link_demo",
    "serve_simulated_drones",
    "takeoff_and_hover",
]
