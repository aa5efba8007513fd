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
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) < 5:
        raise ValueError(f"points must have at least 5 rows, got {len(p)}")
    mean = p.mean(axis=0)
    scale = math.sqrt(2.0) / max(float(np.sqrt(((p - mean) ** 2).sum(axis=1)).mean()), 1e-300)
    x = (p[:, 0] - mean[0]) * scale
    y = (p[:, 1] - mean[1]) * scale
    design = np.column_stack((x * x, x * y, y * y, x, y, np.ones_like(x)))
    _, _, vt = np.linalg.svd(design, full_matrices=False)
    a, b, c, d, e, f = vt[-1]
    qn = np.array([[a, b / 2, d / 2], [b / 2, c, e / 2], [d / 2, e / 2, f]])
    t = np.array([[scale, 0.0, -scale * mean[0]], [0.0, scale, -scale * mean[1]], [0.0, 0.0, 1.0]])
    q = t.T @ qn @ t
    q = 0.5 * (q + q.T)
    q /= np.linalg.norm(q)
    centre = (
        np.linalg.solve(q[:2, :2], -q[:2, 2]) if abs(np.linalg.det(q[:2, :2])) > 1e-300 else mean
    )
    value = float(np.array([*centre, 1.0]) @ q @ np.array([*centre, 1.0]))
    out: FloatArray = -q if value > 0.0 else q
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
    q = np.asarray(q_normalised, dtype=np.float64).reshape(3, 3)
    q = 0.5 * (q + q.T)
    if np.linalg.det(q[:2, :2]) <= 0.0:
        raise ValueError("conic is not a real ellipse in front of the camera (not an ellipse)")
    w, v = np.linalg.eigh(q)
    if np.sum(w > 0) == 1:  # make it two positive, one negative
        w = -w
    order = np.argsort(-w)
    w, v = w[order], v[:, order]
    l0, l1, l2 = w
    if not (l0 >= l1 > 0.0 > l2):
        raise ValueError(f"conic is not a real ellipse in front of the camera (eigenvalues {w})")
    e0, e2 = v[:, 0], v[:, 2]
    c0 = math.sqrt(max((l0 - l1) / (l0 - l2), 0.0))
    c1 = math.sqrt(max((l1 - l2) / (l0 - l2), 0.0))
    k = radius_m / math.sqrt(-l0 * l2)
    found: list[CirclePose] = []
    seen: list[FloatArray] = []
    for s0 in (1.0, -1.0):
        for s1 in (1.0, -1.0):
            n = s0 * c0 * e0 + s1 * c1 * e2
            t = k * (s0 * l2 * c0 * e0 + s1 * l0 * c1 * e2)
            if t[2] < 0.0:
                t = -t
            if float(n @ t) > 0.0:
                n = -n
            n = n / np.linalg.norm(n)
            if any(
                np.allclose(t, u, atol=1e-12 * max(1.0, float(np.linalg.norm(t)))) for u in seen
            ):
                continue
            seen.append(t)
            found.append(CirclePose(t, n))
    if len(found) == 1:  # fronto-parallel: both solutions coincide
        found.append(found[0])
    found.sort(key=lambda c: -abs(float(c.normal[2])))
    return found[0], found[1]
