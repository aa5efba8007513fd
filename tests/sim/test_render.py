"""The virtual overhead camera: marker geometry, blur, noise, tags, hoops and edge cases."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.sim.render import RenderedFrame, Renderer, RenderOptions
from navlab.sim.scene import (
    DiscMarker,
    FloorParams,
    Hoop,
    Scene,
    aruco_patch,
    rotation_from_normal,
)
from navlab.vision.camera import CameraModel, DistortionModel

F_PX = 600.0
CAMERA_HEIGHT_M = 2.0
OUTER_M = 0.122
INNER_M = 0.050
CLEAN = RenderOptions(
    noise_sigma_dn=0.0,
    shot_noise_dn=0.0,
    floor_texture=False,
    lighting_amplitude=0.0,
    vignetting=0.0,
    exposure_s=0.0,
    white_dn=255.0,
    black_dn=0.0,
)
GREY_FLOOR = FloorParams(albedo=0.5, contrast=0.0)
WHITE_FLOOR = FloorParams(albedo=1.0, contrast=0.0)


def _pinhole() -> CameraModel:
    """640×480, f = 600 px, no distortion, 2 m above the floor looking down."""
    return CameraModel.overhead(CAMERA_HEIGHT_M, 640, 480, f_px=F_PX, coefficients=(0.0,) * 5)


@pytest.fixture(scope="module")
def clean() -> Renderer:
    """A noise-free, blur-free, distortion-free renderer with pure black ink and white paper."""
    return Renderer(_pinhole(), CLEAN)


@pytest.fixture(scope="module")
def realistic() -> Renderer:
    """The default wide-angle USB camera at 2.5 m with default (noisy) options."""
    return Renderer(CameraModel.overhead(2.5), RenderOptions())


def _marker(marker_id: int, position: tuple[float, float, float], **kwargs: object) -> DiscMarker:
    """A 122/50 mm WhyCon marker with pure black ink and white paper."""
    return DiscMarker(
        id=marker_id,
        position_m=np.array(position, dtype=np.float64),
        outer_m=OUTER_M,
        inner_m=INNER_M,
        ink_albedo=0.0,
        paper_albedo=1.0,
        **kwargs,  # type: ignore[arg-type]
    )


def _darkness(image: NDArray[np.uint8]) -> NDArray[np.float64]:
    """1 − I/255 per pixel."""
    return 1.0 - image.astype(np.float64) / 255.0


def _moments(
    weights: NDArray[np.float64], x0: int, y0: int
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Mass, centroid (2,) and covariance (2, 2) of ``weights`` placed at pixel (x0, y0)."""
    yy, xx = np.mgrid[y0 : y0 + weights.shape[0], x0 : x0 + weights.shape[1]]
    mass = float(weights.sum())
    c = np.array([(weights * xx).sum(), (weights * yy).sum()]) / mass
    dx, dy = xx - c[0], yy - c[1]
    cov = np.array(
        [
            [(weights * dx * dx).sum(), (weights * dx * dy).sum()],
            [(weights * dx * dy).sum(), (weights * dy * dy).sum()],
        ]
    )
    return mass, c, cov / mass


def _render(renderer: Renderer, markers: list[DiscMarker], floor: FloorParams) -> RenderedFrame:
    """Render markers only, with a fixed rng."""
    return renderer.render(Scene(markers=tuple(markers), floor=floor), np.random.default_rng(0))


POSITIONS = [
    (0.0, 0.0, 0.5),
    (0.2123, -0.2456, 0.65),
    (0.31, 0.17, 0.8),
    (-0.52, 0.33, 0.2),
    (0.6, -0.4, 0.0),
    (-0.61, -0.43, 0.37),
]


def test_fronto_parallel_centres_within_0_05_px(clean: Renderer) -> None:
    """Each level marker's darkness centroid in its paper lies within 0.05 px of its projection."""
    markers = [_marker(i, p) for i, p in enumerate(POSITIONS)]
    frame = _render(clean, markers, GREY_FLOOR)
    dark = _darkness(frame.image)
    for marker, truth in zip(markers, frame.truth, strict=True):
        assert truth.visible
        assert marker.paper_scale is not None
        depth = CAMERA_HEIGHT_M - float(marker.position_m[2])
        ring_px = 0.5 * OUTER_M * F_PX / depth
        paper_px = 0.5 * marker.paper_scale * OUTER_M * F_PX / depth
        half = math.ceil(ring_px + 1.0)
        assert half < paper_px - 1.0  # the window holds the ring and only paper around it
        u, v = (round(float(c)) for c in truth.center_px)
        window = dark[v - half : v + half + 1, u - half : u + half + 1]
        _, centroid, _ = _moments(window, u - half, v - half)
        assert np.max(np.abs(centroid - truth.center_px)) < 0.05


