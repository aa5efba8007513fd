"""Swarm metrics against a hand-made truth: swaps, separation, contacts, the baseline."""

from __future__ import annotations

import numpy as np

from navlab.runtime.swarm_metrics import collisions, id_swaps, min_separation, replay_nearest


def _two_drones(frames: int = 10) -> np.ndarray:
    t = np.arange(frames, dtype=float)
    a = np.column_stack([t * 0.1, np.zeros(frames), np.ones(frames)])
    b = np.column_stack([1.0 - t * 0.1, np.full(frames, 0.3), np.ones(frames)])
    return np.stack([a, b], axis=1)


def test_a_swap_is_a_change_of_source_against_the_truth() -> None:
    truth = _two_drones()
    assigned = truth.copy()
    assert id_swaps(truth, assigned).tolist() == [0, 0]
    assigned[6:, 0], assigned[6:, 1] = truth[6:, 1], truth[6:, 0]  # they swap at frame 6
    assert id_swaps(truth, assigned).tolist() == [1, 1]
    assigned[:, 1] = np.nan  # a track never seen has no swaps
    assert id_swaps(truth, assigned).tolist() == [1, 0]


def test_a_track_that_starts_on_the_wrong_drone_counts_once() -> None:
    truth = _two_drones()
    assigned = truth[:, ::-1].copy()
    assert id_swaps(truth, assigned).tolist() == [1, 1]


def test_separation_and_contacts() -> None:
    truth = _two_drones()
    d = np.linalg.norm(truth[:, 0] - truth[:, 1], axis=1)
    assert min_separation(truth) == d.min()
    assert collisions(truth, radius_m=0.1) == 0  # never closer than 0.2 m
    assert collisions(truth, radius_m=0.2) == 1  # one contact, several frames long
    assert min_separation(truth[:, :1]) is None


def test_nearest_replay_swaps_when_a_marker_is_missing() -> None:
    """A marker missing for one frame: harmless if it is the last drone's, a swap if not."""
    truth = _two_drones()
    frames = [truth[k] for k in range(10)]
    frames[5] = truth[5, :1]  # only drone 0 seen
    assigned, per_frame = replay_nearest(truth[0], frames)
    assert per_frame >= 0.0
    assert np.isnan(assigned[5, 1]).all()
    assert id_swaps(truth, assigned).tolist() == [0, 0]
    frames[5] = truth[5, 1:]  # only drone 1 seen: drone 0, served first, takes it
    assigned, _ = replay_nearest(truth[0], frames)
    assert id_swaps(truth, assigned).tolist() == [1, 1]  # and the two stay swapped
