"""WhyCode identities: the necklace code, the marker texture, decoding of id and yaw."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import WHYCON_RATIO, DiscMarker, Scene, TexturedPatch, rotation_from_normal
from navlab.vision import (
    WHYCODE_AREA_RATIO,
    VisionInputError,
    WhyconConfig,
    WhyconDetector,
    decode_identities,
    detect_markers,
    necklace_code,
    whycode_texture,
)
from navlab.vision.camera import CameraModel, project_points
from navlab.vision.whycode import CODE_INNER, CODE_OUTER

FloatArray = NDArray[np.float64]

# whycon.md §6.1: ids per bit count at minimum Hamming distance 1, 2, 3.
NECKLACES = {
    2: (1, 1, 1),
    3: (2, 1, 1),
    4: (3, 2, 1),
    5: (6, 3, 2),
    6: (9, 5, 2),
    7: (18, 9, 3),
    8: (30, 16, 3),
    9: (56, 28, 6),
    10: (99, 51, 7),
    11: (186, 93, 11),
    12: (335, 170, 16),
}


@pytest.fixture(scope="module")
def renderer() -> Renderer:
    """Default sensor model through the pinhole overhead camera at 2.5 m."""
    return Renderer(CameraModel.overhead(2.5, coefficients=()), RenderOptions())


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _expected_yaw(camera: CameraModel, centre: FloatArray, rot: FloatArray) -> float:
    """Image yaw of a patch: the rotation of the affine map texture → image (polar part)."""
    eps = 1e-3
    c, ex, ey = project_points(
        camera, np.array([centre, centre + eps * rot[:, 0], centre - eps * rot[:, 1]])
    )
    u, _, vt = np.linalg.svd(np.column_stack((ex - c, ey - c)) / eps)
    q = u @ vt
    return math.atan2(q[1, 0], q[0, 0])


def _patch(
    ident: int, bits: int, centre: FloatArray, rot: FloatArray, outer_m: float
) -> TexturedPatch:
    texture = whycode_texture(ident, bits, 256)
    return TexturedPatch(
        texture=texture, centre_m=centre, size_m=(1.25 * outer_m, 1.25 * outer_m), world_R_patch=rot
    )


def test_necklace_counts_match_the_reference_generator() -> None:
    """Ids per bit count and Hamming distance equal whycode-gen's table (whycon.md §6.1)."""
    for bits, counts in NECKLACES.items():
        assert tuple(necklace_code(bits, min_hamming=h).count for h in (1, 2, 3)) == counts


@pytest.mark.parametrize(("bits", "hamming"), [(6, 1), (8, 2), (10, 3)])
def test_code_words_are_aperiodic_canonical_rotations(bits: int, hamming: int) -> None:
    """Each id is the smallest rotation of an aperiodic word; the tables invert rotations."""
    code = necklace_code(bits, min_hamming=hamming)
    mask = (1 << bits) - 1

    def rotl(word: int, m: int) -> int:
        return ((word << m) | (word >> (bits - m))) & mask if m else word

    for ident, word in enumerate(code.words):
        rotations = [rotl(word, m) for m in range(bits)]
        assert word == min(rotations)
        assert len(set(rotations)) == bits
        for m, rotated in enumerate(rotations):
            assert code.lut_id[rotated] == ident
            assert code.lut_rot[rotated] == m
    for a in range(code.count):
        for b in range(a):
            dist = min(bin(rotl(code.words[a], m) ^ code.words[b]).count("1") for m in range(bits))
            assert dist >= hamming
    assert np.sum(code.lut_id >= 0) == bits * code.count


@pytest.mark.parametrize("ident", range(9))
def test_texture_has_half_black_code_ring_for_every_id(ident: int) -> None:
    """Manchester coding: the code annulus is half ink whatever the id; rings as specified."""
    n = 400
    texture = whycode_texture(ident, 6, n, paper_scale=1.0)
    assert texture.shape == (n, n)
    assert texture.dtype == np.uint8
    y, x = np.mgrid[0:n, 0:n] + 0.5
    r = np.hypot(x - n / 2, y - n / 2) / (n / 2)
    ink = 1.0 - texture / 255.0
    annulus = (r > CODE_INNER + 0.02) & (r < CODE_OUTER - 0.02)
    assert ink[annulus].mean() == pytest.approx(0.5, abs=0.02)
    assert ink[r < CODE_INNER - 0.02].max() < 0.01
    assert ink[(r > CODE_OUTER + 0.02) & (r < 0.98)].min() > 0.99
    white = np.sum(1.0 - ink[r < 1.0]) / np.sum(r < 1.0)
    assert math.sqrt(white) == pytest.approx(WHYCODE_AREA_RATIO, abs=0.01)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"marker_id": 9, "bits": 6, "size_px": 64}, "marker_id"),
        ({"marker_id": 0, "bits": 1, "size_px": 64}, "bits"),
        ({"marker_id": 0, "bits": 6, "size_px": 8}, "size_px"),
        ({"marker_id": 0, "bits": 6, "size_px": 64, "paper_scale": 0.5}, "paper_scale"),
    ],
)
def test_texture_rejects_bad_arguments(kwargs: dict[str, int | float], field: str) -> None:
    """Out-of-range arguments raise VisionInputError naming the argument."""
    with pytest.raises(VisionInputError, match=field):
        whycode_texture(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("bits", [4, 6, 8])
def test_id_and_yaw_of_level_markers(renderer: Renderer, bits: int) -> None:
    """Fronto-parallel WhyCode patches at any yaw decode to their id and yaw (< 2°)."""
    rng = np.random.default_rng(bits)
    code = necklace_code(bits)
    config = WhyconConfig(identity_bits=bits)
    for k in range(6):
        ident = int(rng.integers(code.count))
        yaw = rng.uniform(-math.pi, math.pi)
        centre = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.4, 0.4), 1.0 + 0.1 * k])
        rot = rotation_from_normal((0.0, 0.0, 1.0), yaw_rad=yaw)
        frame = renderer.render(Scene(patches=(_patch(ident, bits, centre, rot, 0.122),)), rng)
        (found,) = detect_markers(frame.image, config)
        assert found.id == ident
        assert found.yaw_rad is not None
        # The overhead camera's image y runs along world −y: image yaw = −world yaw.
        assert abs(_wrap(found.yaw_rad + yaw)) < math.radians(2.0)


