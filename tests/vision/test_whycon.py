"""The WhyCon detector: kernel against the reference, accuracy, tracking, robustness."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray
from scipy import ndimage

from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import (
    WHYCON_RATIO,
    DiscMarker,
    Scene,
    TexturedPatch,
    TextureFilter,
    aruco_patch,
    rotation_from_normal,
)
from navlab.vision import (
    MarkerDetection,
    VisionInputError,
    WhyconConfig,
    WhyconDetector,
    detect_markers,
)
from navlab.vision import _whycon_kernels as _k
from navlab.vision.camera import CameraModel
from tests.vision.reference_whycon import FOUR, reference_search

FloatArray = NDArray[np.float64]
SHIFT = 8  # fractional bits of cv2.ellipse coordinates
CLEAN = RenderOptions(
    noise_sigma_dn=0.0, shot_noise_dn=0.0, exposure_s=0.0, lighting_amplitude=0.0, vignetting=0.0
)


@pytest.fixture(scope="module")
def pinhole() -> CameraModel:
    """The default overhead camera at 2.5 m without lens distortion (f ≈ 293 px)."""
    return CameraModel.overhead(2.5, coefficients=())


@pytest.fixture(scope="module")
def clean_renderer(pinhole: CameraModel) -> Renderer:
    """Noise-free, blur-free, evenly lit renders through the pinhole camera."""
    return Renderer(pinhole, CLEAN)


@pytest.fixture(scope="module")
def noisy_renderer(pinhole: CameraModel) -> Renderer:
    """Default sensor model (noise, uneven light, vignetting, motion blur), pinhole camera."""
    return Renderer(pinhole, RenderOptions())


@pytest.fixture(scope="module")
def webcam_renderer() -> Renderer:
    """The default 50 USD webcam: 95° field of view with barrel distortion, default noise."""
    return Renderer(CameraModel.overhead(2.5), RenderOptions())


def _marker(
    i: int,
    position: tuple[float, float, float] | FloatArray,
    outer_m: float = 0.122,
    **kwargs: object,
) -> DiscMarker:
    return DiscMarker(
        id=i,
        position_m=np.asarray(position, dtype=float),
        outer_m=outer_m,
        inner_m=outer_m * WHYCON_RATIO,
        **kwargs,  # type: ignore[arg-type]
    )


def _nearest(detections: tuple[MarkerDetection, ...], uv: FloatArray) -> float:
    """Distance from ``uv`` to the nearest detected centre, px (inf if none)."""
    return min(
        (math.hypot(d.center_px[0] - uv[0], d.center_px[1] - uv[1]) for d in detections),
        default=math.inf,
    )


def _scatter(
    rng: np.random.Generator, n: int, *, half_x: float = 1.0, half_y: float = 0.7
) -> list[FloatArray]:
    """``n`` floor positions at least 0.3 m apart."""
    out: list[FloatArray] = []
    while len(out) < n:
        p = np.array([rng.uniform(-half_x, half_x), rng.uniform(-half_y, half_y), 0.0])
        if all(np.hypot(*(p - q)[:2]) > 0.3 for q in out):
            out.append(p)
    return out


# -- the kernel against the slow reference -------------------------------------------------


def test_flood_fill_matches_scipy_components() -> None:
    """The run-based fill labels exactly ndimage's 4-connected component, with its moments."""
    rng = np.random.default_rng(0)
    img = (ndimage.gaussian_filter(rng.normal(size=(90, 120)), 2.0) > 0).astype(np.uint8) * 200
    h, w = img.shape
    flat = img.reshape(-1)
    lab = np.zeros(h * w, dtype=np.int32)
    runs = np.zeros((_k.queue_capacity(h, w), 3), dtype=np.int32)
    ctr = np.zeros(_k.N_CTR, dtype=np.int64)
    ctr[_k.C_NEXT] = 1
    st = np.zeros(_k.N_STAT, dtype=np.int64)
    tmap = _k.scalar_map(100)
    labels, _ = ndimage.label(img < 100, structure=FOUR)
    ys, xs = np.nonzero(img < 100)
    for k in rng.choice(len(ys), 25, replace=False):
        y, x = int(ys[k]), int(xs[k])
        base = _k.new_pass(ctr)
        seg = base + 2
        ctr[0] = seg + 1
        _k.flood_fill(
            flat,
            lab,
            w,
            h,
            x,
            y,
            base + 1,
            seg,
            tmap,
            _k.SCALAR_SHIFT,
            1,
            base,
            -5,
            runs,
            0,
            h * w,
            0,
            0,
            w - 1,
            h - 1,
            st,
            False,
        )
        mine = lab.reshape(h, w) == seg
        ref = labels == labels[y, x]
        assert np.array_equal(mine, ref)
        cy, cx = np.nonzero(ref)
        assert st[_k.S_N] == ref.sum()
        assert (st[_k.S_SX], st[_k.S_SY]) == (cx.sum(), cy.sum())
        assert (st[_k.S_SXX], st[_k.S_SXY], st[_k.S_SYY]) == (
            (cx * cx).sum(),
            (cx * cy).sum(),
            (cy * cy).sum(),
        )
        assert (st[_k.S_X0], st[_k.S_Y0], st[_k.S_X1], st[_k.S_Y1]) == (
            cx.min(),
            cy.min(),
            cx.max(),
            cy.max(),
        )
        runs_px = sum(int(r[2] - r[1] + 1) for r in runs[: st[_k.S_END]])
        assert runs_px == ref.sum()


