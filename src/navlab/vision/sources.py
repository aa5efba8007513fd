"""Frame sources: USB/V4L2 cameras, video files, image files, folders and globs.

Every source yields :class:`Frame` values with a capture timestamp and a sequence
number, and counts the frames it dropped. :func:`open_source` picks the source from
a string, as ``navlab detect SOURCE`` does: a camera index (``0``) or device
(``/dev/video0``), a video file, an image file, a folder of images, or a glob. The
simulator's camera implements the same :class:`FrameSource` protocol in
:mod:`navlab.sim`.

A camera can hang: ``cv2.VideoCapture.read()`` has no timeout, and a blocked C call
also blocks Ctrl-C. :class:`FrameGrabber` reads any source in its own thread and
hands out the newest frame with a timeout, so a real-time loop keeps running (and
can land the drones) while the camera is stalled. :class:`CameraSource` checks what
the driver accepted of the requested settings (:attr:`CameraSource.delivered`,
:attr:`CameraSource.warnings`) and stamps frames at capture: the driver's buffer
timestamp where it is on the monotonic clock (V4L2), else the moment ``grab()``
returned, before decoding.
"""

from __future__ import annotations

import glob
import logging
import math
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, Self

import cv2
import numpy as np
from numpy.typing import NDArray

from navlab.errors import InputError

_log = logging.getLogger(__name__)

__all__ = [
    "IMAGE_SUFFIXES",
    "VIDEO_SUFFIXES",
    "CameraSource",
    "Frame",
    "FrameGrabber",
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
        self.warnings: list[str] = []
        if mjpg:
            self._apply(cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*"MJPG"), "MJPG")
        if width:
            self._apply(cv2.CAP_PROP_FRAME_WIDTH, width, "width")
        if height:
            self._apply(cv2.CAP_PROP_FRAME_HEIGHT, height, "height")
        if fps:
            self._apply(cv2.CAP_PROP_FPS, fps, "fps")
        if exposure is not None:
            self._apply(cv2.CAP_PROP_AUTO_EXPOSURE, 1, "manual exposure")  # V4L2: 1 = manual
            self._apply(cv2.CAP_PROP_EXPOSURE, exposure, "exposure")
        self.delivered = self._read_back()
        for name, want in (("width", width), ("height", height), ("fps", fps)):
            got = self.delivered[name]
            if want and got and abs(float(got) - float(want)) > 0.01 * float(want):
                self.warnings.append(f"asked for {name} {want:g}, the camera delivers {got:g}")
        if mjpg and self.delivered["fourcc"] not in ("MJPG", ""):
            self.warnings.append(f"asked for MJPG, the camera delivers {self.delivered['fourcc']}")
        for warning in self.warnings:
            _log.warning("camera %s: %s", device, warning)
        reported = float(self.delivered["fps"] or 0.0)
        self.fps = reported if reported > 0 else (fps or 30.0)
        self._seq = 0
        self._dropped = 0
        self._last_t: float | None = None
        self.timestamps = "grab"
        """Where frame times come from: ``"driver"`` (buffer timestamps) or ``"grab"``."""

    def _apply(self, prop: int, value: float, name: str) -> None:
        if not self._cap.set(prop, value):
            self.warnings.append(f"the driver refused {name} ({value:g})")

    def _read_back(self) -> dict[str, Any]:
        def get(prop: int) -> float:
            value = float(self._cap.get(prop) or 0.0)
            return value if math.isfinite(value) else 0.0

        code = int(get(cv2.CAP_PROP_FOURCC))
        fourcc = "".join(chr((code >> (8 * k)) & 0xFF) for k in range(4)).strip("\x00 ")
        return {
            "width": int(get(cv2.CAP_PROP_FRAME_WIDTH)),
            "height": int(get(cv2.CAP_PROP_FRAME_HEIGHT)),
            "fps": get(cv2.CAP_PROP_FPS),
            "fourcc": fourcc,
            "exposure": get(cv2.CAP_PROP_EXPOSURE),
            "auto_exposure": get(cv2.CAP_PROP_AUTO_EXPOSURE),
        }

    def describe(self) -> str:
        """What the camera actually delivers, in one line (and any refused setting)."""
        d = self.delivered
        text = (
            f"{self.device}: {d['width']}×{d['height']} at {d['fps']:g} fps, "
            f"{d['fourcc'] or 'unknown format'}, exposure {d['exposure']:g} "
            f"(auto {d['auto_exposure']:g}), timestamps from {self.timestamps}"
        )
        return text + "".join(f"; {w}" for w in self.warnings)

    @property
    def dropped(self) -> int:
        """Frames missed, judged from gaps longer than 1.5 frame periods."""
        return self._dropped

    def read(self) -> Frame | None:
        """Grab the next frame (None if the camera stopped delivering); blocks, no timeout.

        Use a :class:`FrameGrabber` where a hung camera must not block the caller.
        """
        if not self._cap.grab():
            return None
        t_grab = time.monotonic()
        driver = float(self._cap.get(cv2.CAP_PROP_POS_MSEC) or 0.0) / 1e3
        # V4L2 buffers carry CLOCK_MONOTONIC capture times; trust them only when they are.
        if 0.0 < t_grab - driver < 1.0:
            t = driver
            self.timestamps = "driver"
        else:
            t = t_grab
            self.timestamps = "grab"
        ok, image = self._cap.retrieve()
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