def test_id_and_yaw_of_tilted_markers(renderer: Renderer) -> None:
    """Markers tilted by 35° decode; yaw is the rotation of the marker-to-image map."""
    rng = np.random.default_rng(20)
    bits = 6
    config = WhyconConfig(identity_bits=bits)
    for _ in range(8):
        ident = int(rng.integers(necklace_code(bits).count))
        tilt, azimuth = math.radians(35.0), rng.uniform(0.0, 2.0 * math.pi)
        normal = (
            math.sin(tilt) * math.cos(azimuth),
            math.sin(tilt) * math.sin(azimuth),
            math.cos(tilt),
        )
        rot = rotation_from_normal(normal, yaw_rad=rng.uniform(-math.pi, math.pi))
        centre = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.4, 0.4), 1.0])
        frame = renderer.render(Scene(patches=(_patch(ident, bits, centre, rot, 0.122),)), rng)
        (found,) = detect_markers(frame.image, config)
        assert found.id == ident
        assert found.yaw_rad is not None
        expected = _expected_yaw(renderer.camera, centre, rot)
        assert abs(_wrap(found.yaw_rad - expected)) < math.radians(2.0)


def test_plain_markers_have_no_id(renderer: Renderer) -> None:
    """Plain WhyCon markers are found next to WhyCode ones and report id None."""
    rng = np.random.default_rng(21)
    plain = DiscMarker(
        id=0, position_m=np.array([-0.4, 0.2, 1.0]), outer_m=0.122, inner_m=0.122 * WHYCON_RATIO
    )
    patch = _patch(3, 6, np.array([0.4, -0.2, 1.0]), np.eye(3), 0.122)
    frame = renderer.render(Scene(markers=(plain,), patches=(patch,)), rng)
    found = detect_markers(frame.image, WhyconConfig(identity_bits=6))
    assert sorted((d.id is None, d.id) for d in found) == [(False, 3), (True, None)]
    assert all((d.id is None) == (d.yaw_rad is None) for d in found)
    (plain_found,) = [d for d in found if d.id is None]
    without = detect_markers(frame.image)  # WhyCode's ratio (0.49) is not WhyCon's (0.41)
    assert any(abs(d.center_px[0] - plain_found.center_px[0]) < 0.01 for d in without)
    assert all(d.id is None and d.yaw_rad is None for d in without)


def test_decode_identities_agrees_with_the_detector(renderer: Renderer) -> None:
    """The stand-alone decoder gives the detector's ids and yaws."""
    rng = np.random.default_rng(22)
    patches = tuple(
        _patch(ident, 8, np.array([x, 0.1, 1.0]), rotation_from_normal((0, 0, 1), yaw_rad=x), 0.122)
        for ident, x in ((5, -0.5), (17, 0.0), (29, 0.5))
    )
    frame = renderer.render(Scene(patches=patches), rng)
    with_ids = detect_markers(frame.image, WhyconConfig(identity_bits=8))
    plain = detect_markers(frame.image)
    decoded = decode_identities(frame.image, plain, bits=8)
    assert sorted(d.id for d in with_ids if d.id is not None) == [5, 17, 29]
    by_position = {round(d.center_px[0]): (d.id, d.yaw_rad) for d in with_ids}
    for det, (ident, yaw) in zip(plain, decoded, strict=True):
        ref_id, ref_yaw = by_position[round(det.center_px[0])]
        assert ident == ref_id
        assert yaw == pytest.approx(ref_yaw, abs=1e-9)
    with pytest.raises(VisionInputError, match="image"):
        decode_identities(frame.image.astype(np.float32), plain, bits=8)


def test_identities_while_tracking_a_turning_marker(renderer: Renderer) -> None:
    """A tracked WhyCode marker keeps its id while it turns; its yaw follows."""
    rng = np.random.default_rng(23)
    detector = WhyconDetector(WhyconConfig(identity_bits=6, outer_m=0.122))
    centre = np.array([0.1, 0.1, 1.2])
    for k in range(12):
        yaw = 0.2 * k
        patch = _patch(7, 6, centre, rotation_from_normal((0, 0, 1), yaw_rad=yaw), 0.122)
        found = detector.detect(renderer.render(Scene(patches=(patch,)), rng).image)
        if k >= 2:
            (det,) = found
            assert det.id == 7
            assert det.tracked
            assert det.yaw_rad is not None
            assert abs(_wrap(det.yaw_rad + yaw)) < math.radians(2.0)


def test_necklace_code_rejects_bad_arguments() -> None:
    """Bit counts outside 2..16 and distances below 1 raise, naming the argument."""
    with pytest.raises(VisionInputError, match="bits"):
        necklace_code(17)
    with pytest.raises(VisionInputError, match="min_hamming"):
        necklace_code(6, min_hamming=0)
