"""run_detect: a live camera's settings and hangs; ArUco tags beside the markers (--aruco)."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from navlab.apps.detect import run_detect
from navlab.apps.flight_demo import paper_arena
from navlab.errors import InputError, NavlabError
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import DiscMarker, Scene, aruco_patch, rotation_from_normal
from navlab.vision import ArucoConfig, CameraModel, project_points, write_camera_info
from tests.conftest import Ran
from tests.vision.test_sources import _FakeCapture


def test_camera_that_hangs_is_reported_not_waited_for(monkeypatch: pytest.MonkeyPatch) -> None:
    """Three frames, then the driver stops: a clear error after the stall timeout."""
    monkeypatch.setattr(cv2, "VideoCapture", _FakeCapture)
    said: list[str] = []
    t0 = time.monotonic()
    with pytest.raises(NavlabError, match=r"camera /dev/video9 delivered no frame for 0\.3 s"):
        run_detect("/dev/video9", stall_timeout_s=0.3, on_camera=said.append)
    assert time.monotonic() - t0 < 3.0
    assert said
    assert said[0].startswith("/dev/video9: 640×480 at 30 fps, YUYV")


def test_camera_settings_reach_the_json(monkeypatch: pytest.MonkeyPatch) -> None:
    """``--json`` carries what the camera delivers (``camera``) beside the frames."""
    monkeypatch.setattr(cv2, "VideoCapture", _FakeCapture)
    out = run_detect("/dev/video9", max_frames=1).to_json()
    assert out["camera"]["fps"] == 30.0
    assert out["camera"]["fourcc"] == "YUYV"
    assert len(out["frames"]) == 1


# -- --aruco / --tag-size ---------------------------------------------------------------------
TAGS = {4: ((0.4, 0.3, 0.0), 0.5), 11: ((-0.5, -0.2, 0.6), -2.0)}  # id: (centre m, yaw rad)


@pytest.fixture(scope="module")
def tag_frame(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, CameraModel]:
    """A simulated frame of the paper's camera with two 0.15 m tags and a WhyCon marker."""
    camera = paper_arena().cameras[0].model()
    patches = tuple(
        aruco_patch("DICT_4X4_50", i, 0.15, c, rotation_from_normal((0, 0, 1), yaw_rad=yaw))
        for i, (c, yaw) in TAGS.items()
    )
    marker = DiscMarker(0, np.array([0.1, -0.4, 1.0]), outer_m=0.055, inner_m=0.020)
    scene = Scene(markers=(marker,), patches=patches)
    frame = Renderer(camera, RenderOptions()).render(scene, np.random.default_rng(3))
    folder = tmp_path_factory.mktemp("tags")
    image = folder / "frame.png"
    cv2.imwrite(str(image), frame.image)
    calib = write_camera_info(camera, folder / "camera.yaml")
    return image, calib, camera


def _json(ran: Ran) -> dict[str, Any]:
    assert ran.code == 0, ran.err
    out: dict[str, Any] = json.loads(ran.out)
    return out


def _error(ran: Ran) -> str:
    """The one ``error:`` line of a run that exited 2."""
    assert ran.code == 2, ran.err
    lines = [line for line in ran.err.splitlines() if line.strip()]
    assert len(lines) == 1, ran.err
    assert lines[0].startswith("error: ")
    return lines[0].removeprefix("error: ")


def test_detect_reports_tags_beside_markers(
    navlab_main: Callable[..., Ran], tag_frame: tuple[Path, Path, CameraModel], tmp_path: Path
) -> None:
    """--calib --aruco --tag-size --json: per frame "tags" with corners and camera-frame pose."""
    image, calib, camera = tag_frame
    drawn = tmp_path / "drawn.png"
    args = ("detect", str(image), "--calib", str(calib), "--aruco", "4X4_50", "--json")
    doc = _json(navlab_main(*args, "--tag-size", "0.15", "--annotate", str(drawn)))
    (frame,) = doc["frames"]
    assert len(frame["markers"]) == 1
    assert [tag["id"] for tag in frame["tags"]] == sorted(TAGS)
    camera_T_world = camera.camera_T_world
    for tag in frame["tags"]:
        assert list(tag) == ["id", "corners_px", "position_m", "rotation"]
        centre, yaw = TAGS[tag["id"]]
        truth = (camera_T_world @ np.array([*centre, 1.0]))[:3]
        position = np.array(tag["position_m"])
        assert position * (truth[2] / position[2]) == pytest.approx(truth, abs=0.002)
        assert position[2] == pytest.approx(truth[2], rel=0.03)  # range from apparent size
        world_R_tag = camera.world_T_camera[:3, :3] @ np.array(tag["rotation"])
        assert math.atan2(world_R_tag[1, 0], world_R_tag[0, 0]) == pytest.approx(yaw, abs=0.03)
        assert np.shape(tag["corners_px"]) == (4, 2)
    assert cv2.imread(str(drawn)) is not None
    # the default size is 0.15 m: the same numbers without --tag-size
    assert _json(navlab_main(*args))["frames"][0]["tags"] == frame["tags"]


def test_detect_tags_without_calibration_have_no_pose(
    navlab_main: Callable[..., Ran], tag_frame: tuple[Path, Path, CameraModel]
) -> None:
    """Without --calib: corners, and null position_m and rotation; no --aruco: no "tags"."""
    image, _, camera = tag_frame
    doc = _json(navlab_main("detect", str(image), "--aruco", "dict_4x4_50", "--json"))
    tags = doc["frames"][0]["tags"]
    assert [tag["id"] for tag in tags] == sorted(TAGS)
    for tag in tags:
        assert tag["position_m"] is None
        assert tag["rotation"] is None
        middle = project_points(camera, np.array([TAGS[tag["id"]][0]]))[0]
        assert np.mean(tag["corners_px"], axis=0) == pytest.approx(middle, abs=0.5)
    plain = _json(navlab_main("detect", str(image), "--json"))
    assert "tags" not in plain["frames"][0]


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (("--tag-size", "0.15"), "--tag-size needs --aruco DICT, the tags' OpenCV dictionary"),
        (("--aruco", "4X4_51"), "--aruco: dictionary must be an OpenCV ArUco dictionary such as"),
        (("--aruco", "4X4_50", "--tag-size", "-1"), "'--tag-size': must be a positive number"),
        (("--aruco", "4X4_50", "--tag-size", "inf"), "'--tag-size': must be a positive number"),
    ],
)
def test_detect_tag_options_are_checked(
    navlab_main: Callable[..., Ran],
    tag_frame: tuple[Path, Path, CameraModel],
    args: tuple[str, ...],
    says: str,
) -> None:
    """--tag-size without --aruco, an unknown dictionary, a bad size: one message, exit 2."""
    message = _error(navlab_main("detect", str(tag_frame[0]), *args))
    assert says in message
    if "4X4_51" in args:
        assert "got '4X4_51'; did you mean '4X4_50'?" in message


def test_tag_size_help_shows_the_config_default(navlab_main: Callable[..., Ran]) -> None:
    """The CLI cannot import navlab.vision cheaply: its help text must match ArucoConfig."""
    ran = navlab_main("detect", "--help")
    assert f"default {ArucoConfig().tag_size_m:g})" in " ".join(ran.out.split())


def test_run_detect_tag_size_without_aruco() -> None:
    """The app checks the pair too (other callers than the CLI)."""
    with pytest.raises(InputError, match="--tag-size needs --aruco"):
        run_detect("frame.png", tag_size_m=0.1)
