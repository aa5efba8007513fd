"""``navlab bench accuracy``: localization error against the simulator's ground truth.

The paper's geometry: a 640×480 wide-angle camera (95°, barrel distortion) 3 m above
the floor, markers 0.5–2.5 m below it, tilted a few degrees as a hovering drone is,
moving at up to 0.3 m/s during an 8 ms exposure, with sensor noise. Each frame is
rendered, searched from scratch with the WhyCon detector, and every detection is
located in 3D with the (exact) calibration; errors are the located world position
minus the true marker centre. Run for the paper's 55/20 mm markers and WhyCon's
122/50 mm ones, and for the 55 mm markers again through a fisheye (equidistant) lens
of the same field of view. A second part measures what the paper's z correction surface still
adds once the conic pose and calibration are right.

The third part does not use the simulator's renderer, on which the detector was developed:
frames from :mod:`navlab.bench.raycast` (rays through an OpenCV plumb_bob lens, a Gaussian
lens blur of σ = 0.5, 1.0 and 1.5 px, 4 DN noise) of 55/20 mm markers printed on 85 mm
paper, 1–2.5 m from a 640×480 camera with fx = 380 px. ``range_bias_pct`` is the signed
mean range error over the range, per blur: the bias that a size measurement biased by
blur (or a threshold) puts on every drone's height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from navlab.bench.raycast import PrintedMarker, render_raycast
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import DiscMarker, Scene, rotation_from_normal
from navlab.vision.calibration import ZCorrection
from navlab.vision.camera import CameraModel, DistortionModel, project_points
from navlab.vision.localize import MarkerLocalizer
from navlab.vision.whycon import WhyconConfig, detect_markers

__all__ = [
    "FISHEYE_COEFFICIENTS",
    "RAYCAST_BLURS",
    "AccuracyCase",
    "bench_accuracy",
    "fisheye_camera",
    "measure_case",
    "measure_raycast",
]

FloatArray = NDArray[np.float64]
FISHEYE_COEFFICIENTS = (-0.03, 0.004, 0.0, 0.0)  # k1..k4: a mild real lens, not the ideal r = f·θ
RAYCAST_BLURS = (0.5, 0.7, 1.0, 1.5)  # lens blur of the second renderer's frames, px
RAYCAST_FX = 380.0  # px, 640×480
RAYCAST_DIST = (-0.08, 0.012, 0.0004, -0.0003, 0.0)  # plumb_bob k1, k2, p1, p2, k3


@dataclass(frozen=True, slots=True)
class AccuracyCase:
    """Errors for one marker size (``to_json`` field names are a contract)."""

    name: str
    outer_m: float
    inner_m: float
    samples: int
    detected: int
    errors_m: FloatArray  # (n, 3) world-frame errors
    depth_m: FloatArray  # (n,) distance below the camera

    def _stats(self, mask: NDArray[np.bool_]) -> dict[str, Any]:
        e = self.errors_m[mask]
        if len(e) == 0:
            return {"n": 0}
        horizontal = np.hypot(e[:, 0], e[:, 1])
        abs_e = np.abs(e)
        return {
            "n": len(e),
            "mean_m": {
                "x": round(float(abs_e[:, 0].mean()), 5),
                "y": round(float(abs_e[:, 1].mean()), 5),
                "z": round(float(abs_e[:, 2].mean()), 5),
                "horizontal": round(float(horizontal.mean()), 5),
                "3d": round(float(np.linalg.norm(e, axis=1).mean()), 5),
            },
            "p95_m": {
                "x": round(float(np.percentile(abs_e[:, 0], 95)), 5),
                "y": round(float(np.percentile(abs_e[:, 1], 95)), 5),
                "z": round(float(np.percentile(abs_e[:, 2], 95)), 5),
                "horizontal": round(float(np.percentile(horizontal, 95)), 5),
            },
            "bias_z_m": round(float(e[:, 2].mean()), 5),
        }

    def to_json(self) -> dict[str, Any]:
        """Mean and 95th-percentile errors, overall and for markers 1.8–2.2 m from the camera."""
        everything = np.ones(len(self.errors_m), bool)
        at_2m = np.abs(self.depth_m - 2.0) <= 0.2
        return {
            "outer_m": self.outer_m,
            "inner_m": self.inner_m,
            "samples": self.samples,
            "detected_pct": round(100.0 * self.detected / max(self.samples, 1), 2),
            "all": self._stats(everything),
            "at_2m": self._stats(at_2m),
        }


def _random_markers(
    rng: np.random.Generator,
    camera: CameraModel,
    n: int,
    outer: float,
    inner: float,
    *,
    height_m: float | None,
) -> list[DiscMarker]:
    cam_z = float(camera.world_T_camera[2, 3])
    markers = []
    for i in range(n):
        z = height_m if height_m is not None else cam_z - rng.uniform(0.5, 2.5)
        depth = cam_z - z
        half_w = 0.8 * depth * math.tan(0.5 * 1.66) * 0.75
        half_h = half_w * camera.height / camera.width
        tilt = math.radians(rng.uniform(0.0, 5.0))
        az = rng.uniform(0, 2 * math.pi)
        normal = np.array(
            [math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)]
        )
        speed = rng.uniform(0.0, 0.3)
        heading = rng.uniform(0, 2 * math.pi)
        markers.append(
            DiscMarker(
                id=i,
                position_m=np.array(
                    [rng.uniform(-half_w, half_w), rng.uniform(-half_h, half_h), z]
                ),
                world_R_marker=rotation_from_normal(normal, yaw_rad=rng.uniform(0, 2 * math.pi)),
                outer_m=outer,
                inner_m=inner,
                velocity_m_s=np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0]),
            )
        )
    return markers


def _spread(markers: list[DiscMarker], camera: CameraModel) -> list[DiscMarker]:
    """Drop markers that would overlap in the image (keep the scene unambiguous)."""
    kept: list[DiscMarker] = []
    centres: list[FloatArray] = []
    for m in markers:
        px = project_points(camera, m.position_m[None, :])[0]
        if not np.all(np.isfinite(px)):
            continue
        if all(np.linalg.norm(px - c) > 30.0 for c in centres):
            kept.append(m)
            centres.append(px)
    return kept


def measure_case(
    name: str,
    outer_m: float,
    inner_m: float,
    *,
    frames: int = 30,
    per_frame: int = 10,
    seed: int = 0,
    height_m: float | None = None,
    camera: CameraModel | None = None,
) -> AccuracyCase:
    """Render, detect and locate markers of one size; collect world-frame errors."""
    cam = camera or CameraModel.overhead(3.0, 640, 480)
    renderer = Renderer(cam, RenderOptions())
    rng = np.random.default_rng(seed)
    localizer = MarkerLocalizer(cam, outer_m)
    config = WhyconConfig(outer_m=outer_m, inner_m=inner_m)
    errors: list[FloatArray] = []
    depths: list[float] = []
    samples = detected = 0
    cam_z = float(cam.world_T_camera[2, 3])
    for _ in range(frames):
        markers = _spread(
            _random_markers(rng, cam, per_frame, outer_m, inner_m, height_m=height_m), cam
        )
        frame = renderer.render(Scene(markers=tuple(markers)), rng)
        truth = [t for t in frame.truth if t.visible]
        samples += len(truth)
        dets = detect_markers(frame.image, config)
        for t in truth:
            best = min(dets, key=lambda d: math.dist(d.center_px, t.center_px), default=None)
            if best is None or math.dist(best.center_px, t.center_px) > 3.0:
                continue
            obs = localizer.locate(best)
            if obs is None:
                continue
            detected += 1
            errors.append(obs.position_world_m - t.position_m)
            depths.append(cam_z - float(t.position_m[2]))
    return AccuracyCase(
        name,
        outer_m,
        inner_m,
        samples,
        detected,
        np.asarray(errors).reshape(-1, 3),
        np.asarray(depths),
    )


def fisheye_camera(height_m: float = 3.0) -> CameraModel:
    """The paper's 640×480 overhead camera with an equidistant (fisheye) lens instead.

    Parameters
    ----------
    height_m : float
        Height of the camera above the floor, m.

    Returns
    -------
    CameraModel
        95° horizontal field of view, ``EQUIDISTANT`` model with
        :data:`FISHEYE_COEFFICIENTS`.
    """
    return CameraModel.overhead(
        height_m,
        640,
        480,
        distortion=DistortionModel.EQUIDISTANT,
        coefficients=FISHEYE_COEFFICIENTS,
    )


def measure_raycast(blur_px: float, *, frames: int = 12, seed: int = 0) -> dict[str, Any]:
    """Range and depth errors of 55/20 mm markers on second-renderer frames (see module doc).

    Parameters
    ----------
    blur_px : float
        Lens blur of the frames, Gaussian σ, px.
    frames : int
        Frames of 12 markers each (a 4 × 3 grid, depths uniform in 1–2.5 m, tilts up to 5°).
    seed : int
        Seed of the scenes and the noise.

    Returns
    -------
    dict
        ``samples``, ``detected_pct``, ``range_bias_pct`` (signed mean range error over
        range, %), ``depth_mean_m`` and ``depth_p95_m`` (|depth error|), and
        ``horizontal_mean_m`` (the error across the ray at the true depth).
    """
    width, height = 640, 480
    k = np.array([[RAYCAST_FX, 0.0, 319.5], [0.0, RAYCAST_FX, 239.5], [0.0, 0.0, 1.0]])
    dist = np.array(RAYCAST_DIST)
    camera = CameraModel(
        width=width,
        height=height,
        fx=RAYCAST_FX,
        fy=RAYCAST_FX,
        cx=319.5,
        cy=239.5,
        distortion=DistortionModel.PLUMB_BOB,
        coefficients=RAYCAST_DIST,
    )
    localizer = MarkerLocalizer(camera, 0.055)
    config = WhyconConfig(outer_m=0.055, inner_m=0.020)
    rng = np.random.default_rng(seed)
    rel: list[float] = []
    depth: list[float] = []
    across: list[float] = []
    samples = 0
    for _ in range(frames):
        markers = []
        for gx in np.linspace(-0.75, 0.75, 4):
            for gy in np.linspace(-0.65, 0.65, 3):
                z = rng.uniform(1.0, 2.5)
                x = (gx + rng.uniform(-0.08, 0.08)) * z * 0.8 * (width / 2) / RAYCAST_FX
                y = (gy + rng.uniform(-0.08, 0.08)) * z * 0.8 * (height / 2) / RAYCAST_FX
                tilt = math.radians(rng.uniform(0.0, 5.0))
                az = rng.uniform(0.0, 2.0 * math.pi)
                normal = np.array(
                    [math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), -math.cos(tilt)]
                )
                markers.append(PrintedMarker(np.array([x, y, z]), normal))
        image = render_raycast(k, dist, width, height, markers, rng=rng, blur_px=blur_px)
        observations = localizer.locate_all(detect_markers(image, config))
        for m in markers:
            samples += 1
            ray = m.centre_m / np.linalg.norm(m.centre_m)
            best = min(
                observations,
                key=lambda o: float(np.linalg.norm(o.bearing_cam - ray)),
                default=None,
            )
            if best is None or np.linalg.norm(best.bearing_cam - ray) * RAYCAST_FX > 3.0:
                continue
            true_range = float(np.linalg.norm(m.centre_m))
            rel.append((best.range_m - true_range) / true_range)
            depth.append(float(best.position_cam_m[2] - m.centre_m[2]))
            at_depth = best.bearing_cam * (m.centre_m[2] / best.bearing_cam[2])
            across.append(float(np.linalg.norm(at_depth[:2] - m.centre_m[:2])))
    if not rel:
        return {"samples": samples, "detected_pct": 0.0}
    abs_depth = np.abs(depth)
    return {
        "samples": samples,
        "detected_pct": round(100.0 * len(rel) / samples, 2),
        "range_bias_pct": round(100.0 * float(np.mean(rel)), 4),
        "depth_mean_m": round(float(abs_depth.mean()), 5),
        "depth_p95_m": round(float(np.percentile(abs_depth, 95)), 5),
        "horizontal_mean_m": round(float(np.mean(across)), 6),
    }


def bench_accuracy(*, frames: int = 30, seed: int = 0) -> dict[str, Any]:
    """The accuracy bench: every case, the z correction and the second renderer's range bias.

    Errors for 55/20 and 122/50 mm markers, 55 mm through a fisheye, the z correction,
    and the range bias on frames of the second renderer at three blurs.
    """
    small = measure_case("55mm", 0.055, 0.020, frames=frames, seed=seed)
    large = measure_case("122mm", 0.122, 0.050, frames=frames, seed=seed + 1)
    fisheye = measure_case(
        "55mm_fisheye", 0.055, 0.020, frames=frames, seed=seed + 4, camera=fisheye_camera()
    )
    # the paper's z correction: markers at one constant height (1 m below the camera... 1.0 m up)
    fit_half = measure_case("zfit", 0.055, 0.020, frames=frames, seed=seed + 2, height_m=1.0)
    test_half = measure_case("ztest", 0.055, 0.020, frames=frames, seed=seed + 3, height_m=1.0)
    zfit: dict[str, Any] = {"n_fit": len(fit_half.errors_m), "n_test": len(test_half.errors_m)}
    if len(fit_half.errors_m) >= 6 and len(test_half.errors_m):
        # positions measured = truth + error; truth z = 1.0 for every marker
        measured_fit = fit_half.errors_m + np.array([0.0, 0.0, 1.0])
        corr = ZCorrection.fit(measured_fit, 1.0)
        measured_test = test_half.errors_m + np.array([0.0, 0.0, 1.0])
        after = corr.apply(measured_test)[:, 2] - 1.0
        zfit.update(
            {
                "z_mean_abs_before_m": round(float(np.abs(test_half.errors_m[:, 2]).mean()), 5),
                "z_mean_abs_after_m": round(float(np.abs(after).mean()), 5),
                "z_bias_before_m": round(float(test_half.errors_m[:, 2].mean()), 5),
                "z_bias_after_m": round(float(after.mean()), 5),
            }
        )
    raycast = {
        str(blur): measure_raycast(blur, frames=max(frames // 2, 4), seed=seed + 10 + i)
        for i, blur in enumerate(RAYCAST_BLURS)
    }
    return {
        "cases": {
            "55mm": small.to_json(),
            "122mm": large.to_json(),
            "55mm_fisheye": fisheye.to_json(),
        },
        "zfit": zfit,
        "raycast": raycast,
        "range_bias_pct": {blur: case.get("range_bias_pct") for blur, case in raycast.items()},
        "frames": frames,
    }
