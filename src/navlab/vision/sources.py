"""Frame sources: USB/V4L2 cameras, video files, image files, folders and globs.

Every source yields :class:`Frame` values with a capture timestamp and a sequence
number, and counts the frames it dropped. :func:`open_source` picks the source from
a string, as ``navlab detect SOURCE`` does: a camera index (``0``) or device
(``/dev/video0``), a video file, an image file, a folder of images, or a glob. The
simulator's camera implements the same :class:`FrameSource` protocol in
:mod:`navlab.sim`.
"""

from __future__ import annotations

import glob
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, Self

import cv2
import numpy as np
from numpy.typing import NDArray

from navlab.errors import InputError

__all__ = [
    "IMAGE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "CameraSource",
    "Frame",
    "FrameSource",
    "ImageFilesSource",
    "VideoFileSource",
    "open_source",
]

IMAGE_SUFFIXES = frozenset(
    {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp"}
)
VIDEO_SUFFIXES = frozenset({".mp4", ".avi", ".mkv", ".mov", ".webm", ".mjpg", ".mjpeg", ".m4v"})


@dataclass(frozen=True, slots=True)
class Frame:
    """One image from a source.

    Attributes
    ----------
    image : ndarray of shape (H, W), uint8
        Grayscale pixels.
    seq : int
        Sequence number (0, 1, ...; gaps mean dropped frames).
    t_s : float
        Capture time, s (monotonic clock for cameras, media time for files).
    source : str
        Where it came from (device, file name).
    """

    image: NDArray[np.uint8]
    seq: int
    t_s: float
    source: str = ""


class FrameSource(Protocol):
    """Anything that yields frames."""

    @property
    def dropped(self) -> int:
        """Frames lost so far (gaps in the sequence, unreadable files)."""
        ...

    def read(self) -> Frame | None:
        """The next frame, or None at the end."""
        ...

    def close(self) -> None:
        """Release the device or file."""
        ...

    def __iter__(self) -> Iterator[Frame]:
        """Frames until the end."""
        ...


def _gray(image: Any) -> NDArray[np.uint8]:
    arr = np.asarray(image)
    if arr.ndim == 3:
        code = cv2.COLOR_BGRA2GRAY if arr.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        arr = cv2.cvtColor(arr, code)
    if arr.dtype != np.uint8:
        arr = cv2.normalize(arr, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    return np.ascontiguousarray(arr)


class _Iterable:
    def __iter__(self) -> Iterator[Frame]:
        while True:
            frame = self.read()  # type: ignore[attr-defined]
            if frame is None:
                return
            yield frame

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()  # type: ignore[attr-defined]


class CameraSource(_Iterable):
    """A USB/V4L2 camera.

    Parameters
    ----------
    device : int or str
        Camera index or device path (``/dev/video0``).
    width, height : int, optional
        Requested resolution, px.
    fps : float, optional
        Requested frame rate.
    mjpg : bool
        Ask for MJPG compression (needed for high frame rates on USB 2 cameras).
    exposure : float, optional
        Manual exposure in the driver's units (V4L2: 100 µs steps); None keeps auto.

    Raises
    ------
    InputError
        The device cannot be opened.
    """

    def __init__(
        self,
        device: int | str,
        *,
        width: int | None = None,
        height: int | None = None,
        fps: float | None = None,
        mjpg: bool = False,
        exposure: float | None = None,
    ) -> None:
        self.device = device
        backend = (
            cv2.CAP_V4L2 if isinstance(device, str) and device.startswith("/dev/") else cv2.CAP_ANY
        )
        self._cap = cv2.VideoCapture(device, backend)
        if not self._cap.isOpened():
            self._cap.release()
            raise InputError(f"cannot open camera {device!r}: no such device, or it is busy")
        if mjpg:
            self._cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*"MJPG"))
        if width:
            self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        if height:
            self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        if fps:
            self._cap.set(cv2.CAP_PROP_FPS, fps)
        if exposure is not None:
            self._cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1)  # V4L2: 1 = manual
            self._cap.set(cv2.CAP_PROP_EXPOSURE, exposure)
        reported = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps or (reported if reported > 0 else 30.0)
        self._seq = 0
        self._dropped = 0
        self._last_t: float | None = None

    @property
    def dropped(self) -> int:
        """Frames missed, judged from gaps longer than 1.5 frame periods."""
        return self._dropped

    def read(self) -> Frame | None:
        """Grab the next frame (None if the camera stopped delivering)."""
        ok, image = self._cap.read()
        t = time.monotonic()
        if not ok or image is None:
            return None
        if self._last_t is not None:
            gap = (t - self._last_t) * self.fps
            if gap > 1.5:
                missed = round(gap) - 1
                self._dropped += missed
                self._seq += missed
        self._last_t = t
        frame = Frame(_gray(image), self._seq, t, str(self.device))
        self._seq += 1
        return frame

    def close(self) -> None:
        """Release the camera."""
        self._cap.release()


