"""Camera calibration: ROS ``camera_info`` files, intrinsics from boards, extrinsics, z correction.

* :func:`read_camera_info` / :func:`write_camera_info`: the ROS YAML format
  (:class:`CameraInfoFile`: ``image_width``, ``image_height``, ``camera_name``,
  ``camera_matrix``, ``distortion_model``, ``distortion_coefficients``,
  ``rectification_matrix``, ``projection_matrix``), so files from ROS's calibrator load
  here and ours load in ROS. ``plumb_bob`` (5), ``rational_polynomial`` (8) and
  ``equidistant`` (4; ``fisheye`` accepted on read) distortion models.
* :func:`read_extrinsics`: the pose file of ``navlab calibrate extrinsics``
  (:class:`ExtrinsicsFile`). Both files are pydantic models, so a bad one fails with
  the message every navlab file gives (file, field, a suggestion for an unknown key).
* :func:`calibrate_intrinsics`: checkerboard or ChArUco views → camera model.
* :func:`fit_rigid`: ``world_T_camera`` from matched 3D points (Kabsch/Umeyama without
  scale), with residuals: the extrinsic calibration from reference markers.
* :class:`ZCorrection`: the paper's correction of z across the field, a quadratic
  surface fitted to readings of a marker moved at constant height.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from navlab.errors import InputError
from navlab.files import parse_yaml, read_text, read_yaml, validate_file, write_atomic
from navlab.vision.camera import CameraModel, DistortionModel

__all__ = [
    "BoardKind",
    "BoardSpec",
    "CameraInfoFile",
    "ExtrinsicsFile",
    "IntrinsicsResult",
    "RigidFit",
    "RosMatrix",
    "ZCorrection",
    "calibrate_intrinsics",
    "fit_rigid",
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


# -- intrinsics from boards -------------------------------------------------------------------
class BoardKind(Enum):
    """Kind of calibration target: a checkerboard or a ChArUco board."""

    CHECKERBOARD = "checkerboard"
    CHARUCO = "charuco"


@dataclass(frozen=True, slots=True)
class BoardSpec:
    """A calibration board.

    Attributes
    ----------
    cols, rows : int
        Inner corners of a checkerboard (e.g. 9×6), or squares of a ChArUco board.
    square_m : float
        Square side, m.
    kind : BoardKind
    marker_m : float
        ChArUco marker side, m (default 0.75 × square).
    dictionary : str
        ChArUco dictionary name.
    """

    cols: int
    rows: int
    square_m: float
    kind: BoardKind = BoardKind.CHECKERBOARD
    marker_m: float | None = None
    dictionary: str = "DICT_5X5_100"

    def object_points(self) -> FloatArray:
        """Checkerboard inner-corner positions on the board plane (z = 0), m, (cols·rows, 3)."""
        grid = np.mgrid[0 : self.cols, 0 : self.rows].T.reshape(-1, 2)
        pts = np.zeros((len(grid), 3))
        pts[:, :2] = grid * self.square_m
        return pts

    def charuco_board(self) -> Any:
        """The OpenCV ChArUco board object."""
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        marker = self.marker_m if self.marker_m is not None else 0.75 * self.square_m
        return cv2.aruco.CharucoBoard((self.cols, self.rows), self.square_m, marker, dictionary)


@dataclass(frozen=True, slots=True)
class IntrinsicsResult:
    """Outcome of :func:`calibrate_intrinsics`.

    Attributes
    ----------
    camera : CameraModel
    rms_px : float
        Root-mean-square reprojection error, px.
    views_used : int
    views_rejected : int
        Images in which the board was not found.
    """

    camera: CameraModel
    rms_px: float
    views_used: int
    views_rejected: int


def _find_board(gray: NDArray[np.uint8], board: BoardSpec) -> tuple[FloatArray, FloatArray] | None:
    if board.kind is BoardKind.CHECKERBOARD:
        ok, corners = cv2.findChessboardCornersSB(
            gray, (board.cols, board.rows), flags=cv2.CALIB_CB_NORMALIZE_IMAGE
        )
        if not ok:
            return None
        return board.object_points(), np.asarray(corners, dtype=np.float64).reshape(-1, 2)
    cboard = board.charuco_board()
    ch_corners, ch_ids, _, _ = cv2.aruco.CharucoDetector(cboard).detectBoard(gray)
    if ch_ids is None or len(np.asarray(ch_ids).ravel()) < 6:
        return None
    obj, img = cboard.matchImagePoints(ch_corners, ch_ids)
    return np.asarray(obj, dtype=np.float64).reshape(-1, 3), np.asarray(
        img, dtype=np.float64
    ).reshape(-1, 2)


def calibrate_intrinsics(
    images: Iterable[NDArray[np.uint8]],
    board: BoardSpec,
    *,
    fisheye: bool = False,
    min_views: int = 5,
) -> IntrinsicsResult:
    """Calibrate a camera from views of a board.

    Parameters
    ----------
    images : iterable of ndarray of shape (H, W), uint8
        Grayscale views (all the same size).
    board : BoardSpec
    fisheye : bool
        Fit the equidistant (Kannala–Brandt) model instead of plumb_bob.
    min_views : int
        Fewest views with a detected board.

    Raises
    ------
    InputError
        Too few usable views, or images of different sizes.
    """
    obj_list: list[FloatArray] = []
    img_list: list[FloatArray] = []
    size: tuple[int, int] | None = None
    rejected = 0
    for image in images:
        gray = np.asarray(image, dtype=np.uint8)
        if gray.ndim == 3:
            gray = np.asarray(cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
        shape = (int(gray.shape[1]), int(gray.shape[0]))
        if size is None:
            size = shape
        elif shape != size:
            raise InputError(f"calibration images differ in size: {size} and {shape}")
        found = _find_board(gray, board)
        if found is None:
            rejected += 1
            continue
        obj_list.append(found[0])
        img_list.append(found[1])
    if size is None or len(obj_list) < min_views:
        raise InputError(
            f"the board ({board.cols}x{board.rows} {board.kind.value}) was found in "
            f"{len(obj_list)} "
            f"image(s) of {len(obj_list) + rejected}; need at least {min_views}"
        )
    if fisheye:
        flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
        rms, k, d, _, _ = cv2.fisheye.calibrate(
            [o.reshape(-1, 1, 3) for o in obj_list],
            [i.reshape(-1, 1, 2) for i in img_list],
            size,
            np.zeros((3, 3)),
            np.zeros((4, 1)),
            flags=flags,
            criteria=(cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-9),
        )
        model = DistortionModel.EQUIDISTANT
    else:
        rms, k, d, _, _ = cv2.calibrateCamera(
            [o.astype(np.float32) for o in obj_list],
            [i.astype(np.float32) for i in img_list],
            size,
            None,
            None,
        )
        model = DistortionModel.PLUMB_BOB
    coeffs = np.asarray(d, dtype=np.float64).ravel()[: model.n_coefficients]
    k = np.asarray(k, dtype=np.float64)
    camera = CameraModel(
        width=size[0],
        height=size[1],
        fx=float(k[0, 0]),
        fy=float(k[1, 1]),
        cx=float(k[0, 2]),
        cy=float(k[1, 2]),
        distortion=model,
        coefficients=tuple(float(c) for c in coeffs),
    )
    return IntrinsicsResult(camera, float(rms), len(obj_list), rejected)


# -- extrinsics ----------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class RigidFit:
    """A rigid transform fitted to matched points.

    Attributes
    ----------
    world_T_camera : ndarray of shape (4, 4)
    residuals_m : ndarray of shape (N,)
        Distance of each transformed camera point from its world point, m.
    """

    world_T_camera: FloatArray
    residuals_m: FloatArray

    @property
    def rms_m(self) -> float:
        """Root-mean-square residual, m."""
        return float(np.sqrt(np.mean(self.residuals_m**2)))


def fit_rigid(camera_points: ArrayLike, world_points: ArrayLike) -> RigidFit:
    """Least-squares rigid transform with ``world ≈ R · camera + t`` (Kabsch, no scale).

    Parameters
    ----------
    camera_points, world_points : array_like of shape (N, 3), N ≥ 3, not collinear
        Matched points, m.

    References
    ----------
    .. [1] S. Umeyama, "Least-squares estimation of transformation parameters between
       two point patterns", IEEE TPAMI 13 (1991) 376–380.
    """
    a = np.asarray(camera_points, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(world_points, dtype=np.float64).reshape(-1, 3)
    if len(a) != len(b) or len(a) < 3:
        raise InputError(
            f"need at least 3 matched points, got {len(a)} camera and {len(b)} world points"
        )
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ca).T @ (b - cb)
    u, s, vt = np.linalg.svd(h)
    if s[1] < 1e-9 * max(s[0], 1e-300):
        raise InputError("the reference points are collinear: the rotation is not determined")
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    t = cb - r @ ca
    pose = np.eye(4)
    pose[:3, :3] = r
    pose[:3, 3] = t
    residuals = np.linalg.norm(a @ r.T + t - b, axis=1)
    return RigidFit(pose, residuals)


# -- z correction --------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ZCorrection:
    """The paper's correction of measured height across the field of view.

    ``z_true ≈ z_measured − s(x, y)`` with the quadratic surface
    ``s = c0 + c1·x + c2·y + c3·x² + c4·x·y + c5·y²`` fitted to readings of a marker
    moved at one constant height (an ellipsoid cap, to second order).

    Attributes
    ----------
    coefficients : tuple of 6 floats
    """

    coefficients: tuple[float, float, float, float, float, float]

    @staticmethod
    def _design(xy: FloatArray) -> FloatArray:
        x, y = xy[:, 0], xy[:, 1]
        return np.column_stack((np.ones_like(x), x, y, x * x, x * y, y * y))

    @classmethod
    def fit(cls, positions_m: ArrayLike, true_z_m: float | ArrayLike) -> ZCorrection:
        """Fit from measured positions (N, 3) of a marker whose true height is ``true_z_m``."""
        p = np.asarray(positions_m, dtype=np.float64).reshape(-1, 3)
        if len(p) < 6:
            raise InputError(f"z correction needs at least 6 readings, got {len(p)}")
        err = p[:, 2] - np.broadcast_to(np.asarray(true_z_m, dtype=np.float64), (len(p),))
        coef, *_ = np.linalg.lstsq(cls._design(p[:, :2]), err, rcond=None)
        return cls(tuple(float(c) for c in coef))  # type: ignore[arg-type]

    def surface(self, xy: ArrayLike) -> FloatArray:
        """The correction s(x, y), m, for points of shape (N, 2)."""
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        out: FloatArray = self._design(pts) @ np.asarray(self.coefficients)
        return out

    def apply(self, positions_m: ArrayLike) -> FloatArray:
        """Corrected copies of positions (N, 3): z minus the surface."""
        p = np.array(positions_m, dtype=np.float64).reshape(-1, 3)
        p[:, 2] -= self.surface(p[:, :2])
        return p

    def to_dict(self) -> dict[str, Any]:
        """For YAML files."""
        return {"z_correction": {"model": "quadratic", "coefficients": list(self.coefficients)}}

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "z correction") -> ZCorrection:
        """From :meth:`to_dict` output."""
        try:
            coef = data["z_correction"]["coefficients"]
            if len(coef) != 6:
                raise ValueError
            return cls(tuple(float(c) for c in coef))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as err:
            raise InputError(
                f"{source}: field 'z_correction.coefficients' must be 6 numbers"
            ) from err


def rms(values: Sequence[float] | FloatArray) -> float:
    """Root mean square."""
    arr = np.asarray(values, dtype=np.float64)
    return float(math.sqrt(float(np.mean(arr**2)))) if arr.size else 0.0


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
