"""Estimation: camera measurements, the per-drone Kalman filter and drone identities.

Layers: :mod:`~navlab.estimate.measurement` (a detection as a precise bearing plus a
noisy range, in the world frame), :mod:`~navlab.estimate.kalman` (constant-velocity
filter per drone fusing camera fixes with the telemetry altitude and its bias) and
:mod:`~navlab.estimate.identity` (the optimal assignment solver, with WhyCode ids) and
:mod:`~navlab.estimate.tracks` (each drone's track predicted, gated by its own
covariance, coasting, lost and re-acquired; the paper's nearest-position baseline);
:mod:`~navlab.estimate.command_model` turns the sticks sent into the acceleration a
coasting filter predicts with.
Nothing here imports :mod:`navlab.sim` or :mod:`navlab.runtime`.
"""

from navlab.estimate.command_model import CommandModel, CommandModelConfig
from navlab.estimate.identity import Assignment, Identifier
from navlab.estimate.kalman import DroneEstimator, DroneState, EstimatorConfig, predict_positions
from navlab.estimate.measurement import (
    CameraMeasurement,
    bearing_sigma_rad,
    camera_measurement,
    measurement_covariances,
)
from navlab.estimate.platform import (
    PlatformConfig,
    PlatformState,
    PlatformTracker,
    locate_on_plane,
)
from navlab.estimate.tracks import (
    Association,
    IdentityMethod,
    NearestIdentifier,
    TrackAssociator,
    TrackerConfig,
    TrackPrediction,
    TrackStatus,
)

__all__ = [
    "Assignment",
    "Association",
    "CameraMeasurement",
    "CommandModel",
    "CommandModelConfig",
    "DroneEstimator",
    "DroneState",
    "EstimatorConfig",
    "Identifier",
    "IdentityMethod",
    "NearestIdentifier",
    "PlatformConfig",
    "PlatformState",
    "PlatformTracker",
    "TrackAssociator",
    "TrackPrediction",
    "TrackStatus",
    "TrackerConfig",
    "bearing_sigma_rad",
    "camera_measurement",
    "locate_on_plane",
    "measurement_covariances",
    "predict_positions",
]
