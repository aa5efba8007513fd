"""ArUco tags: detection, camera-frame pose and world location on two independent renderers.

The first renderer is written here for clarity (one ray per sub-pixel sample through its
own plumb-bob inverse, intersected with the tag's plane; tag bits from
``cv2.aruco.generateImageMarker``), so the detector is checked against a model that
shares no code with navlab's simulator; the second is the simulator itself
(``aruco_patch`` drawn by ``navlab.sim.render``). Both use the paper's camera: 640×480,
a 95° lens with barrel distortion, 3 m above the floor, where a 0.15 m tag is 18-32 px
across.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.apps.flight_demo import paper_arena
from navlab.errors import InputError
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import Scene, aruco_patch, rotation_from_normal
from navlab.vision import (
    ArucoConfig,
    CameraModel,
    CornerRefinement,
    TagDetector,
    TagObservation,
    VisionInputError,
    locate_on_plane,
    project_points,
    tag_pose_world,
)

FloatArray = NDArray[np.float64]

TAG_M = 0.15
PAPER = paper_arena().cameras[0].model()

# The issue's acceptance numbers.
CORNER_TOL_PX = 1.5
BEARING_TOL_M = 0.005
YAW_TOL_DEG = 2.0
PLANE_TOL_M = 0.01


def _rz(yaw: float) -> FloatArray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _turned_camera() -> CameraModel:
    """The paper's lens with tangential distortion, yawed 25°, tilted 4°, off the origin."""
    tilt = math.radians(4.0)
    rx = np.array(
        [[1.0, 0.0, 0.0], [0.0, math.cos(tilt), -math.sin(tilt)], [0.0, math.sin(tilt), 0.0]]
    )
    rx[2, 2] = math.cos(tilt)
    pose = np.eye(4)
    pose[:3, :3] = _rz(math.radians(25.0)) @ rx @ PAPER.world_T_camera[:3, :3]
    pose[:3, 3] = (0.2, -0.1, 3.05)
    lens = replace(PAPER, coefficients=(-0.25, 0.06, 0.0012, -0.0008, 0.0))
    return lens.with_pose(pose)


# -- the reference renderer ------------------------------------------------------------------
def _distort(cam: CameraModel, xy: FloatArray) -> FloatArray:
    """Plumb-bob: undistorted normalised (N, 2) → distorted pixels (N, 2)."""
    k1, k2, p1, p2, k3 = cam.coefficients
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.column_stack((cam.fx * xd + cam.cx, cam.fy * yd + cam.cy))


def _undistort(cam: CameraModel, uv: FloatArray) -> FloatArray:
    """Distorted pixels (N, 2) → undistorted normalised (N, 2), by fixed-point iteration."""
    k1, k2, p1, p2, k3 = cam.coefficients
    xd = (uv[:, 0] - cam.cx) / cam.fx
    yd = (uv[:, 1] - cam.cy) / cam.fy
    x, y = xd.copy(), yd.copy()
    for _ in range(60):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        x = (xd - 2.0 * p1 * x * y - p2 * (r2 + 2.0 * x * x)) / radial
        y = (yd - p1 * (r2 + 2.0 * y * y) - 2.0 * p2 * x * y) / radial
    xy = np.column_stack((x, y))
    assert np.max(np.abs(_distort(cam, xy) - uv)) < 1e-6
    return xy


def _project(cam: CameraModel, world: FloatArray) -> FloatArray:
    """World points (N, 3) → distorted pixels (N, 2) through the camera's pose."""
    t = cam.world_T_camera
    p = (world - t[:3, 3]) @ t[:3, :3]
    return _distort(cam, p[:, :2] / p[:, 2:3])


@dataclass(frozen=True)
class Tag:
    """A tag lying face up: id, centre (m, world) and yaw (rad)."""

    id: int
    centre: tuple[float, float, float]
    yaw: float

    @property
    def world_R_tag(self) -> FloatArray:
        """The tag's orientation: its yaw about world z."""
        return _rz(self.yaw)

    def corners_world(self) -> FloatArray:
        """Top-left, top-right, bottom-right, bottom-left of the black square, (4, 3), m."""
        h = TAG_M / 2
        local = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        corners: FloatArray = np.asarray(self.centre) + local @ self.world_R_tag.T
        return corners


