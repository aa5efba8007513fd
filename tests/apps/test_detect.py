"""run_detect on a live camera: what it delivers is reported, and a hang is an error."""

from __future__ import annotations

import time

import cv2
import pytest

from navlab.apps.detect import run_detect
from navlab.errors import NavlabError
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
