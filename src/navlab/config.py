"""Arena configuration files (YAML): drones, cameras, the world around them, simulator settings.

One file describes an arena for both the simulator and the hardware: where the
drones start (and their addresses when real), which markers they carry, the
overhead cameras (with their calibration files on hardware), the ground robot, hoops,
obstacles and floor reference markers, plus ``sim:`` (any
:class:`~navlab.sim.params.SimParams` field), ``render:`` (any
:class:`~navlab.sim.render.RenderOptions` field), ``control:`` (position-controller gains
over the shipped defaults, :class:`~navlab.control.ControllerConfig`), ``estimate:``
(:class:`~navlab.estimate.EstimatorConfig`) and ``safety:``
(:class:`~navlab.missions.SafetyConfig`). Bad files fail with one message
naming the file and the field (:class:`~navlab.errors.InputError`, exit code 2).

Defaults that also exist in the domain dataclasses are taken from them, so each
default has one home.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
from pydantic import Field, model_validator

from navlab.control import ControllerConfig
from navlab.course import HoopConfig, ObstacleConfig, PlanSettings, StrictModel
from navlab.errors import InputError
from navlab.estimate import EstimatorConfig, IdentityMethod, TrackerConfig
from navlab.estimate.landmarks import TagMount
from navlab.files import read_yaml, validate_file
from navlab.missions import SafetyConfig
from navlab.sim.params import SimParams, dataclass_from_dict, sim_params_from_dict
from navlab.sim.render import RenderOptions
from navlab.sim.world import (
    ClosedPath,
    HoopSpec,
    MarkerSpec,
    ObstacleSpec,
    ReferenceMarkerSpec,
    RobotSpec,
    SpeedProfile,
    TagSpec,
    WorldSpec,
)
from navlab.vision.calibration import read_camera_info, read_extrinsics
from navlab.vision.camera import CameraModel, DistortionModel, project_points

__all__ = [
    "DRONE_MARKER",
    "REFERENCE_MARKER",
    "ArenaConfig",
    "CameraConfig",
    "DroneConfig",
    "MarkerConfig",
    "load_arena",
    "marker_sizes",
]

_MARKER = MarkerSpec()
_ROBOT = RobotSpec()
_SPEED = SpeedProfile()
_REFERENCE = ReferenceMarkerSpec((0.0, 0.0))


_Model = StrictModel


class MarkerConfig(_Model):
    """A WhyCon marker's diameters, m."""

    outer_m: float = Field(default=_MARKER.outer_m, gt=0.0)
    inner_m: float = Field(default=_MARKER.inner_m, ge=0.0)

    @model_validator(mode="after")
    def _inner_smaller(self) -> MarkerConfig:
        if self.inner_m >= self.outer_m:
            raise ValueError(
                f"inner_m ({self.inner_m}) must be smaller than outer_m ({self.outer_m})"
            )
        return self

    def spec(self) -> MarkerSpec:
        """As a :class:`MarkerSpec`."""
        return MarkerSpec(self.outer_m, self.inner_m)

    @classmethod
    def of(cls, spec: MarkerSpec) -> MarkerConfig:
        """From a :class:`MarkerSpec`."""
        return cls(outer_m=spec.outer_m, inner_m=spec.inner_m)


DRONE_MARKER = MarkerConfig()
"""The drone's marker unless the arena says otherwise (the paper's 55/20 mm)."""

REFERENCE_MARKER = MarkerConfig.of(_REFERENCE.marker)
"""A floor reference marker unless the arena says otherwise (WhyCon's 122/50 mm)."""