def render_reference(
    cam: CameraModel,
    tags: list[Tag],
    rng: np.random.Generator,
    *,
    ss: int = 8,
    blur_px: float = 0.6,
    noise_dn: float = 2.0,
) -> NDArray[np.uint8]:
    """Ray-cast ``tags`` (4X4_50, 1-cell white quiet zone) over a grey floor; blur, noise."""
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    img = np.full((cam.height, cam.width), 110.0)
    t = cam.world_T_camera
    offsets = (np.arange(ss) + 0.5) / ss - 0.5
    for tag in tags:
        bits = cv2.aruco.generateImageMarker(dictionary, tag.id, 6, borderBits=1) > 127
        box = _project(cam, tag.corners_world())
        u0, v0 = np.floor(box.min(axis=0)).astype(int) - 6
        u1, v1 = np.ceil(box.max(axis=0)).astype(int) + 6
        us = (np.arange(u0, u1 + 1)[:, None] + offsets).ravel()
        vs = (np.arange(v0, v1 + 1)[:, None] + offsets).ravel()
        uu, vv = np.meshgrid(us, vs)
        xy = _undistort(cam, np.column_stack((uu.ravel(), vv.ravel())))
        rays = np.column_stack((xy, np.ones(len(xy)))) @ t[:3, :3].T
        scale = (tag.centre[2] - t[2, 3]) / rays[:, 2]
        local = (t[:3, 3] + scale[:, None] * rays - tag.centre) @ tag.world_R_tag
        cell = TAG_M / 6
        col = np.floor((local[:, 0] + TAG_M / 2) / cell).astype(int)
        row = np.floor((TAG_M / 2 - local[:, 1]) / cell).astype(int)
        inside = (col >= 0) & (col < 6) & (row >= 0) & (row < 6)
        quiet = (col >= -1) & (col < 7) & (row >= -1) & (row < 7)
        grey = np.where(quiet, 215.0, 110.0)
        grey[inside] = np.where(bits[row[inside], col[inside]], 215.0, 25.0)
        grey = grey.reshape(len(vs), len(us))
        grey = grey.reshape(v1 - v0 + 1, ss, u1 - u0 + 1, ss).mean(axis=(1, 3))
        img[v0 : v1 + 1, u0 : u1 + 1] = grey
    if blur_px > 0.0:
        img = cv2.GaussianBlur(img, (0, 0), blur_px)
    img += rng.normal(0.0, noise_dn, img.shape)
    out: NDArray[np.uint8] = np.clip(np.round(img), 0, 255).astype(np.uint8)
    return out


def _cases(seed: int, n: int) -> list[Tag]:
    """Seeded tags (distinct ids) over the middle of the view, 0-1.2 m up, at any yaw."""
    rng = np.random.default_rng(seed)
    ids = rng.choice(50, size=n, replace=False)
    out = []
    for k in range(n):
        z = float(rng.uniform(0.0, 1.2))
        reach = (3.0 - z) * 0.7
        x, y = rng.uniform(-reach, reach), rng.uniform(-0.65 * reach, 0.65 * reach)
        out.append(Tag(int(ids[k]), (x, y, z), rng.uniform(-np.pi, np.pi)))
    return out


# -- the measurements ------------------------------------------------------------------------
@dataclass
class Errors:
    """Worst errors over the cases seen so far."""

    corner_px: float = 0.0
    bearing_m: float = 0.0
    yaw_deg: float = 0.0
    plane_m: float = 0.0
    plane_yaw_deg: float = 0.0
    tilt_deg: float = 0.0
    side_px: tuple[float, float] = (math.inf, 0.0)


def _angle_deg(a: float, b: float) -> float:
    return abs(math.degrees(math.remainder(a - b, 2 * math.pi)))


def _rotation_angle(a: FloatArray, b: FloatArray) -> float:
    """Angle of the rotation between two rotation matrices, rad."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(a.T @ b)) - 1.0) / 2.0)))


def _measure(cam: CameraModel, tag: Tag, obs: TagObservation, err: Errors) -> None:
    """Fold one detection's errors against the truth into ``err``."""
    truth_px = project_points(cam, tag.corners_world())
    assert np.allclose(truth_px, _project(cam, tag.corners_world()), atol=1e-6)
    corner = float(np.max(np.linalg.norm(obs.corners_px - truth_px, axis=1)))
    err.corner_px = max(err.corner_px, corner)
    side = float(np.mean(np.linalg.norm(truth_px - np.roll(truth_px, 1, axis=0), axis=1)))
    err.side_px = (min(err.side_px[0], side), max(err.side_px[1], side))
    assert obs.position_m is not None
    true_cam = (cam.camera_T_world @ np.append(tag.centre, 1.0))[:3]
    on_ray = obs.position_m * (true_cam[2] / obs.position_m[2])
    err.bearing_m = max(err.bearing_m, float(np.linalg.norm(on_ray - true_cam)))
    pose = tag_pose_world(cam, obs)
    err.yaw_deg = max(err.yaw_deg, _angle_deg(pose.yaw_rad, tag.yaw))
    err.tilt_deg = max(
        err.tilt_deg, math.degrees(_rotation_angle(pose.world_R_tag, tag.world_R_tag))
    )
    flat = locate_on_plane(cam, obs, tag.centre[2])
    err.plane_m = max(err.plane_m, float(np.linalg.norm(flat.position_m - tag.centre)))
    err.plane_yaw_deg = max(err.plane_yaw_deg, _angle_deg(flat.yaw_rad, tag.yaw))
    assert flat.world_R_tag == pytest.approx(_rz(flat.yaw_rad))


