"""Many drones, judged against the simulator's truth: identity swaps, separation, formation error.

Every function takes arrays of a :class:`~navlab.runtime.flight.FlightLog` (F frames,
N drones) and knows nothing of how they were flown.

- An **identity swap** is counted against the truth: each observation a track was given
  came from the true drone nearest it; a swap is a track whose observations start
  coming from another true drone than before (the first source of track ``i`` is
  drone ``i``, its own).
- The paper's "nearest previous position" is replayed on the same recorded
  observations (:func:`replay_nearest`) and judged the same way, so the two methods
  are compared on identical frames.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.estimate import NearestIdentifier

__all__ = [
    "collisions",
    "formation_rms",
    "id_swaps",
    "min_separation",
    "replay_nearest",
]

FloatArray = NDArray[np.float64]


def id_swaps(truth_m: ArrayLike, assigned_m: ArrayLike) -> NDArray[np.int64]:
    """Identity swaps per track, shape (N,).

    Parameters
    ----------
    truth_m : array_like of shape (F, N, 3)
        True marker positions, m.
    assigned_m : array_like of shape (F, N, 3)
        The observation each track was given per frame (NaN: none), m.
    """
    truth = np.asarray(truth_m, dtype=np.float64)
    obs = np.asarray(assigned_m, dtype=np.float64)
    f, n, _ = truth.shape
    swaps = np.zeros(n, dtype=np.int64)
    if f == 0:
        return swaps
    for i in range(n):
        seen = np.isfinite(obs[:, i, 0])
        d2 = ((obs[seen, i, None, :] - truth[seen]) ** 2).sum(axis=2)  # (F_seen, N)
        src = np.argmin(d2, axis=1)
        prev = np.concatenate(([i], src[:-1]))
        swaps[i] = int(np.count_nonzero(src != prev))
    return swaps


def replay_nearest(
    starts_m: ArrayLike, observations: Sequence[ArrayLike]
) -> tuple[FloatArray, float]:
    """The paper's identification replayed on recorded observations.

    Parameters
    ----------
    starts_m : array_like of shape (N, 3)
        The configured start positions, m.
    observations : sequence of array_like, each of shape (M, 3)
        Every marker located per frame, m.

    Returns
    -------
    assigned : ndarray of shape (F, N, 3)
        The observation each drone was given (NaN: none), m.
    per_frame_s : float
        Median wall-clock time of one frame's identification, s.
    """
    ident = NearestIdentifier(starts_m)
    n = ident.n
    out = np.full((len(observations), n, 3), np.nan)
    times = []
    for k, frame in enumerate(observations):
        obs = np.asarray(frame, dtype=np.float64).reshape(-1, 3)
        t0 = time.perf_counter()
        a = ident.assign(obs)
        times.append(time.perf_counter() - t0)
        for i, j in enumerate(a.observation_for_drone):
            if j is not None:
                out[k, i] = obs[j]
    return out, float(np.median(times)) if times else 0.0


def formation_rms(position_m: ArrayLike, setpoint_m: ArrayLike, window: ArrayLike) -> float | None:
    """RMS distance of every drone from its setpoint over the frames of ``window``, m.

    ``position_m`` and ``setpoint_m`` have shape (F, N, 3), ``window`` (F,) bool; pairs
    without a setpoint (NaN) are left out. None when nothing is left.
    """
    mask = np.asarray(window, dtype=bool)
    pos = np.asarray(position_m, dtype=np.float64)[mask]
    sp = np.asarray(setpoint_m, dtype=np.float64)[mask]
    d = np.linalg.norm(pos - sp, axis=2)
    d = d[np.isfinite(d)]
    return float(np.sqrt(np.mean(d * d))) if d.size else None


def _pair_distances(truth: FloatArray) -> list[FloatArray]:
    """Distances from each drone to every later one per frame: shapes (F, N-1-i)."""
    n = truth.shape[1]
    return [
        np.linalg.norm(truth[:, i + 1 :, :] - truth[:, i : i + 1, :], axis=2) for i in range(n - 1)
    ]


def min_separation(truth_m: ArrayLike) -> float | None:
    """Smallest true distance between two drones over the flight, m (None for one drone)."""
    truth = np.asarray(truth_m, dtype=np.float64)
    if truth.shape[1] < 2 or truth.shape[0] == 0:
        return None
    return float(min(d.min() for d in _pair_distances(truth)))


def collisions(truth_m: ArrayLike, radius_m: float) -> int:
    """Times two drones came into contact (centres closer than twice ``radius_m``)."""
    truth = np.asarray(truth_m, dtype=np.float64)
    if truth.shape[1] < 2 or truth.shape[0] == 0:
        return 0
    count = 0
    for d in _pair_distances(truth):
        touching = d < 2.0 * radius_m
        before = np.vstack([np.zeros((1, touching.shape[1]), dtype=bool), touching[:-1]])
        count += int((touching & ~before).sum())
    return count
