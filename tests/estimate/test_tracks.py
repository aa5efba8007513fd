"""Tracks of identical markers: Mahalanobis gates, cues, merged markers, the baseline."""

from __future__ import annotations

import numpy as np
import pytest

from navlab.estimate import (
    CameraMeasurement,
    DroneEstimator,
    EstimatorConfig,
    NearestIdentifier,
    TrackAssociator,
    TrackerConfig,
    TrackPrediction,
    TrackStatus,
)

TIGHT = np.eye(3) * 1e-6  # a track seen on every frame: σ = 1 mm
R = np.eye(3) * 1e-6


def _track(
    x: float, y: float, z: float = 1.0, cov: np.ndarray = TIGHT, **kw: object
) -> TrackPrediction:
    since = float(kw.pop("since", 0.008))  # type: ignore[arg-type]
    return TrackPrediction(np.array([x, y, z]), cov, since, **kw)  # type: ignore[arg-type]


def _assoc(n: int, **kw: object) -> TrackAssociator:
    return TrackAssociator(n, TrackerConfig(**kw))  # type: ignore[arg-type]


def _cov(m: int) -> np.ndarray:
    return np.tile(R, (m, 1, 1))


def test_gate_is_the_filters_own_and_grows_while_coasting() -> None:
    """8 cm off: outside a tight track's gate, inside one that coasted (σ 5 cm)."""
    obs = np.array([[0.08, 0.0, 1.0]])
    tight = _assoc(1).associate([_track(0, 0)], obs, _cov(1))
    assert tight.assignment.observation_for_drone == (None,)
    assert tight.status == (TrackStatus.COASTING,)
    wide = _assoc(1).associate([_track(0, 0, cov=np.eye(3) * 0.05**2, since=0.02)], obs, _cov(1))
    assert wide.assignment.observation_for_drone == (0,)
    assert wide.status == (TrackStatus.CONFIRMED,)


def test_coasting_filter_covariance_reacquires_after_a_loss() -> None:
    """A real filter: predicted through 0.4 s of occlusion, its gate takes the marker back."""
    est = DroneEstimator(EstimatorConfig(), [0.0, 0.0, 1.0], 0.0)
    st = est.predicted(0.4)
    track = TrackPrediction(st.position_m, st.covariance[:3, :3], 0.4)
    a = _assoc(1, max_speed_m_s=0.1).associate([track], [[0.12, 0.0, 1.0]], _cov(1))
    assert a.assignment.observation_for_drone == (0,)


def test_a_shove_is_followed_within_the_drones_top_speed() -> None:
    """Outside the Mahalanobis gate but reachable at 3 m/s since last seen: allowed."""
    obs = np.array([[0.05, 0.0, 1.0]])
    fresh = _assoc(1).associate([_track(0, 0, since=0.008)], obs, _cov(1))
    assert fresh.assignment.observation_for_drone == (None,)
    later = _assoc(1).associate([_track(0, 0, since=0.02)], obs, _cov(1))
    assert later.assignment.observation_for_drone == (0,)


def test_altitude_cue_tells_crossing_drones_apart() -> None:
    """Two drones over the same spot, 30 cm apart in height; the camera's z is poor.

    Both observations are inside both position gates (range σ 0.2 m); only the
    altitudes each drone reports say which is which.
    """
    loose = np.diag([1e-4, 1e-4, 0.2**2])
    tracks = [
        _track(0, 0, 1.15, cov=loose, altitude_z_m=1.0, altitude_var_m2=0.03**2),
        _track(0, 0.01, 1.15, cov=loose, altitude_z_m=1.3, altitude_var_m2=0.03**2),
    ]
    obs = np.array([[0.0, 0.005, 1.31], [0.0, 0.005, 1.02]])
    cov = np.tile(np.diag([1e-6, 1e-6, 0.02**2]), (2, 1, 1))
    a = _assoc(2).associate(tracks, obs, cov)
    assert a.assignment.observation_for_drone == (1, 0)
    without = _assoc(2, use_altitude=False).associate(tracks, obs, cov)
    assert without.assignment.observation_for_drone != (None, None)  # some order, by luck