def test_full_search_matches_reference(webcam_renderer: Renderer) -> None:
    """Lazy classification against local thresholds gives the reference's markers and claims."""
    rng = np.random.default_rng(1)
    config = WhyconConfig(subpixel=False, acquisition_passes=3)
    checked = 0
    for _ in range(3):
        markers = tuple(
            _marker(i, p + np.array([0.0, 0.0, rng.uniform(0.0, 0.8)]), rng.choice([0.055, 0.122]))
            for i, p in enumerate(_scatter(rng, 6))
        )
        distractors = (DiscMarker(id=99, position_m=np.array([0.0, 0.0, 0.0]), inner_m=0.0),)
        image = webcam_renderer.render(Scene(markers=markers + distractors), rng).image
        detector = WhyconDetector(config, image_shape=image.shape)
        rows = detector._acquire(image)
        ref, ref_claimed = reference_search(image, list(config.acquisition_fractions), config)
        assert len(rows) == len(ref) >= 4
        for row, mark in zip(rows, ref, strict=True):
            assert (row[_k.R_NO], row[_k.R_NI], row[_k.R_THR]) == (
                mark.n_ring,
                mark.n_inner,
                mark.threshold,
            )
            assert row[_k.R_CX] == pytest.approx(mark.center[0], abs=1e-9)
            assert row[_k.R_CY] == pytest.approx(mark.center[1], abs=1e-9)
            assert row[_k.R_A] == pytest.approx(mark.axes[0], abs=1e-9)
            assert row[_k.R_B] == pytest.approx(mark.axes[1], abs=1e-9)
            assert row[_k.R_ICX] == pytest.approx(mark.inner_center[0], abs=1e-9)
            checked += 1
        cy, cx = round(rows[0][_k.R_ICY]), round(rows[0][_k.R_ICX])
        lab = detector._lab.reshape(image.shape)
        assert np.array_equal(lab == lab[cy, cx], ref_claimed)
    assert checked >= 12


# -- accuracy ----------------------------------------------------------------------------


def test_centre_exact_on_noise_free_renders(clean_renderer: Renderer) -> None:
    """Fronto-parallel 122 mm markers (18–24 px) are located within 0.05 px of the truth."""
    rng = np.random.default_rng(2)
    errors = []
    for _ in range(6):
        markers = tuple(
            _marker(i, p + np.array([0.0, 0.0, rng.uniform(0.0, 0.8)]))
            for i, p in enumerate(_scatter(rng, 5, half_x=0.9, half_y=0.6))
        )
        frame = clean_renderer.render(Scene(markers=markers), rng)
        found = detect_markers(frame.image)
        assert len(found) == len(markers)
        errors += [_nearest(found, t.center_px) for t in frame.truth]
    assert max(errors) < 0.05


