"""The WhyCon detector across lenses and image degradations: detection rate, no false positives.

Each case renders seeded frames of markers (some close to the image border) among round
dark distractors (dark discs, rings of the wrong diameter ratio, dark holes in a light
surround), through one lens and one degradation, and checks that the markers are found
and that nothing else is reported, by a stateless search and by a tracking detector.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.bench.accuracy import FISHEYE_COEFFICIENTS
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import WHYCON_RATIO, DiscMarker, Scene, TexturedPatch
from navlab.vision import MarkerDetection, WhyconDetector, detect_markers
from navlab.vision.camera import CameraModel, DistortionModel, undistort_points

FloatArray = NDArray[np.float64]
CAMERA_HEIGHT_M = 2.5
DISTRACTOR_ID = 100  # ids from here on are distractors, not markers
# From 10 cm (12 px across and more); smaller wrong-ratio rings under JPEG: the test below.
DISTRACTOR_SIZES_M = (0.1, 0.122)
LENSES = {
    "plumb_bob": (DistortionModel.PLUMB_BOB, None),
    "rational": (DistortionModel.RATIONAL_POLYNOMIAL, (-0.25, 0.06, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0)),
    "fisheye": (DistortionModel.EQUIDISTANT, FISHEYE_COEFFICIENTS),
}
CONDITIONS = {
    "jpeg60": RenderOptions(jpeg_quality=60),
    "jpeg75": RenderOptions(jpeg_quality=75),
    "jpeg90": RenderOptions(jpeg_quality=90),
    "vignetting": RenderOptions(vignetting=0.7),
    "uneven light": RenderOptions(lighting_amplitude=0.4),
    "motion blur": RenderOptions(exposure_s=0.02),
}


def _hole(n: int = 64) -> NDArray[np.uint8]:
    """A dark round hole (a screw hole, a cable end) in a light grey surround."""
    t = np.full((n, n), 200, dtype=np.uint8)
    cv2.circle(t, (n // 2, n // 2), int(0.3 * n), 15, -1, cv2.LINE_AA)
    return t


def _scene(rng: np.random.Generator, camera: CameraModel) -> Scene:
    """Six markers inside, two near the image border, and eight round dark distractors."""
    half_x = CAMERA_HEIGHT_M * math.tan(math.radians(47.5)) * 0.9
    half_y = half_x * camera.height / camera.width
    spots: list[FloatArray] = []
    while len(spots) < 14:
        p = np.array([rng.uniform(-0.75, 0.75) * half_x, rng.uniform(-0.75, 0.75) * half_y, 0.0])
        if all(np.hypot(*(p - q)[:2]) > 0.3 for q in spots):
            spots.append(p)
    markers: list[DiscMarker] = []
    patches: list[TexturedPatch] = []
    for i, p in enumerate(spots[:6]):
        outer = float(rng.choice([0.08, 0.122]))
        speed = rng.uniform(0.0, 0.5)
        heading = rng.uniform(0.0, 2.0 * math.pi)
        velocity = np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0])
        pos = p + np.array([0.0, 0.0, rng.uniform(0.0, 0.8)])
        markers.append(
            DiscMarker(i, pos, outer_m=outer, inner_m=outer * WHYCON_RATIO, velocity_m_s=velocity)
        )
    # Two markers whose paper nearly touches the left and top image borders.
    for i, (u, v) in enumerate(((24.0, camera.height / 2 + 40.0), (camera.width / 2 - 60.0, 24.0))):
        pos = _floor_point(camera, u, v)
        markers.append(DiscMarker(6 + i, pos, outer_m=0.122, inner_m=0.122 * WHYCON_RATIO))
    for k, p in enumerate(spots[6:]):
        size = float(rng.choice(DISTRACTOR_SIZES_M))
        pos = p + np.array([0.0, 0.0, rng.uniform(0.0, 0.5)])
        ident = DISTRACTOR_ID + k
        kind = k % 4
        if kind == 0:  # a dark disc
            markers.append(DiscMarker(ident, pos, outer_m=size, inner_m=0.0))
        elif kind in (1, 2):  # rings of the wrong ratio
            ratio = 0.28 if kind == 1 else 0.6
            markers.append(DiscMarker(ident, pos, outer_m=size, inner_m=size * ratio))
        else:
            patches.append(TexturedPatch(texture=_hole(), centre_m=pos, size_m=(size, size)))
    return Scene(markers=tuple(markers), patches=tuple(patches))


def _floor_point(camera: CameraModel, u: float, v: float) -> FloatArray:
    """The floor point (z = 0) seen at pixel (u, v), m."""
    x, y = undistort_points(camera, np.array([[u, v]]))[0]
    ray = np.array([x, y, 1.0])
    rot = camera.world_T_camera[:3, :3]
    origin = camera.world_T_camera[:3, 3]
    d: FloatArray = rot @ ray
    point: FloatArray = origin + d * (-origin[2] / d[2])
    return point


def _matches(dets: tuple[MarkerDetection, ...], uv: FloatArray, tol_px: float) -> bool:
    return any(math.hypot(d.center_px[0] - uv[0], d.center_px[1] - uv[1]) < tol_px for d in dets)


def _inside(camera: CameraModel, uv: FloatArray, margin_px: float = 14.0) -> bool:
    """Whether the centre lies far enough inside the image for the whole ring to be seen."""
    u, v = float(uv[0]), float(uv[1])
    return min(u, v, camera.width - 1 - u, camera.height - 1 - v) > margin_px


@pytest.mark.parametrize("condition", list(CONDITIONS))
@pytest.mark.parametrize("lens", list(LENSES))
def test_detection_rate_and_no_false_positives(lens: str, condition: str) -> None:
    """Markers found (>= 90 %), distractors never reported, stateless and tracking, every lens."""
    model, coefficients = LENSES[lens]
    camera = CameraModel.overhead(CAMERA_HEIGHT_M, distortion=model, coefficients=coefficients)
    renderer = Renderer(camera, CONDITIONS[condition])
    seed = 20 + 7 * list(LENSES).index(lens) + list(CONDITIONS).index(condition)
    rng = np.random.default_rng(seed)
    expected = found = false = 0
    for _ in range(3):
        frame = renderer.render(_scene(rng, camera), rng)
        markers = [t for t in frame.truth if t.visible and t.id < DISTRACTOR_ID]
        truths = [t for t in markers if _inside(camera, t.center_px)]
        tracker = WhyconDetector()
        runs = [detect_markers(frame.image)]
        # The tracker, once its periodic full search has had a chance to run.
        runs += [tracker.detect(frame.image) for _ in range(2 * tracker.config.search_interval)]
        for dets in (runs[0], runs[-1]):
            expected += len(truths)
            found += sum(_matches(dets, t.center_px, 1.0) for t in truths)
        for dets in runs:
            false += sum(not any(_matches((d,), t.center_px, 3.0) for t in markers) for d in dets)
    assert expected >= 40
    assert false == 0
    assert found >= 0.9 * expected


def test_small_wrong_ratio_rings_under_jpeg_are_not_reported() -> None:
    """6 cm rings of diameter ratio 0.28 at 2.5 m (about 7 px across), JPEG 60: none reported."""
    camera = CameraModel.overhead(CAMERA_HEIGHT_M)
    renderer = Renderer(camera, RenderOptions(jpeg_quality=60))
    rng = np.random.default_rng(40)
    false = 0
    for _ in range(3):
        rings = tuple(
            DiscMarker(i, np.array([x, y, 0.0]), outer_m=0.06, inner_m=0.06 * 0.28)
            for i, (x, y) in enumerate(
                (x, y) for x in np.linspace(-1.5, 1.5, 6) for y in np.linspace(-1.0, 1.0, 4)
            )
        )
        image = renderer.render(Scene(markers=rings), rng).image
        false += len(detect_markers(image))
    assert false == 0
