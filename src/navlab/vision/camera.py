"""Camera models of the virtual overhead camera: intrinsics, lens distortion, pose, projection.

A :class:`CameraModel` is a value: image size, pinhole intrinsics, one of the three
distortion models ROS and OpenCV share (``plumb_bob``, ``rational_polynomial``,
``equidistant``), a frame rate and the pose ``world_T_camera`` (camera → world).
The camera frame is OpenCV's (x right, y down, z out of the lens); the world frame
is right-handed with z up and the floor at z = 0.

:func:`project_points` is the forward model (world points → distorted pixels) and
agrees with ``cv2.projectPoints`` / ``cv2.fisheye.projectPoints``; :func:`pixel_rays`
is the inverse over the whole image (pixel centres → undistorted normalised
coordinates), computed once per camera with OpenCV's iterative undistortion run to
convergence.

Pixel coordinates follow OpenCV: the centre of pixel (column u, row v) is at (u, v),
so the image spans [−0.5, W − 0.5] × [−0.5, H − 0.5].

:class:`CameraModel` is defined here; the distortion models live in
``_camera_distortion`` and the projection functions in ``_camera_projection``, both
re-exported from this module.

References
----------
.. [1] OpenCV, "Camera Calibration and 3D Reconstruction" (``calib3d``) and the
   ``fisheye`` module: the projection equations reproduced in :func:`distort_points`.
.. [2] ROS ``camera_calibration_parsers``: distortion model names and coefficient order
   (``shared/reference/ecosystem.md`` §5.4).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.vision._camera_distortion import DistortionModel, default_coefficients
from navlab.vision._camera_projection import (
    distort_points,
    pixel_rays,
    project_points,
    undistort_points,
    valid_radius,
)

__all__ = [
    "DEFAULT_HFOV_RAD",
    "CameraModel",
    "DistortionModel",
    "default_coefficients",
    "distort_points",
    "pixel_rays",
    "project_points",
    "undistort_points",
    "valid_radius",
]

FloatArray = NDArray[np.float64]
Pose = tuple[
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
]

DEFAULT_HFOV_RAD = math.radians(95.0)
"""Horizontal field of view of the default camera, rad (95°, a wide-angle 50 USD USB camera)."""

_MAX_SIDE_PX = 8192
_RIGID_TOL = 1e-6


_IDENTITY_POSE: Pose = (
    (1.0, 0.0, 0.0, 0.0),
    (0.0, 1.0, 0.0, 0.0),
    (0.0, 0.0, 1.0, 0.0),
    (0.0, 0.0, 0.0, 1.0),
)


def _overhead_pose(height_m: float) -> Pose:
    # Camera x along world +x, camera z along world −z, hence camera y along world −y.
    return (
        (1.0, 0.0, 0.0, 0.0),
        (0.0, -1.0, 0.0, 0.0),
        (0.0, 0.0, -1.0, float(height_m)),
        (0.0, 0.0, 0.0, 1.0),
    )


def _pose_from_matrix(matrix: ArrayLike, name: str) -> Pose:
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (4, 4):
        raise ValueError(f"{name} must have shape (4, 4), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name} must be finite")
    if not np.allclose(m[3], (0.0, 0.0, 0.0, 1.0), atol=_RIGID_TOL, rtol=0.0):
        raise ValueError(f"{name} must have a last row of (0, 0, 0, 1), got {m[3].tolist()}")
    rot = m[:3, :3]
    if not np.allclose(rot.T @ rot, np.eye(3), atol=_RIGID_TOL, rtol=0.0):
        raise ValueError(f"{name} rotation block is not orthonormal")
    if np.linalg.det(rot) < 0.0:
        raise ValueError(f"{name} rotation block is a reflection (det < 0)")
    rows = [tuple(float(v) for v in m[i]) for i in range(4)]
    return (rows[0], rows[1], rows[2], rows[3])  # type: ignore[return-value]


@dataclass(frozen=True, slots=True)
class CameraModel:
    """A calibrated camera: image size, intrinsics, distortion, frame rate and pose.

    Parameters
    ----------
    width, height : int
        Image size, px (2..8192 each; 640×480 up to 1920×1080 are the usual sizes).
    fx, fy : float
        Focal lengths, px.
    cx, cy : float
        Principal point, px (pixel centres at integer coordinates, so the centre of a
        W × H image is ((W − 1)/2, (H − 1)/2)).
    distortion : DistortionModel
        Lens model (default ``PLUMB_BOB``).
    coefficients : tuple of float
        Distortion coefficients in OpenCV/ROS order; their number must match
        ``distortion.n_coefficients``. An empty tuple means all zero (no distortion).
    fps : float
        Frame rate, frames/s (default 30).
    pose : tuple of 4 tuples of 4 floats
        ``world_T_camera`` row by row: the rigid transform taking camera-frame points
        to the world frame. Any 4×4 array-like is accepted and stored as a tuple of
        tuples, so the value stays immutable and hashable; read it as an ndarray with
        :attr:`world_T_camera`. Default identity.

    Raises
    ------
    ValueError
        If a parameter is out of range; the message names the parameter.

    Notes
    -----
    A 50 USD USB camera (the paper's setup) is well modelled by
    ``CameraModel.overhead(2.5)``: 640×480, 30 fps, a 95° horizontal field of view and
    mild barrel distortion (k1 = −0.25, k2 = 0.06), i.e. fx = fy ≈ 372 px.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: DistortionModel = DistortionModel.PLUMB_BOB
    coefficients: tuple[float, ...] = ()
    fps: float = 30.0
    pose: Pose = _IDENTITY_POSE

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer):
                raise ValueError(f"{name} must be an integer number of pixels, got {value!r}")
            if not 2 <= int(value) <= _MAX_SIDE_PX:
                raise ValueError(f"{name} must be in 2..{_MAX_SIDE_PX} px, got {value}")
            object.__setattr__(self, name, int(value))
        for name in ("fx", "fy"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(
                    f"{name} must be a finite positive focal length in px, got {value}"
                )
            object.__setattr__(self, name, value)
        for name in ("cx", "cy"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        if not isinstance(self.distortion, DistortionModel):
            raise ValueError(f"distortion must be a DistortionModel, got {self.distortion!r}")
        n = self.distortion.n_coefficients
        coeffs = (
            tuple(float(c) for c in self.coefficients) if len(self.coefficients) else (0.0,) * n
        )
        if len(coeffs) != n:
            raise ValueError(
                f"coefficients must have {n} values for {self.distortion.value}, got {len(coeffs)}"
            )
        if not all(math.isfinite(c) for c in coeffs):
            raise ValueError(f"coefficients must be finite, got {coeffs}")
        object.__setattr__(self, "coefficients", coeffs)
        fps = float(self.fps)
        if not (math.isfinite(fps) and fps > 0.0):
            raise ValueError(f"fps must be a finite positive frame rate, got {fps}")
        object.__setattr__(self, "fps", fps)
        object.__setattr__(self, "pose", _pose_from_matrix(self.pose, "pose (world_T_camera)"))

    @classmethod
    def overhead(
        cls,
        height_m: float,
        width: int = 640,
        height: int = 480,
        *,
        hfov_rad: float | None = None,
        f_px: float | None = None,
        distortion: DistortionModel = DistortionModel.PLUMB_BOB,
        coefficients: tuple[float, ...] | None = None,
        fps: float = 30.0,
    ) -> CameraModel:
        """A camera at (0, 0, ``height_m``) looking straight down, image x along world +x.

        Parameters
        ----------
        height_m : float
            Height of the optical centre above the floor, m (> 0).
        width, height : int
            Image size, px (default 640×480).
        hfov_rad : float, optional
            Horizontal field of view, rad, measured *through* the distortion model: the
            ray at angle ``hfov_rad``/2 off the axis lands on the left/right image edge.
            Default :data:`DEFAULT_HFOV_RAD` (95°). Give this or ``f_px``, not both.
        f_px : float, optional
            Focal length fx = fy, px.
        distortion : DistortionModel
            Lens model (default ``PLUMB_BOB``).
        coefficients : tuple of float, optional
            Distortion coefficients; default :func:`default_coefficients` of the model.
        fps : float
            Frame rate, frames/s.

        Returns
        -------
        CameraModel
            Principal point at the image centre; camera y along world −y, so world +y
            points up in the image.

        Raises
        ------
        ValueError
            On a bad parameter (named in the message).
        """
        if not (math.isfinite(height_m) and height_m > 0.0):
            raise ValueError(f"height_m must be a finite positive height in m, got {height_m}")
        if hfov_rad is not None and f_px is not None:
            raise ValueError("give hfov_rad or f_px, not both")
        coeffs = default_coefficients(distortion) if coefficients is None else tuple(coefficients)
        cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
        if f_px is None:
            hfov = DEFAULT_HFOV_RAD if hfov_rad is None else float(hfov_rad)
            limit = math.pi if distortion is DistortionModel.EQUIDISTANT else math.radians(170.0)
            if not (math.isfinite(hfov) and 0.0 < hfov < limit):
                raise ValueError(
                    f"hfov_rad must be in (0, {limit:.3f}) rad for {distortion.value}, got {hfov}"
                )
            probe = cls(width, height, 1.0, 1.0, 0.0, 0.0, distortion, coeffs, fps)
            edge = math.tan(hfov / 2.0)
            xd = float(distort_points(probe, np.array([[edge, 0.0]]))[0, 0])
            if not (math.isfinite(xd) and xd > 0.0):
                raise ValueError(f"hfov_rad {hfov} is beyond the range of the distortion model")
            f_px = (width / 2.0) / xd
        return cls(
            width,
            height,
            float(f_px),
            float(f_px),
            cx,
            cy,
            distortion,
            coeffs,
            fps,
            _overhead_pose(height_m),
        )

    def with_pose(self, world_T_camera: ArrayLike) -> CameraModel:
        """The same camera moved to a new pose.

        Parameters
        ----------
        world_T_camera : array-like of shape (4, 4)
            Rigid transform camera → world (rotation block orthonormal, det +1).

        Returns
        -------
        CameraModel
            A copy with the new pose.
        """
        return replace(self, pose=_pose_from_matrix(world_T_camera, "world_T_camera"))

    @property
    def world_T_camera(self) -> FloatArray:
        """The pose camera → world, ndarray of shape (4, 4) (a new array each call)."""
        return np.array(self.pose, dtype=np.float64)

    @property
    def camera_T_world(self) -> FloatArray:
        """The inverse pose world → camera, ndarray of shape (4, 4)."""
        t = self.world_T_camera
        inv = np.eye(4)
        inv[:3, :3] = t[:3, :3].T
        inv[:3, 3] = -t[:3, :3].T @ t[:3, 3]
        return inv

    @property
    def position_m(self) -> FloatArray:
        """The optical centre in the world frame, ndarray of shape (3,), m."""
        return np.array(self.pose, dtype=np.float64)[:3, 3]

    @property
    def camera_matrix(self) -> FloatArray:
        """The intrinsic matrix K, ndarray of shape (3, 3), px."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> FloatArray:
        """The distortion coefficients as OpenCV takes them, ndarray of shape (n,)."""
        return np.array(self.coefficients, dtype=np.float64)

    def opencv_extrinsics(self) -> tuple[FloatArray, FloatArray]:
        """Rotation vector and translation of ``camera_T_world``, as ``cv2.projectPoints`` wants.

        Returns
        -------
        rvec : ndarray of shape (3,)
            Rodrigues vector, rad.
        tvec : ndarray of shape (3,)
            Translation, m.
        """
        t = self.camera_T_world
        rvec, _ = cv2.Rodrigues(t[:3, :3])
        return np.asarray(rvec, dtype=np.float64).reshape(3), t[:3, 3].copy()