def marker_sizes(
    outer_m: float | None,
    inner_m: float | None,
    default: MarkerConfig = DRONE_MARKER,
    *,
    names: tuple[str, str] = ("--outer", "--inner"),
) -> MarkerConfig:
    """Marker diameters given as options, each checked and named on its own.

    Parameters
    ----------
    outer_m, inner_m : float or None
        Outer diameter of the black ring and diameter of the white centre, m; None
        takes ``default``'s.
    default : MarkerConfig
        The marker when a size is not given.
    names : tuple of 2 str
        How the two sizes are called in messages (the command's options).

    Raises
    ------
    InputError
        A size that is not a positive number, or an inner diameter not smaller than
        the outer one.
    """
    outer = default.outer_m if outer_m is None else float(outer_m)
    inner = default.inner_m if inner_m is None else float(inner_m)
    for name, value in zip(names, (outer, inner), strict=True):
        if not (math.isfinite(value) and value > 0.0):
            raise InputError(f"{name} must be a positive diameter in m, got {value:g}")
    if inner >= outer:
        raise InputError(f"{names[1]} ({inner:g} m) must be smaller than {names[0]} ({outer:g} m)")
    return MarkerConfig(outer_m=outer, inner_m=inner)


class DroneConfig(_Model):
    """One drone: where it starts and, on hardware, where it is reached."""

    name: str | None = Field(default=None, min_length=1, description="shown in reports")
    start_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading_deg: float = 0.0
    address: str | None = Field(default=None, description="HOST[:PORT] of the real drone")
    marker_id: int | None = Field(default=None, ge=0, description="WhyCode id of its marker")


class CameraConfig(_Model):
    """An overhead camera: image size, lens, frame rate and mounting."""

    width: int = Field(default=640, ge=16, le=1920)
    height: int = Field(default=480, ge=16, le=1080)
    fps: float = Field(default=120.0, gt=0.0, le=1000.0)
    height_m: float = Field(default=3.0, gt=0.0, description="optical centre above the floor")
    position_m: tuple[float, float] = (0.0, 0.0)
    yaw_deg: float = 0.0
    hfov_deg: float = Field(default=95.0, gt=1.0, lt=179.0)
    distortion: Literal["plumb_bob", "rational_polynomial", "equidistant"] = "plumb_bob"
    coefficients: tuple[float, ...] | None = None
    source: str | None = Field(
        default=None, description="hardware: camera index, /dev/videoN, or a video file"
    )
    mjpg: bool = False
    exposure: float | None = None
    calibration: str | None = Field(
        default=None, description="ROS camera_info YAML (intrinsics), relative to the arena file"
    )
    extrinsics: str | None = Field(
        default=None,
        description="world_T_camera YAML from `navlab calibrate extrinsics`, relative to the file",
    )

    def model(self, base_dir: Path | None = None) -> CameraModel:
        """The :class:`CameraModel` this describes.

        With ``calibration`` the intrinsics come from that camera_info file and with
        ``extrinsics`` the pose from that file (paths relative to ``base_dir``);
        otherwise both come from the fields here.

        Raises
        ------
        InputError
            A calibration or extrinsics file is unreadable or malformed.
        """
        if self.calibration is not None or self.extrinsics is not None:
            return self._calibrated(base_dir or Path())
        distortion = DistortionModel(self.distortion)
        cam = CameraModel.overhead(
            self.height_m,
            self.width,
            self.height,
            hfov_rad=math.radians(self.hfov_deg),
            distortion=distortion,
            coefficients=self.coefficients,
            fps=self.fps,
        )
        yaw = math.radians(self.yaw_deg)
        rz = np.array(
            [
                [math.cos(yaw), -math.sin(yaw), 0.0],
                [math.sin(yaw), math.cos(yaw), 0.0],
                [0.0, 0.0, 1.0],
            ]
        )
        pose = cam.world_T_camera.copy()
        pose[:3, :3] = rz @ pose[:3, :3]
        pose[:3, 3] = (self.position_m[0], self.position_m[1], self.height_m)
        return cam.with_pose(pose)

    def _calibrated(self, base_dir: Path) -> CameraModel:
        plain = self.model_copy(update={"calibration": None, "extrinsics": None}).model()
        cam = plain
        if self.calibration is not None:
            cam, _ = read_camera_info(base_dir / self.calibration)
            cam = replace(cam, fps=self.fps).with_pose(plain.world_T_camera)
        if self.extrinsics is not None:
            cam = cam.with_pose(read_extrinsics(base_dir / self.extrinsics))
        return cam


