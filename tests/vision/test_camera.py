"""Camera models: projection against OpenCV, the ray table, constructors and validation."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.vision.camera import (
    DEFAULT_HFOV_RAD,
    CameraModel,
    DistortionModel,
    default_coefficients,
    distort_points,
    pixel_rays,
    project_points,
    undistort_points,
    valid_radius,
)

PLUMB_BOB = (-0.28, 0.09, 0.0012, -0.0008, -0.012)
RATIONAL = (0.4, -0.15, 0.001, -0.0005, 0.02, 0.7, -0.1, 0.05)
RATIONAL_MILD = (-0.2, 0.05, 0.001, -0.0005, 0.01, 0.1, 0.02, 0.001)
FISHEYE = (0.05, -0.012, 0.003, -0.0004)


def _tilted_pose() -> NDArray[np.float64]:
    """A camera 2.8 m up, pitched and rolled a little off straight down."""
    rot, _ = cv2.Rodrigues(np.array([math.pi - 0.2, 0.15, 0.3]))
    pose = np.eye(4)
    pose[:3, :3] = rot
    pose[:3, 3] = (0.4, -0.3, 2.8)
    return pose


def _camera(model: DistortionModel, coeffs: tuple[float, ...]) -> CameraModel:
    """A 1280×720 camera with distinct fx, fy and an off-centre principal point."""
    cam = CameraModel(1280, 720, 700.0, 705.0, 642.3, 355.9, model, coeffs)
    return cam.with_pose(_tilted_pose())


def _points_in_front(cam: CameraModel, n: int, seed: int) -> NDArray[np.float64]:
    """World points 0.5–6 m in front of ``cam`` within ±50° of its axis."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.5, 6.0, n)
    xy = rng.uniform(-1.2, 1.2, (n, 2)) * z[:, None]
    pc = np.column_stack((xy, z))
    pose = cam.world_T_camera
    return pc @ pose[:3, :3].T + pose[:3, 3]


@pytest.mark.parametrize(
    ("model", "coeffs"),
    [(DistortionModel.PLUMB_BOB, PLUMB_BOB), (DistortionModel.RATIONAL_POLYNOMIAL, RATIONAL)],
)
def test_project_points_matches_cv2(model: DistortionModel, coeffs: tuple[float, ...]) -> None:
    """project_points equals cv2.projectPoints to 1e-6 px for pinhole models."""
    cam = _camera(model, coeffs)
    pts = _points_in_front(cam, 500, seed=1)
    rvec, tvec = cam.opencv_extrinsics()
    ref, _ = cv2.projectPoints(pts, rvec, tvec, cam.camera_matrix, cam.dist_coeffs)
    np.testing.assert_allclose(project_points(cam, pts), ref.reshape(-1, 2), rtol=0, atol=1e-6)


def test_project_points_matches_cv2_fisheye() -> None:
    """project_points equals cv2.fisheye.projectPoints to 1e-6 px for EQUIDISTANT."""
    cam = _camera(DistortionModel.EQUIDISTANT, FISHEYE)
    pts = _points_in_front(cam, 500, seed=2)
    rvec, tvec = cam.opencv_extrinsics()
    ref, _ = cv2.fisheye.projectPoints(
        pts.reshape(-1, 1, 3),
        rvec.reshape(3, 1),
        tvec.reshape(3, 1),
        cam.camera_matrix,
        cam.dist_coeffs,
    )
    np.testing.assert_allclose(project_points(cam, pts), ref.reshape(-1, 2), rtol=0, atol=1e-6)


def test_project_points_behind_camera_is_nan() -> None:
    """Points at or behind the camera plane project to NaN; an empty input gives (0, 2)."""
    cam = CameraModel.overhead(2.5)
    out = project_points(cam, np.array([[0.0, 0.0, 3.0], [0.1, 0.0, 2.5], [0.0, 0.0, 0.0]]))
    assert np.all(np.isnan(out[:2]))
    assert np.all(np.isfinite(out[2]))
    assert project_points(cam, np.zeros((0, 3))).shape == (0, 2)


@pytest.mark.parametrize(
    ("model", "coeffs"),
    [
        (DistortionModel.PLUMB_BOB, default_coefficients(DistortionModel.PLUMB_BOB)),
        (DistortionModel.RATIONAL_POLYNOMIAL, RATIONAL_MILD),
        (DistortionModel.EQUIDISTANT, FISHEYE),
    ],
)
def test_pixel_rays_roundtrip(model: DistortionModel, coeffs: tuple[float, ...]) -> None:
    """Projecting the ray table back lands on every pixel centre within 1e-3 px."""
    cam = CameraModel.overhead(2.5, 640, 480, distortion=model, coefficients=coeffs)
    rays = pixel_rays(cam)
    assert rays.shape == (480, 640, 2)
    assert rays.dtype == np.float32
    pc = np.concatenate((rays.reshape(-1, 2).astype(np.float64), np.ones((640 * 480, 1))), axis=1)
    pose = cam.world_T_camera
    back = project_points(cam, pc @ pose[:3, :3].T + pose[:3, 3])
    u, v = np.meshgrid(np.arange(640.0), np.arange(480.0))
    centres = np.column_stack((u.ravel(), v.ravel()))
    assert float(np.max(np.abs(back - centres))) < 1e-3