def test_axes_and_angle_of_tilted_markers(clean_renderer: Renderer) -> None:
    """A marker tilted by θ about a known axis gives semi-axes ratio cos θ and that axis."""
    rng = np.random.default_rng(3)
    for tilt_deg in (20.0, 35.0, 50.0):
        tilt = math.radians(tilt_deg)
        # Tilt about the world x axis: the minor axis is along image v, the major along u.
        rot = rotation_from_normal((0.0, math.sin(tilt), math.cos(tilt)))
        marker = _marker(0, (0.0, 0.0, 0.8), world_R_marker=rot)
        frame = clean_renderer.render(Scene(markers=(marker,)), rng)
        (found,) = detect_markers(frame.image)
        a, b = found.axes_px
        assert b / a == pytest.approx(math.cos(tilt), abs=0.02)
        assert abs(math.sin(found.angle_rad)) < 0.03
        true_a = clean_renderer.camera.fx * 0.061 / 1.7
        assert a == pytest.approx(true_a, rel=0.03)


def test_centre_with_sensor_noise(noisy_renderer: Renderer) -> None:
    """With noise, uneven light and motion blur the median error stays well below 0.2 px."""
    rng = np.random.default_rng(4)
    errors = []
    for _ in range(8):
        markers = tuple(
            _marker(
                i,
                p + np.array([0.0, 0.0, rng.uniform(0.0, 1.0)]),
                rng.choice([0.055, 0.122]),
                velocity_m_s=np.array([rng.normal(0, 0.3), rng.normal(0, 0.3), 0.0]),
            )
            for i, p in enumerate(_scatter(rng, 5, half_x=0.9, half_y=0.6))
        )
        frame = noisy_renderer.render(Scene(markers=markers), rng)
        found = detect_markers(frame.image)
        errors += [_nearest(found, t.center_px) for t in frame.truth]
    errors_arr = np.array(errors)
    assert np.mean(errors_arr < 0.5) > 0.95
    assert np.median(errors_arr) < 0.1


def _axes(a: float, b: float) -> tuple[int, int]:
    """cv2.ellipse axes in its fixed point (SHIFT fractional bits)."""
    return (round(a * 2**SHIFT), round(b * 2**SHIFT))


def _cv2_growth(a: float, b: float, angle_deg: float) -> float:
    """How far cv2's anti-aliased fill of an (a, b) ellipse reaches past it, px.

    δ of the same-area ellipse (a + δ, b + δ).
    """
    alone = np.zeros((160, 160), dtype=np.uint8)
    mid = (80 * 2**SHIFT, 80 * 2**SHIFT)
    cv2.ellipse(alone, mid, _axes(a, b), angle_deg, 0, 360, 255, -1, cv2.LINE_AA, SHIFT)
    area = alone.sum() / 255.0
    return (-(a + b) + math.sqrt((a - b) ** 2 + 4.0 * area / math.pi)) / 2.0


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 60.0, 90.0, 120.0, 150.0])
def test_rings_drawn_by_opencv(angle_deg: float) -> None:
    """Anti-aliased sub-pixel ellipses drawn by cv2.ellipse, blurred and noisy, are measured."""
    rng = np.random.default_rng(int(angle_deg))
    image = np.full((240, 320), 200, dtype=np.uint8)
    truths = []
    for k, (a, ratio) in enumerate(((8.0, 1.0), (14.0, 0.8), (22.0, 0.6))):
        centre = np.array([60.0 + 100.0 * k, 120.0]) + rng.uniform(-0.5, 0.5, 2)
        b = a * ratio
        c = (round(centre[0] * 2**SHIFT), round(centre[1] * 2**SHIFT))

        def axes(s: float, a: float = a, b: float = b) -> tuple[int, int]:
            return (round(s * a * 2**SHIFT), round(s * b * 2**SHIFT))

        # OpenCV's anti-aliased fill reaches about half a pixel past the nominal axes:
        # the truth is the ellipse of the same area, with axes a + δ and b + δ. The
        # white centre's nominal axes are shrunk by its own δ so that its same-area
        # ellipse is the marker's: r·(a + δ), r·(b + δ).
        grow = _cv2_growth(a, b, angle_deg)
        inner = WHYCON_RATIO * (a + grow)
        inner_b = WHYCON_RATIO * (b + grow)
        grow_i = _cv2_growth(inner, inner_b, angle_deg)
        cv2.ellipse(image, c, axes(1.0), angle_deg, 0, 360, 20, -1, cv2.LINE_AA, SHIFT)
        cv2.ellipse(
            image, c, _axes(inner - grow_i, inner_b - grow_i), angle_deg, 0, 360, 200, -1,
            cv2.LINE_AA, SHIFT,
        )  # fmt: skip
        truths.append((centre, a + grow, b + grow))
    blurred = cv2.GaussianBlur(image, (0, 0), 0.7).astype(np.float64)
    noisy = np.clip(blurred + rng.normal(0.0, 2.0, image.shape), 0, 255).astype(np.uint8)
    found = detect_markers(noisy)
    assert len(found) == 3
    for centre, a, b in truths:
        (det,) = [d for d in found if _nearest((d,), centre) < 1.0]
        assert _nearest((det,), centre) < 0.06
        assert det.axes_px[0] == pytest.approx(a, abs=0.15)
        assert det.axes_px[1] == pytest.approx(b, abs=0.15)
        if b < 0.9 * a:
            diff = (det.angle_rad - math.radians(angle_deg) + math.pi / 2) % math.pi - math.pi / 2
            assert abs(diff) < math.radians(1.5)


