"""Numba kernels of the camera models (private; see ``camera.py``).

Distortion, its Newton inversion, and world-point projection for the pinhole
(plumb_bob / rational_polynomial) and fisheye (equidistant) models. Callers check
shapes, dtypes and ranges; the kernels trust their inputs.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

MODEL_RATIONAL = 0  # plumb_bob and rational_polynomial (plumb_bob has k4 = k5 = k6 = 0)
MODEL_EQUIDISTANT = 1


@njit(cache=True)
def distort_one(x, y, code, k):
    """Distorted normalised coordinates of one undistorted point (OpenCV equations)."""
    if code == MODEL_EQUIDISTANT:
        r = math.sqrt(x * x + y * y)
        theta = math.atan(r)
        t2 = theta * theta
        t4 = t2 * t2
        theta_d = theta * (1.0 + k[0] * t2 + k[1] * t4 + k[2] * t4 * t2 + k[3] * t4 * t4)
        c = theta_d / r if r > 1e-8 else 1.0
        return x * c, y * c
    r2 = x * x + y * y
    r4 = r2 * r2
    r6 = r4 * r2
    cdist = 1.0 + k[0] * r2 + k[1] * r4 + k[4] * r6
    icdist = 1.0 / (1.0 + k[5] * r2 + k[6] * r4 + k[7] * r6)
    a1 = 2.0 * x * y
    xd = x * cdist * icdist + k[2] * a1 + k[3] * (r2 + 2.0 * x * x)
    yd = y * cdist * icdist + k[2] * (r2 + 2.0 * y * y) + k[3] * a1
    return xd, yd


@njit(cache=True)
def distort_normalized(xy, fx, fy, cx, cy, code, k, out):
    """Pixel coordinates of undistorted normalised points ``xy`` (N, 2) into ``out`` (N, 2)."""
    for i in range(xy.shape[0]):
        xd, yd = distort_one(xy[i, 0], xy[i, 1], code, k)
        out[i, 0] = fx * xd + cx
        out[i, 1] = fy * yd + cy


@njit(cache=True)
def undistort_newton(targets, guess, code, k, out):
    """Refine undistorted normalised points so that distort(out) = targets (both (N, 2)).

    Damped Newton iterations with a central-difference Jacobian, from ``guess`` or from
    the target itself, whichever has the smaller residual.
    """
    h = 1e-7
    for i in range(targets.shape[0]):
        tx, ty = targets[i, 0], targets[i, 1]
        x, y = guess[i, 0], guess[i, 1]
        xd, yd = distort_one(x, y, code, k)
        res = math.hypot(xd - tx, yd - ty)
        if not res < math.inf:
            res = math.inf
        xd0, yd0 = distort_one(tx, ty, code, k)
        res0 = math.hypot(xd0 - tx, yd0 - ty)
        if res0 < res:
            x, y, res = tx, ty, res0
        for _ in range(50):
            if res < 1e-15:
                break
            ax, ay = distort_one(x + h, y, code, k)
            bx, by = distort_one(x - h, y, code, k)
            cx_, cy_ = distort_one(x, y + h, code, k)
            dx_, dy_ = distort_one(x, y - h, code, k)
            j11 = (ax - bx) / (2.0 * h)
            j21 = (ay - by) / (2.0 * h)
            j12 = (cx_ - dx_) / (2.0 * h)
            j22 = (cy_ - dy_) / (2.0 * h)
            det = j11 * j22 - j12 * j21
            if det == 0.0:
                break
            fx_, fy_ = distort_one(x, y, code, k)
            ex = fx_ - tx
            ey = fy_ - ty
            sx = (j22 * ex - j12 * ey) / det
            sy = (-j21 * ex + j11 * ey) / det
            step = 1.0
            improved = False
            for _ in range(30):
                nx_ = x - step * sx
                ny_ = y - step * sy
                gx, gy = distort_one(nx_, ny_, code, k)
                r_new = math.hypot(gx - tx, gy - ty)
                if r_new < res:
                    x, y, res = nx_, ny_, r_new
                    improved = True
                    break
                step *= 0.5
            if not improved:
                break
        out[i, 0] = x
        out[i, 1] = y


@njit(cache=True)
def project_world(pts, rot, trans, fx, fy, cx, cy, code, k, out):
    """Project world points (N, 3) with camera_T_world = (rot, trans); NaN behind the camera."""
    for i in range(pts.shape[0]):
        px, py, pz = pts[i, 0], pts[i, 1], pts[i, 2]
        xc = rot[0, 0] * px + rot[0, 1] * py + rot[0, 2] * pz + trans[0]
        yc = rot[1, 0] * px + rot[1, 1] * py + rot[1, 2] * pz + trans[1]
        zc = rot[2, 0] * px + rot[2, 1] * py + rot[2, 2] * pz + trans[2]
        if zc <= 0.0:
            out[i, 0] = np.nan
            out[i, 1] = np.nan
            continue
        xd, yd = distort_one(xc / zc, yc / zc, code, k)
        out[i, 0] = fx * xd + cx
        out[i, 1] = fy * yd + cy