def test_merged_markers_go_to_neither_track() -> None:
    """One blob between two close tracks that both could have made it: both coast."""
    cov = np.eye(3) * 0.02**2
    tracks = [_track(0, 0, cov=cov), _track(0.04, 0, cov=cov)]
    a = _assoc(2).associate(tracks, [[0.02, 0.0, 1.0]], _cov(1))
    assert a.assignment.observation_for_drone == (None, None)
    assert a.ambiguous == (0,)
    assert a.status == (TrackStatus.COASTING, TrackStatus.COASTING)


def test_a_coasting_tracks_wide_gate_does_not_make_a_neighbour_ambiguous() -> None:
    """A neighbour's marker is inside a coasting track's wide gate, but far less likely."""
    tracks = [_track(0, 0), _track(0.3, 0, cov=np.eye(3) * 0.15**2, since=0.3)]
    a = _assoc(2).associate(tracks, [[0.0, 0.001, 1.0]], _cov(1))
    assert a.assignment.observation_for_drone == (0, None)
    assert a.ambiguous == ()


def test_likelihood_keeps_a_wide_track_from_stealing_a_tight_ones_marker() -> None:
    """Only one marker visible, inside both gates: the tight track (its owner) keeps it."""
    tracks = [_track(0, 0, cov=np.eye(3) * 0.003**2), _track(0.1, 0, cov=np.eye(3) * 0.1**2)]
    a = _assoc(2).associate(tracks, [[0.005, 0.0, 1.0]], _cov(1))
    assert a.assignment.observation_for_drone == (0, None)


def test_whycode_ids_are_a_hard_constraint() -> None:
    """An id decoded on the marker beats position: drone 1 carries id 7."""
    assoc = TrackAssociator(2, TrackerConfig(), marker_ids=[3, 7])
    cov = np.eye(3) * 0.05**2
    tracks = [_track(0, 0, cov=cov), _track(0.3, 0, cov=cov)]
    a = assoc.associate(tracks, [[0.01, 0.0, 1.0]], _cov(1), observed_ids=[7])
    assert a.assignment.observation_for_drone == (None, None)  # 0.29 m from drone 1: outside
    a = assoc.associate(tracks, [[0.25, 0.0, 1.0]], _cov(1), observed_ids=[7])
    assert a.assignment.observation_for_drone == (None, 0)


def test_lost_tracks_take_only_what_live_tracks_leave() -> None:
    """A lost track (never mind its huge gate) re-acquires a leftover, never a live marker."""
    huge = np.eye(3) * 1.0
    tracks = [_track(0, 0), _track(0.2, 0, cov=huge, since=5.0)]
    cfg = {"lost_after_s": 2.5}
    a = _assoc(2, **cfg).associate(tracks, [[0.0, 0.0, 1.0]], _cov(1))
    assert a.assignment.observation_for_drone == (0, None)
    assert a.status == (TrackStatus.CONFIRMED, TrackStatus.LOST)
    a = _assoc(2, **cfg).associate(tracks, [[0.0, 0.0, 1.0], [0.4, 0.0, 1.0]], _cov(2))
    assert a.assignment.observation_for_drone == (0, 1)
    assert a.status == (TrackStatus.CONFIRMED, TrackStatus.CONFIRMED)


@pytest.mark.parametrize(
    ("field", "value"),
    [("method", "closest"), ("gate_probability", 1.0), ("max_gate_m", 0.0), ("lost_after_s", -1)],
)
def test_bad_config_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        TrackerConfig(**{field: value})  # type: ignore[arg-type]


