"""The noise model and options of the per-drone Kalman filter: :class:`EstimatorConfig`.

Process noise (horizontal, vertical), camera range scaling, the telemetry altitude's
noise, correlation time and bias walk, the priors, the gate and lag limits, and bias
re-seeding; each field checked on construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

__all__ = ["EstimatorConfig"]


@dataclass(frozen=True, slots=True)
class EstimatorConfig:
    """Noise model and options of :class:`DroneEstimator`.

    Attributes
    ----------
    accel_sigma_xy_m_s2 : float
        Horizontal white-acceleration process noise, m/s²: the square root of its
        spectral density (m²/s³) per 1 s, i.e. the 1σ of the unmodelled acceleration
        averaged over one second. 1.0: a Pluto tilts up to 20° (≈ 3.6 m/s²) but its
        hover and waypoint accelerations are ≈ 0.5 m/s² and change within a few
        tenths of a second; larger follows manoeuvres faster, smaller smooths more.
    accel_sigma_z_m_s2 : float
        Vertical counterpart, m/s² (0.5: altitude hold keeps vertical accelerations
        small).
    range_sigma_scale : float
        Multiplies the measurement's range σ (only the along-ray part when the
        measurement carries its ray, the whole covariance otherwise), > 0.
    altitude_sigma_m : float
        1σ noise of the telemetry altitude, m (0.03, the simulator's sensor).
    altitude_noise_tau_s : float
        Correlation time of that noise, s (0.5, as the simulator; 0 for white).
    altitude_bias_walk_m_sqrt_s : float
        Random walk of the altitude bias, m/√s (0.005, baro drift).
    altitude_bias_sigma0_m : float
        Prior 1σ of the altitude bias, m (0.1).
    initial_position_sigma_m : float
        1σ of the initial position per axis, m (0.05).
    initial_velocity_sigma_m_s : float
        1σ of the initial velocity per axis, m/s (0.5, so a reset in flight is safe).
    gate_chi2 : float
        Mahalanobis gate: a camera (3 dof) or altitude (1 dof) update whose squared
        normalised innovation exceeds it is rejected (16: p ≈ 0.001 for 3 dof).
    max_lag_s : float
        Measurements older than the filter by more than this are rejected, s (0.5).
    altitude_reseed_after : int
        After this many consecutive gated-out altitude samples the bias is re-seeded
        as ``altitude − z`` (a take-off floor above the arena floor, a sensor jump).
        The first sample after construction or :meth:`DroneEstimator.reset` re-seeds
        at once if it falls outside the prior's gate (10; 0 disables re-seeding).
    use_altitude : bool
        Fuse the telemetry altitude (False: :meth:`DroneEstimator.update_altitude`
        ignores its input).

    Raises
    ------
    ValueError
        A field is out of range; the message names it.
    """

    accel_sigma_xy_m_s2: float = 1.0
    accel_sigma_z_m_s2: float = 0.5
    range_sigma_scale: float = 1.0
    altitude_sigma_m: float = 0.03
    altitude_noise_tau_s: float = 0.5
    altitude_bias_walk_m_sqrt_s: float = 0.005
    altitude_bias_sigma0_m: float = 0.1
    initial_position_sigma_m: float = 0.05
    initial_velocity_sigma_m_s: float = 0.5
    gate_chi2: float = 16.0
    max_lag_s: float = 0.5
    altitude_reseed_after: int = 10
    use_altitude: bool = True

    def __post_init__(self) -> None:
        positive = {
            "accel_sigma_xy_m_s2",
            "accel_sigma_z_m_s2",
            "range_sigma_scale",
            "altitude_sigma_m",
            "altitude_bias_sigma0_m",
            "initial_position_sigma_m",
            "initial_velocity_sigma_m_s",
            "gate_chi2",
        }
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "use_altitude":
                if not isinstance(value, bool):
                    raise ValueError(f"use_altitude must be a bool, got {value!r}")
                continue
            if f.name == "altitude_reseed_after":
                if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    raise ValueError(f"altitude_reseed_after must be an int >= 0, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{f.name} must be a number, got {value!r}")
            ok = math.isfinite(value) and (value > 0.0 if f.name in positive else value >= 0.0)
            if not ok:
                bound = "> 0" if f.name in positive else ">= 0"
                raise ValueError(f"{f.name} must be finite and {bound}, got {value!r}")