class VideoFileSource(_Iterable):
    """A video file; timestamps are the media time.

    Raises
    ------
    InputError
        The file does not exist or cannot be decoded.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(f"video file {self.path} does not exist")
        self._cap = cv2.VideoCapture(str(self.path))
        if not self._cap.isOpened():
            self._cap.release()
            raise InputError(f"cannot decode video file {self.path}")
        fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if fps > 0 and math.isfinite(fps) else 30.0
        self._seq = 0
        self._dropped = 0
        self._started = False

    @property
    def dropped(self) -> int:
        """Frames that failed to decode."""
        return self._dropped

    def read(self) -> Frame | None:
        """The next decoded frame, or None at the end of the file."""
        ok, image = self._cap.read()
        if not ok or image is None:
            if not self._started:
                raise InputError(f"video file {self.path} has no decodable frames")
            return None
        self._started = True
        t = self._seq / self.fps
        frame = Frame(_gray(image), self._seq, t, self.path.name)
        self._seq += 1
        return frame

    def close(self) -> None:
        """Release the file."""
        self._cap.release()


class ImageFilesSource(_Iterable):
    """Image files in name order (a file, a folder, or a glob), at a nominal frame rate.

    Parameters
    ----------
    paths : list of Path
        Files to read, in order.
    fps : float
        Nominal rate used for the timestamps (``seq / fps``).

    Raises
    ------
    InputError
        No files.
    """

    def __init__(self, paths: list[Path], *, fps: float = 30.0) -> None:
        if not paths:
            raise InputError("no image files to read")
        self.paths = paths
        self.fps = fps
        self._next = 0
        self._dropped = 0

    @classmethod
    def from_pattern(cls, pattern: str, *, fps: float = 30.0) -> ImageFilesSource:
        """Images from a file, a folder (its image files) or a glob pattern."""
        p = Path(pattern)
        if p.is_dir():
            files = sorted(f for f in p.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
            if not files:
                raise InputError(
                    f"folder {p} contains no image files ({', '.join(sorted(IMAGE_SUFFIXES))})"
                )
        elif any(ch in pattern for ch in "*?["):
            files = sorted(
                Path(f) for f in glob.glob(pattern) if Path(f).suffix.lower() in IMAGE_SUFFIXES
            )
            if not files:
                raise InputError(f"no image files match {pattern!r}")
        else:
            if not p.is_file():
                raise InputError(f"image file {p} does not exist")
            files = [p]
        return cls(files, fps=fps)

    @property
    def dropped(self) -> int:
        """Files that could not be decoded (skipped)."""
        return self._dropped

    def read(self) -> Frame | None:
        """The next readable image; raises if a single given file is unreadable."""
        while self._next < len(self.paths):
            seq = self._next
            path = self.paths[seq]
            self._next += 1
            image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if image is None:
                if len(self.paths) == 1:
                    raise InputError(f"cannot read image {path}: not an image or corrupt")
                self._dropped += 1
                continue
            return Frame(_gray(image), seq, seq / self.fps, path.name)
        return None

    def close(self) -> None:
        """Nothing to release."""


def open_source(spec: str, *, fps: float | None = None, **camera_options: Any) -> FrameSource:
    """Open a frame source from its description.

    ``"0"`` or ``"/dev/video0"`` opens a camera; a video suffix a video file; anything
    else an image file, a folder or a glob.

    Raises
    ------
    InputError
        Unreadable or missing source (the message names it).
    """
    text = spec.strip()
    if text.isdigit():
        return CameraSource(int(text), fps=fps, **camera_options)
    if text.startswith("/dev/video"):
        return CameraSource(text, fps=fps, **camera_options)
    if Path(text).suffix.lower() in VIDEO_SUFFIXES:
        return VideoFileSource(text)
    return ImageFilesSource.from_pattern(text, fps=fps or 30.0)