def _check(err: Errors) -> None:
    assert err.side_px[0] > 15.0, err  # the issue's tags of 20-30 px
    assert err.side_px[1] < 34.0, err
    assert err.corner_px < CORNER_TOL_PX, err
    assert err.bearing_m < BEARING_TOL_M, err
    assert err.yaw_deg < YAW_TOL_DEG, err
    assert err.plane_m < PLANE_TOL_M, err
    assert err.plane_yaw_deg < YAW_TOL_DEG, err


@pytest.mark.parametrize("cam", [PAPER, _turned_camera()], ids=["paper", "turned"])
def test_reference_renderer_meets_the_issue_numbers(cam: CameraModel) -> None:
    """Tags ray-cast here: corners ≤ 1.5 px, bearing ≤ 5 mm, yaw ≤ 2°, plane ≤ 1 cm."""
    rng = np.random.default_rng(16)
    detector = TagDetector(ArucoConfig("4X4_50", TAG_M), cam)
    err = Errors()
    for tag in _cases(160 + int(cam is PAPER), 12):
        (obs,) = detector.detect(render_reference(cam, [tag], rng))
        assert obs.id == tag.id
        _measure(cam, tag, obs, err)
    print(f"reference renderer, {'paper' if cam is PAPER else 'turned'} camera: {err}")
    _check(err)


def test_sim_renderer_meets_the_issue_numbers() -> None:
    """Tags drawn by the simulator (``aruco_patch``): the same numbers, and its frame is OpenCV's.

    ``world_R_tag`` from the PnP pose agrees with the patch's ``world_R_patch`` (no fixed
    rotation between the simulator's patch frame and OpenCV's tag frame) and the yaw
    of ``locate_on_plane`` is the ψ of ``rotation_from_normal((0, 0, 1), yaw_rad=ψ)``.
    """
    renderer = Renderer(PAPER, RenderOptions(bank_seed=3))
    rng = np.random.default_rng(17)
    detector = TagDetector(ArucoConfig("4X4_50", TAG_M), PAPER)
    err = Errors()
    cases = _cases(170, 12)
    for k in range(0, len(cases), 3):  # three tags per frame
        group = cases[k : k + 3]
        patches = tuple(
            aruco_patch(
                "DICT_4X4_50",
                tag.id,
                TAG_M,
                tag.centre,
                rotation_from_normal((0, 0, 1), yaw_rad=tag.yaw),
            )
            for tag in group
        )
        frame = renderer.render(Scene(patches=patches), rng)
        found = {obs.id: obs for obs in detector.detect(frame.image)}
        for tag in group:
            obs = found[tag.id]
            _measure(PAPER, tag, obs, err)
            assert rotation_from_normal((0, 0, 1), yaw_rad=tag.yaw) == pytest.approx(
                tag.world_R_tag
            )
            pose = tag_pose_world(PAPER, obs)
            assert np.degrees(_rotation_angle(pose.world_R_tag, tag.world_R_tag)) < 5.0
    print(f"simulator renderer: {err}")
    _check(err)


# -- the API around the measurements ---------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "says"),
    [
        ({"dictionary": "4X4_51"}, r"dictionary must be .*'4X4_50'.*got '4X4_51'; did you mean"),
        ({"dictionary": "nope"}, r"dictionary must be an OpenCV ArUco dictionary such as '4X4_50'"),
        ({"tag_size_m": 0.0}, "tag_size_m must be finite and > 0, got 0.0"),
        ({"tag_size_m": -0.1}, "tag_size_m"),
        ({"tag_size_m": math.nan}, "tag_size_m"),
        ({"tag_size_m": math.inf}, "tag_size_m"),
        ({"refinement_window_px": 0}, "refinement_window_px must be an integer in 1..50"),
        ({"error_correction_rate": 1.5}, "error_correction_rate"),
    ],
)
def test_config_names_the_bad_parameter(kwargs: dict[str, Any], says: str) -> None:
    """A bad dictionary or size raises a ValueError (an InputError too) naming the field."""
    with pytest.raises(ValueError, match=says) as info:
        ArucoConfig(**kwargs)
    assert isinstance(info.value, InputError)


