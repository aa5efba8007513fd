"""Numba kernels behind :mod:`navlab.vision.geometry` (the per-marker hot path).

Same mathematics as the documented functions there; kept free of Python objects so a
marker's conic fit and both circle poses cost microseconds instead of a few hundred
numpy calls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Status codes of :func:`circle_poses`.
OK, NOT_ELLIPSE, BAD_EIGENVALUES = 0, 1, 2


@njit(cache=True)
def fit_conic(p: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Normalised direct algebraic conic fit of points (N, 2); see geometry.fit_conic."""
    n = p.shape[0]
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += p[i, 0]
        my += p[i, 1]
    mx /= n
    my /= n
    spread = 0.0
    for i in range(n):
        spread += math.sqrt((p[i, 0] - mx) ** 2 + (p[i, 1] - my) ** 2)
    spread /= n
    scale = math.sqrt(2.0) / max(spread, 1e-300)
    design = np.empty((n, 6))
    for i in range(n):
        x = (p[i, 0] - mx) * scale
        y = (p[i, 1] - my) * scale
        design[i, 0] = x * x
        design[i, 1] = x * y
        design[i, 2] = y * y
        design[i, 3] = x
        design[i, 4] = y
        design[i, 5] = 1.0
    _, _, vt = np.linalg.svd(design, full_matrices=False)
    a, b, c, d, e, f = vt[5, 0], vt[5, 1], vt[5, 2], vt[5, 3], vt[5, 4], vt[5, 5]
    qn = np.array([[a, b / 2, d / 2], [b / 2, c, e / 2], [d / 2, e / 2, f]])
    t = np.array([[scale, 0.0, -scale * mx], [0.0, scale, -scale * my], [0.0, 0.0, 1.0]])
    q = t.T @ qn @ t
    q = 0.5 * (q + q.T)
    q /= math.sqrt(np.sum(q * q))
    det = q[0, 0] * q[1, 1] - q[0, 1] * q[1, 0]
    if abs(det) > 1e-300:
        cx = (-q[0, 2] * q[1, 1] + q[1, 2] * q[0, 1]) / det
        cy = (-q[1, 2] * q[0, 0] + q[0, 2] * q[1, 0]) / det
    else:
        cx, cy = mx, my
    value = (
        q[0, 0] * cx * cx
        + 2.0 * q[0, 1] * cx * cy
        + q[1, 1] * cy * cy
        + 2.0 * q[0, 2] * cx
        + 2.0 * q[1, 2] * cy
        + q[2, 2]
    )
    out: np.ndarray = -q if value > 0.0 else q
    return out


@njit(cache=True)
def circle_poses(
    q_in: np.ndarray, radius: float
) -> tuple[int, np.ndarray, np.ndarray, int]:  # pragma: no cover
    """Both circle poses of a conic; see geometry.circle_poses_from_conic.

    Returns (status, t (2, 3), n (2, 3), count) with the closer-to-axis normal first;
    ``count`` is 1 when both solutions coincide (fronto-parallel).
    """
    q = 0.5 * (q_in + q_in.T)
    t_out = np.zeros((2, 3))
    n_out = np.zeros((2, 3))
    if q[0, 0] * q[1, 1] - q[0, 1] * q[1, 0] <= 0.0:
        return NOT_ELLIPSE, t_out, n_out, 0
    w, v = np.linalg.eigh(q)
    positive = 0
    for k in range(3):
        if w[k] > 0.0:
            positive += 1
    if positive == 1:
        w = -w
    order = np.argsort(-w)
    l0, l1, l2 = w[order[0]], w[order[1]], w[order[2]]
    if not (l0 >= l1 > 0.0 > l2):
        return BAD_EIGENVALUES, t_out, n_out, 0
    e0 = v[:, order[0]].copy()
    e2 = v[:, order[2]].copy()
    c0 = math.sqrt(max((l0 - l1) / (l0 - l2), 0.0))
    c1 = math.sqrt(max((l1 - l2) / (l0 - l2), 0.0))
    kk = radius / math.sqrt(-l0 * l2)
    count = 0
    for s0 in (1.0, -1.0):
        for s1 in (1.0, -1.0):
            n = s0 * c0 * e0 + s1 * c1 * e2
            t = kk * (s0 * l2 * c0 * e0 + s1 * l0 * c1 * e2)
            if t[2] < 0.0:
                t = -t
            if n[0] * t[0] + n[1] * t[1] + n[2] * t[2] > 0.0:
                n = -n
            n = n / math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
            tol = 1e-12 * max(1.0, math.sqrt(t[0] ** 2 + t[1] ** 2 + t[2] ** 2))
            duplicate = False
            for j in range(count):
                diff = 0.0
                for c in range(3):
                    diff = max(diff, abs(t[c] - t_out[j, c]))
                if diff <= tol:
                    duplicate = True
            if duplicate or count == 2:
                continue
            t_out[count] = t
            n_out[count] = n
            count += 1
    if count == 1:
        t_out[1] = t_out[0]
        n_out[1] = n_out[0]
    if abs(n_out[1, 2]) > abs(n_out[0, 2]):
        t0 = t_out[0].copy()
        n0 = n_out[0].copy()
        t_out[0] = t_out[1]
        n_out[0] = n_out[1]
        t_out[1] = t0
        n_out[1] = n0
    return OK, t_out, n_out, count
