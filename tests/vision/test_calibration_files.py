"""The camera_info and extrinsics files: byte-stable writing, one error style on reading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from navlab.errors import InputError
from navlab.vision.calibration import (
    CameraInfoFile,
    ExtrinsicsFile,
    read_camera_info,
    read_extrinsics,
    write_camera_info,
)
from navlab.vision.camera import CameraModel, DistortionModel

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

# What write_camera_info wrote before the file became a pydantic model (ROS's layout).
WRITTEN = """image_width: 800
image_height: 600
camera_name: test
camera_matrix:
  rows: 3
  cols: 3
  data: [465.5185930605297, 0.0, 399.5, 0.0, 465.5185930605297, 299.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.25, 0.06, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [465.5185930605297, 0.0, 399.5, 0.0, 0.0, 465.5185930605297, 299.5, 0.0, 0.0,
    0.0, 1.0, 0.0]
"""


def test_camera_info_is_written_as_before(tmp_path: Path) -> None:
    """The written file is byte for byte what navlab wrote before (and ROS reads)."""
    camera = CameraModel.overhead(3.0, 800, 600)
    path = write_camera_info(camera, tmp_path / "camera.yaml", name="test")
    assert path.read_text() == WRITTEN


def test_example_files_load() -> None:
    """The shipped camera_info and extrinsics examples validate."""
    camera, name = read_camera_info(EXAMPLES / "camera.yaml")
    assert name == "example_usb_camera"
    assert camera.distortion is DistortionModel.PLUMB_BOB
    assert read_extrinsics(EXAMPLES / "extrinsics.yaml")[2, 3] == pytest.approx(3.0)


def test_lenient_reading_stays(tmp_path: Path) -> None:
    """A fisheye model is equidistant; rows/cols may be left out; short distortion is padded."""
    path = tmp_path / "cam.yaml"
    path.write_text(
        "image_width: 640\nimage_height: 480\ncamera_name: 7\n"
        "camera_matrix: {data: [300, 0, 320, 0, 300, 240, 0, 0, 1]}\n"
        "distortion_model: fisheye\ndistortion_coefficients: {rows: 1, cols: 2, data: [0.1, 0]}\n"
    )
    camera, name = read_camera_info(path)
    assert name == "7"
    assert camera.distortion is DistortionModel.EQUIDISTANT
    assert camera.coefficients == (0.1, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("camera_matrix:", "camera_matrx:"), "unknown field 'camera_matrx'; did you mean"),
        (("  data: [-0.25", "  dat: [-0.25"), "'distortion_coefficients.dat'; did you mean 'data'"),
        (("image_width: 640", "image_width: 100000"), "field 'image_width': width must be in"),
        (("data: [372.4148744484238, 0.0", "data: [-372.4, 0.0"), "fx and fy must be positive"),
        (
            (
                "cols: 5\n  data: [-0.25, 0.06, 0.0, 0.0, 0.0]",
                "cols: 6\n  data: [1, 0, 0, 0, 0, 1]",
            ),
            "field 'distortion_coefficients': plumb_bob takes 5 values, got 6",
        ),
        (("rows: 3\n  cols: 4", "rows: 4\n  cols: 3"), "field 'projection_matrix': must be 3x4"),
        (("image_height: 480", "image_height 480"), r"camera\.yaml:5:1: not valid YAML"),
    ],
)
def test_camera_info_errors(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    """A bad camera_info file names itself and the field, with a suggestion for typos."""
    path = tmp_path / "camera.yaml"
    path.write_text((EXAMPLES / "camera.yaml").read_text().replace(*edit))
    with pytest.raises(InputError, match=message) as info:
        read_camera_info(path)
    assert str(info.value).startswith(f"{path}:")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ((EXAMPLES / "sim.yaml").read_text(), "looks like an arena file (has drones:)"),
        ((EXAMPLES / "extrinsics.yaml").read_text(), "looks like an extrinsics file"),
        ("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n  rows: 3\n", "OpenCV FileStorage"),
        ("", "the file is empty"),
        ("- 1\n", "the top level must be a mapping of fields, got a list"),
    ],
)
def test_other_files_are_not_camera_info(tmp_path: Path, text: str, message: str) -> None:
    """Another kind of file given as camera_info says what it looks like."""
    path = tmp_path / "calib.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_camera_info(path)
    assert str(info.value).startswith(f"{path}: not a ROS camera_info file: ")
    assert message in str(info.value)


def test_extrinsics_round_trip_as_before(tmp_path: Path) -> None:
    """An extrinsics file is written as the plain YAML dump it was, and reads back."""
    doc = {
        "world_T_camera": [
            [1.0, 0.0, 0.0, 0.1],
            [0.0, -1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 3.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
        "residual_rms_m": 0.004,
        "residuals_m": [0.003, 0.005, 0.004],
        "markers": 3,
    }
    text = ExtrinsicsFile.model_validate(doc).to_yaml()
    assert text == yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    path = tmp_path / "pose.yaml"
    path.write_text(text)
    assert np.array_equal(read_extrinsics(path), np.asarray(doc["world_T_camera"]))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("world_T_camera", "world_T_cam"), "unknown field 'world_T_cam'; did you mean"),
        (("- [0.0, 0.0, 0.0, 1.0]", "- [0.0, 0.0, 0.1, 1.0]"), "last row must be"),
        (("- [1.0, 0.0, 0.0, 0.0]", "- [1.1, 0.0, 0.0, 0.0]"), "not orthonormal"),
        (("- [1.0, 0.0, 0.0, 0.0]", "- [-1.0, 0.0, 0.0, 0.0]"), "reflection"),
        (("- [0.0, -1.0, 0.0, 0.0]", "- [0.0, -1.0, 0.0]"), "'world_T_camera.1': needs 4 values"),
        (("world_T_camera:", "image_width: 640\ncamera_matrix:"), "looks like a ROS camera_info"),
    ],
)
def test_extrinsics_errors(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    """A bad extrinsics file names itself and the field."""
    path = tmp_path / "pose.yaml"
    path.write_text((EXAMPLES / "extrinsics.yaml").read_text().replace(*edit))
    with pytest.raises(InputError, match=message) as info:
        read_extrinsics(path)
    assert str(info.value).startswith(f"{path}: ")


def test_camera_info_model_round_trip() -> None:
    """CameraInfoFile.of(camera).camera() is the camera (at the identity pose)."""
    for model in DistortionModel:
        camera = CameraModel.overhead(3.0, 640, 480, distortion=model).with_pose(np.eye(4))
        assert CameraInfoFile.of(camera, "c").camera() == camera
