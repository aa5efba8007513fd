"""Foxglove messages for navlab's world: the arena, the camera, the drones, the image overlays.

Pure functions from navlab values to ``foxglove.messages`` (the standard Foxglove
schemas, so every panel works without a plugin): the 3D scene (:func:`static_entities`,
:func:`drone_entities`), the transforms (:func:`transforms`), the camera's calibration
(:func:`camera_calibration`) and the image annotations (:func:`image_annotations`).

Frames: ``world`` (navlab's world frame, z up, m), ``camera`` (OpenCV: x right, y down,
z out of the lens) and ``drone<i>`` (each drone's marker, x along its heading).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    CameraCalibration,
    CircleAnnotation,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    ImageAnnotations,
    LinePrimitive,
    LinePrimitiveLineType,
    Point2,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SpherePrimitive,
    TextAnnotation,
    TextPrimitive,
    Timestamp,
    Vector3,
)
from numpy.typing import NDArray

from navlab.config import ArenaConfig
from navlab.vision import CameraModel, project_points
from navlab.vision.detection import MarkerDetection
from navlab.viz.pose import quaternion_from_matrix, yaw_quaternion

__all__ = [
    "DroneView",
    "SceneSetup",
    "camera_calibration",
    "drone_entities",
    "image_annotations",
    "scene_setup",
    "stamp",
    "static_entities",
    "transforms",
]

FloatArray = NDArray[np.float64]

_PALETTE = (
    (0.12, 0.47, 0.71),
    (1.00, 0.50, 0.05),
    (0.17, 0.63, 0.17),
    (0.84, 0.15, 0.16),
    (0.58, 0.40, 0.74),
    (0.55, 0.34, 0.29),
    (0.89, 0.47, 0.76),
    (0.50, 0.50, 0.50),
    (0.74, 0.74, 0.13),
    (0.09, 0.75, 0.81),
)
DRONE_RADIUS_M = 0.08
"""Radius of the sphere drawn for a drone (a Pluto X's span is about 16 cm), m."""


@dataclass(frozen=True, slots=True, eq=False)
class SceneSetup:
    """The still part of the scene.

    Attributes
    ----------
    camera : CameraModel
    bounds_m : tuple of two (3,) arrays or None
        The arena's flight bounds (lower, upper corner), m.
    hoops : tuple of (centre (3,), yaw rad, inner radius m, tube m)
    obstacles : tuple of (shape, centre (x, y), dimensions (r,) or (sx, sy), height m, yaw rad)
    robot_line_m : ndarray of shape (M, 2) or None
        The ground robot's line, m.
    """

    camera: CameraModel
    bounds_m: tuple[FloatArray, FloatArray] | None = None
    hoops: tuple[tuple[FloatArray, float, float, float], ...] = ()
    obstacles: tuple[tuple[str, tuple[float, float], tuple[float, ...], float, float], ...] = ()
    robot_line_m: FloatArray | None = None


@dataclass(frozen=True, slots=True, eq=False)
class DroneView:
    """One drone as the scene draws it.

    Attributes
    ----------
    position_m : ndarray of shape (3,)
        Its estimate, world frame, m.
    yaw_rad : float
        Its heading in the world frame, rad.
    setpoint_m : ndarray of shape (3,) or None
    label : str
        Shown above it (its phase and track).
    trail_m : sequence of (3,) arrays
        Its recent positions, oldest first, m.
    observed_m : ndarray of shape (3,) or None
        Its marker as located in this frame (None: not seen), m.
    """

    position_m: FloatArray
    yaw_rad: float
    setpoint_m: FloatArray | None = None
    label: str = ""
    trail_m: Sequence[FloatArray] = ()
    observed_m: FloatArray | None = None


def scene_setup(arena: ArenaConfig, camera: CameraModel) -> SceneSetup:
    """The still scene of an arena seen by ``camera``."""
    bounds = None
    if arena.hoops or arena.obstacles:
        bounds = (np.asarray(arena.plan.bounds_min_m), np.asarray(arena.plan.bounds_max_m))
    hoops = tuple(
        (np.asarray(h.centre_m, dtype=np.float64), h.yaw_rad, h.inner_radius_m, h.tube_m)
        for h in arena.hoops
    )
    obstacles = tuple(
        (
            o.shape,
            o.centre_m,
            (float(o.radius_m or 0.0),) if o.shape == "cylinder" else tuple(o.size_m or (0, 0)),
            o.height_m,
            math.radians(o.yaw_deg),
        )
        for o in arena.obstacles
    )
    line = None
    if arena.robot is not None:
        line = np.asarray(arena.robot.path.path().points_m, dtype=np.float64)
    return SceneSetup(camera, bounds, hoops, obstacles, line)


def stamp(t_ns: int) -> Timestamp:
    """A Foxglove timestamp from nanoseconds since the epoch."""
    return Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000)


