"""Circle pose from its image: the marker's 3D position and normal from the outer ellipse.

A circle of known radius R seen by a calibrated camera projects to an ellipse. In
normalised (undistorted) camera coordinates the ellipse is a conic ``xᵀ Q x = 0``
with ``x = (x, y, 1)``; the cone through the camera centre and that conic is cut by
exactly two planes in a circle of radius R (the classic two-fold ambiguity). Both
solutions come from the eigen-decomposition of Q (Krajník et al. 2014, §4.3):

    sort eigenvalues L0 ≥ L1 > 0 > L2, eigenvectors e0, e2;
    c0 = √((L0 − L1)/(L0 − L2)),  c1 = √((L1 − L2)/(L0 − L2)),  k = R/√(−L0·L2);
    n = s0·c0·e0 + s1·c1·e2,      t = s2·k·(s0·L2·c0·e0 + s1·L0·c1·e2),

keeping the sign choices with the centre in front of the camera (t_z > 0) and the
normal facing it. Which of the two is the marker is decided by the inner disc: its
centroid lies nearer the true centre's projection, so the solution whose re-projected
centre is nearer the inner centroid wins (whycon-ros ``ambiguityPlain``).

The ellipse's *points*, not the image, are undistorted: sample the detected outer
ellipse, undistort the samples, fit the conic to them in normalised coordinates.

References
----------
.. [1] T. Krajník et al., "A practical multirobot localization system", J. Intell.
   Robot. Syst. 76 (2014) 539–562.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.vision import _geometry_kernels as _kg

__all__ = [
    "CirclePose",
    "circle_poses_from_conic",
    "conic_from_ellipse",
    "ellipse_points",
    "fit_conic",
]

FloatArray = NDArray[np.float64]


def ellipse_points(center: ArrayLike, axes: ArrayLike, angle_rad: float, n: int = 32) -> FloatArray:
    """Points on an ellipse.

    Parameters
    ----------
    center : array_like of shape (2,)
        Centre (u, v), any planar units (pixels for a detection).
    axes : array_like of shape (2,)
        Semi-axes (a, b), same units.
    angle_rad : float
        Direction of the ``a`` axis from +u, rad.
    n : int
        Number of points, evenly spaced in the ellipse parameter.

    Returns
    -------
    ndarray of shape (n, 2)
    """
    c = np.asarray(center, dtype=np.float64).reshape(2)
    a, b = np.asarray(axes, dtype=np.float64).reshape(2)
    if n < 5:
        raise ValueError(f"n must be at least 5 to define a conic, got {n}")
    s = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    ca, sa = math.cos(angle_rad), math.sin(angle_rad)
    x = a * np.cos(s)
    y = b * np.sin(s)
    return np.column_stack((c[0] + ca * x - sa * y, c[1] + sa * x + ca * y))


def conic_from_ellipse(center: ArrayLike, axes: ArrayLike, angle_rad: float) -> FloatArray:
    """The symmetric 3×3 conic matrix of an ellipse (``pᵀ Q p = 0`` for p = (u, v, 1)).

    Normalised so that ``Q[2, 2]`` is ``-1`` at the centre's value, i.e.
    ``(p − c)ᵀ M (p − c) = 1`` with ``M = R diag(1/a², 1/b²) Rᵀ``.

    Returns
    -------
    ndarray of shape (3, 3)
    """
    cx, cy = np.asarray(center, dtype=np.float64).reshape(2)
    a, b = np.asarray(axes, dtype=np.float64).reshape(2)
    if a <= 0.0 or b <= 0.0:
        raise ValueError(f"axes must be positive, got {(a, b)}")
    r = np.array(
        [[math.cos(angle_rad), -math.sin(angle_rad)], [math.sin(angle_rad), math.cos(angle_rad)]]
    )
    m = r @ np.diag((1.0 / a**2, 1.0 / b**2)) @ r.T
    c = np.array([cx, cy])
    q = np.zeros((3, 3))
    q[:2, :2] = m
    q[:2, 2] = q[2, :2] = -m @ c
    q[2, 2] = float(c @ m @ c) - 1.0
    return q


def fit_conic(points: ArrayLike) -> FloatArray:
    """Least-squares conic through planar points (direct algebraic fit, normalised data).

    Parameters
    ----------
    points : array_like of shape (N, 2), N ≥ 5
        Points on (or near) the conic.

    Returns
    -------
    ndarray of shape (3, 3)
        Symmetric conic matrix scaled to unit Frobenius norm, sign chosen so that an
        ellipse's interior is negative (``Q[2,2]``-side of the centre).
    """
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) < 5:
        raise ValueError(f"points must have at least 5 rows, got {len(p)}")
    out: FloatArray = _kg.fit_conic(p)
    return out


@dataclass(frozen=True, slots=True)
class CirclePose:
    """One of the two poses of a circle that explain an ellipse.

    Attributes
    ----------
    position_m : ndarray of shape (3,)
        Centre of the circle in the camera frame (OpenCV: x right, y down, z forward), m.
    normal : ndarray of shape (3,)
        Unit normal of the circle's plane, pointing towards the camera (n · t < 0).
    """

    position_m: FloatArray
    normal: FloatArray


def circle_poses_from_conic(
    q_normalised: ArrayLike, radius_m: float
) -> tuple[CirclePose, CirclePose]:
    """Both poses of a circle of ``radius_m`` whose image is the conic ``q_normalised``.

    Parameters
    ----------
    q_normalised : array_like of shape (3, 3)
        The ellipse as a conic in normalised camera coordinates (any scale and sign).
    radius_m : float
        Radius of the circle, m.

    Returns
    -------
    tuple of two CirclePose
        The two admissible solutions (centre in front of the camera, normal facing it),
        the one with the normal closer to the optical axis first.

    Raises
    ------
    ValueError
        If the conic is not an ellipse seen from in front (wrong eigenvalue signs).
    """
    q = np.ascontiguousarray(q_normalised, dtype=np.float64).reshape(3, 3)
    status, t, n, _ = _kg.circle_poses(q, float(radius_m))
    if status == _kg.NOT_ELLIPSE:
        raise ValueError("conic is not a real ellipse in front of the camera (not an ellipse)")
    if status != _kg.OK:
        raise ValueError("conic is not a real ellipse in front of the camera (eigenvalue signs)")
    return CirclePose(t[0].copy(), n[0].copy()), CirclePose(t[1].copy(), n[1].copy())
