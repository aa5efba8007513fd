"""Frame sources: image files, folders, globs, video files, and their errors."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from navlab.errors import InputError
from navlab.vision.sources import (
    CameraSource,
    FrameGrabber,
    ImageFilesSource,
    VideoFileSource,
    open_source,
)


def _write_images(folder: Path, n: int) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(n):
        p = folder / f"frame_{i:03d}.png"
        cv2.imwrite(str(p), np.full((24, 32, 3), 10 * i, np.uint8))
        paths.append(p)
    return paths


def test_folder_glob_and_file(tmp_path: Path) -> None:
    """A folder, a glob and one file yield grayscale frames in name order with seq and t."""
    _write_images(tmp_path / "imgs", 4)
    frames = list(ImageFilesSource.from_pattern(str(tmp_path / "imgs"), fps=10.0))
    assert [f.seq for f in frames] == [0, 1, 2, 3]
    assert [f.t_s for f in frames] == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert frames[2].image.shape == (24, 32)
    assert frames[2].image.dtype == np.uint8
    assert int(frames[2].image[0, 0]) == 20
    globbed = list(open_source(str(tmp_path / "imgs" / "frame_00[12].png")))
    assert [f.source for f in globbed] == ["frame_001.png", "frame_002.png"]
    (single,) = list(open_source(str(tmp_path / "imgs" / "frame_003.png")))
    assert single.seq == 0


def test_unreadable_files(tmp_path: Path) -> None:
    """One unreadable image is an error; in a folder it is skipped and counted as dropped."""
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(InputError, match="cannot read image"):
        list(open_source(str(bad)))
    _write_images(tmp_path, 2)
    source = ImageFilesSource.from_pattern(str(tmp_path))
    assert len(list(source)) == 2
    assert source.dropped == 1


def test_missing_sources_name_themselves(tmp_path: Path) -> None:
    """Missing files, empty folders and globs without matches raise InputError naming them."""
    with pytest.raises(InputError, match="does not exist"):
        open_source(str(tmp_path / "nope.png"))
    with pytest.raises(InputError, match="contains no image files"):
        open_source(str(tmp_path))
    with pytest.raises(InputError, match="no image files match"):
        open_source(str(tmp_path / "*.png"))
    with pytest.raises(InputError, match=r"video file .* does not exist"):
        open_source(str(tmp_path / "clip.mp4"))


def test_video_file(tmp_path: Path) -> None:
    """A video file yields its frames with media timestamps."""
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 20.0, (64, 48))
    for i in range(5):
        writer.write(np.full((48, 64, 3), 40 * i, np.uint8))
    writer.release()
    with VideoFileSource(path) as source:
        frames = list(source)
    assert len(frames) == 5
    assert frames[3].t_s == pytest.approx(3 / 20.0)
    assert frames[0].image.shape == (48, 64)


def test_corrupt_video(tmp_path: Path) -> None:
    """A file that is not a video raises InputError."""
    path = tmp_path / "broken.mp4"
    path.write_bytes(b"\x00" * 100)
    with pytest.raises(InputError, match=r"broken\.mp4"):
        list(open_source(str(path)))


def test_camera_that_does_not_exist() -> None:
    """A camera device that does not exist is reported, not crashed on."""
    with pytest.raises(InputError, match="cannot open camera"):
        open_source("/dev/video99")


class _FakeCapture:
    """A V4L2 camera that accepts a resolution but not the frame rate, and hangs on demand."""

    def __init__(self, device: object, backend: int) -> None:
        self.props = {
            cv2.CAP_PROP_FRAME_WIDTH: 640.0,
            cv2.CAP_PROP_FRAME_HEIGHT: 480.0,
            cv2.CAP_PROP_FPS: 30.0,
            cv2.CAP_PROP_FOURCC: float(cv2.VideoWriter.fourcc(*"YUYV")),
            cv2.CAP_PROP_EXPOSURE: 156.0,
            cv2.CAP_PROP_AUTO_EXPOSURE: 3.0,
        }
        self.frames = 0
        self.hang = threading.Event()
        self.released = threading.Event()

    def isOpened(self) -> bool:
        return True

    def set(self, prop: int, value: float) -> bool:
        if prop in (cv2.CAP_PROP_FPS, cv2.CAP_PROP_FOURCC):
            return False  # refused, as many UVC cameras do at this resolution
        self.props[prop] = float(value)
        return True

    def get(self, prop: int) -> float:
        if prop == cv2.CAP_PROP_POS_MSEC:  # a V4L2 buffer timestamp: 20 ms before now
            return (time.monotonic() - 0.02) * 1e3
        return self.props.get(prop, 0.0)

    def grab(self) -> bool:
        if self.frames >= 3:
            self.hang.set()
            self.released.wait()  # the driver stopped delivering
            return False
        self.frames += 1
        return True

    def retrieve(self) -> tuple[bool, np.ndarray]:
        return True, np.full((4, 4, 3), 100, np.uint8)

    def release(self) -> None:
        self.released.set()


def test_camera_reports_what_it_delivers_and_stamps_at_capture(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Refused settings are reported; frames carry the driver's capture time, not read time."""
    monkeypatch.setattr(cv2, "VideoCapture", _FakeCapture)
    cam = CameraSource("/dev/video9", width=1280, height=720, fps=60, mjpg=True, exposure=50)
    assert cam.delivered["width"] == 1280
    assert cam.delivered["fps"] == 30.0
    assert cam.delivered["fourcc"] == "YUYV"
    assert "the driver refused fps (60)" in cam.warnings
    assert "asked for fps 60, the camera delivers 30" in cam.warnings
    assert "asked for MJPG, the camera delivers YUYV" in cam.warnings
    assert cam.fps == 30.0
    frame = cam.read()
    assert frame is not None
    assert cam.timestamps == "driver"
    assert time.monotonic() - frame.t_s >= 0.019
    assert "1280×720 at 30 fps, YUYV" in cam.describe()
    cam.close()


def test_grabber_survives_a_hung_camera(monkeypatch: pytest.MonkeyPatch) -> None:
    """The camera hangs after 3 frames: get() times out instead of blocking; close() returns."""
    monkeypatch.setattr(cv2, "VideoCapture", _FakeCapture)
    cam = CameraSource("/dev/video9")
    grabber = FrameGrabber(cam)
    assert grabber.get(1.0) is not None
    taken = 1
    while grabber.get(0.3) is not None:
        taken += 1
    assert taken + grabber.dropped == 3
    t0 = time.monotonic()
    assert grabber.get(0.2) is None
    assert 0.15 < time.monotonic() - t0 < 1.0
    assert not grabber.ended
    grabber.close()
    assert time.monotonic() - t0 < 2.0


def test_grabber_ends_with_its_source(tmp_path: Path) -> None:
    """A finite source: frames, then ``ended``; a source error is raised by get()."""
    for k in range(2):
        cv2.imwrite(str(tmp_path / f"{k}.png"), np.zeros((8, 8), np.uint8))
    grabber = FrameGrabber(ImageFilesSource.from_pattern(str(tmp_path)))
    frames = []
    while not grabber.ended:
        f = grabber.get(1.0)
        if f is not None:
            frames.append(f)
    assert 1 <= len(frames) <= 2
    assert len(frames) + grabber.dropped == 2