def _color(i: int, alpha: float = 1.0) -> Color:
    r, g, b = _PALETTE[i % len(_PALETTE)]
    return Color(r=r, g=g, b=b, a=alpha)


_GREY = Color(r=0.6, g=0.6, b=0.6, a=1.0)


def _point(p: Sequence[float] | FloatArray) -> Point3:
    return Point3(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _yaw_q(yaw: float) -> Quaternion:
    x, y, z, w = yaw_quaternion(yaw)
    return Quaternion(x=x, y=y, z=z, w=w)


def _pose(p: Sequence[float] | FloatArray, q: Quaternion | None = None) -> Pose:
    v = Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2]))
    return Pose(position=v, orientation=q or Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


def _quaternion(r: FloatArray) -> Quaternion:
    x, y, z, w = quaternion_from_matrix(r)
    return Quaternion(x=x, y=y, z=z, w=w)


def _footprint(camera: CameraModel) -> FloatArray:
    """Where the image corners' rays meet the floor (z = 0), shape (4, 3), m."""
    w, h = camera.width, camera.height
    k_inv = np.linalg.inv(camera.camera_matrix)
    rays = (k_inv @ np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], float).T).T
    r = camera.world_T_camera[:3, :3]
    c = camera.position_m
    out = []
    for ray in rays @ r.T:
        s = -c[2] / ray[2] if ray[2] < -1e-9 else 10.0
        out.append(c + s * ray)
    return np.asarray(out)


