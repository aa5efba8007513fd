"""What the closed loop knows about the arena and its drones: :class:`FlightConfig`.

Camera, marker size, start poses, the controller, estimator and safety settings, and the
loop's latency, identity-tracker, link-timeout and start-up settings, and the drones'
stick → acceleration model for coasting.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from navlab.control import ControllerConfig
from navlab.estimate import CommandModelConfig, EstimatorConfig, PlatformConfig, TrackerConfig
from navlab.missions import SafetyConfig
from navlab.msp.rc import HeadingMode
from navlab.vision.camera import CameraModel

__all__ = ["FlightConfig"]


@dataclass(frozen=True, slots=True)
class FlightConfig:
    """What the closed loop needs to know about the arena and its drones.

    Attributes
    ----------
    camera : CameraModel
        Calibrated camera with ``world_T_camera``.
    marker_outer_m, marker_inner_m : float
        The drones' WhyCon marker diameters, m.
    starts_m : tuple of (x, y, z)
        Where each drone starts (identities come from these), world frame, m.
    headings_rad : tuple of float
        Each drone's heading (world yaw of its nose) where it starts, rad; the loop follows
        turns from there with the drone's own heading telemetry.
    controller : ControllerConfig
    estimator : EstimatorConfig
    safety : SafetyConfig
    act_delay_s : float
        Latency compensation horizon: from the frame's capture to the moment its command
        acts on the drone (capture, compute, waiting for the RC writer, Wi-Fi), s.
    capture_latency_s : float
        The capture latency (exposure midpoint to frame in memory) included in
        ``act_delay_s``, s. In real time, a frame processed later than that after its
        capture (``now_s`` − ``t_s``, measured per frame) lengthens the horizon by the
        difference.
    link_latency_s : float
        The one-way Wi-Fi latency included in ``act_delay_s``, s. A runtime that measures
        a drone's link (half its round trip) replaces it with the measurement for that
        drone (:meth:`Pipeline.set_link_latency`).
    center_sigma_px : float
        1σ error of a marker's image centre, px (sets the bearing noise).
    tracker : TrackerConfig
        How observations are told apart: the identity method and its gates.
    marker_ids : tuple of (int or None), or None
        WhyCode id of each drone's marker (None: plain WhyCon, all alike).
    telemetry_timeout_s : float
        No telemetry for this long → the link counts as lost, s.
    mission_start_s : float
        Stream disarmed sticks until this time before starting the missions, s (the
        firmware must see the switch off before it arms).
    heading : HeadingMode
        AUX1 heading mode streamed with every command.
    platform : PlatformConfig or None
        The landing platform (ground robot) whose marker is tracked beside the drones'
        (None: no platform; every marker is a drone candidate).
    command_model : CommandModelConfig or None
        Stick → horizontal acceleration model of the drones: while a drone's camera fix
        is missing, its filter coasts on the acceleration the streamed RC frames cause
        (None: constant velocity).
    """

    camera: CameraModel
    marker_outer_m: float
    marker_inner_m: float
    starts_m: tuple[tuple[float, float, float], ...]
    headings_rad: tuple[float, ...]
    controller: ControllerConfig = field(default_factory=ControllerConfig.default)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    act_delay_s: float = 0.06
    link_latency_s: float = 0.0
    capture_latency_s: float = 0.0
    center_sigma_px: float = 0.05
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    marker_ids: tuple[int | None, ...] | None = None
    telemetry_timeout_s: float = 1.0
    mission_start_s: float = 0.3
    heading: HeadingMode = HeadingMode.FREE
    platform: PlatformConfig | None = None
    command_model: CommandModelConfig | None = field(default_factory=CommandModelConfig)

    def __post_init__(self) -> None:
        if len(self.starts_m) == 0:
            raise ValueError("starts_m: at least one drone is needed")
        if len(self.headings_rad) != len(self.starts_m):
            raise ValueError(
                f"headings_rad: need {len(self.starts_m)} headings, got {len(self.headings_rad)}"
            )
        if self.marker_ids is not None and len(self.marker_ids) != len(self.starts_m):
            raise ValueError(
                f"marker_ids: need {len(self.starts_m)} ids (None for plain markers), "
                f"got {len(self.marker_ids)}"
            )
        if not 0.0 <= self.act_delay_s <= 1.0:
            raise ValueError(f"act_delay_s must be within 0..1 s, got {self.act_delay_s}")

    @property
    def n(self) -> int:
        """Number of drones."""
        return len(self.starts_m)