def test_config_accepts_opencv_spellings() -> None:
    """Case and a leading ``DICT_`` do not matter; the stored name is OpenCV's without it."""
    assert ArucoConfig("dict_4x4_50").dictionary == "4X4_50"
    assert ArucoConfig("APRILTAG_36h11").dictionary == "APRILTAG_36H11"
    assert ArucoConfig().tag_size_m == TAG_M
    assert ArucoConfig().corner_refinement is CornerRefinement.SUBPIX
    params = ArucoConfig().detector_parameters()
    assert params.cornerRefinementMethod == cv2.aruco.CORNER_REFINE_SUBPIX


def _one_tag_frame() -> tuple[Tag, NDArray[np.uint8]]:
    tag = Tag(7, (0.2, -0.1, 0.8), 0.0)
    return tag, render_reference(PAPER, [tag], np.random.default_rng(5))


def test_nothing_found_is_an_empty_tuple() -> None:
    """A blank frame, a frame without pixels and a 1-pixel frame give ``()``."""
    detector = TagDetector(ArucoConfig(), PAPER)
    assert detector.detect(np.full((480, 640), 128, dtype=np.uint8)) == ()
    assert TagDetector(ArucoConfig()).detect(np.zeros((0, 0), dtype=np.uint8)) == ()
    assert TagDetector(ArucoConfig()).detect(np.zeros((1, 1), dtype=np.uint8)) == ()


def test_bgr_and_grey_frames_give_the_same_tags() -> None:
    """A BGR frame is converted to grey: the same id and corners."""
    _, image = _one_tag_frame()
    detector = TagDetector(ArucoConfig(), PAPER)
    (grey,) = detector.detect(image)
    (bgr,) = detector.detect(np.asarray(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR), dtype=np.uint8))
    assert bgr.id == grey.id == 7
    assert bgr.corners_px == pytest.approx(grey.corners_px, abs=1e-9)


def test_without_a_camera_there_is_no_pose() -> None:
    """No camera model: corners only; ``to_json`` says null; tag_pose_world refuses."""
    tag, image = _one_tag_frame()
    (obs,) = TagDetector(ArucoConfig()).detect(image)
    assert obs.position_m is None
    assert obs.rotation is None
    truth = project_points(PAPER, tag.corners_world())
    assert np.max(np.linalg.norm(obs.corners_px - truth, axis=1)) < 0.2
    doc = obs.to_json()
    assert doc["position_m"] is None
    assert doc["rotation"] is None
    with pytest.raises(VisionInputError, match="tag 7 has no pose"):
        tag_pose_world(PAPER, obs)
    flat = locate_on_plane(PAPER, obs, tag.centre[2])  # needs corners only
    assert flat.position_m == pytest.approx(tag.centre, abs=0.005)


def test_observation_json_and_corner_order() -> None:
    """``to_json`` lists; an upright tag's corners run TL, TR, BR, BL in the image."""
    _, image = _one_tag_frame()
    (obs,) = TagDetector(ArucoConfig(), PAPER).detect(image)
    (tl, tr, br, bl) = obs.corners_px
    assert tl[0] < tr[0]  # world +y is up in the overhead image, so the print reads upright
    assert bl[0] < br[0]
    assert tl[1] < bl[1]
    assert tr[1] < br[1]
    doc = obs.to_json()
    assert list(doc) == ["id", "corners_px", "position_m", "rotation"]
    assert doc["id"] == 7
    assert np.shape(doc["corners_px"]) == (4, 2)
    assert np.shape(doc["position_m"]) == (3,)
    assert np.shape(doc["rotation"]) == (3, 3)
    assert obs.rotation is not None
    assert obs.rotation.T @ obs.rotation == pytest.approx(np.eye(3), abs=1e-9)


def test_tags_are_sorted_by_id() -> None:
    """Several tags in one frame come back in id order."""
    tags = [Tag(31, (0.5, 0.3, 0.5), 0.4), Tag(2, (-0.6, -0.2, 0.5), 2.0), Tag(17, (0, 0, 1), 1)]
    image = render_reference(PAPER, tags, np.random.default_rng(8))
    found = TagDetector(ArucoConfig(), PAPER).detect(image)
    assert [obs.id for obs in found] == [2, 17, 31]


def test_bad_frames_and_planes_are_refused() -> None:
    """Wrong dtype, a frame of another size, a plane behind the camera: named errors."""
    _, image = _one_tag_frame()
    detector = TagDetector(ArucoConfig(), PAPER)
    with pytest.raises(VisionInputError, match="dtype uint8"):
        detector.detect(image.astype(np.float32))
    with pytest.raises(VisionInputError, match="calibrated for 640x480"):
        detector.detect(image[:240])
    (obs,) = detector.detect(image)
    with pytest.raises(ValueError, match=r"does not hit the plane z = 3\.5 m"):
        locate_on_plane(PAPER, obs, 3.5)
    with pytest.raises(VisionInputError, match="config must be an ArucoConfig"):
        TagDetector("4X4_50")  # type: ignore[arg-type]