def static_entities(setup: SceneSetup, t_ns: int) -> list[SceneEntity]:
    """Camera frustum and footprint, arena bounds, hoops, obstacles, the robot's line."""
    ts = stamp(t_ns)
    entities = []
    c = setup.camera.position_m
    corners = _footprint(setup.camera)
    rays = [p for corner in corners for p in (_point(c), _point(corner))]
    entities.append(
        SceneEntity(
            timestamp=ts,
            frame_id="world",
            id="camera",
            lines=[
                LinePrimitive(type=LinePrimitiveLineType.LineList, points=rays, thickness=0.01,
                              color=_GREY),
                LinePrimitive(type=LinePrimitiveLineType.LineLoop,
                              points=[_point(p) for p in corners], thickness=0.01, color=_GREY),
            ],
        )
    )  # fmt: skip
    if setup.bounds_m is not None:
        lo, hi = setup.bounds_m
        box = [(x, y, z) for z in (lo[2], hi[2]) for x, y in
               ((lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1]))]  # fmt: skip
        edges = [(a, (a + 1) % 4) for a in range(4)]
        edges += [(a + 4, (a + 1) % 4 + 4) for a in range(4)] + [(a, a + 4) for a in range(4)]
        pts = [_point(box[k]) for e in edges for k in e]
        entities.append(
            SceneEntity(
                timestamp=ts, frame_id="world", id="bounds",
                lines=[LinePrimitive(type=LinePrimitiveLineType.LineList, points=pts,
                                     thickness=0.005, color=Color(r=0.3, g=0.6, b=0.3, a=0.8))],
            )
        )  # fmt: skip
    for k, (centre, yaw, radius, tube) in enumerate(setup.hoops):
        # the hoop's plane holds z and the direction across the way through
        side = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        up = np.array([0.0, 0.0, 1.0])
        r = radius + 0.5 * tube
        ring = [
            _point(centre + r * (math.cos(a) * side + math.sin(a) * up))
            for a in np.linspace(0.0, 2.0 * math.pi, 48, endpoint=False)
        ]
        entities.append(
            SceneEntity(
                timestamp=ts, frame_id="world", id=f"hoop{k}",
                lines=[LinePrimitive(type=LinePrimitiveLineType.LineLoop, points=ring,
                                     thickness=tube, color=Color(r=0.9, g=0.3, b=0.1, a=1.0))],
            )
        )  # fmt: skip
    for k, (shape, (x, y), dims, height, yaw) in enumerate(setup.obstacles):
        pose = _pose((x, y, 0.5 * height), _yaw_q(yaw))
        colour = Color(r=0.45, g=0.45, b=0.5, a=0.9)
        prim: dict[str, list[Any]]
        if shape == "cylinder":
            d = 2.0 * dims[0]
            prim = {
                "cylinders": [
                    CylinderPrimitive(
                        pose=pose,
                        size=Vector3(x=d, y=d, z=height),
                        bottom_scale=1.0,
                        top_scale=1.0,
                        color=colour,
                    )
                ]
            }
        else:
            prim = {
                "cubes": [
                    CubePrimitive(
                        pose=pose, color=colour, size=Vector3(x=dims[0], y=dims[1], z=height)
                    )
                ]
            }
        entities.append(SceneEntity(timestamp=ts, frame_id="world", id=f"obstacle{k}", **prim))  # type: ignore[arg-type]  # fmt: skip
    if setup.robot_line_m is not None and len(setup.robot_line_m) > 1:
        pts = [_point((p[0], p[1], 0.001)) for p in setup.robot_line_m]
        entities.append(
            SceneEntity(
                timestamp=ts, frame_id="world", id="robot_line",
                lines=[LinePrimitive(type=LinePrimitiveLineType.LineLoop, points=pts,
                                     thickness=0.02, color=Color(r=0.1, g=0.1, b=0.1, a=1.0))],
            )
        )  # fmt: skip
    return entities


def drone_entities(
    drones: Sequence[DroneView], platform_m: FloatArray | None, t_ns: int
) -> list[SceneEntity]:
    """Each drone (sphere, heading arrow, label), its setpoint and trail; the platform."""
    ts = stamp(t_ns)
    out = []
    for i, d in enumerate(drones):
        p = d.position_m
        colour = _color(i)
        prims: dict[str, list[Any]] = {
            "spheres": [SpherePrimitive(pose=_pose(p), color=colour,
                                        size=Vector3(x=2 * DRONE_RADIUS_M, y=2 * DRONE_RADIUS_M,
                                                     z=0.06))],
            "arrows": [ArrowPrimitive(pose=_pose(p, _yaw_q(d.yaw_rad)), shaft_length=0.12,
                                      shaft_diameter=0.015, head_length=0.05, head_diameter=0.04,
                                      color=colour)],
            "texts": [TextPrimitive(pose=_pose(p + np.array([0.0, 0.0, 0.12])), billboard=True,
                                    font_size=14.0, scale_invariant=True, color=colour,
                                    text=f"drone {i} · {d.label}" if d.label else f"drone {i}")],
            "lines": [],
        }  # fmt: skip
        if d.setpoint_m is not None:
            prims["spheres"].append(
                SpherePrimitive(pose=_pose(d.setpoint_m), color=_color(i, 0.35),
                                size=Vector3(x=0.05, y=0.05, z=0.05))
            )  # fmt: skip
        if len(d.trail_m) > 1:
            prims["lines"].append(
                LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=0.01,
                              points=[_point(q) for q in d.trail_m], color=_color(i, 0.7))
            )  # fmt: skip
        out.append(
            SceneEntity(timestamp=ts, frame_id="world", id=f"drone{i}", spheres=prims["spheres"],
                        arrows=prims["arrows"], texts=prims["texts"], lines=prims["lines"])
        )  # fmt: skip
    if platform_m is not None:
        out.append(
            SceneEntity(
                timestamp=ts, frame_id="world", id="platform",
                cubes=[CubePrimitive(pose=_pose(platform_m - np.array([0.0, 0.0, 0.01])),
                                     size=Vector3(x=0.3, y=0.3, z=0.02),
                                     color=Color(r=0.2, g=0.2, b=0.2, a=0.8))],
            )
        )  # fmt: skip
    return out


