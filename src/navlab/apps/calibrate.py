"""``navlab calibrate extrinsics|zfit``: camera pose from floor markers, and the z correction."""

from __future__ import annotations

import contextlib
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, field_validator

from navlab.config import REFERENCE_MARKER, marker_sizes
from navlab.errors import InputError
from navlab.files import read_yaml, validate, validate_file, write_atomic
from navlab.vision.calibration import (
    ExtrinsicsFile,
    RigidFit,
    ZCorrection,
    fit_rigid,
    read_camera_info,
    read_extrinsics,
)
from navlab.vision.camera import CameraModel
from navlab.vision.localize import MarkerLocalizer
from navlab.vision.sources import open_source
from navlab.vision.whycon import WhyconConfig, WhyconDetector

__all__ = ["calibrate_extrinsics", "fit_z_correction", "write_yaml"]

FloatArray = NDArray[np.float64]


def write_yaml(path: Path, doc: dict[str, Any]) -> Path:
    """Write ``doc`` as YAML atomically."""
    return write_atomic(path, yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))


class _ReferenceMarker(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    position_m: tuple[float, ...]
    marker: dict[str, Any] | None = Field(default=None, description="as in an arena file")

    @field_validator("position_m")
    @classmethod
    def _two_or_three(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if len(value) not in (2, 3):
            n = len(value)
            raise ValueError(f"must be [x, y] or [x, y, z] in m, got {n} value{'s' * (n != 1)}")
        return value


class _ReferenceFile(BaseModel):
    """A list of floor markers at measured positions; an arena file's other sections pass."""

    model_config = ConfigDict(extra="ignore", frozen=True)

    reference_markers: tuple[_ReferenceMarker, ...]

    @field_validator("reference_markers")
    @classmethod
    def _at_least_three(cls, value: tuple[_ReferenceMarker, ...]) -> tuple[_ReferenceMarker, ...]:
        if len(value) < 3:
            raise ValueError(f"must list at least 3 markers, got {len(value)}")
        return value


def _reference_points(path: Path) -> FloatArray:
    data = read_yaml(path, "reference marker file")
    if isinstance(data, dict) and "reference_markers" in data:
        refs = validate(_ReferenceFile, data, str(path))  # an arena file's other keys pass
    else:
        refs = validate_file(
            _ReferenceFile,
            {} if data is None else data,
            str(path),
            what="a reference marker file",
            hint="list them as reference_markers: [{position_m: [x, y]}, ...] "
            "(an arena file that has them will do)",
        )
    pts = [
        (*r.position_m[:2], r.position_m[2] if len(r.position_m) == 3 else 0.0)
        for r in refs.reference_markers
    ]
    return np.asarray(pts, dtype=np.float64)


def _observe(
    source: str, camera: CameraModel, outer_m: float, inner_m: float, frames: int
) -> list[list[FloatArray]]:
    """Camera-frame positions of every marker, per frame (tracked detections keep their order)."""
    detector = WhyconDetector(WhyconConfig(outer_m=outer_m, inner_m=inner_m))
    localizer = MarkerLocalizer(camera, outer_m)
    readings: list[list[FloatArray]] = []
    with contextlib.closing(open_source(source)) as src:
        for frame in src:
            obs = localizer.locate_all(detector.detect(frame.image))
            readings.append([o.position_cam_m for o in obs])
            if len(readings) >= frames:
                break
    if not readings:
        raise InputError(f"{source}: no frames")
    return readings


def _mean_positions(readings: list[list[FloatArray]]) -> FloatArray:
    """Average each marker over frames, matching by nearest position to the first frame's."""
    base = np.asarray(readings[0]).reshape(-1, 3)
    sums = base.copy()
    counts = np.ones(len(base))
    for frame in readings[1:]:
        for p in frame:
            d = np.linalg.norm(base - p, axis=1) if len(base) else np.array([])
            if len(d) and d.min() < 0.05:
                k = int(d.argmin())
                sums[k] += p
                counts[k] += 1
    out: FloatArray = sums / counts[:, None]
    return out


def _best_assignment(cam_pts: FloatArray, world_pts: FloatArray) -> tuple[RigidFit, list[int]]:
    n = len(world_pts)
    if len(cam_pts) < n:
        raise InputError(f"found {len(cam_pts)} markers but the reference file lists {n}")
    if len(cam_pts) > 8 or n > 8:
        raise InputError("use at most 8 reference markers (the matching tries every assignment)")
    best: tuple[RigidFit, list[int]] | None = None
    for perm in itertools.permutations(range(len(cam_pts)), n):
        fit = fit_rigid(cam_pts[list(perm)], world_pts)
        if best is None or fit.rms_m < best[0].rms_m:
            best = (fit, list(perm))
    assert best is not None
    return best


def calibrate_extrinsics(
    source: str,
    calib: Path,
    references: Path,
    output: Path,
    *,
    outer_m: float | None = None,
    inner_m: float | None = None,
    frames: int = 20,
) -> dict[str, Any]:
    """Fit ``world_T_camera`` to reference markers at measured floor positions.

    Each marker's camera-frame position is averaged over ``frames`` frames, matched
    to the listed positions by the assignment with the smallest rigid-fit residual,
    and the rigid transform is written to ``output`` with its residuals
    (:class:`~navlab.vision.calibration.ExtrinsicsFile`).

    Parameters
    ----------
    source : str
        Frames showing the reference markers.
    calib : Path
        ROS camera_info file of the camera.
    references : Path
        YAML with ``reference_markers: [{position_m: [x, y(, z)]}, ...]``, m (an arena
        file will do).
    output : Path
        Where to write the extrinsics file.
    outer_m, inner_m : float, optional
        Reference marker diameters, m (default: the arena's reference marker,
        :data:`~navlab.config.REFERENCE_MARKER`).
    frames : int
        Frames to average.

    Raises
    ------
    InputError
        A bad file or marker size, too few markers seen, or collinear markers.
    """
    marker = marker_sizes(outer_m, inner_m, REFERENCE_MARKER)
    camera, _ = read_camera_info(calib)
    world = _reference_points(references)
    cam_pts = _mean_positions(_observe(source, camera, marker.outer_m, marker.inner_m, frames))
    fit, _ = _best_assignment(cam_pts, world)
    result = ExtrinsicsFile.model_validate(
        {
            "world_T_camera": [[round(float(v), 9) for v in row] for row in fit.world_T_camera],
            "residual_rms_m": round(fit.rms_m, 6),
            "residuals_m": [round(float(r), 6) for r in fit.residuals_m],
            "markers": len(world),
        }
    )
    write_atomic(output, result.to_yaml())
    return {"output": str(output), **result.model_dump(mode="json")}


def fit_z_correction(
    source: str,
    calib: Path,
    extrinsics: Path | None,
    height_m: float,
    output: Path,
    *,
    outer_m: float | None = None,
    inner_m: float | None = None,
    frames: int = 1000,
) -> dict[str, Any]:
    """The paper's z correction from readings of a marker moved at constant ``height_m``.

    Writes the fitted surface and reports the mean |z error| before and after it. The
    marker's diameters, m, default to the arena's drone marker
    (:data:`~navlab.config.DRONE_MARKER`).
    """
    marker = marker_sizes(outer_m, inner_m)
    camera, _ = read_camera_info(calib)
    if extrinsics is not None:
        camera = camera.with_pose(read_extrinsics(extrinsics))
    pose = camera.world_T_camera
    readings = _observe(source, camera, marker.outer_m, marker.inner_m, frames)
    points = np.asarray(
        [pose[:3, :3] @ p + pose[:3, 3] for frame in readings for p in frame]
    ).reshape(-1, 3)
    corr = ZCorrection.fit(points, height_m)
    before = float(np.abs(points[:, 2] - height_m).mean())
    after = float(np.abs(corr.apply(points)[:, 2] - height_m).mean())
    write_yaml(output, corr.to_dict())
    return {
        "output": str(output),
        "readings": len(points),
        "z_mean_abs_before_m": round(before, 5),
        "z_mean_abs_after_m": round(after, 5),
        "coefficients": list(corr.coefficients),
    }
