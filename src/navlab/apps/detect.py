"""``navlab detect SOURCE``: WhyCon markers (and ArUco tags) in camera frames, optionally in 3D."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from navlab.config import marker_sizes
from navlab.errors import InputError, NavlabError
from navlab.files import write_atomic
from navlab.vision.aruco import ArucoConfig, TagDetector, TagObservation
from navlab.vision.calibration import read_camera_info
from navlab.vision.localize import MarkerLocalizer
from navlab.vision.sources import CameraSource, Frame, FrameGrabber, FrameSource, open_source
from navlab.vision.whycon import MarkerDetection, WhyconConfig, WhyconDetector

__all__ = ["DetectResult", "annotate", "run_detect"]


@dataclass(frozen=True, slots=True)
class DetectResult:
    """Per-frame detections (``to_json`` is the ``--json`` contract)."""

    frames: tuple[dict[str, Any], ...]
    dropped: int
    camera: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """``{"frames": [{"seq", "t", "markers": [...]}], "dropped"}``, and ``"camera"``.

        With ``--aruco`` each frame also has ``"tags"``: ``[{"id", "corners_px",
        "position_m", "rotation"}]`` (:meth:`~navlab.vision.aruco.TagObservation.to_json`;
        ``position_m`` and ``rotation``, ``camera_R_tag``, are null without ``--calib``).

        ``camera`` (live cameras only) is what the camera actually delivers: ``width``,
        ``height``, ``fps``, ``fourcc``, ``exposure``, ``auto_exposure`` and the
        ``warnings`` about settings it refused.
        """
        out: dict[str, Any] = {"frames": list(self.frames), "dropped": self.dropped}
        if self.camera is not None:
            out["camera"] = self.camera
        return out


def annotate(
    image: np.ndarray,
    detections: tuple[MarkerDetection, ...] | list[MarkerDetection],
    tags: tuple[TagObservation, ...] = (),
) -> np.ndarray:
    """A BGR copy of ``image`` with each detection's outer ellipse, centre and id drawn.

    Each tag is drawn as its outline, with its top-left corner marked and its id.
    """
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR) if image.ndim == 2 else image.copy()
    for tag in tags:
        quad = np.round(tag.corners_px * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [quad], True, (255, 128, 0), 1, cv2.LINE_AA, 4)
        top_left = (int(quad[0, 0, 0]), int(quad[0, 0, 1]))
        cv2.circle(out, top_left, 2 * 16, (0, 0, 255), -1, cv2.LINE_AA, 4)
        org = (int(tag.corners_px[:, 0].max() + 3), int(tag.corners_px[:, 1].mean()))
        cv2.putText(out, str(tag.id), org, cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 128, 0), 1)
    for k, det in enumerate(detections):
        centre = (round(det.center_px[0] * 16), round(det.center_px[1] * 16))
        axes = (round(det.axes_px[0] * 16), round(det.axes_px[1] * 16))
        angle = float(np.degrees(det.angle_rad))
        cv2.ellipse(out, centre, axes, angle, 0, 360, (0, 200, 0), 1, cv2.LINE_AA, 4)
        cv2.circle(out, centre, 2 * 16, (0, 0, 255), -1, cv2.LINE_AA, 4)
        label = str(det.id) if det.id is not None else str(k)
        org = (int(det.center_px[0] + det.axes_px[0] + 3), int(det.center_px[1]))
        cv2.putText(out, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 200, 255), 1, cv2.LINE_AA)
    return out


def run_detect(
    source: str,
    *,
    calib: Path | None = None,
    outer_m: float | None = None,
    inner_m: float | None = None,
    identity_bits: int = 0,
    max_frames: int | None = None,
    annotate_path: Path | None = None,
    stall_timeout_s: float = 2.0,
    on_camera: Callable[[str], None] | None = None,
    aruco: str | None = None,
    tag_size_m: float | None = None,
) -> DetectResult:
    """Detect markers (and, with ``aruco``, ArUco tags) in every frame of ``source``.

    ``position_m`` is the marker or tag centre in the camera frame (m) when a
    calibration is given, else None.

    Parameters
    ----------
    source : str
        Camera index or /dev/videoN, video, image, folder or glob.
    calib : Path, optional
        ROS camera_info file; adds ``position_m``.
    outer_m, inner_m : float, optional
        Marker diameters, m (default: the arena's drone marker,
        :data:`~navlab.config.DRONE_MARKER`).
    identity_bits : int
        WhyCode bits to decode ids (0: plain WhyCon, else 2..16).
    max_frames : int, optional
        Stop after this many frames (at least 1).
    annotate_path : Path, optional
        Write the last frame here with its detections drawn.
    stall_timeout_s : float
        A camera that delivers no frame for this long is an error, s.
    on_camera : callable, optional
        Called once with what a camera actually delivers (resolution, rate, format,
        exposure, refused settings), before the first frame.
    aruco : str, optional
        Also detect the ArUco tags of this OpenCV dictionary (``--aruco``, e.g.
        ``"4X4_50"``; see :class:`~navlab.vision.aruco.ArucoConfig`): each frame gets
        ``"tags"``.
    tag_size_m : float, optional
        Side of the tags' black square, m (``--tag-size``; needs ``aruco``). Default
        :class:`~navlab.vision.aruco.ArucoConfig`'s, 0.15 m.

    Raises
    ------
    InputError
        Unreadable source or calibration, a bad marker size, bit count or frame count,
        an unknown tag dictionary, a bad tag size or a tag size without a dictionary
        (the message names the option).
    NavlabError
        A camera stopped delivering frames.
    """
    marker = marker_sizes(outer_m, inner_m)
    if identity_bits != 0 and not 2 <= identity_bits <= 16:
        raise InputError(f"--bits must be 0 (plain WhyCon) or 2..16, got {identity_bits}")
    if max_frames is not None and max_frames < 1:
        raise InputError(f"--frames must be at least 1, got {max_frames}")
    tag_config = _aruco_config(aruco, tag_size_m)
    localizer = None
    camera = None
    if calib is not None:
        camera, _ = read_camera_info(calib)
        localizer = MarkerLocalizer(camera, marker.outer_m)
    tag_detector = None if tag_config is None else TagDetector(tag_config, camera)
    detector = WhyconDetector(
        WhyconConfig(outer_m=marker.outer_m, inner_m=marker.inner_m, identity_bits=identity_bits)
    )
    frames: list[dict[str, Any]] = []
    last: tuple[Frame, tuple[MarkerDetection, ...], tuple[TagObservation, ...]] | None = None
    camera_info: dict[str, Any] | None = None
    with contextlib.closing(open_source(source)) as opened:
        src: FrameSource | FrameGrabber = opened
        if isinstance(opened, CameraSource):
            camera_info = {**opened.delivered, "warnings": list(opened.warnings)}
            if on_camera is not None:
                on_camera(opened.describe())
            src = FrameGrabber(opened, name=str(opened.device))
        for frame in _frames(src, stall_timeout_s):
            if localizer is not None and (frame.image.shape[1], frame.image.shape[0]) != (
                localizer.camera.width,
                localizer.camera.height,
            ):
                cam = localizer.camera
                raise InputError(
                    f"{calib}: calibrated for {cam.width}x{cam.height}, but "
                    f"{frame.source} is {frame.image.shape[1]}x{frame.image.shape[0]}"
                )
            detections = detector.detect(frame.image)
            markers = []
            for det in detections:
                position = None
                if localizer is not None:
                    obs = localizer.locate(det)
                    position = (
                        None if obs is None else [round(float(v), 6) for v in obs.position_cam_m]
                    )
                markers.append(
                    {
                        "center_px": [round(det.center_px[0], 4), round(det.center_px[1], 4)],
                        "axes_px": [round(det.axes_px[0], 4), round(det.axes_px[1], 4)],
                        "angle_rad": round(det.angle_rad, 6),
                        "position_m": position,
                        "id": det.id,
                    }
                )
            record: dict[str, Any] = {
                "seq": frame.seq,
                "t": round(frame.t_s, 6),
                "markers": markers,
            }
            tags: tuple[TagObservation, ...] = ()
            if tag_detector is not None:
                tags = tag_detector.detect(frame.image)
                record["tags"] = [tag.to_json() for tag in tags]
            frames.append(record)
            last = (frame, detections, tags)
            if max_frames is not None and len(frames) >= max_frames:
                break
        dropped = src.dropped
    if annotate_path is not None and last is not None:
        frame, detections, tags = last
        drawn = annotate(frame.image, detections, tags)
        ok, data = cv2.imencode(annotate_path.suffix or ".png", drawn)
        if not ok:
            raise InputError(f"--annotate {annotate_path}: cannot write that image format")
        write_atomic(annotate_path, data.tobytes())
    return DetectResult(tuple(frames), dropped, camera_info)


def _aruco_config(dictionary: str | None, tag_size_m: float | None) -> ArucoConfig | None:
    """The tag settings of ``--aruco``/``--tag-size`` (None without ``--aruco``)."""
    if dictionary is None:
        if tag_size_m is not None:
            raise InputError(
                "--tag-size needs --aruco DICT, the tags' OpenCV dictionary (e.g. 4X4_50)"
            )
        return None
    try:
        default = ArucoConfig(dictionary)
    except ValueError as err:
        raise InputError(f"--aruco: {err}") from err
    if tag_size_m is None:
        return default
    try:
        return ArucoConfig(dictionary, tag_size_m)
    except ValueError as err:
        raise InputError(f"--tag-size: {err}") from err


def _frames(src: FrameSource | FrameGrabber, stall_timeout_s: float) -> Iterator[Frame]:
    """Every frame of a file source; the newest frames of a grabbed camera, with a watchdog."""
    if not isinstance(src, FrameGrabber):
        yield from src
        return
    try:
        while True:
            frame = src.get(stall_timeout_s)
            if frame is None:
                if src.ended:
                    return
                raise NavlabError(
                    f"camera {src.name} delivered no frame for {stall_timeout_s:g} s: "
                    "is it unplugged, or used by another program?"
                )
            yield frame
    finally:
        src.close()
