"""The calibration files: ROS ``camera_info`` (intrinsics) and the extrinsics pose file.

* :func:`read_camera_info` / :func:`write_camera_info`: the ROS YAML format
  (:class:`CameraInfoFile`: ``image_width``, ``image_height``, ``camera_name``,
  ``camera_matrix``, ``distortion_model``, ``distortion_coefficients``,
  ``rectification_matrix``, ``projection_matrix``), so files from ROS's calibrator load
  here and ours load in ROS. ``plumb_bob`` (5), ``rational_polynomial`` (8) and
  ``equidistant`` (4; ``fisheye`` accepted on read) distortion models.
* :func:`read_extrinsics`: the pose file of ``navlab calibrate extrinsics``
  (:class:`ExtrinsicsFile`). Both files are pydantic models, so a bad one fails with
  the message every navlab file gives (file, field, a suggestion for an unknown key).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from navlab.errors import InputError
from navlab.files import parse_yaml, read_text, read_yaml, validate_file, write_atomic
from navlab.vision.camera import CameraModel, DistortionModel

__all__ = [
    "CameraInfoFile",
    "ExtrinsicsFile",
    "RosMatrix",
    "read_camera_info",
    "read_extrinsics",
    "write_camera_info",
]

FloatArray = NDArray[np.float64]

# -- ROS camera_info YAML -------------------------------------------------------------------
_CAMERA_INFO = "a ROS camera_info file"
_CAMERA_INFO_HINT = "pass the camera_info YAML written by `navlab calibrate intrinsics`"
_EXTRINSICS = "an extrinsics file"
_EXTRINSICS_HINT = "pass the world_T_camera YAML written by `navlab calibrate extrinsics`"


def _dump(doc: dict[str, Any]) -> str:
    """YAML as ROS's calibrator writes it: keys in order, number lists inline."""
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


