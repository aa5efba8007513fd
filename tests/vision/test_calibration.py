"""Calibration: ROS camera_info files, board intrinsics, rigid extrinsics, z correction."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from navlab.errors import InputError
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import Scene, TexturedPatch, rotation_from_normal
from navlab.vision.calibration import (
    BoardSpec,
    ZCorrection,
    calibrate_intrinsics,
    fit_rigid,
    read_camera_info,
    write_camera_info,
)
from navlab.vision.camera import CameraModel, DistortionModel

ROS_FILE = """image_width: 640
image_height: 480
camera_name: overhead_cam
camera_matrix:
  rows: 3
  cols: 3
  data: [372.4, 0, 319.5, 0, 372.1, 239.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.25, 0.06, 0.001, -0.0005, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [372.4, 0, 319.5, 0, 0, 372.1, 239.5, 0, 0, 0, 1, 0]
"""


def test_ros_file_loads(tmp_path: Path) -> None:
    """A camera_info file as ROS's calibrator writes it loads with its values."""
    path = tmp_path / "ros.yaml"
    path.write_text(ROS_FILE)
    camera, name = read_camera_info(path)
    assert name == "overhead_cam"
    assert (camera.width, camera.height) == (640, 480)
    assert camera.fx == pytest.approx(372.4)
    assert camera.fy == pytest.approx(372.1)
    assert camera.distortion is DistortionModel.PLUMB_BOB
    assert camera.coefficients == pytest.approx((-0.25, 0.06, 0.001, -0.0005, 0.0))


@pytest.mark.parametrize("model", list(DistortionModel))
def test_our_file_loads_back_identically(tmp_path: Path, model: DistortionModel) -> None:
    """Writing then reading a camera gives the same intrinsics and distortion, every model."""
    camera = CameraModel.overhead(3.0, 800, 600, distortion=model)
    path = write_camera_info(camera, tmp_path / "cam.yaml", name="test")
    back, name = read_camera_info(path)
    assert name == "test"
    assert back.camera_matrix == pytest.approx(camera.camera_matrix)
    assert back.coefficients == pytest.approx(camera.coefficients)
    assert back.distortion is camera.distortion
    assert "equidistant" in path.read_text() or model is not DistortionModel.EQUIDISTANT


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("image_width: 640", "image_width: wide"), "image_width"),
        (
            ("rows: 3\n  cols: 3\n  data: [372.4", "rows: 2\n  cols: 3\n  data: [372.4"),
            "camera_matrix",
        ),
        (("distortion_model: plumb_bob", "distortion_model: cubic"), "distortion_model"),
        (("data: [-0.25, 0.06, 0.001, -0.0005, 0]", "data: [a, b]"), "distortion_coefficients"),
    ],
)
def test_malformed_file_names_the_field(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    """A malformed calibration file raises InputError naming the field."""
    path = tmp_path / "bad.yaml"
    path.write_text(ROS_FILE.replace(*edit))
    with pytest.raises(InputError, match=message):
        read_camera_info(path)


def test_missing_calibration_file() -> None:
    """A missing file is reported by name."""
    with pytest.raises(InputError, match="cannot read calibration file"):
        read_camera_info("/nonexistent/camera.yaml")


def _checkerboard(cols: int, rows: int, px: int = 40) -> np.ndarray:
    """A board texture with cols×rows inner corners and a one-square white margin."""
    squares = np.indices((rows + 1, cols + 1)).sum(axis=0) % 2
    tex = np.kron(squares, np.ones((px, px))) * 255
    return np.pad(tex, px, constant_values=255).astype(np.uint8)


def render_board_views(n: int, seed: int = 3) -> tuple[CameraModel, list[np.ndarray]]:
    """Views of an 8×5 checkerboard (4 cm squares) rendered by a known camera."""
    truth = CameraModel.overhead(1.0, 640, 480, coefficients=(-0.2, 0.05, 0.0, 0.0, 0.0))
    renderer = Renderer(
        truth, RenderOptions(noise_sigma_dn=1.0, floor_texture=False, exposure_s=0.0)
    )
    tex = _checkerboard(8, 5)
    side = 0.04 * (8 + 1 + 2), 0.04 * (5 + 1 + 2)
    rng = np.random.default_rng(seed)
    images = []
    for k in range(n):
        tilt = math.radians(rng.uniform(10, 40))
        az = rng.uniform(0, 2 * math.pi)
        normal = (math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt))
        centre = (rng.uniform(-0.15, 0.15), rng.uniform(-0.1, 0.1), rng.uniform(0.35, 0.55))
        patch = TexturedPatch(
            texture=tex,
            centre_m=np.array(centre),
            size_m=side,
            world_R_patch=rotation_from_normal(
                normal, yaw_rad=rng.uniform(-0.4, 0.4) + (k % 2) * 0.1
            ),
        )
        images.append(renderer.render(Scene(patches=(patch,)), rng).image)
    return truth, images


def test_synthetic_checkerboard_recovers_intrinsics() -> None:
    """Checkerboard views rendered from a known camera recover fx within 1 %."""
    truth, images = render_board_views(14)
    result = calibrate_intrinsics(images, BoardSpec(cols=8, rows=5, square_m=0.04))
    assert result.views_used >= 8
    assert result.camera.fx == pytest.approx(truth.fx, rel=0.01)
    assert result.camera.fy == pytest.approx(truth.fy, rel=0.01)
    assert result.rms_px < 0.5


def test_too_few_views() -> None:
    """Blank images give a clear error about the board not being found."""
    blank = [np.full((120, 160), 128, np.uint8)] * 3
    with pytest.raises(InputError, match="was found in 0 image"):
        calibrate_intrinsics(blank, BoardSpec(cols=8, rows=5, square_m=0.04))


def test_fit_rigid_recovers_transform() -> None:
    """Kabsch recovers a known rotation and translation; residuals are the noise."""
    rng = np.random.default_rng(1)
    angle = 0.7
    r = np.array(
        [[math.cos(angle), -math.sin(angle), 0], [math.sin(angle), math.cos(angle), 0], [0, 0, 1]]
    )
    r = r @ np.diag([1.0, -1.0, -1.0])  # a camera looking down
    t = np.array([0.2, -0.1, 3.0])
    cam = rng.uniform(-1, 1, (6, 3)) + np.array([0.0, 0.0, 3.0])
    world = cam @ r.T + t
    fit = fit_rigid(cam, world)
    assert fit.world_T_camera[:3, :3] == pytest.approx(r, abs=1e-12)
    assert fit.world_T_camera[:3, 3] == pytest.approx(t, abs=1e-12)
    assert fit.rms_m < 1e-12
    with pytest.raises(InputError, match="collinear"):
        fit_rigid(np.outer(np.arange(4.0), [1, 1, 0]), np.outer(np.arange(4.0), [1, 0, 0]))


def test_z_correction_recovers_quadratic_surface() -> None:
    """A bowl-shaped z error across the field is fitted and removed."""
    rng = np.random.default_rng(2)
    xy = rng.uniform(-1.5, 1.5, (40, 2))
    true_z = 1.0
    bias = 0.01 + 0.02 * xy[:, 0] ** 2 + 0.015 * xy[:, 1] ** 2 - 0.005 * xy[:, 0]
    measured = np.column_stack((xy, true_z + bias))
    corr = ZCorrection.fit(measured, true_z)
    fixed = corr.apply(measured)
    assert np.abs(fixed[:, 2] - true_z).max() < 1e-12
    assert ZCorrection.from_dict(corr.to_dict()) == corr
