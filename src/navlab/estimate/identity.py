"""Which observed marker is which drone: gated optimal assignment with WhyCode ids.

Plain WhyCon markers all look alike, so each frame's observations are matched to the
drones' predicted positions by a minimum-cost assignment (Hungarian / Jonker-Volgenant,
``scipy.optimize.linear_sum_assignment``). A pair is allowed only inside the drone's
gate; a WhyCode id, when both the drone and the observation carry one, must match.
Among allowed assignments the solver maximises, in this order,

1. the number of matched drones,
2. the number of id-confirmed pairs,
3. the likelihood: the sum of ``d² / g²`` (distance over the drone's gate) is minimal.

The first predictions are the configured start positions; after that the caller
passes each drone's predicted position (e.g. from
:meth:`~navlab.estimate.kalman.DroneEstimator.predicted`). The identifier keeps no
per-frame state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

__all__ = ["Assignment", "Identifier"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Assignment:
    """Result of one frame's identification.

    Attributes
    ----------
    drone_for_observation : tuple of (int or None), length M
        Per observation: index of the drone it belongs to, or None (clutter, or a
        drone that is not configured).
    observation_for_drone : tuple of (int or None), length N
        Per drone: index of its observation, or None (not seen this frame).
    """

    drone_for_observation: tuple[int | None, ...]
    observation_for_drone: tuple[int | None, ...]


def _id_array(name: str, ids: Sequence[int | None], length: int, *, none: int) -> NDArray[np.int64]:
    """``ids`` (non-negative ints or None) as an int array with ``none`` for None."""
    out: list[int] = []
    items: Sequence[object] = ids  # callers may pass numpy ints, or anything at all
    for value in items:
        if value is None:
            out.append(none)
        elif isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 0:
            out.append(int(value))
        else:
            raise ValueError(f"{name} must hold non-negative ints or None, got {value!r}")
    if len(out) != length:
        raise ValueError(f"{name} must have length {length}, got {len(out)}")
    return np.array(out, dtype=np.int64)


def _points(name: str, value: ArrayLike, rows: int | None) -> FloatArray:
    """``value`` as a finite float array of shape (rows, 3) (any rows if None)."""
    out = np.asarray(value, dtype=np.float64)
    if out.ndim == 1 and out.size == 0:
        out = out.reshape(0, 3)
    if out.ndim != 2 or out.shape[1] != 3 or (rows is not None and out.shape[0] != rows):
        want = f"({rows}, 3)" if rows is not None else "(M, 3)"
        raise ValueError(f"{name} must have shape {want}, got {out.shape}")
    if not np.isfinite(out).all():
        raise ValueError(f"{name} must be finite")
    return out


class Identifier:
    """Matches observed marker positions to drones, one frame at a time.

    Parameters
    ----------
    n_drones : int
        Number of drones N (≥ 1).
    gate_m : float
        Largest distance between a drone's prediction and its observation, m (0.3:
        a Pluto flies ≲ 1 m/s in the arena, ≲ 1 cm per frame at 120 Hz, so the gate
        covers a prediction that coasted through a few hundred ms of occlusion while
        staying below typical formation spacing).
    gate_sigmas : float
        With ``sigma_m`` given to :meth:`assign`, drone i's gate widens to
        ``sqrt(gate_m² + (gate_sigmas·σ_i)²)`` (3.0), so a drone whose estimate
        coasted is re-acquired.
    marker_ids : sequence of (int or None), length N, or None
        WhyCode id of each drone's marker; None (or None entries) for plain WhyCon
        markers. Ids must be unique non-negative ints.

    Raises
    ------
    ValueError
        A parameter is out of range; the message names it.

    Examples
    --------
    >>> ident = Identifier(2)
    >>> a = ident.assign([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]], [[1.02, 0.0, 1.0]])
    >>> a.observation_for_drone, a.drone_for_observation
    ((None, 0), (1,))
    """

    def __init__(
        self,
        n_drones: int,
        *,
        gate_m: float = 0.3,
        gate_sigmas: float = 3.0,
        marker_ids: Sequence[int | None] | None = None,
    ) -> None:
        if isinstance(n_drones, bool) or not isinstance(n_drones, (int, np.integer)):
            raise ValueError(f"n_drones must be an int, got {n_drones!r}")
        if n_drones < 1:
            raise ValueError(f"n_drones must be >= 1, got {n_drones}")
        if not (math.isfinite(gate_m) and gate_m > 0.0):
            raise ValueError(f"gate_m must be a finite positive distance, got {gate_m}")
        if not (math.isfinite(gate_sigmas) and gate_sigmas >= 0.0):
            raise ValueError(f"gate_sigmas must be finite and >= 0, got {gate_sigmas}")
        n = int(n_drones)
        drone_ids = _id_array(
            "marker_ids", (None,) * n if marker_ids is None else marker_ids, n, none=-1
        )
        known = drone_ids[drone_ids >= 0].tolist()
        if len(set(known)) != len(known):
            raise ValueError(f"marker_ids must be unique, got {list(marker_ids or ())}")
        self.n_drones = n
        self.gate_m = float(gate_m)
        self.gate_sigmas = float(gate_sigmas)
        self.marker_ids: tuple[int | None, ...] = tuple(
            None if v < 0 else v for v in drone_ids.tolist()
        )
        self._drone_ids = drone_ids
        self._no_id = drone_ids < 0
        self._has_ids = bool(known)
        self._gate2 = np.full(n, self.gate_m * self.gate_m)

    def assign(
        self,
        predicted_m: ArrayLike,
        observed_m: ArrayLike,
        *,
        observed_ids: Sequence[int | None] | None = None,
        sigma_m: ArrayLike | None = None,
    ) -> Assignment:
        """Assign this frame's observations to the drones.

        Parameters
        ----------
        predicted_m : array_like of shape (N, 3)
            Each drone's predicted marker position (world frame) at the frame's
            time, m; the configured start positions for the first frame.
        observed_m : array_like of shape (M, 3)
            Observed marker positions, m; M may be 0.
        observed_ids : sequence of (int or None), length M, or None
            Decoded WhyCode id per observation (None where not decoded).
        sigma_m : array_like of shape (N,) or None
            1σ position uncertainty of each prediction, m (e.g. the largest of
            ``DroneState.position_sigma_m``); widens the gates.

        Returns
        -------
        Assignment
            Drone per observation (length M) and observation per drone (length N).

        Raises
        ------
        ValueError
            An argument of the wrong shape, non-finite, or a negative sigma.

        Notes
        -----
        An observation whose id belongs to a configured drone may only go to that
        drone; one with an id no drone carries may only go to a drone without an id.
        """
        n = self.n_drones
        pred = _points("predicted_m", predicted_m, n)
        obs = _points("observed_m", observed_m, None)
        m = obs.shape[0]
        if m == 0:
            return Assignment((), (None,) * n)
        gate2 = self._gate2
        if sigma_m is not None:
            sig = np.asarray(sigma_m, dtype=np.float64)
            if sig.shape != (n,):
                raise ValueError(f"sigma_m must have shape ({n},), got {sig.shape}")
            values = sig.tolist()
            if not (math.isfinite(sum(values)) and min(values) >= 0.0):
                raise ValueError(f"sigma_m must be finite and >= 0, got {values}")
            gate2 = gate2 + (self.gate_sigmas * sig) ** 2
        diff = pred[:, None, :] - obs[None, :, :]
        cost = (diff * diff).sum(axis=2)
        cost /= gate2[:, None]
        return self.assign_costs(cost, allowed=cost <= 1.0, observed_ids=observed_ids)

    def assign_costs(
        self,
        cost: ArrayLike,
        *,
        allowed: ArrayLike | None = None,
        observed_ids: Sequence[int | None] | None = None,
    ) -> Assignment:
        """Assign from precomputed costs.

        Parameters
        ----------
        cost : array_like of shape (N, M)
            Per drone and observation a cost (e.g. a squared normalised distance, or a
            negative log-likelihood); the sum over the chosen pairs is minimised.
        allowed : array_like of bool, shape (N, M), or None
            Pairs inside the drones' gates (default: ``cost <= 1``).
        observed_ids : sequence of (int or None), length M, or None
            Decoded WhyCode id per observation.

        Returns
        -------
        Assignment
        """
        n = self.n_drones
        c = np.asarray(cost, dtype=np.float64)
        if c.ndim != 2 or c.shape[0] != n:
            raise ValueError(f"cost must have shape ({n}, M), got {c.shape}")
        m = c.shape[1]
        if m == 0:
            return Assignment((), (None,) * n)
        if allowed is None:
            ok = c <= 1.0
        else:
            ok = np.asarray(allowed, dtype=bool)
            if ok.shape != c.shape:
                raise ValueError(f"allowed must have shape {c.shape}, got {ok.shape}")
            ok = ok & np.isfinite(c)
        # Lexicographic costs (see the module notes): allowed costs shifted to [0, span)
        # sum to < N·span, an id bonus outweighs any sum of them, a forbidden pair
        # outweighs both.
        values = c[ok]
        lo = float(values.min()) if values.size else 0.0
        span = float(values.max()) - lo + 1.0 if values.size else 1.0
        id_bonus = span * (n + 1)
        forbidden = float(n + 1) * (id_bonus + span)
        work = np.where(ok, c - lo, forbidden)
        if observed_ids is not None:
            oid = _id_array("observed_ids", observed_ids, m, none=-2)
            if self._has_ids:
                # match[i, j]: drone i carries observation j's id (None is -1 for drones,
                # -2 for observations, so None never matches). An observation with an id
                # goes only to the drone carrying it; with an id no drone carries, only
                # to a drone without an id.
                match = self._drone_ids[:, None] == oid[None, :]
                unowned = ~match.any(axis=0)
                keep = match | (oid < 0)[None, :]
                keep |= self._no_id[:, None] & unowned[None, :]
                ok &= keep
                work[~ok] = forbidden
                work[match & ok] -= id_bonus
        rows, cols = linear_sum_assignment(work)
        allowed_pairs = ok
        drone_for_obs: list[int | None] = [None] * m
        obs_for_drone: list[int | None] = [None] * n
        for i, j, fine in zip(
            rows.tolist(), cols.tolist(), allowed_pairs[rows, cols].tolist(), strict=True
        ):
            if fine:
                drone_for_obs[j] = i
                obs_for_drone[i] = j
        return Assignment(tuple(drone_for_obs), tuple(obs_for_drone))