class FrameGrabber:
    """Reads a source in its own thread; :meth:`get` hands out the newest frame, with a timeout.

    Frames the consumer did not take before a newer one arrived are dropped (counted
    in :attr:`dropped`): a real-time loop wants the newest image, not a backlog. A
    source that hangs (a camera whose driver stopped) blocks only the grabber thread.

    Parameters
    ----------
    source : FrameSource
    name : str
        For the thread and log lines.
    """

    def __init__(self, source: FrameSource, *, name: str = "camera") -> None:
        self.source = source
        self.name = name
        self._cond = threading.Condition()
        self._frame: Frame | None = None
        self._ended = False
        self._error: BaseException | None = None
        self._skipped = 0
        self._stop = threading.Event()
        self.last_frame_at: float | None = None
        """``time.monotonic()`` when the newest frame arrived (None before the first)."""
        self._thread = threading.Thread(target=self._run, name=f"grab {name}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                frame = self.source.read()
                with self._cond:
                    if frame is None:
                        self._ended = True
                        self._cond.notify_all()
                        return
                    if self._frame is not None:
                        self._skipped += 1
                    self._frame = frame
                    self.last_frame_at = time.monotonic()
                    self._cond.notify_all()
        except BaseException as err:  # reported to the consumer by get()
            _log.error("frame source %s failed: %s", self.name, err)
            with self._cond:
                self._error = err
                self._ended = True
                self._cond.notify_all()

    @property
    def ended(self) -> bool:
        """The source ended (or failed) and every frame was taken."""
        with self._cond:
            return self._ended and self._frame is None

    @property
    def dropped(self) -> int:
        """Frames the source dropped plus frames replaced before they were taken."""
        return self.source.dropped + self._skipped

    def get(self, timeout_s: float) -> Frame | None:
        """The newest frame not yet taken, waiting up to ``timeout_s`` (None: none came).

        Raises
        ------
        Exception
            What the source raised, once its frames are taken.
        """
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._frame is None and not self._ended:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)
            frame, self._frame = self._frame, None
            if frame is None and self._error is not None:
                raise self._error
            return frame

    def close(self) -> None:
        """Stop grabbing and close the source.

        A camera whose driver hangs inside ``grab()`` is not released under the stuck
        thread (OpenCV's capture is not thread-safe): it is left to the process's exit,
        with a warning. Other sources are closed, which also frees a read blocked on them.
        """
        self._stop.set()
        self._thread.join(timeout=0.2)
        if self._thread.is_alive() and isinstance(self.source, CameraSource):
            _log.warning(
                "camera %s hangs in its driver: not released until navlab exits", self.name
            )
            return
        self.source.close()
        self._thread.join(timeout=0.5)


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