def test_truth_is_cv2_projection_with_distortion(realistic: Renderer) -> None:
    """With lens distortion the truth centre equals cv2.projectPoints of the marker centre."""
    cam = realistic.camera
    markers = [_marker(i, p) for i, p in enumerate(POSITIONS)]
    frame = realistic.render(Scene(markers=tuple(markers)), np.random.default_rng(1))
    rvec, tvec = cam.opencv_extrinsics()
    pts = np.array([m.position_m for m in markers])
    ref, _ = cv2.projectPoints(pts, rvec, tvec, cam.camera_matrix, cam.dist_coeffs)
    got = np.array([t.center_px for t in frame.truth])
    np.testing.assert_allclose(got, ref.reshape(-1, 2), rtol=0, atol=1e-9)
    assert [t.id for t in frame.truth] == list(range(len(markers)))


@pytest.mark.parametrize("tilt_deg", [25.0, 40.0, 60.0])
def test_tilted_marker_is_the_projected_ellipse(clean: Renderer, tilt_deg: float) -> None:
    """A marker tilted about x images as an ellipse of the analytic area and axis ratio."""
    tilt = math.radians(tilt_deg)
    rot = rotation_from_normal((0.0, -math.sin(tilt), math.cos(tilt)))
    marker = _marker(0, (0.0, 0.0, 0.5), world_R_marker=rot)
    frame = _render(clean, [marker], WHITE_FLOOR)
    mass, _, cov = _moments(_darkness(frame.image), 0, 0)
    scale = F_PX / (CAMERA_HEIGHT_M - 0.5)
    area = math.pi * ((OUTER_M / 2) ** 2 - (INNER_M / 2) ** 2) * scale**2 * math.cos(tilt)
    assert mass == pytest.approx(area, rel=0.01)
    minor, major = np.sqrt(np.linalg.eigvalsh(cov))
    assert minor / major == pytest.approx(math.cos(tilt), rel=0.01)
    radius_rms = math.sqrt(((OUTER_M / 2) ** 2 + (INNER_M / 2) ** 2) / 4.0) * scale
    assert major == pytest.approx(radius_rms, rel=0.01)
    assert cov[0, 0] > cov[1, 1]  # foreshortened along image y


def _reference_disc(
    renderer: Renderer,
    marker: DiscMarker,
    background: NDArray[np.float32],
    box: tuple[int, int, int, int],
) -> NDArray[np.float64]:
    """Slow, plain numpy render of one static disc over ``background`` inside ``box``."""
    cam, opts = renderer.camera, renderer.options
    ss = opts.supersampling
    x0, y0, x1, y1 = box
    rays = renderer.rays.astype(np.float64)
    h, w = cam.height, cam.width
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    us = np.arange(x0, x1)[None, :, None, None] + offs[None, None, None, :]
    vs = np.arange(y0, y1)[:, None, None, None] + offs[None, None, :, None]
    us, vs = np.broadcast_arrays(us, vs)
    iu = np.clip(np.floor(us).astype(int), 0, w - 2)
    iv = np.clip(np.floor(vs).astype(int), 0, h - 2)
    tu, tv = (us - iu)[..., None], (vs - iv)[..., None]
    ray = (
        (1 - tu) * (1 - tv) * rays[iv, iu]
        + tu * (1 - tv) * rays[iv, iu + 1]
        + (1 - tu) * tv * rays[iv + 1, iu]
        + tu * tv * rays[iv + 1, iu + 1]
    )
    d = np.concatenate((ray, np.ones((*ray.shape[:-1], 1))), axis=-1)
    pose = cam.camera_T_world
    c = pose[:3, :3] @ marker.position_m + pose[:3, 3]
    axes = pose[:3, :3] @ marker.world_R_marker
    t = (axes[:, 2] @ c) / (d @ axes[:, 2])
    p = t[..., None] * d - c
    a, b = p @ axes[:, 0], p @ axes[:, 1]
    assert marker.paper_scale is not None
    half_paper = 0.5 * marker.paper_scale * marker.outer_m
    on_paper = (np.abs(a) <= half_paper) & (np.abs(b) <= half_paper) & (t > 0)
    r2 = a * a + b * b
    ink = (r2 >= (marker.inner_m / 2) ** 2) & (r2 < (marker.outer_m / 2) ** 2)
    gain = renderer.gain.astype(np.float64)[y0:y1, x0:x1, None, None]
    albedo = np.where(ink, marker.ink_albedo, marker.paper_albedo)
    shade = opts.black_dn + opts.white_dn * albedo * gain
    bg = background.astype(np.float64)[y0:y1, x0:x1, None, None]
    return np.asarray(np.where(on_paper, shade, bg).mean(axis=(2, 3)))


