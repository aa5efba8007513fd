"""3D localization from detections, on rendered frames and on frames drawn by OpenCV."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
import pytest

from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import DiscMarker, Scene, rotation_from_normal
from navlab.vision.camera import CameraModel, project_points
from navlab.vision.localize import MarkerLocalizer, whycon_units
from navlab.vision.whycon import WhyconConfig, detect_markers

OUTER, INNER = 0.122, 0.050


def _match(dets: tuple[Any, ...], px: np.ndarray) -> Any:
    best = min(dets, key=lambda d: math.dist(d.center_px, px))
    assert math.dist(best.center_px, px) < 2.0
    return best


def test_rendered_markers_are_located_to_millimetres() -> None:
    """Noise-free renders of tilted markers 1.5–2.5 m away are located within a few mm."""
    camera = CameraModel.overhead(3.0, 640, 480)
    renderer = Renderer(
        camera, RenderOptions(noise_sigma_dn=0.0, shot_noise_dn=0.0, exposure_s=0.0)
    )
    rng = np.random.default_rng(5)
    markers = []
    for i, (x, y) in enumerate([(-0.8, -0.5), (0.0, 0.0), (0.7, 0.4), (0.9, -0.6), (-0.6, 0.6)]):
        tilt = math.radians(rng.uniform(0, 8))
        normal = (math.sin(tilt), 0.0, math.cos(tilt))
        markers.append(
            DiscMarker(
                i,
                np.array([x, y, rng.uniform(0.5, 1.5)]),
                rotation_from_normal(normal),
                OUTER,
                INNER,
            )
        )
    frame = renderer.render(Scene(markers=tuple(markers)), rng)
    dets = detect_markers(frame.image, WhyconConfig(outer_m=OUTER, inner_m=INNER))
    localizer = MarkerLocalizer(camera, OUTER)
    for truth in frame.truth:
        obs = localizer.locate(_match(dets, truth.center_px))
        assert obs is not None
        error = obs.position_world_m - truth.position_m
        assert np.hypot(error[0], error[1]) < 0.005
        assert abs(error[2]) < 0.02
        assert obs.center_px == pytest.approx(truth.center_px, abs=0.3)


def _fill_growth(a: float, b: float, angle: float, ss: int) -> float:
    """How far cv2's plain fill of an (a, b) ellipse reaches past it, coarse px.

    Drawn on an ``ss``-times finer canvas: δ of the same-area ellipse (a + δ, b + δ).
    """
    shift = 4
    scale = (1 << shift) * ss
    size = int(2 * (max(a, b) + 4) * ss)
    canvas = np.zeros((size, size), np.uint8)
    mid = ((size // 2) << shift, (size // 2) << shift)
    cv2.ellipse(
        canvas, mid, (round(a * scale), round(b * scale)), angle, 0, 360, 255, -1, cv2.LINE_8,
        shift,
    )  # fmt: skip
    area = canvas.sum() / 255.0 / (ss * ss)
    return (-(a + b) + float(np.sqrt((a - b) ** 2 + 4.0 * area / np.pi))) / 2.0


def _draw_marker(
    image: np.ndarray, camera: CameraModel, centre_cam: np.ndarray, ss: int = 8
) -> None:
    """Draw a fronto-parallel marker's projected ring with OpenCV (not the project's renderer).

    Filled ellipses are drawn without anti-aliasing on a canvas ``ss`` times finer and
    area-averaged down: OpenCV's own LINE_AA fill grows shapes by about half a pixel.
    Its plain fill grows them too, by about half a fine pixel (its boundary pixels are
    filled): each ellipse is drawn that much smaller, measured on the fine canvas, so
    that its area is the projected circle's.
    """
    h, w = image.shape
    canvas = cv2.resize(image, (w * ss, h * ss), interpolation=cv2.INTER_NEAREST)
    shift = 4
    scale = (1 << shift) * ss
    for diameter, colour in ((OUTER * 1.25, 235), (OUTER, 10), (INNER, 235)):
        s = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        ring = centre_cam + 0.5 * diameter * np.column_stack(
            (np.cos(s), np.sin(s), np.zeros_like(s))
        )
        world = ring @ camera.world_T_camera[:3, :3].T + camera.world_T_camera[:3, 3]
        px = project_points(camera, world).astype(np.float32)
        (cx, cy), (ew, eh), angle = cv2.fitEllipse(px)
        centre = (
            round((cx + 0.5) * scale - (1 << shift) / 2),
            round((cy + 0.5) * scale - (1 << shift) / 2),
        )
        grow = _fill_growth(ew / 2, eh / 2, angle, ss)
        axes = (round((ew / 2 - grow) * scale), round((eh / 2 - grow) * scale))
        cv2.ellipse(canvas, centre, axes, angle, 0, 360, colour, -1, cv2.LINE_8, shift)
    image[:] = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)


def test_frames_drawn_by_opencv() -> None:
    """Markers drawn with cv2.ellipse, blurred and noisy, are found and located (pinhole camera)."""
    camera = CameraModel.overhead(3.0, 640, 480, coefficients=(0.0, 0.0, 0.0, 0.0, 0.0))
    rng = np.random.default_rng(9)
    image = np.full((480, 640), 120, np.uint8)
    truths = []
    for x, y, depth in [(-0.6, -0.3, 2.0), (0.5, 0.2, 1.6), (0.1, -0.5, 2.4), (-0.4, 0.5, 1.8)]:
        centre = np.array([x, y, depth])
        _draw_marker(image, camera, centre)
        truths.append(centre)
    blurred = cv2.GaussianBlur(image, (0, 0), 0.7)
    image = np.clip(blurred + rng.normal(0, 2.0, image.shape), 0, 255).astype(np.uint8)
    dets = detect_markers(image, WhyconConfig(outer_m=OUTER, inner_m=INNER))
    localizer = MarkerLocalizer(camera, OUTER)
    assert len(dets) == len(truths)
    for centre in truths:
        world = camera.world_T_camera[:3, :3] @ centre + camera.world_T_camera[:3, 3]
        px = project_points(camera, world[None, :])[0]
        obs = localizer.locate(_match(dets, px))
        assert obs is not None
        err = obs.position_cam_m - centre
        assert np.hypot(err[0], err[1]) < 0.006
        assert abs(err[2]) < 0.03


def test_whycon_units() -> None:
    """The paper's axes: x is depth, y = −x_cam, z = −y_cam."""
    assert whycon_units(np.array([1.0, 2.0, 3.0])).tolist() == [3.0, -1.0, -2.0]
