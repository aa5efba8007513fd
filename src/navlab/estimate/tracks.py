r"""Identities of identical markers: tracks predicted, gated and assigned frame by frame.

Plain WhyCon markers all look alike. Each drone owns one *track*: its Kalman filter
(:class:`~navlab.estimate.kalman.DroneEstimator`), confirmed at start-up from the
configured start position. On every frame :class:`TrackAssociator` matches the frame's
observations to the tracks:

1. **Predict.** Each track's filter is predicted to the frame's capture time; its
   position covariance :math:`P` and the observation's own covariance :math:`R` give
   the innovation covariance :math:`S = P + R + \sigma_f^2 I` (:math:`\sigma_f`,
   ``gate_floor_m``, covers the marker-centre errors no filter models: blur,
   perspective).
2. **Gate.** A pair is allowed when the squared Mahalanobis distance
   :math:`d^2 = \nu^\top S^{-1} \nu` is inside the :math:`\chi^2` quantile of
   ``gate_probability`` (3 degrees of freedom; 4 with the altitude cue) and the
   distance is within ``max_gate_m``. The gate is the filter's own: it is tight while a
   track is seen every frame and grows while it coasts, as :math:`P` grows.
3. **Altitude cue.** A drone reports its own barometric altitude. When it is recent,
   the observation's height is compared with it too, as one more independent
   dimension: :math:`(z_\text{obs} - (a - b))^2 / (\sigma_a^2 + \sigma_b^2 + R_{zz})`
   with :math:`b` the filter's altitude bias. Drones crossing at different heights
   are told apart by which one reports which height. (The filter already fused the
   same altitude into :math:`z`; counting it again as independent makes the gate a
   little tighter than the exact joint test.)
4. **Assign.** :class:`~navlab.estimate.identity.Identifier` solves the optimal
   assignment of the pairs inside the gates, minimising the total negative
   log-likelihood :math:`\tfrac12 (d^2 + \ln\det S)` (so a coasting track's wide gate
   does not make it the cheaper owner of a marker); WhyCode ids, where both sides carry
   one, are a hard constraint. Tracks seen within ``lost_after_s``, or not seen yet
   (still at their configured start, where their gate is ``max_gate_m``), are live
   (*confirmed* or *coasting*) and assigned first; *lost* tracks may then take what
   is left, inside their (capped) gate: that is re-acquisition.
5. **Merged markers.** An observation inside the gate of the track it was given to
   and of another live track that got nothing this frame, and at least a tenth as
   likely to come from that one (likelihoods with :math:`\det S`, so a coasting
   track's wide gate does not count as a rival), is *ambiguous*: two drones passing
   close can merge into one blob whose centre lies between them. It is given to
   neither; both coast.

The paper's method, "nearest previous position" (:class:`NearestIdentifier`), is kept
as a baseline: each drone, in order, takes the observation nearest where it was last
seen, with no prediction and no gate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.stats import chi2

from navlab.estimate._track_kernels import gate_pairs
from navlab.estimate.identity import Assignment, Identifier

__all__ = [
    "Association",
    "IdentityMethod",
    "NearestIdentifier",
    "TrackAssociator",
    "TrackPrediction",
    "TrackStatus",
    "TrackerConfig",
]

FloatArray = NDArray[np.float64]

_AMBIGUOUS_LOG_RATIO = math.log(10.0)
"""A rival track at least a tenth as likely to have made an observation makes it ambiguous."""

IdentityMethod = Literal["gated", "nearest"]
"""``gated``: this module's tracks; ``nearest``: the paper's nearest previous position."""


class TrackStatus(StrEnum):
    """Where a track is in its life cycle."""

    CONFIRMED = "confirmed"
    """Seen on this frame."""
    COASTING = "coasting"
    """Not seen on this frame, seen within ``lost_after_s``: predicted, gate growing."""
    LOST = "lost"
    """Not seen for longer than ``lost_after_s`` (its drone lands); re-acquired in its gate."""


@dataclass(frozen=True, slots=True)
class TrackerConfig:
    """Options of :class:`TrackAssociator`.

    Attributes
    ----------
    method : {"gated", "nearest"}
        The identity method (``identity:`` in the arena file).
    gate_probability : float
        Probability mass of the Mahalanobis gate (0.999: the χ² quantile is 16.3 for
        3 degrees of freedom, 18.5 for 4).
    gate_floor_m : float
        Isotropic 1σ added to every innovation covariance, m (0.01).
    max_gate_m : float
        No pair farther apart than this, whatever the covariance, m (0.5: below twice
        any formation spacing, so a long-coasting track cannot reach a neighbour's
        marker before its own).
    max_speed_m_s : float
        Fastest a drone can move, m/s (3.0): an observation within this speed times
        the time since the track was seen is inside its gate too, so a drone shoved
        faster than its filter's process noise allows is followed after a few frames.
    lost_after_s : float
        A track unseen for longer is lost, s (2.5, the safety rule's ``lost_land_s``).
    use_altitude : bool
        Use each drone's telemetry altitude as a cue.
    altitude_max_age_s : float
        Only altitude samples this recent are used, s (0.1).

    Raises
    ------
    ValueError
        A field is out of range; the message names it.
    """

    method: IdentityMethod = "gated"
    gate_probability: float = 0.999
    gate_floor_m: float = 0.01
    max_gate_m: float = 0.5
    max_speed_m_s: float = 3.0
    lost_after_s: float = 2.5
    use_altitude: bool = True
    altitude_max_age_s: float = 0.1

    def __post_init__(self) -> None:
        if self.method not in ("gated", "nearest"):
            raise ValueError(f"method must be 'gated' or 'nearest', got {self.method!r}")
        if not 0.5 < self.gate_probability < 1.0:
            raise ValueError(f"gate_probability must be in (0.5, 1), got {self.gate_probability}")
        for name in (
            "gate_floor_m",
            "max_gate_m",
            "max_speed_m_s",
            "lost_after_s",
            "altitude_max_age_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")


@dataclass(frozen=True, slots=True)
class TrackPrediction:
    """One track predicted to the frame's time.

    Attributes
    ----------
    position_m : ndarray of shape (3,)
        Predicted marker position, world frame, m.
    covariance_m2 : ndarray of shape (3, 3)
        Its covariance, m².
    since_seen_s : float
        Time since the track's filter last took an observation, s (``inf``: never, a
        track still at its configured start position, which counts as live).
    altitude_z_m : float or None
        The height the drone's own recent altitude telemetry implies (altitude minus
        the filter's bias), m; None without a recent sample.
    altitude_var_m2 : float
        Variance of ``altitude_z_m``, m².
    """

    position_m: FloatArray
    covariance_m2: FloatArray
    since_seen_s: float
    altitude_z_m: float | None = None
    altitude_var_m2: float = 0.0


@dataclass(frozen=True, slots=True)
class Association:
    """One frame's identities.

    Attributes
    ----------
    assignment : Assignment
        Observation per track and track per observation.
    status : tuple of TrackStatus, length N
    ambiguous : tuple of int
        Observations given to no track because two tracks could explain them.
    """

    assignment: Assignment
    status: tuple[TrackStatus, ...]
    ambiguous: tuple[int, ...]


class TrackAssociator:
    """Gated optimal assignment of observations to tracks (see the module notes).

    Parameters
    ----------
    n_tracks : int
        Number of drones N.
    config : TrackerConfig
    marker_ids : sequence of (int or None), length N, or None
        WhyCode id of each drone's marker (None: plain WhyCon).

    Examples
    --------
    >>> import numpy as np
    >>> assoc = TrackAssociator(2, TrackerConfig())
    >>> tracks = [
    ...     TrackPrediction(np.array([0.0, 0.0, 1.0]), np.eye(3) * 1e-4, 0.0),
    ...     TrackPrediction(np.array([0.5, 0.0, 1.0]), np.eye(3) * 1e-4, 0.0),
    ... ]
    >>> obs = np.array([[0.51, 0.0, 1.0], [0.0, 0.01, 1.0]])
    >>> a = assoc.associate(tracks, obs, np.tile(np.eye(3) * 1e-4, (2, 1, 1)))
    >>> a.assignment.observation_for_drone
    (1, 0)
    """

    def __init__(
        self,
        n_tracks: int,
        config: TrackerConfig,
        *,
        marker_ids: Sequence[int | None] | None = None,
    ) -> None:
        self.config = config
        self.n = int(n_tracks)
        self._identifier = Identifier(self.n, gate_m=config.max_gate_m, marker_ids=marker_ids)
        self._chi2 = {dof: float(chi2.ppf(config.gate_probability, dof)) for dof in (3, 4)}

    def associate(
        self,
        tracks: Sequence[TrackPrediction],
        observed_m: ArrayLike,
        observed_cov_m2: ArrayLike,
        *,
        observed_ids: Sequence[int | None] | None = None,
    ) -> Association:
        """Assign this frame's observations to the tracks.

        Parameters
        ----------
        tracks : sequence of TrackPrediction, length N
        observed_m : array_like of shape (M, 3)
            Observed marker positions, world frame, m.
        observed_cov_m2 : array_like of shape (M, 3, 3)
            Their covariances, m².
        observed_ids : sequence of (int or None), length M, or None
            Decoded WhyCode id per observation.

        Returns
        -------
        Association

        Raises
        ------
        ValueError
            Arguments of the wrong length or shape.
        """
        if len(tracks) != self.n:
            raise ValueError(f"tracks: need {self.n}, got {len(tracks)}")
        return self.associate_arrays(
            np.array([t.position_m for t in tracks], dtype=np.float64).reshape(-1, 3),
            np.array([t.covariance_m2 for t in tracks], dtype=np.float64).reshape(-1, 3, 3),
            observed_m,
            observed_cov_m2,
            since_seen_s=np.array([t.since_seen_s for t in tracks], dtype=np.float64),
            altitude_z_m=np.array(
                [math.nan if t.altitude_z_m is None else t.altitude_z_m for t in tracks],
                dtype=np.float64,
            ),
            altitude_var_m2=np.array([t.altitude_var_m2 for t in tracks], dtype=np.float64),
            observed_ids=observed_ids,
        )

    def associate_arrays(
        self,
        position_m: FloatArray,
        covariance_m2: FloatArray,
        observed_m: ArrayLike,
        observed_cov_m2: ArrayLike,
        *,
        since_seen_s: FloatArray,
        altitude_z_m: FloatArray,
        altitude_var_m2: FloatArray,
        observed_ids: Sequence[int | None] | None = None,
    ) -> Association:
        """:meth:`associate` on the tracks' fields stacked into arrays.

        Shapes: ``position_m`` (N, 3), ``covariance_m2`` (N, 3, 3), ``since_seen_s``,
        ``altitude_z_m`` (NaN: no altitude cue) and ``altitude_var_m2`` (N,).
        """
        cfg = self.config
        n = self.n
        if position_m.shape != (n, 3) or covariance_m2.shape != (n, 3, 3):
            raise ValueError(
                f"tracks: need positions ({n}, 3) and covariances ({n}, 3, 3), got "
                f"{position_m.shape} and {covariance_m2.shape}"
            )
        obs = np.ascontiguousarray(observed_m, dtype=np.float64).reshape(-1, 3)
        m = obs.shape[0]
        cov = np.ascontiguousarray(observed_cov_m2, dtype=np.float64).reshape(m, 3, 3)
        # a track never seen yet stands at its configured start: live, not lost
        lost = np.isfinite(since_seen_s) & (since_seen_s > cfg.lost_after_s)
        if m == 0:
            status = tuple(TrackStatus.LOST if lost[i] else TrackStatus.COASTING for i in range(n))
            return Association(Assignment((), (None,) * n), status, ())
        alt = altitude_z_m if cfg.use_altitude else np.full(n, np.nan)
        inside, loglik = gate_pairs(
            np.ascontiguousarray(position_m, dtype=np.float64),
            np.ascontiguousarray(covariance_m2, dtype=np.float64),
            np.ascontiguousarray(since_seen_s, dtype=np.float64),
            np.ascontiguousarray(alt, dtype=np.float64),
            np.ascontiguousarray(altitude_var_m2, dtype=np.float64),
            obs,
            cov,
            cfg.gate_floor_m**2,
            self._chi2[3],
            self._chi2[4],
            cfg.max_speed_m_s,
            cfg.max_gate_m**2,
        )
        cost = np.where(inside, -loglik, 0.0)
        # live tracks first, then lost ones with what is left (re-acquisition)
        obs_for: list[int | None] = [None] * n
        live = ~lost
        for group in (live, lost):
            ok = inside & group[:, None]
            if not ok.any():
                continue
            taken = [j for j in obs_for if j is not None]
            if taken:
                ok[:, taken] = False
            a = self._identifier.assign_costs(cost, allowed=ok, observed_ids=observed_ids)
            for i, j in enumerate(a.observation_for_drone):
                if group[i] and j is not None:
                    obs_for[i] = j
        carried = {v for v in self._identifier.marker_ids if v is not None}
        identified = (
            np.zeros(m, dtype=bool)
            if observed_ids is None or not carried
            else np.array([v in carried for v in observed_ids], dtype=bool)
        )
        ambiguous = self._ambiguous(obs_for, inside, loglik, live, identified)
        for j in ambiguous:
            for i in range(n):
                if obs_for[i] == j:
                    obs_for[i] = None
        drone_for: list[int | None] = [None] * m
        for i, j in enumerate(obs_for):
            if j is not None:
                drone_for[j] = i
        status = tuple(
            TrackStatus.CONFIRMED
            if obs_for[i] is not None
            else TrackStatus.LOST
            if lost[i]
            else TrackStatus.COASTING
            for i in range(n)
        )
        return Association(Assignment(tuple(drone_for), tuple(obs_for)), status, ambiguous)

    @staticmethod
    def _ambiguous(
        obs_for: list[int | None],
        inside: NDArray[np.bool_],
        loglik: FloatArray,
        live: NDArray[np.bool_],
        identified: NDArray[np.bool_],
    ) -> tuple[int, ...]:
        """Observations that a live track left without one could have made as well.

        An observation whose decoded WhyCode id a drone carries is never ambiguous: the
        id already says whose it is.
        """
        pairs = [(i, j) for i, j in enumerate(obs_for) if j is not None and not identified[j]]
        idle = live & np.array([j is None for j in obs_for])
        if not pairs or not idle.any():
            return ()
        rows = np.array([i for i, _ in pairs])
        cols = np.array([j for _, j in pairs])
        near = inside[:, cols] & idle[:, None]
        near &= loglik[:, cols] >= loglik[rows, cols][None, :] - _AMBIGUOUS_LOG_RATIO
        return tuple(sorted(int(j) for j in cols[near.any(axis=0)]))


class NearestIdentifier:
    """The paper's baseline: each drone takes the observation nearest its last position.

    Drones are served in configuration order; an observation goes to one drone at
    most; a drone with no observation left keeps its last position. No prediction,
    no gate.

    Parameters
    ----------
    starts_m : array_like of shape (N, 3)
        Start positions (the first "previous positions"), m.

    Examples
    --------
    >>> ident = NearestIdentifier([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    >>> ident.assign([[0.9, 0.0, 0.0]]).observation_for_drone
    (0, None)
    """

    def __init__(self, starts_m: ArrayLike) -> None:
        self._last = np.array(starts_m, dtype=np.float64).reshape(-1, 3)

    @property
    def n(self) -> int:
        """Number of drones."""
        return int(self._last.shape[0])

    def assign(self, observed_m: ArrayLike) -> Assignment:
        """Assign one frame's observations (shape (M, 3), m); updates the last positions."""
        obs = np.asarray(observed_m, dtype=np.float64).reshape(-1, 3)
        m = obs.shape[0]
        free = np.ones(m, dtype=bool)
        obs_for: list[int | None] = [None] * self.n
        drone_for: list[int | None] = [None] * m
        for i in range(self.n):
            if not free.any():
                break
            d2 = ((obs - self._last[i]) ** 2).sum(axis=1)
            d2[~free] = np.inf
            j = int(np.argmin(d2))
            free[j] = False
            obs_for[i] = j
            drone_for[j] = i
            self._last[i] = obs[j]
        return Assignment(tuple(drone_for), tuple(obs_for))