def test_disc_kernel_matches_slow_reference(realistic: Renderer) -> None:
    """The fast kernel equals a plain numpy ray-casting reference, distortion and tilt on."""
    marker = DiscMarker(
        id=0,
        position_m=np.array([0.42, -0.31, 1.3]),
        world_R_marker=rotation_from_normal((0.3, 0.2, 1.0), yaw_rad=0.4),
        outer_m=OUTER_M,
        inner_m=INNER_M,
    )
    opts = RenderOptions(noise_sigma_dn=0.0, shot_noise_dn=0.0, exposure_s=0.0)
    renderer = Renderer(realistic.camera, opts)
    floor = FloorParams(seed=3)
    frame = renderer.render(Scene(markers=(marker,), floor=floor), np.random.default_rng(0))
    background = renderer.background(floor)
    u, v = (round(float(c)) for c in frame.truth[0].center_px)
    box = (u - 40, v - 40, u + 41, v + 41)
    ref = _reference_disc(renderer, marker, background, box)
    crop = frame.image[box[1] : box[3], box[0] : box[2]].astype(np.float64)
    assert np.max(np.abs(crop - ref)) <= 0.5 + 1e-3
    assert float(np.ptp(ref)) > 100.0  # the crop holds the marker, not just floor
    outside = frame.image.astype(np.float64)
    rounded = np.floor(background.astype(np.float64) + 0.5)
    outside[box[1] : box[3], box[0] : box[2]] = rounded[box[1] : box[3], box[0] : box[2]]
    np.testing.assert_array_equal(outside, rounded)


def test_marker_edge_cases(clean: Renderer) -> None:
    """Markers off-image, behind the camera, upside down or at the camera plane don't crash."""
    flipped = np.diag([1.0, -1.0, -1.0])
    markers = [
        _marker(0, (5.0, 0.0, 0.0)),  # in front, far outside the view
        _marker(1, (0.0, 0.0, 3.0)),  # above (behind) the camera
        _marker(2, (0.2, 0.1, 0.5), world_R_marker=flipped),  # printed side down
        _marker(3, (0.05, 0.0, CAMERA_HEIGHT_M), world_R_marker=rotation_from_normal((-1, 0, 0))),
        _marker(4, (0.0, 0.0, 0.5)),  # an ordinary one
    ]
    frame = _render(clean, markers, WHITE_FLOOR)
    visible = [t.visible for t in frame.truth]
    assert visible == [False, False, False, False, True]
    assert np.all(np.isnan(frame.truth[1].center_px))
    dark = _darkness(frame.image)
    alone = _darkness(_render(clean, [markers[4]], WHITE_FLOOR).image)
    np.testing.assert_array_equal(dark, alone)


def test_markers_partly_outside_are_clipped(clean: Renderer) -> None:
    """A marker across the border is drawn up to it; its visibility follows its centre."""
    depth = CAMERA_HEIGHT_M
    inside = _marker(0, (-319.0 * depth / F_PX, 0.0, 0.0))  # centre at u ≈ 0.5 px
    outside = _marker(1, (324.0 * depth / F_PX, 0.5, 0.0))  # centre at u ≈ 643.5 px
    frame = _render(clean, [inside, outside], WHITE_FLOOR)
    assert frame.truth[0].visible
    assert not frame.truth[1].visible
    dark = _darkness(frame.image)
    assert dark[:, 0].max() > 0.9
    assert dark[:, -1].max() > 0.9
    scale = F_PX / depth
    ring_area = math.pi * ((OUTER_M / 2) ** 2 - (INNER_M / 2) ** 2) * scale**2
    assert 0.5 < dark[:, :320].sum() / ring_area < 0.6