def test_undistort_inverts_distort() -> None:
    """undistort_points(distort_points(x)) returns x for the wide-angle default camera."""
    cam = CameraModel.overhead(2.5)
    xy = np.random.default_rng(3).uniform(-1.0, 1.0, (200, 2)) * (1.0, 0.75)
    np.testing.assert_allclose(undistort_points(cam, distort_points(cam, xy)), xy, atol=1e-9)


def test_overhead_orientation_and_fov() -> None:
    """The overhead camera maps world +x to image right, +y to image up, hfov to the edges."""
    cam = CameraModel.overhead(3.0, 640, 480)
    assert cam.distortion is DistortionModel.PLUMB_BOB
    uv = project_points(cam, np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.5, 0.0]]))
    np.testing.assert_allclose(uv[0], (319.5, 239.5), atol=1e-12)
    assert uv[1, 0] > uv[0, 0]
    assert uv[1, 1] == pytest.approx(uv[0, 1])
    assert uv[2, 1] < uv[0, 1]
    edge = 3.0 * math.tan(DEFAULT_HFOV_RAD / 2.0)
    right = project_points(cam, np.array([[edge, 0.0, 0.0]]))[0]
    assert right[0] - cam.cx == pytest.approx(320.0, abs=1e-9)
    np.testing.assert_allclose(cam.position_m, (0.0, 0.0, 3.0))
    np.testing.assert_allclose(cam.world_T_camera @ cam.camera_T_world, np.eye(4), atol=1e-12)


def test_overhead_with_focal_length() -> None:
    """Passing f_px sets fx = fy directly; passing both f_px and hfov is an error."""
    cam = CameraModel.overhead(2.0, 1280, 720, f_px=900.0)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (900.0, 900.0, 639.5, 359.5)
    with pytest.raises(ValueError, match="hfov_rad or f_px"):
        CameraModel.overhead(2.0, f_px=900.0, hfov_rad=1.0)


def test_camera_is_a_hashable_value() -> None:
    """Equal parameters give equal, hashable cameras; a new pose gives a different one."""
    a = CameraModel.overhead(2.5)
    b = CameraModel.overhead(2.5)
    assert a == b
    assert hash(a) == hash(b)
    moved = a.with_pose(_tilted_pose())
    assert moved != a
    np.testing.assert_allclose(moved.world_T_camera, _tilted_pose())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width": 1}, "width"),
        ({"height": 640.5}, "height"),
        ({"fx": -1.0}, "fx"),
        ({"fy": math.nan}, "fy"),
        ({"cx": math.inf}, "cx"),
        ({"coefficients": (0.1, 0.2)}, "coefficients must have 5"),
        ({"fps": 0.0}, "fps"),
        ({"pose": np.eye(3)}, "pose"),
    ],
)
def test_camera_validation(kwargs: dict[str, object], match: str) -> None:
    """Bad camera parameters raise ValueError naming the parameter."""
    params: dict[str, object] = {
        "width": 640,
        "height": 480,
        "fx": 400.0,
        "fy": 400.0,
        "cx": 319.5,
        "cy": 239.5,
    }
    params.update(kwargs)
    with pytest.raises(ValueError, match=match):
        CameraModel(**params)  # type: ignore[arg-type]


def test_with_pose_rejects_non_rigid() -> None:
    """A scaled or reflected rotation block is refused."""
    cam = CameraModel.overhead(2.5)
    scaled = np.eye(4)
    scaled[:3, :3] *= 1.1
    with pytest.raises(ValueError, match="orthonormal"):
        cam.with_pose(scaled)
    mirrored = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="reflection"):
        cam.with_pose(mirrored)


def test_projection_input_validation() -> None:
    """Wrongly shaped or non-finite points raise ValueError naming the argument."""
    cam = CameraModel.overhead(2.5)
    with pytest.raises(ValueError, match="points_world"):
        project_points(cam, np.zeros(3))
    with pytest.raises(ValueError, match="points_world"):
        project_points(cam, np.array([[0.0, math.nan, 0.0]]))
    with pytest.raises(ValueError, match="xy_normalized"):
        distort_points(cam, np.zeros((2, 3)))


def test_pixel_rays_rejects_folding_distortion() -> None:
    """Distortion that folds back inside the image cannot be inverted and raises."""
    cam = CameraModel.overhead(2.5, f_px=300.0, coefficients=(-0.6, 0.0, 0.0, 0.0, 0.0))
    assert valid_radius(cam) < 1.0
    with pytest.raises(ValueError, match="not invertible"):
        pixel_rays(cam)