def _crossing(n: int, seed: int, *, dropout: float) -> tuple[np.ndarray, list[np.ndarray]]:
    """``n`` drones on a line swap sides through the centre at one height (our own toy model).

    Returns the true positions (F, n, 3) and per frame the shuffled observations, each
    marker missing with probability ``dropout`` and 3 mm of noise: a generator written
    here, not the simulator's renderer.
    """
    rng = np.random.default_rng(seed)
    dt = 1.0 / 60.0
    frames = int(12.0 / dt)
    angles = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    start = np.stack([0.9 * np.cos(angles), 0.9 * np.sin(angles), np.ones(n)], axis=1)
    truth = np.empty((frames, n, 3))
    obs: list[np.ndarray] = []
    for k in range(frames):
        t = k * dt
        s = np.clip((t - 1.0) / 10.0, 0.0, 1.0)
        s = 3 * s * s - 2 * s * s * s
        # through the centre, each drone offset sideways so paths do not meet
        pos = start.copy()
        pos[:, :2] = start[:, :2] * (1.0 - 2.0 * s)
        side = np.stack([-np.sin(angles), np.cos(angles)], axis=1)
        pos[:, :2] += 0.3 * np.sin(np.pi * s) * side
        truth[k] = pos
        seen = pos[rng.random(n) >= dropout]
        seen = seen + rng.normal(0.0, 0.003, seen.shape)
        obs.append(rng.permutation(seen))
    return truth, obs


def _swaps(truth: np.ndarray, assigned: list[list[np.ndarray | None]]) -> int:
    """Times a track's observation comes from another true drone than its last one."""
    n = truth.shape[1]
    last: list[int | None] = [None] * n
    swaps = 0
    for k, row in enumerate(assigned):
        for i, p in enumerate(row):
            if p is None:
                continue
            src = int(np.argmin(((truth[k] - p) ** 2).sum(axis=1)))
            if last[i] is not None and src != last[i]:
                swaps += 1
            last[i] = src
    return swaps


def test_crossing_ten_drones_no_swaps_where_nearest_position_swaps() -> None:
    """Ten drones swap sides through the centre with 20 % dropped detections.

    Our tracks (real filters, predicted and gated) keep every identity; the paper's
    nearest previous position, on the same observations, swaps.
    """
    truth, frames = _crossing(10, seed=3, dropout=0.2)
    cfg = EstimatorConfig(use_altitude=False)
    ests = [DroneEstimator(cfg, p, 0.0) for p in truth[0]]
    assoc = TrackAssociator(10, TrackerConfig())
    nearest = NearestIdentifier(truth[0])
    ours: list[list[np.ndarray | None]] = []
    base: list[list[np.ndarray | None]] = []
    dt = 1.0 / 60.0
    r = np.eye(3) * 0.003**2
    for k, obs in enumerate(frames):
        t = k * dt
        preds = []
        for e in ests:
            st = e.predicted(t)
            preds.append(TrackPrediction(st.position_m, st.covariance[:3, :3], st.since_camera_s))
        a = assoc.associate(preds, obs, np.tile(r, (len(obs), 1, 1)))
        row: list[np.ndarray | None] = []
        for i, j in enumerate(a.assignment.observation_for_drone):
            if j is None:
                ests[i].predict(t)
                row.append(None)
            else:
                ests[i].update_camera(CameraMeasurement(t, obs[j], r))
                row.append(obs[j])
        ours.append(row)
        b = nearest.assign(obs)
        base.append([None if j is None else obs[j] for j in b.observation_for_drone])
    assert _swaps(truth, ours) == 0
    assert _swaps(truth, base) > 0


def test_an_id_decoded_marker_is_never_ambiguous() -> None:
    """Drone 0's marker shows its own id beside coasting drone 1: drone 0 keeps it."""
    assoc = TrackAssociator(2, TrackerConfig(), marker_ids=[3, 7])
    cov = np.eye(3) * 0.02**2
    tracks = [_track(0, 0, cov=cov), _track(0.04, 0, cov=cov)]
    a = assoc.associate(tracks, [[0.02, 0.0, 1.0]], _cov(1), observed_ids=[3])
    assert a.assignment.observation_for_drone == (0, None)
    assert a.ambiguous == ()


def test_a_track_never_seen_is_live_at_its_start() -> None:
    """At start-up (no camera fix yet) a track is not lost: it takes a marker at its start."""
    a = _assoc(1).associate([_track(0, 0, since=np.inf)], [[0.01, 0.0, 1.0]], _cov(1))
    assert a.assignment.observation_for_drone == (0,)
    assert a.status == (TrackStatus.CONFIRMED,)
    a = _assoc(1).associate([_track(0, 0, since=np.inf)], np.zeros((0, 3)), _cov(0))
    assert a.status == (TrackStatus.COASTING,)