def test_motion_blur_keeps_mass_and_centre(clean: Renderer) -> None:
    """Blur along x keeps the ink mass and centroid and widens x by L²/12."""
    speed, exposure = 2.0, 0.01
    blurred = Renderer(_pinhole(), replace(CLEAN, exposure_s=exposure))
    still = _marker(0, (0.1, 0.05, 0.5))
    moving = _marker(0, (0.1, 0.05, 0.5), velocity_m_s=np.array([speed, 0.0, 0.0]))
    m0, c0, cov0 = _moments(_darkness(_render(blurred, [still], WHITE_FLOOR).image), 0, 0)
    m1, c1, cov1 = _moments(_darkness(_render(blurred, [moving], WHITE_FLOOR).image), 0, 0)
    length_px = speed * exposure * F_PX / (CAMERA_HEIGHT_M - 0.5)
    assert m1 == pytest.approx(m0, rel=0.01)
    assert np.max(np.abs(c1 - c0)) < 0.05
    assert cov1[0, 0] - cov0[0, 0] == pytest.approx(length_px**2 / 12.0, rel=0.1)
    assert cov1[1, 1] == pytest.approx(cov0[1, 1], rel=0.02)


def test_seeded_noise_is_reproducible(realistic: Renderer) -> None:
    """The same rng seed gives identical bytes; different seeds give different noise."""
    scene = Scene(markers=(_marker(0, (0.1, 0.2, 0.7)),))
    a = realistic.render(scene, np.random.default_rng(42)).image
    b = realistic.render(scene, np.random.default_rng(42)).image
    c = realistic.render(scene, np.random.default_rng(43)).image
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()
    assert a.dtype == np.uint8
    assert a.shape == (480, 640)


def test_noise_level_matches_options() -> None:
    """On a flat floor the pixel noise has σ² = noise_sigma² + shot · (I − black)."""
    opts = RenderOptions(floor_texture=False, lighting_amplitude=0.0, vignetting=0.0)
    renderer = Renderer(_pinhole(), opts)
    floor = FloorParams(albedo=0.6, contrast=0.0)
    level = float(renderer.background(floor)[0, 0])
    image = renderer.render(Scene(floor=floor), np.random.default_rng(5)).image
    expected = math.sqrt(opts.noise_sigma_dn**2 + opts.shot_noise_dn * (level - opts.black_dn))
    assert float(image.std()) == pytest.approx(math.sqrt(expected**2 + 1.0 / 12.0), rel=0.05)
    assert float(image.mean()) == pytest.approx(level, abs=0.1)


def test_jpeg_roundtrip_option() -> None:
    """jpeg_quality re-encodes the frame: same shape and dtype, slightly different pixels."""
    cam = _pinhole()
    scene = Scene(markers=(_marker(0, (0.0, 0.0, 0.5)),))
    plain = Renderer(cam, CLEAN).render(scene, np.random.default_rng(0)).image
    opts = replace(CLEAN, jpeg_quality=70)
    jpeg = Renderer(cam, opts).render(scene, np.random.default_rng(0)).image
    assert jpeg.shape == plain.shape
    assert jpeg.dtype == np.uint8
    assert 0.0 < float(np.abs(jpeg.astype(int) - plain).mean()) < 2.0


def test_aruco_patch_is_detected(realistic: Renderer) -> None:
    """cv2.aruco finds rendered tags with the right ids, upright and rotated."""
    tags = (
        aruco_patch("DICT_4X4_50", 7, 0.2, (0.3, -0.2, 0.0)),
        aruco_patch(
            "DICT_4X4_50", 3, 0.18, (-0.4, 0.3, 0.4), rotation_from_normal((0, 0, 1), yaw_rad=0.6)
        ),
    )
    frame = realistic.render(Scene(patches=tags), np.random.default_rng(2))
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    detector = cv2.aruco.ArucoDetector(dictionary, cv2.aruco.DetectorParameters())
    _, ids, _ = detector.detectMarkers(frame.image)
    assert ids is not None
    assert sorted(np.asarray(ids).ravel().tolist()) == [3, 7]


