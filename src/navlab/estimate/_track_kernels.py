"""Compiled inner loops of identity tracking (numba): predictions and gates of N×M pairs.

Plain loops over 3×3 matrices (adjugate inverses, determinants), so ten drones and ten
markers cost a few microseconds instead of hundreds of NumPy calls.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["gate_pairs", "predict_positions"]

FloatArray = NDArray[np.float64]


@njit(cache=True)
def predict_positions(
    xs: FloatArray, ps: FloatArray, dts: FloatArray, qdiag: FloatArray
) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled
    """Constant-velocity prediction of the position block of N filters.

    Parameters
    ----------
    xs : (N, 7) states [p, v, bias]; ps : (N, 7, 7) covariances; dts : (N,) horizons, s
    (≤ 0: no prediction); qdiag : (N, 3) white-acceleration spectral densities per axis.

    Returns
    -------
    positions (N, 3) and their covariances (N, 3, 3).
    """
    n = xs.shape[0]
    pos = np.empty((n, 3))
    cov = np.empty((n, 3, 3))
    for k in range(n):
        dt = max(dts[k], 0.0)
        for a in range(3):
            pos[k, a] = xs[k, a] + dt * xs[k, a + 3]
            for b in range(3):
                c = ps[k, a, b] + dt * (ps[k, a, b + 3] + ps[k, a + 3, b])
                c += dt * dt * ps[k, a + 3, b + 3]
                if a == b:
                    c += dt * dt * dt / 3.0 * qdiag[k, a]
                cov[k, a, b] = c
    return pos, cov


@njit(cache=True)
def gate_pairs(
    pos: FloatArray,
    cov: FloatArray,
    since: FloatArray,
    alt_z: FloatArray,
    alt_var: FloatArray,
    obs: FloatArray,
    obs_cov: FloatArray,
    floor2: float,
    chi3: float,
    chi4: float,
    reach_speed: float,
    max2: float,
) -> tuple[NDArray[np.bool_], FloatArray]:  # pragma: no cover - compiled
    """Which of the N×M pairs are inside the gates, and their log-likelihoods.

    ``alt_z[i]`` NaN: no altitude cue for track i. See :mod:`navlab.estimate.tracks`.
    """
    n = pos.shape[0]
    m = obs.shape[0]
    inside = np.zeros((n, m), dtype=np.bool_)
    loglik = np.full((n, m), -np.inf)
    for i in range(n):
        reach = reach_speed * since[i]
        for j in range(m):
            v0 = obs[j, 0] - pos[i, 0]
            v1 = obs[j, 1] - pos[i, 1]
            v2 = obs[j, 2] - pos[i, 2]
            dist2 = v0 * v0 + v1 * v1 + v2 * v2
            if dist2 > max2:
                continue
            a = cov[i, 0, 0] + obs_cov[j, 0, 0] + floor2
            b = cov[i, 0, 1] + obs_cov[j, 0, 1]
            c = cov[i, 0, 2] + obs_cov[j, 0, 2]
            e = cov[i, 1, 1] + obs_cov[j, 1, 1] + floor2
            f = cov[i, 1, 2] + obs_cov[j, 1, 2]
            h = cov[i, 2, 2] + obs_cov[j, 2, 2] + floor2
            # symmetric S = [[a b c] [b e f] [c f h]]: adjugate and determinant
            A = e * h - f * f
            B = c * f - b * h
            C = b * f - c * e
            det = a * A + b * B + c * C
            if det <= 0.0:
                continue
            E = a * h - c * c
            F = b * c - a * f
            H = a * e - b * b
            d2 = (
                v0 * (A * v0 + B * v1 + C * v2)
                + v1 * (B * v0 + E * v1 + F * v2)
                + v2 * (C * v0 + F * v1 + H * v2)
            ) / det
            logdet = math.log(det)
            gate = chi3
            if not math.isnan(alt_z[i]):
                dz = obs[j, 2] - alt_z[i]
                var = alt_var[i] + obs_cov[j, 2, 2] + floor2
                d2 += dz * dz / var
                logdet += math.log(var)
                gate = chi4
            inside[i, j] = d2 <= gate or dist2 <= reach * reach
            loglik[i, j] = -0.5 * (d2 + logdet)
    return inside, loglik