def transforms(camera: CameraModel, drones: Sequence[DroneView], t_ns: int) -> FrameTransforms:
    """``world`` → ``camera`` and ``world`` → ``drone<i>`` (each estimate, its heading)."""
    ts = stamp(t_ns)
    c = camera.position_m
    out = [
        FrameTransform(
            timestamp=ts, parent_frame_id="world", child_frame_id="camera",
            translation=Vector3(x=float(c[0]), y=float(c[1]), z=float(c[2])),
            rotation=_quaternion(camera.world_T_camera[:3, :3]),
        )
    ]  # fmt: skip
    for i, d in enumerate(drones):
        p = d.position_m
        out.append(
            FrameTransform(
                timestamp=ts, parent_frame_id="world", child_frame_id=f"drone{i}",
                translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                rotation=_yaw_q(d.yaw_rad),
            )
        )  # fmt: skip
    return FrameTransforms(transforms=out)


def camera_calibration(camera: CameraModel, t_ns: int) -> CameraCalibration:
    """The camera's intrinsics for Foxglove's image panel (frame ``camera``)."""
    k = camera.camera_matrix
    return CameraCalibration(
        timestamp=stamp(t_ns),
        frame_id="camera",
        width=camera.width,
        height=camera.height,
        distortion_model=camera.distortion.value,
        D=[float(x) for x in camera.coefficients],
        K=[float(x) for x in k.ravel()],
        R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P=[float(k[0, 0]), 0.0, float(k[0, 2]), 0.0,
           0.0, float(k[1, 1]), float(k[1, 2]), 0.0, 0.0, 0.0, 1.0, 0.0],
    )  # fmt: skip


def image_annotations(
    camera: CameraModel,
    markers: Sequence[MarkerDetection],
    drones: Sequence[DroneView],
    t_ns: int,
) -> ImageAnnotations:
    """Every detected marker circled; each drone's identified marker labelled with its index."""
    ts = stamp(t_ns)
    circles = [
        CircleAnnotation(
            timestamp=ts,
            position=Point2(x=float(m.center_px[0]) + 0.5, y=float(m.center_px[1]) + 0.5),
            diameter=2.0 * float(m.axes_px[0]) + 2.0,
            thickness=1.5,
            outline_color=Color(r=0.1, g=0.9, b=0.2, a=1.0),
            fill_color=Color(r=0.0, g=0.0, b=0.0, a=0.0),
        )
        for m in markers
    ]
    texts = []
    seen = [(i, d.observed_m) for i, d in enumerate(drones) if d.observed_m is not None]
    if seen:
        uv = project_points(camera, np.array([p for _, p in seen]))
        for (i, _), (u, v) in zip(seen, uv, strict=True):
            if math.isfinite(u) and math.isfinite(v):
                texts.append(
                    TextAnnotation(
                        timestamp=ts, position=Point2(x=float(u) + 8.0, y=float(v) - 8.0),
                        text=str(i), font_size=14.0, text_color=_color(i),
                        background_color=Color(r=0.0, g=0.0, b=0.0, a=0.5),
                    )
                )  # fmt: skip
    return ImageAnnotations(circles=circles, texts=texts)
