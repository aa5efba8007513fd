"""The WhyCon detector across lenses and image degradations: detection rate, no false positives.

Each case renders seeded frames of markers (some close to the image border) among round
dark distractors (dark discs, rings of the wrong diameter ratio, dark holes in a light
surround), through one lens and one degradation, and checks that the markers are found
and that nothing else is reported, by a stateless search and by a tracking detector.

Besides the renderer's own sensor effects, the degradations of real cameras are applied
to its frames here, by code of this test: defocus (a pillbox PSF, not the renderer's
Gaussian), a strong JPEG, a tone curve the detector is not told of, glare (a saturated
highlight and a veil), greyish paper and ink, and markers tilted 60° from the camera.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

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


def _facing(view: FloatArray, degrees: float, heading: float) -> FloatArray:
    """An orientation whose normal makes ``degrees`` with ``view``.

    ``view`` is the unit direction to the camera; the tilt is towards ``heading`` (rad)
    about it.
    """
    side = np.cross(view, [1.0, 0.0, 0.0] if abs(view[0]) < 0.9 else [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    axis_rot, _ = cv2.Rodrigues(view * heading)
    side = axis_rot @ side
    tilt, _ = cv2.Rodrigues(side * math.radians(degrees))
    normal = tilt @ view
    # The rotation taking +z to the normal.
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, normal)
    angle = math.atan2(float(np.linalg.norm(axis)), float(z @ normal))
    if np.linalg.norm(axis) < 1e-12:
        return np.eye(3)
    rot, _ = cv2.Rodrigues(axis / np.linalg.norm(axis) * angle)
    return np.asarray(rot, dtype=np.float64)


def _scene(
    rng: np.random.Generator,
    camera: CameraModel,
    *,
    tilt_deg: float = 0.0,
    sizes: tuple[float, ...] = (0.08, 0.122),
    ink: float = 0.05,
    paper: float = 0.85,
) -> Scene:
    """Six markers inside, two near the image border, and eight round dark distractors.

    ``tilt_deg`` turns the six inner markers that far from facing the camera (each
    towards a random heading), of outer diameters drawn from ``sizes`` (m); ``ink`` and
    ``paper`` are every marker's albedos.
    """
    eye = camera.world_T_camera[:3, 3]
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
        outer = float(rng.choice(sizes))
        speed = rng.uniform(0.0, 0.5)
        heading = rng.uniform(0.0, 2.0 * math.pi)
        velocity = np.array([speed * math.cos(heading), speed * math.sin(heading), 0.0])
        pos = p + np.array([0.0, 0.0, rng.uniform(0.0, 0.8)])
        markers.append(
            DiscMarker(
                i, pos,
                world_R_marker=_facing(
                    (eye - pos) / np.linalg.norm(eye - pos), tilt_deg,
                    rng.uniform(0.0, 2.0 * math.pi),
                ),
                outer_m=outer, inner_m=outer * WHYCON_RATIO, velocity_m_s=velocity,
                ink_albedo=ink, paper_albedo=paper,
            )
        )  # fmt: skip
    # Two markers whose paper nearly touches the left and top image borders.
    for i, (u, v) in enumerate(((24.0, camera.height / 2 + 40.0), (camera.width / 2 - 60.0, 24.0))):
        pos = _floor_point(camera, u, v)
        markers.append(
            DiscMarker(
                6 + i,
                pos,
                outer_m=0.122,
                inner_m=0.122 * WHYCON_RATIO,
                ink_albedo=ink,
                paper_albedo=paper,
            )
        )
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
        # The tracker, once its periodic search has swept the frame.
        runs += [tracker.detect(frame.image) for _ in range(_sweep(tracker))]
        for dets in (runs[0], runs[-1]):
            expected += len(truths)
            found += sum(_matches(dets, t.center_px, 1.0) for t in truths)
        for dets in runs:
            false += sum(not any(_matches((d,), t.center_px, 3.0) for t in markers) for d in dets)
    assert expected >= 40
    assert false == 0
    assert found >= 0.9 * expected


def _sweep(tracker: WhyconDetector) -> int:
    """Frames in which the periodic search covers the whole frame once."""
    return tracker.config.search_interval * tracker.config.search_bands + 1


def _defocus(image: NDArray[np.uint8], radius_px: float) -> NDArray[np.uint8]:
    """A defocused lens: the image convolved with a pillbox (uniform disc) PSF."""
    n = math.ceil(radius_px)
    yy, xx = np.mgrid[-n : n + 1, -n : n + 1]
    # The disc's area in each pixel, from 8×8 subsamples.
    sub = (np.arange(8) + 0.5) / 8.0 - 0.5
    inside = (
        (xx[..., None, None] + sub[:, None]) ** 2 + (yy[..., None, None] + sub[None, :]) ** 2
        <= radius_px**2
    ).mean(axis=(2, 3))
    kernel = inside / inside.sum()
    out = cv2.filter2D(image.astype(np.float64), -1, kernel, borderType=cv2.BORDER_REFLECT)
    return np.asarray(np.clip(out + 0.5, 0, 255), dtype=np.uint8)


def _gamma(image: NDArray[np.uint8], gamma: float) -> NDArray[np.uint8]:
    """A tone curve the detector is not told of: I' = 255·(I/255)^gamma."""
    lut = np.clip(255.0 * (np.arange(256) / 255.0) ** gamma + 0.5, 0, 255).astype(np.uint8)
    return lut[image]