class PathConfig(_Model):
    """The robot's printed line: a circle, an ellipse, a figure-8, a rounded rectangle or points.

    Exactly one shape may be given (none: the default circle); ``centre_m`` moves it.
    ``points_m`` are joined by straight segments, or by a closed spline through them
    with ``spline: true``.
    """

    circle_radius_m: float | None = Field(default=None, gt=0.0)
    ellipse_m: tuple[float, float] | None = Field(
        default=None, description="semi-axes along x and y, m"
    )
    figure8_m: tuple[float, float] | None = Field(
        default=None, description="half length along x and half width along y, m"
    )
    rectangle_m: tuple[float, float] | None = None
    corner_radius_m: float = Field(default=0.3, gt=0.0)
    points_m: tuple[tuple[float, float], ...] | None = None
    spline: bool = False
    centre_m: tuple[float, float] = (0.0, 0.0)

    @model_validator(mode="after")
    def _one_shape(self) -> PathConfig:
        given = [
            k
            for k in ("circle_radius_m", "ellipse_m", "figure8_m", "rectangle_m", "points_m")
            if getattr(self, k) is not None
        ]
        if len(given) > 1:
            raise ValueError(f"give one shape of line, not {' and '.join(given)}")
        for key in ("ellipse_m", "figure8_m", "rectangle_m"):
            value = getattr(self, key)
            if value is not None and min(value) <= 0.0:
                raise ValueError(f"{key} must be positive, got {list(value)}")
        if self.points_m is not None and len(self.points_m) < 3:
            raise ValueError("points_m needs at least 3 points")
        return self

    def path(self) -> ClosedPath:
        """As a :class:`ClosedPath` (default: the robot default's circle)."""
        c = self.centre_m
        if self.points_m is not None:
            pts = tuple((x + c[0], y + c[1]) for x, y in self.points_m)
            return ClosedPath.spline(pts) if self.spline else ClosedPath(pts)
        if self.ellipse_m is not None:
            return ClosedPath.ellipse(*self.ellipse_m, centre=c)
        if self.figure8_m is not None:
            return ClosedPath.figure8(*self.figure8_m, centre=c)
        if self.rectangle_m is not None:
            rect = ClosedPath.rounded_rectangle(*self.rectangle_m, self.corner_radius_m)
            return ClosedPath(tuple((x + c[0], y + c[1]) for x, y in rect.points_m))
        if self.circle_radius_m is not None:
            return ClosedPath.circle(self.circle_radius_m, c)
        return ClosedPath(tuple((x + c[0], y + c[1]) for x, y in _ROBOT.path.points_m))


class SpeedConfig(_Model):
    """The robot's speed along its line over time (see :class:`SpeedProfile`)."""

    kind: Literal["constant", "varying", "stop_and_go"] = "constant"
    speed_m_s: float = Field(default=_SPEED.speed_m_s, ge=0.0)
    min_m_s: float = Field(default=_SPEED.min_m_s, ge=0.0)
    max_m_s: float = Field(default=_SPEED.max_m_s, ge=0.0)
    period_s: float = Field(default=_SPEED.period_s, gt=0.0)
    stop_s: float = Field(default=_SPEED.stop_s, ge=0.0)
    ramp_s: float = Field(default=_SPEED.ramp_s, ge=0.0)
    phase_deg: float = 0.0

    @model_validator(mode="after")
    def _consistent(self) -> SpeedConfig:
        if self.max_m_s < self.min_m_s:
            raise ValueError(f"max_m_s ({self.max_m_s}) is below min_m_s ({self.min_m_s})")
        if self.stop_s >= self.period_s:
            raise ValueError(f"stop_s ({self.stop_s}) must be shorter than period_s")
        return self

    def profile(self) -> SpeedProfile:
        """As a :class:`SpeedProfile`."""
        return SpeedProfile(
            self.kind,
            self.speed_m_s,
            self.min_m_s,
            self.max_m_s,
            self.period_s,
            self.stop_s,
            self.ramp_s,
            math.radians(self.phase_deg),
        )


PLUTO_TOP_SPEED_M_S = 3.0
"""About the fastest a Pluto flies level, m/s: a robot faster than this cannot be followed."""