def test_hoop_is_a_dark_ring(clean: Renderer) -> None:
    """A level hoop images as a dark circle of the projected radius around a clear opening."""
    hoop = Hoop(centre_m=np.array([0.0, 0.0, 0.5]), inner_radius_m=0.3, tube_m=0.03)
    frame = clean.render(Scene(hoops=(hoop,), floor=WHITE_FLOOR), np.random.default_rng(0))
    scale = F_PX / (CAMERA_HEIGHT_M - 0.5)
    radius_px = (0.3 + 0.015) * scale
    cam = clean.camera
    for angle in np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False):
        u = round(cam.cx + radius_px * math.cos(angle))
        v = round(cam.cy + radius_px * math.sin(angle))
        assert frame.image[v, u] < 60
    assert frame.image[round(cam.cy), round(cam.cx)] == 255
    assert frame.image[round(cam.cy), round(cam.cx + 0.5 * radius_px)] == 255


def test_fisheye_marker_on_axis(clean: Renderer) -> None:
    """An equidistant (fisheye) camera renders an on-axis marker centred on its projection."""
    cam = CameraModel.overhead(
        CAMERA_HEIGHT_M,
        640,
        480,
        distortion=DistortionModel.EQUIDISTANT,
        coefficients=(0.05, -0.01, 0, 0),
    )
    renderer = Renderer(cam, clean.options)
    frame = _render(renderer, [_marker(0, (0.0, 0.0, 0.8))], WHITE_FLOOR)
    _, centroid, _ = _moments(_darkness(frame.image), 0, 0)
    assert np.max(np.abs(centroid - frame.truth[0].center_px)) < 0.05


def test_two_cameras_share_a_scene() -> None:
    """Two renderers of one scene report each camera's own projection of the same marker."""
    top = CameraModel.overhead(2.5, 320, 240)
    pose = top.world_T_camera
    pose[:3, 3] = (0.8, 0.0, 2.5)
    side = top.with_pose(pose)
    scene = Scene(markers=(_marker(0, (0.4, 0.0, 0.3)),))
    a = Renderer(top).render(scene, np.random.default_rng(0)).truth[0]
    b = Renderer(side).render(scene, np.random.default_rng(0)).truth[0]
    assert a.visible
    assert b.visible
    assert b.center_px[0] == pytest.approx(2.0 * side.cx - a.center_px[0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"noise_sigma_dn": -1.0}, "noise_sigma_dn"),
        ({"vignetting": 1.0}, "vignetting"),
        ({"jpeg_quality": 0}, "jpeg_quality"),
        ({"supersampling": 0}, "supersampling"),
        ({"white_dn": 0.0}, "white_dn"),
    ],
)
def test_render_options_validation(kwargs: dict[str, object], match: str) -> None:
    """Bad render options raise ValueError naming the option."""
    with pytest.raises(ValueError, match=match):
        RenderOptions(**kwargs)  # type: ignore[arg-type]


def test_scene_validation() -> None:
    """Bad scene values raise ValueError naming the field."""
    with pytest.raises(ValueError, match="inner_m"):
        DiscMarker(id=0, position_m=np.zeros(3), outer_m=0.05, inner_m=0.06)
    with pytest.raises(ValueError, match="position_m"):
        DiscMarker(id=0, position_m=np.zeros(2))
    with pytest.raises(ValueError, match="world_R_marker"):
        DiscMarker(id=0, position_m=np.zeros(3), world_R_marker=2.0 * np.eye(3))
    with pytest.raises(ValueError, match="dictionary_name"):
        aruco_patch("DICT_NOPE", 0, 0.1, (0, 0, 0))
    with pytest.raises(ValueError, match="marker_id"):
        aruco_patch("DICT_4X4_50", 50, 0.1, (0, 0, 0))
    with pytest.raises(ValueError, match="tube_m"):
        Hoop(centre_m=np.zeros(3), tube_m=0.0)


def test_render_rejects_bad_arguments(clean: Renderer) -> None:
    """render() wants a Scene and a numpy Generator."""
    with pytest.raises(ValueError, match="scene"):
        clean.render([], np.random.default_rng(0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rng"):
        clean.render(Scene(), 0)  # type: ignore[arg-type]
