"""Frame sources: image files, folders, globs, video files, and their errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from navlab.errors import InputError
from navlab.vision.sources import ImageFilesSource, VideoFileSource, open_source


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