def test_ellipse_points_and_conic_agree() -> None:
    """Points from outer_ellipse_points lie on conic_px; the centre is inside."""
    det = MarkerDetection(
        center_px=(100.3, 52.7),
        axes_px=(12.0, 7.5),
        angle_rad=0.6,
        inner_axes_px=(5.0, 3.0),
        inner_center_px=(100.3, 52.7),
        outer_pixels=200,
        inner_pixels=40,
        threshold=100,
        roundness=1.0,
        circularity=1.0,
    )
    pts = det.outer_ellipse_points(32)
    assert pts.shape == (32, 2)
    homog = np.column_stack((pts, np.ones(32)))
    q = det.conic_px
    assert np.allclose(np.einsum("ni,ij,nj->n", homog, q, homog), 0.0, atol=1e-9)
    assert np.array([100.3, 52.7, 1.0]) @ q @ np.array([100.3, 52.7, 1.0]) == pytest.approx(-1.0)
    assert np.linalg.norm(pts[0] - [100.3 + 12 * math.cos(0.6), 52.7 + 12 * math.sin(0.6)]) < 1e-9


# -- tracking ----------------------------------------------------------------------------


def test_tracking_follows_moving_markers(webcam_renderer: Renderer) -> None:
    """Moving markers stay tracked frame after frame, each found once, near its truth."""
    rng = np.random.default_rng(5)
    starts = _scatter(rng, 6, half_x=0.8, half_y=0.5)
    velocities = [np.array([rng.normal(0, 0.6), rng.normal(0, 0.6), 0.0]) for _ in starts]
    detector = WhyconDetector(WhyconConfig(outer_m=0.055, inner_m=0.055 * WHYCON_RATIO))
    tracked_frames = 0
    for k in range(24):
        t = k / 30.0
        markers = tuple(
            _marker(i, p + v * t + [0.0, 0.0, 0.4], 0.055, velocity_m_s=v)
            for i, (p, v) in enumerate(zip(starts, velocities, strict=True))
        )
        frame = webcam_renderer.render(Scene(markers=markers), rng)
        found = detector.detect(frame.image)
        if k >= 3:
            assert len(found) == len(markers)
            assert all(_nearest(found, tr.center_px) < 0.5 for tr in frame.truth)
            tracked_frames += all(d.tracked for d in found)
    assert tracked_frames >= 19
    assert detector.tracked == 6