class RobotConfig(_Model):
    """The ground robot that carries a landing deck along its line.

    ``speed_m_s`` is the short form of a constant ``speed:``; give one or the other.
    """

    path: PathConfig = Field(default_factory=PathConfig)
    speed_m_s: float | None = Field(default=None, ge=0.0)
    speed: SpeedConfig | None = None
    deck_size_m: tuple[float, float] = _ROBOT.deck_size_m
    deck_height_m: float = Field(default=_ROBOT.deck_height_m, ge=0.0)
    marker: MarkerConfig | None = Field(
        default=None,
        description="the robot's marker (default: 122 mm across, the drones' diameter ratio)",
    )
    start_s_m: float = 0.0
    marker_offset_m: float = Field(
        default=0.0,
        description="the marker ahead of the deck's centre along the heading, m (negative: "
        "behind); off the centre a drone landing there does not hide it",
    )

    @model_validator(mode="after")
    def _one_speed(self) -> RobotConfig:
        if self.speed_m_s is not None and self.speed is not None:
            raise ValueError("give speed_m_s (constant) or speed:, not both")
        top = self.profile().max_speed_m_s
        if top > PLUTO_TOP_SPEED_M_S:
            raise ValueError(
                f"the robot drives up to {top:g} m/s, faster than a Pluto can follow "
                f"(about {PLUTO_TOP_SPEED_M_S:g} m/s)"
            )
        if min(self.deck_size_m) <= 0.0:
            raise ValueError(f"deck_size_m must be positive, got {list(self.deck_size_m)}")
        return self

    def profile(self) -> SpeedProfile:
        """The speed profile (default: the robot default's constant speed)."""
        if self.speed is not None:
            return self.speed.profile()
        if self.speed_m_s is not None:
            return SpeedProfile.constant(self.speed_m_s)
        return _ROBOT.speed

    def marker_for(self, drones: MarkerConfig) -> MarkerConfig:
        """The robot's marker: as configured, or 122 mm with the drones' diameter ratio."""
        if self.marker is not None:
            return self.marker
        outer = _ROBOT.marker.outer_m
        return MarkerConfig(outer_m=outer, inner_m=outer * drones.inner_m / drones.outer_m)

    def spec(self, drones: MarkerConfig) -> RobotSpec:
        """As a :class:`RobotSpec` (``drones``: the drones' marker, for the default marker)."""
        return RobotSpec(
            self.path.path(),
            self.profile(),
            self.deck_size_m,
            self.deck_height_m,
            self.marker_for(drones).spec(),
            self.start_s_m,
            self.marker_offset_m,
        )


class ReferenceMarkerConfig(_Model):
    """A marker on the floor at a measured position."""

    position_m: tuple[float, float]
    marker: MarkerConfig = Field(default_factory=lambda: REFERENCE_MARKER)


