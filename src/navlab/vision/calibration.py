"""Camera calibration: intrinsics from boards, extrinsics, z correction; and its files.

* The files (ROS ``camera_info``, the extrinsics pose) live in
  :mod:`navlab.vision.calibration_files` and are re-exported here: :func:`read_camera_info`,
  :func:`write_camera_info`, :func:`read_extrinsics`, :class:`CameraInfoFile`,
  :class:`ExtrinsicsFile`, :class:`RosMatrix`.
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
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.errors import InputError
from navlab.vision.calibration_files import (
    CameraInfoFile,
    ExtrinsicsFile,
    RosMatrix,
    read_camera_info,
    read_extrinsics,
    write_camera_info,
)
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