def test_tracking_touches_only_the_markers_pixels(webcam_renderer: Renderer) -> None:
    """A tracking frame classifies O(marker pixels), never the whole image (lazy, no reset)."""
    rng = np.random.default_rng(17)
    markers = tuple(_marker(i, p, 0.055) for i, p in enumerate(_scatter(rng, 6)))
    detector = WhyconDetector(WhyconConfig(outer_m=0.055, inner_m=0.055 * WHYCON_RATIO))
    frame = webcam_renderer.render(Scene(markers=markers), rng).image
    for _ in range(3):
        detector.detect(frame)
    before = detector._lab.copy()
    found = detector.detect(frame, full_search=False)
    assert len(found) == 6
    assert all(d.tracked for d in found)
    touched = int(np.count_nonzero(detector._lab != before))
    pattern = sum(d.outer_pixels + d.inner_pixels for d in found)
    assert touched < 4 * pattern
    assert touched < 0.01 * frame.size


def test_markers_appear_and_disappear(webcam_renderer: Renderer) -> None:
    """The number of markers may change: new ones are found, lost ones dropped.

    New ones within a sweep of the search bands.
    """
    rng = np.random.default_rng(6)
    spots = _scatter(rng, 8, half_x=0.9, half_y=0.6)
    config = WhyconConfig(search_interval=1, search_bands=3)
    detector = WhyconDetector(config)
    sweep = config.search_interval * config.search_bands
    for count in (2, 5, 8, 3, 0, 4):
        markers = tuple(_marker(i, spots[i]) for i in range(count))
        for _ in range(sweep):
            found = detector.detect(webcam_renderer.render(Scene(markers=markers), rng).image)
        assert len(found) == count
        if count == 0:
            assert found == ()
    assert detector.tracked == 4
    detector.reset()
    assert detector.tracked == 0


@pytest.mark.parametrize("bands", [1, 4])
def test_new_markers_found_within_the_search_interval(
    webcam_renderer: Renderer, bands: int
) -> None:
    """While markers are tracked a new one is found by the periodic search.

    One band per step: within search_interval × search_bands frames, not before its
    band is searched.
    """
    rng = np.random.default_rng(7)
    spots = _scatter(rng, 3)
    config = WhyconConfig(search_interval=2, search_bands=bands)
    detector = WhyconDetector(config)
    for _ in range(3):
        detector.detect(webcam_renderer.render(Scene(markers=(_marker(0, spots[0]),)), rng).image)
    scene = Scene(markers=(_marker(0, spots[0]), _marker(1, spots[1])))
    sweep = config.search_interval * config.search_bands
    counts = [len(detector.detect(webcam_renderer.render(scene, rng).image)) for _ in range(sweep)]
    assert counts[-1] == 2
    assert counts[0] == 1  # the first frame is not a search step


def test_threshold_adapts_to_brightness_change(webcam_renderer: Renderer) -> None:
    """Halving the exposure or a gamma change keeps the markers tracked in the same frame."""
    rng = np.random.default_rng(8)
    markers = tuple(_marker(i, p) for i, p in enumerate(_scatter(rng, 4)))
    detector = WhyconDetector()
    for _ in range(3):
        frame = webcam_renderer.render(Scene(markers=markers), rng)
        detector.detect(frame.image)
    before = detector.detect(frame.image)
    dim = (frame.image.astype(np.float64) * 0.5).astype(np.uint8)
    gamma = (255.0 * (frame.image / 255.0) ** 2.2).astype(np.uint8)
    thresholds = {}
    for name, changed in (("dim", dim), ("gamma", gamma), ("back", frame.image)):
        found = detector.detect(changed, full_search=False)
        assert len(found) == 4
        assert all(d.tracked for d in found)
        assert all(_nearest(found, t.center_px) < 0.5 for t in frame.truth)
        thresholds[name] = np.mean([d.threshold for d in found])
    assert thresholds["dim"] < 0.75 * np.mean([d.threshold for d in before])