class ArenaConfig(_Model):
    """An arena file."""

    name: str = "arena"
    marker: MarkerConfig = Field(default_factory=MarkerConfig)
    drones: tuple[DroneConfig, ...] = (DroneConfig(),)
    mission: str | None = Field(
        default=None,
        description="the mission `navlab fly` flies without --mission (path relative to "
        "the arena file)",
    )
    identity: IdentityMethod = Field(
        default="gated",
        description="gated: Kalman-predicted Mahalanobis-gated tracks; nearest: the paper's "
        "nearest previous position",
    )
    tracking: dict[str, Any] = Field(default_factory=dict)
    cameras: tuple[CameraConfig, ...] = (CameraConfig(),)
    robot: RobotConfig | None = None
    drone_body_m: float | None = Field(
        default=None,
        gt=0.0,
        description="simulator: side of the grey body drawn under each drone's marker, m "
        "(it hides what lies below, e.g. the robot's marker); null: the marker only",
    )
    aruco_dictionary: str = Field(
        default="4X4_50",
        description="OpenCV's ArUco dictionary of the hoops' and obstacles' tags, without "
        "the DICT_ prefix",
    )
    hoops: tuple[HoopConfig, ...] = ()
    obstacles: tuple[ObstacleConfig, ...] = ()
    plan: PlanSettings = Field(default_factory=PlanSettings)
    reference_markers: tuple[ReferenceMarkerConfig, ...] = ()
    sim: dict[str, Any] = Field(default_factory=dict)
    render: dict[str, Any] = Field(default_factory=dict)
    control: dict[str, Any] = Field(default_factory=dict)
    estimate: dict[str, Any] = Field(default_factory=dict)
    safety: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _unique_ids(self) -> ArenaConfig:
        ids = [d.marker_id for d in self.drones if d.marker_id is not None]
        if len(set(ids)) != len(ids):
            raise ValueError(f"drones: marker_id must be unique, got {ids}")
        return self

    def world_spec(self) -> WorldSpec:
        """The :class:`WorldSpec` of this arena."""
        return WorldSpec(
            drone_starts_m=tuple(d.start_m for d in self.drones),
            drone_headings_rad=tuple(math.radians(d.heading_deg) for d in self.drones),
            drone_marker=self.marker.spec(),
            drone_body_m=self.drone_body_m,
            robot=None if self.robot is None else self.robot.spec(self.marker),
            hoops=tuple(
                HoopSpec(
                    h.centre_m,
                    h.yaw_rad,
                    h.inner_radius_m,
                    h.tube_m,
                    self._tag_spec(h.mount(k), h.centre_m, h.yaw_rad),
                )
                for k, h in enumerate(self.hoops)
            ),
            obstacles=tuple(
                ObstacleSpec(
                    o.centre_m,
                    o.height_m,
                    o.radius_m,
                    o.size_m,
                    math.radians(o.yaw_deg),
                    self._tag_spec(o.mount(k), (*o.centre_m, 0.0), math.radians(o.yaw_deg)),
                )
                for k, o in enumerate(self.obstacles)
            ),
            reference_markers=tuple(
                ReferenceMarkerSpec(r.position_m, r.marker.spec()) for r in self.reference_markers
            ),
        )

    def _tag_spec(
        self, mount: TagMount | None, object_m: tuple[float, float, float], yaw_rad: float
    ) -> TagSpec | None:
        if mount is None:
            return None
        centre, tag_yaw = mount.tag_pose(object_m, yaw_rad)
        return TagSpec(mount.tag_id, mount.size_m, centre, tag_yaw, self.aruco_dictionary)

    def tag_mounts(self) -> tuple[TagMount, ...]:
        """Every tag binding of the hoops and obstacles, hoops first, in file order."""
        mounts = [h.mount(k) for k, h in enumerate(self.hoops)]
        mounts += [o.mount(k) for k, o in enumerate(self.obstacles)]
        return tuple(m for m in mounts if m is not None)

    def tag_heights_m(self) -> dict[int, float]:
        """Height of the plane each bound tag lies on, by tag id, m (from the declared poses)."""
        out: dict[int, float] = {}
        for mount in self.tag_mounts():
            z = self.hoops[mount.index].centre_m[2] if mount.kind == "hoop" else 0.0
            out[mount.tag_id] = mount.plane_height_m(z)
        return out

    def check_course(self, source: str = "arena") -> None:
        """Check the hoops, obstacles and tags: a flyable course with unambiguous tags.

        Raises
        ------
        InputError
            An unknown ArUco dictionary, a tag id bound twice or outside the dictionary,
            a hoop the drone (with its margin) cannot pass, a hoop or its entry and exit
            points outside the ``plan:`` bounds, or an ``order`` naming no hoop.
        """
        const = getattr(cv2.aruco, f"DICT_{self.aruco_dictionary}", None)
        if not isinstance(const, int):
            raise InputError(
                f"{source}: aruco_dictionary {self.aruco_dictionary!r} is not an OpenCV ArUco "
                "dictionary (e.g. 4X4_50, 5X5_100, 6X6_250, APRILTAG_36h11)"
            )
        n_ids = int(cv2.aruco.getPredefinedDictionary(const).bytesList.shape[0])
        seen: dict[int, str] = {}
        for mount in self.tag_mounts():
            where = f"{mount.kind}s[{mount.index}].tag"
            if mount.tag_id >= n_ids:
                raise InputError(
                    f"{source}: {where}.id {mount.tag_id} is not in {self.aruco_dictionary} "
                    f"(ids 0..{n_ids - 1})"
                )
            if mount.tag_id in seen:
                raise InputError(
                    f"{source}: {where}.id {mount.tag_id} is already bound to "
                    f"{seen[mount.tag_id]}: each tag locates one object"
                )
            seen[mount.tag_id] = where.removesuffix(".tag")
        plan = self.plan
        need = plan.drone_radius_m + plan.margin_m
        lo, hi = plan.bounds_min_m, plan.bounds_max_m
        for k, hoop in enumerate(self.hoops):
            if hoop.inner_radius_m <= need:
                raise InputError(
                    f"{source}: hoops[{k}].inner_radius_m {hoop.inner_radius_m:g} m is not "
                    f"larger than the drone's radius plus margin ({need:g} m, plan: "
                    "drone_radius_m + margin_m): the drone cannot pass"
                )
            a = plan.approach_m
            for name, p in (
                ("centre", hoop.centre_m),
                ("entry point", hoop.point_on_axis(-a)),
                ("exit point", hoop.point_on_axis(a)),
            ):
                if not all(lo[i] <= p[i] <= hi[i] for i in range(3)):
                    raise InputError(
                        f"{source}: hoops[{k}]: its {name} ({p[0]:.2f}, {p[1]:.2f}, "
                        f"{p[2]:.2f}) m is outside the plan bounds {list(lo)}..{list(hi)}"
                    )
        if plan.order is not None:
            bad = [i for i in plan.order if not 0 <= i < len(self.hoops)]
            if bad:
                raise InputError(
                    f"{source}: plan.order {list(plan.order)} names hoop {bad[0]}, but the "
                    f"arena has {len(self.hoops)} hoop(s)"
                )

    def check_robot(self, base_dir: Path | None = None, source: str = "arena") -> None:
        """Check that a drone can land on the robot: the deck holds it, the camera sees the line.

        Raises
        ------
        InputError
            The deck is narrower than the drone, or part of the line (with the deck's
            half diagonal around it, at deck height) leaves the first camera's image.
        """
        robot = self.robot
        if robot is None:
            return
        marker = robot.marker_for(self.marker)
        ratio, ours = marker.inner_m / marker.outer_m, self.marker.inner_m / self.marker.outer_m
        if abs(ratio / ours - 1.0) > 0.03:
            raise InputError(
                f"{source}: robot.marker: its diameter ratio {ratio:.3f} differs from the "
                f"drones' {ours:.3f}; one detector finds both only with the same ratio: "
                f"print it with inner_m = {marker.outer_m * ours:.4f} (or leave it out)"
            )
        drone_m = 2.0 * self.sim_params(source).drone.radius_m
        if min(robot.deck_size_m) < drone_m:
            raise InputError(
                f"{source}: robot.deck_size_m {list(robot.deck_size_m)} is smaller than the "
                f"drone ({drone_m:.2f} m across): it cannot land on it"
            )
        half = 0.5 * robot.deck_size_m[0]
        if abs(robot.marker_offset_m) + 0.5 * marker.outer_m > half + 1e-9:
            raise InputError(
                f"{source}: robot.marker_offset_m {robot.marker_offset_m:g} m puts the "
                f"{marker.outer_m * 1000:.0f} mm marker off the {robot.deck_size_m[0]:g} m deck"
            )
        camera = self.camera_models(base_dir)[0]
        line = robot.path.path().geometry()
        margin = 0.5 * math.hypot(*robot.deck_size_m)
        centres = np.array(
            [line.position(float(sk)) for sk in np.linspace(0.0, line.length_m, 400)]
        )
        pts = np.vstack(
            [centres + np.array(d) for d in ((margin, 0), (-margin, 0), (0, margin), (0, -margin))]
        )
        px = project_points(camera, np.column_stack((pts, np.full(len(pts), robot.deck_height_m))))
        u, v = px[:, 0], px[:, 1]
        inside = np.isfinite(u) & (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
        if not inside.all():
            x, y = centres[int(np.argmin(inside)) % len(centres)]
            raise InputError(
                f"{source}: robot.path leaves the camera's view near ({x:.2f}, {y:.2f}) m "
                "(the whole deck must stay in the image): make the line smaller or move it "
                "under the camera (path.centre_m)"
            )

    def sim_params(self, source: str = "arena") -> SimParams:
        """The :class:`SimParams` of the ``sim:`` section."""
        return sim_params_from_dict(self.sim, source=f"{source}: sim")

    def render_options(self, source: str = "arena") -> RenderOptions:
        """The :class:`RenderOptions` of the ``render:`` section."""
        return dataclass_from_dict(RenderOptions, self.render, source=f"{source}: render")

    def controller_config(self, source: str = "arena") -> ControllerConfig:
        """The :class:`ControllerConfig` of the ``control:`` section (over the shipped gains)."""
        base = dataclasses.asdict(ControllerConfig.default())
        return dataclass_from_dict(
            ControllerConfig, _merge(base, self.control), source=f"{source}: control"
        )

    def estimator_config(self, source: str = "arena") -> EstimatorConfig:
        """The :class:`EstimatorConfig` of the ``estimate:`` section."""
        return dataclass_from_dict(EstimatorConfig, self.estimate, source=f"{source}: estimate")

    def tracker_config(self, source: str = "arena") -> TrackerConfig:
        """The :class:`TrackerConfig` of ``identity:`` and the ``tracking:`` section.

        A track is lost, by default, after the safety rule's ``lost_land_s``.
        """
        base: dict[str, Any] = {
            "method": self.identity,
            "lost_after_s": self.safety_config(source).lost_land_s,
        }
        return dataclass_from_dict(
            TrackerConfig, _merge(base, self.tracking), source=f"{source}: tracking"
        )

    @property
    def marker_ids(self) -> tuple[int | None, ...] | None:
        """Each drone's WhyCode id, or None when every marker is plain WhyCon."""
        ids = tuple(d.marker_id for d in self.drones)
        return None if all(v is None for v in ids) else ids

    def safety_config(self, source: str = "arena") -> SafetyConfig:
        """The :class:`SafetyConfig` of the ``safety:`` section."""
        return dataclass_from_dict(SafetyConfig, self.safety, source=f"{source}: safety")

    def camera_models(self, base_dir: Path | None = None) -> list[CameraModel]:
        """One :class:`CameraModel` per configured camera (files relative to ``base_dir``)."""
        return [c.model(base_dir) for c in self.cameras]


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``override``'s keys replaced, recursively into nested mappings."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def load_arena(path: str | Path) -> ArenaConfig:
    """Read and validate an arena YAML file.

    Raises
    ------
    InputError
        Missing or unreadable file, bad YAML (the message names the line and column),
        a file of another kind, or a bad field (the message names it and, for an
        unknown key, suggests the closest known one).
    """
    p = Path(path)
    data = read_yaml(p, "arena file")
    config = validate_file(
        ArenaConfig,
        {} if data is None else data,
        str(p),
        what="an arena file",
        hint="pass an arena file (drones:, cameras:, ...; see examples/sim.yaml)",
    )
    try:
        config.sim_params(str(p))
        config.render_options(str(p))
        config.controller_config(str(p))
        config.estimator_config(str(p))
        config.safety_config(str(p))
        config.tracker_config(str(p))
        config.world_spec()
    except ValueError as err:
        raise InputError(f"{p}: {err}") from err
    for i, camera in enumerate(config.cameras):
        try:
            camera.model(p.parent)
        except InputError as err:
            field = "calibration" if camera.calibration is not None else "extrinsics"
            raise InputError(f"{p}: field 'cameras.{i}.{field}': {err}") from err
        except ValueError as err:
            raise InputError(f"{p}: field 'cameras.{i}': {err}") from err
    config.check_robot(p.parent, str(p))
    config.check_course(str(p))
    return config