def _glare(image: NDArray[np.uint8], rng: np.random.Generator) -> NDArray[np.uint8]:
    """A veil of stray light over the frame and one saturated highlight (a lamp's reflection)."""
    h, w = image.shape
    yy, xx = np.mgrid[0:h, 0:w]
    cx, cy = rng.uniform(0.25, 0.75) * w, rng.uniform(0.25, 0.75) * h
    spot = 400.0 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2.0 * (0.06 * w) ** 2))
    veil = 35.0 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2.0 * (0.4 * w) ** 2))
    return np.asarray(np.clip(image + spot + veil, 0, 255), dtype=np.uint8)


def _glare_hides(image: NDArray[np.uint8], uv: FloatArray) -> bool:
    """Whether a marker's centre lies in the saturated highlight (nothing left to see)."""
    u, v = (round(c) for c in uv)
    patch = image[max(v - 6, 0) : v + 7, max(u - 6, 0) : u + 7]
    return bool((patch >= 250).mean() > 0.2)


# name: (render options, scene options, degradation applied to the rendered frame)
DEGRADATIONS: dict[str, tuple[RenderOptions, dict[str, Any], Callable[[Any, Any], Any] | None]] = {
    "defocus r1.5": (RenderOptions(), {}, lambda im, rng: _defocus(im, 1.5)),
    "defocus r2.5": (RenderOptions(), {}, lambda im, rng: _defocus(im, 2.5)),
    "jpeg50": (RenderOptions(jpeg_quality=50), {}, None),
    "gamma 0.45": (RenderOptions(), {}, lambda im, rng: _gamma(im, 0.45)),
    "gamma 2.2": (RenderOptions(), {}, lambda im, rng: _gamma(im, 2.2)),
    "glare": (RenderOptions(), {}, _glare),
    "greyish whites": (RenderOptions(), {"ink": 0.15, "paper": 0.4}, None),
    # 122 mm markers (about 14 px across, 7 px at 60°); an 8 cm one's ring would be 1.4 px
    # wide across its short axis, narrower than the blur.
    "oblique 60": (RenderOptions(), {"tilt_deg": 60.0, "sizes": (0.122,)}, None),
}


@pytest.mark.parametrize("name", list(DEGRADATIONS))
def test_real_camera_degradations(name: str) -> None:
    """Markers found (>= 90 %) and nothing else reported under each real degradation."""
    options, scene_options, degrade = DEGRADATIONS[name]
    camera = CameraModel.overhead(CAMERA_HEIGHT_M)
    renderer = Renderer(camera, options)
    rng = np.random.default_rng(60 + list(DEGRADATIONS).index(name))
    expected = found = false = 0
    for _ in range(3):
        frame = renderer.render(_scene(rng, camera, **scene_options), rng)
        image = frame.image if degrade is None else degrade(frame.image, rng)
        markers = [t for t in frame.truth if t.visible and t.id < DISTRACTOR_ID]
        truths = [
            t
            for t in markers
            if _inside(camera, t.center_px) and not _glare_hides(image, t.center_px)
        ]
        tracker = WhyconDetector()
        runs = [detect_markers(image)]
        runs += [tracker.detect(image) for _ in range(_sweep(tracker))]
        for dets in (runs[0], runs[-1]):
            expected += len(truths)
            found += sum(_matches(dets, t.center_px, 1.5) for t in truths)
        for dets in runs:
            false += sum(not any(_matches((d,), t.center_px, 3.0) for t in markers) for d in dets)
    assert expected >= 36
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
