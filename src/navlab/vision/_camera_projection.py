"""Projection through a camera's lens model, both ways.

:func:`project_points` (world points → distorted pixels), :func:`distort_points` and
:func:`undistort_points` (normalised ↔ pixel coordinates), :func:`pixel_rays` (the ray of
every pixel centre) and :func:`valid_radius` (where the distortion stops being monotonic),
all on the numba kernels of :mod:`navlab.vision._camera_kernels`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.vision import _camera_kernels as _k
from navlab.vision._camera_distortion import DistortionModel

if TYPE_CHECKING:
    from navlab.vision.camera import CameraModel

__all__ = ["distort_points", "pixel_rays", "project_points", "undistort_points", "valid_radius"]

FloatArray = NDArray[np.float64]

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
_ROUNDTRIP_TOL_PX = 1e-3


def _model_code(camera: CameraModel) -> tuple[int, FloatArray]:
    k = np.zeros(8)
    k[: len(camera.coefficients)] = camera.coefficients
    code = (
        _k.MODEL_EQUIDISTANT
        if camera.distortion is DistortionModel.EQUIDISTANT
        else _k.MODEL_RATIONAL
    )
    return code, k


def _check_points(points: ArrayLike, cols: int, name: str) -> FloatArray:
    arr = np.ascontiguousarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise ValueError(f"{name} must have shape (N, {cols}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def project_points(camera: CameraModel, points_world: ArrayLike) -> FloatArray:
    """Project world points into the image through the full distortion model.

    Parameters
    ----------
    camera : CameraModel
        The camera.
    points_world : array-like of shape (N, 3)
        Points in the world frame, m.

    Returns
    -------
    ndarray of shape (N, 2)
        Pixel coordinates (u, v), px; NaN for points at or behind the camera plane
        (camera-frame z ≤ 0). In front of the camera the values equal
        ``cv2.projectPoints`` (``cv2.fisheye.projectPoints`` for ``EQUIDISTANT``).

    Raises
    ------
    ValueError
        If ``points_world`` is not a finite (N, 3) array.

    Notes
    -----
    Far outside the field of view a polynomial distortion model can fold back and
    map points into the image; see :func:`valid_radius`.
    """
    pts = _check_points(points_world, 3, "points_world")
    t = camera.camera_T_world
    code, k = _model_code(camera)
    out = np.empty((len(pts), 2))
    _k.project_world(
        pts,
        t[:3, :3].copy(),
        t[:3, 3].copy(),
        camera.fx,
        camera.fy,
        camera.cx,
        camera.cy,
        code,
        k,
        out,
    )
    return out


def distort_points(camera: CameraModel, xy_normalized: ArrayLike) -> FloatArray:
    """Map undistorted normalised coordinates (x/z, y/z) to distorted pixel coordinates.

    Parameters
    ----------
    camera : CameraModel
        The camera.
    xy_normalized : array-like of shape (N, 2)
        Ideal pinhole coordinates on the plane z = 1 of the camera frame (unitless).

    Returns
    -------
    ndarray of shape (N, 2)
        Pixel coordinates (u, v), px.

    Raises
    ------
    ValueError
        If ``xy_normalized`` is not a finite (N, 2) array.
    """
    xy = _check_points(xy_normalized, 2, "xy_normalized")
    code, k = _model_code(camera)
    out = np.empty((len(xy), 2))
    _k.distort_normalized(xy, camera.fx, camera.fy, camera.cx, camera.cy, code, k, out)
    return out


def undistort_points(camera: CameraModel, points_px: ArrayLike) -> FloatArray:
    """Map distorted pixel coordinates to undistorted normalised coordinates (x/z, y/z).

    Runs OpenCV's iterative undistortion (``cv2.undistortPoints`` or
    ``cv2.fisheye.undistortPoints``) to convergence (up to 100 iterations, 1e-12),
    not OpenCV's default of 5 fixed iterations, which leaves errors of tenths of a
    pixel in the corners of a wide-angle image; then polishes each point with damped
    Newton steps on the same distortion equations, because OpenCV's fixed-point
    iteration stalls for strong (e.g. rational) distortion.

    Parameters
    ----------
    camera : CameraModel
        The camera.
    points_px : array-like of shape (N, 2)
        Pixel coordinates (u, v), px.

    Returns
    -------
    ndarray of shape (N, 2)
        Normalised coordinates (unitless).

    Raises
    ------
    ValueError
        If ``points_px`` is not a finite (N, 2) array.
    """
    pts = _check_points(points_px, 2, "points_px")
    if len(pts) == 0:
        return np.empty((0, 2))
    src = pts.reshape(-1, 1, 2)
    if camera.distortion is DistortionModel.EQUIDISTANT:
        dst = cv2.fisheye.undistortPoints(
            src, camera.camera_matrix, camera.dist_coeffs, criteria=_UNDISTORT_CRITERIA
        )
    else:
        dst = cv2.undistortPoints(
            src, camera.camera_matrix, camera.dist_coeffs, criteria=_UNDISTORT_CRITERIA
        )
    guess = np.ascontiguousarray(np.asarray(dst, dtype=np.float64).reshape(-1, 2))
    # OpenCV's fixed-point iteration can stall for strong distortion; a few Newton
    # steps on the same equations make the result exact wherever the model is invertible.
    targets = np.column_stack(
        ((pts[:, 0] - camera.cx) / camera.fx, (pts[:, 1] - camera.cy) / camera.fy)
    )
    code, k = _model_code(camera)
    out = np.empty_like(guess)
    _k.undistort_newton(np.ascontiguousarray(targets), guess, code, k, out)
    return out


def pixel_rays(camera: CameraModel) -> NDArray[np.float32]:
    """Undistorted normalised coordinates of every pixel centre: the ray lookup table.

    Parameters
    ----------
    camera : CameraModel
        The camera.

    Returns
    -------
    ndarray of shape (H, W, 2), float32
        ``rays[v, u] = (x, y)`` such that the camera-frame ray (x, y, 1) projects onto
        the centre of pixel (u, v). Costs about 0.15 s at 640×480 and 1.3 s at
        1920×1080; the renderer computes it once per camera.

    Raises
    ------
    ValueError
        If the distortion model cannot be inverted over the image (it folds back
        inside the field of view): re-projecting the rays misses the pixel centres by
        more than 1e-3 px.
    """
    u, v = np.meshgrid(
        np.arange(camera.width, dtype=np.float64), np.arange(camera.height, dtype=np.float64)
    )
    centres = np.stack((u.ravel(), v.ravel()), axis=1)
    rays = undistort_points(camera, centres)
    back = distort_points(camera, rays)
    err = float(np.max(np.abs(back - centres)))
    if not err <= _ROUNDTRIP_TOL_PX:
        raise ValueError(
            f"coefficients {camera.coefficients} are not invertible over the "
            f"{camera.width}x{camera.height} image (round-trip error {err:.3g} px)"
        )
    return rays.reshape(camera.height, camera.width, 2).astype(np.float32)


def valid_radius(camera: CameraModel) -> float:
    """Largest normalised radius r = √(x² + y²) up to which the radial distortion is monotonic.

    Beyond it a polynomial model folds back and would place points far outside the
    field of view inside the image; the renderer treats such points as not visible.

    Parameters
    ----------
    camera : CameraModel
        The camera.

    Returns
    -------
    float
        The radius (unitless, tan of the off-axis angle), at most tan(89°) ≈ 57.
    """
    code, k = _model_code(camera)
    r = np.tan(np.linspace(0.0, math.radians(89.0), 8901))
    xy = np.stack((r, np.zeros_like(r)), axis=1)
    out = np.empty_like(xy)
    _k.distort_normalized(xy, 1.0, 1.0, 0.0, 0.0, code, k, out)
    rho = out[:, 0]
    falling = np.nonzero(np.diff(rho) <= 0.0)[0]
    return float(r[falling[0]]) if len(falling) else float(r[-1])