class _FileModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class RosMatrix(_FileModel):
    """A matrix as ROS files hold it: ``rows``, ``cols`` and the row-major ``data``.

    ``rows`` and ``cols`` may be left out (ROS always writes them): then ``rows`` is the
    expected count and ``cols`` follows from the data.
    """

    rows: int | None = Field(default=None, ge=1)
    cols: int | None = Field(default=None, ge=1)
    data: tuple[float, ...]

    @classmethod
    def of(cls, matrix: ArrayLike) -> RosMatrix:
        """The ROS form of a 2D array."""
        m = np.asarray(matrix, dtype=np.float64)
        return cls(
            rows=int(m.shape[0]), cols=int(m.shape[1]), data=tuple(float(v) for v in m.ravel())
        )

    def array(self, rows: int, cols: int | None) -> FloatArray:
        """The matrix, which must be ``rows`` × ``cols`` (any number of columns if None).

        Raises
        ------
        ValueError
            Another shape, or ``rows`` · ``cols`` unlike the number of values.
        """
        n = len(self.data)
        r = rows if self.rows is None else self.rows
        c = (n // max(r, 1)) if self.cols is None else self.cols
        if r != rows or (cols is not None and c != cols) or r * c != n:
            want = f"{rows}x{cols}" if cols is not None else f"{rows}xN"
            raise ValueError(f"must be {want}, got {r}x{c} with {n} values")
        return np.asarray(self.data, dtype=np.float64).reshape(r, c)


def _distortion_model(name: str) -> DistortionModel:
    """The distortion model called ``name`` in a ROS file (``fisheye`` is equidistant)."""
    key = name.lower()
    return DistortionModel("equidistant" if key == "fisheye" else key)


class CameraInfoFile(_FileModel):
    """A ROS ``camera_info`` YAML file, the layout of ROS's ``camera_calibration_parsers``.

    Attributes
    ----------
    image_width, image_height : int
        Image size, px.
    camera_name : str
        The camera's name (``"unknown"`` if absent).
    camera_matrix : RosMatrix
        K, 3 × 3, px.
    distortion_model : str
        ``plumb_bob`` (5 coefficients), ``rational_polynomial`` (8) or ``equidistant``
        (4; ``fisheye`` accepted); ``plumb_bob`` if absent.
    distortion_coefficients : RosMatrix
        1 × N; fewer than the model takes are padded with zeros, more must be zeros.
    rectification_matrix, projection_matrix : RosMatrix, optional
        R (3 × 3) and P (3 × 4); ROS requires them, navlab only checks their shape.
    """

    image_width: int = Field(gt=0)
    image_height: int = Field(gt=0)
    camera_name: str = "unknown"
    camera_matrix: RosMatrix
    distortion_model: str = DistortionModel.PLUMB_BOB.value
    distortion_coefficients: RosMatrix
    rectification_matrix: RosMatrix | None = None
    projection_matrix: RosMatrix | None = None

    @field_validator("camera_name", mode="before")
    @classmethod
    def _name_as_text(cls, value: object) -> object:
        return str(value) if isinstance(value, int | float) else value

    @field_validator("camera_matrix")
    @classmethod
    def _check_k(cls, value: RosMatrix) -> RosMatrix:
        k = value.array(3, 3)
        if not (k[0, 0] > 0.0 and k[1, 1] > 0.0):
            raise ValueError(f"fx and fy must be positive, got {k[0, 0]:g} and {k[1, 1]:g} px")
        return value

    @field_validator("distortion_model")
    @classmethod
    def _check_model(cls, value: str) -> str:
        try:
            _distortion_model(value)
        except ValueError:
            known = ", ".join(m.value for m in DistortionModel)
            raise ValueError(f"{value!r} is not one of {known}") from None
        return value

    @field_validator("distortion_coefficients")
    @classmethod
    def _check_d(cls, value: RosMatrix, info: ValidationInfo) -> RosMatrix:
        d = value.array(1, None).ravel()
        name = info.data.get("distortion_model")
        if name is not None:
            n = _distortion_model(name).n_coefficients
            if len(d) > n and np.any(d[n:] != 0.0):
                raise ValueError(f"{name} takes {n} values, got {len(d)}")
        return value

    @field_validator("rectification_matrix")
    @classmethod
    def _check_r(cls, value: RosMatrix | None) -> RosMatrix | None:
        if value is not None:
            value.array(3, 3)
        return value

    @field_validator("projection_matrix")
    @classmethod
    def _check_p(cls, value: RosMatrix | None) -> RosMatrix | None:
        if value is not None:
            value.array(3, 4)
        return value

    @classmethod
    def of(cls, camera: CameraModel, name: str) -> CameraInfoFile:
        """The file of ``camera``: P = [K | 0] and R = I, as for any monocular camera."""
        k = camera.camera_matrix
        proj = np.zeros((3, 4))
        proj[:, :3] = k
        return cls(
            image_width=camera.width,
            image_height=camera.height,
            camera_name=name,
            camera_matrix=RosMatrix.of(k),
            distortion_model=camera.distortion.value,
            distortion_coefficients=RosMatrix.of(
                np.asarray(camera.coefficients, dtype=np.float64).reshape(1, -1)
            ),
            rectification_matrix=RosMatrix.of(np.eye(3)),
            projection_matrix=RosMatrix.of(proj),
        )

    def camera(self) -> CameraModel:
        """The camera it describes (pose: identity; extrinsics come separately).

        Raises
        ------
        ValueError
            Values the camera model refuses (e.g. an image side beyond 8192 px).
        """
        model = _distortion_model(self.distortion_model)
        k = self.camera_matrix.array(3, 3)
        d = self.distortion_coefficients.array(1, None).ravel()
        n = model.n_coefficients
        d = np.concatenate((d, np.zeros(n - len(d)))) if len(d) < n else d[:n]
        return CameraModel(
            width=self.image_width,
            height=self.image_height,
            fx=float(k[0, 0]),
            fy=float(k[1, 1]),
            cx=float(k[0, 2]),
            cy=float(k[1, 2]),
            distortion=model,
            coefficients=tuple(float(v) for v in d),
        )

    def to_yaml(self) -> str:
        """The file's text, in ROS's key order with inline number lists."""
        return _dump(self.model_dump(mode="json"))


#: The camera_info field of each :class:`CameraModel` parameter, for its messages.
_FIELD_OF = {
    "width": "image_width",
    "height": "image_height",
    "fx": "camera_matrix",
    "fy": "camera_matrix",
    "cx": "camera_matrix",
    "cy": "camera_matrix",
    "coefficients": "distortion_coefficients",
}


def _not_opencv_storage(text: str, path: Path) -> None:
    if text.lstrip().startswith("%YAML:1.") or "!!opencv-matrix" in text:
        raise InputError(
            f"{path}: not {_CAMERA_INFO}: looks like an OpenCV FileStorage file "
            f"(%YAML:1.0, !!opencv-matrix); {_CAMERA_INFO_HINT}"
        )


def read_camera_info(path: str | Path) -> tuple[CameraModel, str]:
    """Load a ROS ``camera_info`` YAML file (see :class:`CameraInfoFile`).

    Returns
    -------
    camera : CameraModel
        Intrinsics and distortion (pose: identity; extrinsics come separately).
    name : str
        ``camera_name`` (``"unknown"`` if absent).

    Raises
    ------
    InputError
        Missing or unreadable file, bad YAML (the message names the line and column),
        another kind of file (an arena file, an OpenCV FileStorage file), or a bad
        field (the message names it; an unknown key gets the closest known one).
    """
    p = Path(path)
    text = read_text(p, "calibration file")
    _not_opencv_storage(text, p)
    data = parse_yaml(text, p)
    if data is None:
        raise InputError(f"{p}: not {_CAMERA_INFO}: the file is empty; {_CAMERA_INFO_HINT}")
    info = validate_file(CameraInfoFile, data, str(p), what=_CAMERA_INFO, hint=_CAMERA_INFO_HINT)
    try:
        camera = info.camera()
    except ValueError as err:
        field = _FIELD_OF.get(str(err).split(" ", 1)[0])
        where = f"field '{field}': " if field else ""
        raise InputError(f"{p}: {where}{err}") from err
    return camera, info.camera_name


def write_camera_info(
    camera: CameraModel, path: str | Path, *, name: str = "navlab_camera"
) -> Path:
    """Write ``camera`` as a ROS ``camera_info`` YAML file (atomically).

    The projection matrix is ``[K | 0]`` and the rectification the identity, as for
    any monocular camera.
    """
    return write_atomic(path, CameraInfoFile.of(camera, name).to_yaml())


# -- extrinsics file -----------------------------------------------------------------------
_Row = tuple[float, float, float, float]


class ExtrinsicsFile(_FileModel):
    """The file ``navlab calibrate extrinsics`` writes: the camera's pose and the fit's residuals.

    Attributes
    ----------
    world_T_camera : 4 rows of 4 floats
        Rigid transform camera → world (rotation block orthonormal, det +1), m.
    residual_rms_m : float, optional
        Root-mean-square residual of the fit, m.
    residuals_m : tuple of float, optional
        Each reference marker's residual, m.
    markers : int, optional
        Reference markers in the fit.
    """

    world_T_camera: tuple[_Row, _Row, _Row, _Row]
    residual_rms_m: float | None = Field(default=None, ge=0.0)
    residuals_m: tuple[float, ...] | None = None
    markers: int | None = Field(default=None, ge=1)

    @field_validator("world_T_camera")
    @classmethod
    def _rigid(cls, value: tuple[_Row, _Row, _Row, _Row]) -> tuple[_Row, _Row, _Row, _Row]:
        m = np.asarray(value, dtype=np.float64)
        tol = 1e-6
        if not np.allclose(m[3], (0.0, 0.0, 0.0, 1.0), atol=tol, rtol=0.0):
            raise ValueError(f"the last row must be [0, 0, 0, 1], got {m[3].tolist()}")
        rot = m[:3, :3]
        off = float(np.abs(rot.T @ rot - np.eye(3)).max())
        if off > tol:
            raise ValueError(f"the rotation block is not orthonormal (RᵀR − I up to {off:.2g})")
        if np.linalg.det(rot) < 0.0:
            raise ValueError("the rotation block is a reflection (det < 0)")
        return value

    @property
    def pose(self) -> FloatArray:
        """``world_T_camera`` as an array of shape (4, 4)."""
        return np.asarray(self.world_T_camera, dtype=np.float64)

    def to_yaml(self) -> str:
        """The file's text (fields left as None are left out)."""
        return _dump(self.model_dump(mode="json", exclude_none=True))


def read_extrinsics(path: str | Path) -> FloatArray:
    """``world_T_camera`` (4×4) from a file written by ``navlab calibrate extrinsics``.

    Returns
    -------
    ndarray of shape (4, 4)

    Raises
    ------
    InputError
        Missing or unreadable file, bad YAML, another kind of file, or a bad field
        (see :class:`ExtrinsicsFile`; the message names the file and the field).
    """
    p = Path(path)
    data = read_yaml(p, "extrinsics file")
    if data is None:
        raise InputError(f"{p}: not {_EXTRINSICS}: the file is empty; {_EXTRINSICS_HINT}")
    return validate_file(ExtrinsicsFile, data, str(p), what=_EXTRINSICS, hint=_EXTRINSICS_HINT).pose
