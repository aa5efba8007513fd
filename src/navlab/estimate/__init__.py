"""Estimation: camera measurements, the per-drone Kalman filter and drone identities.

Layers: :mod:`~navlab.estimate.measurement` (a detection as a precise bearing plus a
noisy range, in the world frame), :mod:`~navlab.estimate.kalman` (constant-velocity
filter per drone fusing camera fixes with the telemetry altitude and its bias) and
:mod:`~navlab.estimate.identity` (gated optimal assignment of observations to drones,
with WhyCode ids). Nothing here imports :mod:`navlab.sim` or :mod:`navlab.runtime`.
"""

from navlab.estimate.identity import Assignment, Identifier
from navlab.estimate.kalman import DroneEstimator, DroneState, EstimatorConfig
from navlab.estimate.measurement import CameraMeasurement, bearing_sigma_rad, camera_measurement

__all__ = [
    "Assignment",
    "CameraMeasurement",
    "DroneEstimator",
    "DroneState",
    "EstimatorConfig",
    "Identifier",
    "bearing_sigma_rad",
    "camera_measurement",
]