def test_lost_marker_found_again_after_a_jump(webcam_renderer: Renderer) -> None:
    """A marker that jumps far from its prediction is found again in the same frame.

    It is lost, and the whole-frame search that the loss triggers finds it.
    """
    rng = np.random.default_rng(9)
    detector = WhyconDetector()
    for x in (-0.5, -0.5, -0.5, 0.6):
        found = detector.detect(
            webcam_renderer.render(Scene(markers=(_marker(0, (x, 0.1, 0.0)),)), rng).image
        )
    assert len(found) == 1
    assert not found[0].tracked


# -- robustness --------------------------------------------------------------------------


def _texture(draw: str, n: int = 128) -> NDArray[np.uint8]:
    t = np.full((n, n), 255, dtype=np.uint8)
    c, r = n // 2, int(n * 0.4)
    if draw == "square ring":
        cv2.rectangle(t, (c - r, c - r), (c + r, c + r), 0, -1)
        s = int(r * WHYCON_RATIO)
        cv2.rectangle(t, (c - s, c - s), (c + s, c + s), 255, -1)
    elif draw == "bullseye":
        cv2.circle(t, (c, c), r, 0, -1, cv2.LINE_AA)
        cv2.circle(t, (c, c), int(r * WHYCON_RATIO), 255, -1, cv2.LINE_AA)
        cv2.circle(t, (c, c), int(r * WHYCON_RATIO * 0.6), 0, -1, cv2.LINE_AA)
    elif draw == "screw":
        t[:] = 200
        cv2.circle(t, (c, c), r, 60, -1, cv2.LINE_AA)
        cv2.circle(t, (c, c), int(r * 0.8), 190, -1, cv2.LINE_AA)
        cv2.line(t, (c - int(r * 0.7), c), (c + int(r * 0.7), c), 20, n // 14, cv2.LINE_AA)
        cv2.line(t, (c, c - int(r * 0.7)), (c, c + int(r * 0.7)), 20, n // 14, cv2.LINE_AA)
    elif draw == "hole":
        t[:] = 120
        cv2.circle(t, (c, c), r, 230, -1, cv2.LINE_AA)
        cv2.circle(t, (c, c), int(r * 0.75), 10, -1, cv2.LINE_AA)
    return t


def test_round_distractors_are_not_reported(webcam_renderer: Renderer) -> None:
    """Dark discs, rings of ratio 0.25–0.7, square rings, bullseyes, screws, holes, tags: none."""
    rng = np.random.default_rng(10)
    kinds = ["disc", "ring 0.25", "ring 0.3", "ring 0.55", "ring 0.7", "square ring"]
    kinds += ["bullseye", "screw", "hole", "aruco"]
    false = 0
    for frame_no in range(6):
        markers: list[DiscMarker] = []
        patches: list[TexturedPatch] = []
        for i, p in enumerate(_scatter(rng, 10, half_x=1.0, half_y=0.7)):
            kind = kinds[(i + frame_no) % len(kinds)]
            # Below ~10 px a square is as round as a circle: square rings from 12 px on.
            size = float(
                rng.choice([0.08, 0.122] if kind == "square ring" else [0.05, 0.08, 0.122])
            )
            pos = p + np.array([0.0, 0.0, rng.uniform(0.0, 0.8)])
            if kind == "disc":
                markers.append(DiscMarker(id=i, position_m=pos, outer_m=size, inner_m=0.0))
            elif kind.startswith("ring"):
                ratio = float(kind.split()[1])
                markers.append(DiscMarker(id=i, position_m=pos, outer_m=size, inner_m=size * ratio))
            elif kind == "aruco":
                patches.append(aruco_patch("DICT_4X4_50", i, size, pos))
            else:
                patches.append(
                    TexturedPatch(texture=_texture(kind), centre_m=pos, size_m=(size, size))
                )
        image = webcam_renderer.render(Scene(tuple(markers), tuple(patches)), rng).image
        false += len(detect_markers(image))
        detector = WhyconDetector()
        for _ in range(3):
            false += len(detector.detect(image))
    assert false == 0


def test_markers_at_the_image_border(noisy_renderer: Renderer) -> None:
    """Markers cut by the border are not reported; inside but touching it they are found."""
    rng = np.random.default_rng(11)
    half_w = 2.5 * math.tan(math.radians(47.5))
    half_h = half_w * 480 / 640
    for dx in (-0.08, -0.04, 0.0, 0.04, 0.07, 0.09):
        markers = (
            _marker(0, (-half_w + dx, 0.0, 0.0)),
            _marker(1, (half_w - dx, 0.2, 0.0)),
            _marker(2, (0.3, half_h - dx, 0.0)),
            _marker(3, (-0.3, -half_h + dx, 0.0)),
        )
        frame = noisy_renderer.render(Scene(markers=markers), rng)
        found = detect_markers(frame.image)
        for d in found:
            assert min(d.center_px) > d.axes_px[0] - 1
            assert d.center_px[0] < 640 - d.axes_px[0]
            assert d.center_px[1] < 480 - d.axes_px[0]
        for t in frame.truth:
            u, v = t.center_px
            margin = min(u, v, 639 - u, 479 - v)
            if margin > 12:  # fully inside, a few pixels of paper to the border
                assert _nearest(found, t.center_px) < 0.3
    detector = WhyconDetector(image_shape=(480, 640))
    for x in np.linspace(-half_w + 0.3, -half_w - 0.1, 12):  # tracked out of the image
        detector.detect(noisy_renderer.render(Scene(markers=(_marker(0, (x, 0, 0)),)), rng).image)
    assert detector.tracked == 0


@pytest.mark.parametrize("cover", [0.2, 0.3, 0.45])
def test_partly_occluded_markers_are_rejected(clean_renderer: Renderer, cover: float) -> None:
    """A light or dark object over part of the ring: rejected, never mis-measured."""
    rng = np.random.default_rng(12)
    for outer, z in ((0.122, 0.0), (0.122, 0.9), (0.055, 0.5)):
        marker = _marker(0, (0.3, 0.2, z), outer)
        for albedo, height in ((0.85, 0.2), (0.05, 0.2), (0.05, 0.02)):
            shade = np.full((4, 4), 255 if albedo > 0.5 else 0, dtype=np.uint8)
            left = 0.3 + outer / 2 - cover * outer
            patch = TexturedPatch(
                texture=shade,
                centre_m=np.array([left + 0.1, 0.2, z + 0.01]),
                size_m=(0.2, height),
                texture_filter=TextureFilter.NEAREST,
            )
            frame = clean_renderer.render(Scene(markers=(marker,), patches=(patch,)), rng)
            assert detect_markers(frame.image) == ()


def test_bgr_input_gives_the_grey_result(webcam_renderer: Renderer) -> None:
    """BGR, BGRA, Fortran-ordered and read-only frames give the grey frame's markers."""
    rng = np.random.default_rng(13)
    markers = tuple(_marker(i, p) for i, p in enumerate(_scatter(rng, 3)))
    grey = webcam_renderer.render(Scene(markers=markers), rng).image
    bgr = np.repeat(grey[:, :, None], 3, axis=2)
    assert detect_markers(bgr) == detect_markers(grey)
    assert len(detect_markers(bgr)) == 3
    bgra = np.concatenate((bgr, np.full((*grey.shape, 1), 255, dtype=np.uint8)), axis=2)
    assert WhyconDetector().detect(bgra) == WhyconDetector().detect(grey)
    view = np.asfortranarray(grey)
    view.setflags(write=False)
    assert detect_markers(view) == detect_markers(grey)
    assert np.array_equal(view, grey)  # the frame is never written to


@pytest.mark.parametrize(
    "image",
    [
        np.zeros((10, 10), dtype=np.float32),
        np.zeros((10, 10), dtype=np.int16),
        np.zeros((10,), dtype=np.uint8),
        np.zeros((10, 10, 2), dtype=np.uint8),
        np.zeros((2, 10, 10, 3), dtype=np.uint8),
        [[0, 1], [2, 3]],
    ],
)
def test_bad_images_raise_naming_the_parameter(image: object) -> None:
    """Wrong dtype or dimensions: a ValueError (VisionInputError) that names ``image``."""
    with pytest.raises(ValueError, match="image"):
        detect_markers(image)  # type: ignore[arg-type]
    with pytest.raises(VisionInputError, match="image"):
        WhyconDetector().detect(image)  # type: ignore[arg-type]


@pytest.mark.parametrize("shape", [(0, 0), (0, 640), (480, 0), (0, 5, 3), (1, 1), (3, 2)])
def test_empty_or_tiny_images_give_nothing(shape: tuple[int, ...]) -> None:
    """Empty and tiny frames give an empty tuple, never an error."""
    image = np.zeros(shape, dtype=np.uint8)
    assert detect_markers(image) == ()
    assert WhyconDetector().detect(image) == ()


def test_blank_and_noise_frames_give_nothing() -> None:
    """Uniform and random frames (any threshold) give no markers and no error."""
    rng = np.random.default_rng(14)
    detector = WhyconDetector()
    for image in (
        np.zeros((120, 160), dtype=np.uint8),
        np.full((120, 160), 255, dtype=np.uint8),
        rng.integers(0, 256, (120, 160), dtype=np.uint8),
    ):
        assert detect_markers(image) == ()
        for _ in range(3):
            assert detector.detect(image) == ()


def test_frame_size_change_restarts_tracking(webcam_renderer: Renderer) -> None:
    """A frame of another size reallocates the buffers and searches afresh."""
    rng = np.random.default_rng(15)
    image = webcam_renderer.render(Scene(markers=(_marker(0, (0.2, 0.1, 0.0)),)), rng).image
    detector = WhyconDetector(image_shape=(480, 640))
    for _ in range(3):
        detector.detect(image)
    assert detector.tracked == 1
    crop = np.ascontiguousarray(image[40:400, 100:600])
    found = detector.detect(crop)
    assert len(found) <= 1
    assert all(not d.tracked for d in found)


def test_max_markers_caps_the_output(webcam_renderer: Renderer) -> None:
    """No more than ``max_markers`` markers are reported, each once."""
    rng = np.random.default_rng(16)
    markers = tuple(_marker(i, p) for i, p in enumerate(_scatter(rng, 6)))
    image = webcam_renderer.render(Scene(markers=markers), rng).image
    assert len(detect_markers(image, WhyconConfig(max_markers=4))) == 4
    centres = [d.center_px for d in detect_markers(image)]
    assert len(centres) == 6
    assert len({(round(u), round(v)) for u, v in centres}) == 6


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("outer_m", 0.0),
        ("inner_m", 0.2),
        ("min_size_px", 0),
        ("max_markers", 0),
        ("identity_bits", 1),
        ("roundness_tolerance", -0.1),
        ("gamma", 10.0),
        ("tile_px", 12),
        ("coast_frames", -1),
        ("acquisition_passes", 9),
        ("min_sectors", 9),
        ("sector_contrast", 0.0),
        ("track", 1),
    ],
)
def test_config_rejects_bad_values_naming_the_field(field: str, value: object) -> None:
    """Every option is checked; the message names it."""
    with pytest.raises(VisionInputError, match=field):
        WhyconConfig(**{field: value})  # type: ignore[arg-type]


def test_window_thresholds_subdivide_the_range() -> None:
    """A lost marker's window is searched at 1/2, 1/4, 3/4, 1/8, … of its grey range."""
    assert [_k.van_der_corput(k) for k in range(1, 8)] == [
        0.5,
        0.25,
        0.75,
        0.125,
        0.375,
        0.625,
        0.875,
    ]


def test_public_api_is_documented() -> None:
    """Every public name of whycon/whycode has a numpy-style docstring with shapes or units."""
    import inspect

    from navlab.vision import whycode, whycon

    for module in (whycon, whycode):
        for name in module.__all__:
            obj = getattr(module, name)
            doc = inspect.getdoc(obj) or ""
            assert doc, name
            if inspect.isfunction(obj):
                assert "Parameters\n----------" in doc, name
                assert "Returns\n-------" in doc, name
            if inspect.isfunction(obj) or inspect.isclass(obj):
                assert any(k in doc for k in ("shape", "px", "DN", " m ", "rad", "m)")), name
