"""Gated optimal assignment of observed markers to drones, with WhyCode ids."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from navlab.estimate.identity import Assignment, Identifier

PADS = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 1.0], [0.0, 0.6, 1.0]])


def _consistent(a: Assignment, n: int, m: int) -> None:
    """Both directions of the assignment agree and have the right lengths."""
    assert len(a.observation_for_drone) == n
    assert len(a.drone_for_observation) == m
    for drone, obs in enumerate(a.observation_for_drone):
        if obs is not None:
            assert a.drone_for_observation[obs] == drone
    for obs_index, owner in enumerate(a.drone_for_observation):
        if owner is not None:
            assert a.observation_for_drone[owner] == obs_index


def test_permuted_observations_are_matched() -> None:
    """Three drones seen in shuffled order, each with a few cm of error."""
    rng = np.random.default_rng(0)
    order = [2, 0, 1]
    observed = PADS[order] + rng.normal(0.0, 0.02, (3, 3))
    a = Identifier(3).assign(PADS, observed)
    _consistent(a, 3, 3)
    assert a.drone_for_observation == (2, 0, 1)
    assert a.observation_for_drone == (1, 2, 0)


def test_missing_observation_gives_none() -> None:
    """A drone not seen this frame gets None; the others keep their match."""
    a = Identifier(3).assign(PADS, PADS[[2, 0]] + 0.01)
    _consistent(a, 3, 2)
    assert a.observation_for_drone == (1, None, 0)


def test_clutter_far_away_is_unassigned() -> None:
    """A reflection 2 m away and a marker between the gates are left unassigned."""
    observed = np.vstack([PADS[1] + 0.01, [2.0, 2.0, 0.0], PADS[0], [0.3, 0.3, 1.5]])
    a = Identifier(3).assign(PADS, observed)
    _consistent(a, 3, 4)
    assert a.drone_for_observation == (1, None, 0, None)
    assert a.observation_for_drone == (2, 0, None)


def test_no_observations() -> None:
    """An empty frame: nobody is seen."""
    a = Identifier(3).assign(PADS, np.empty((0, 3)))
    assert a == Assignment((), (None, None, None))


def test_single_drone() -> None:
    """One drone, one detection and one clutter point."""
    a = Identifier(1).assign([[0.0, 0.0, 1.0]], [[3.0, 0.0, 1.0], [0.05, 0.0, 1.0]])
    assert a == Assignment((None, 0), (1,))


def test_gate_is_respected() -> None:
    """0.29 m is inside the 0.3 m gate, 0.31 m is not; a drone's σ widens its gate."""
    ident = Identifier(1, gate_m=0.3)
    pred = np.array([[0.0, 0.0, 1.0]])
    assert ident.assign(pred, [[0.29, 0.0, 1.0]]).observation_for_drone == (0,)
    assert ident.assign(pred, [[0.31, 0.0, 1.0]]).observation_for_drone == (None,)
    far = [[0.5, 0.0, 1.0]]
    assert ident.assign(pred, far, sigma_m=[0.1]).observation_for_drone == (None,)
    assert ident.assign(pred, far, sigma_m=[0.15]).observation_for_drone == (0,)


def test_closer_drone_wins_a_contested_observation() -> None:
    """Two drones within the gate of one observation: the nearer takes it."""
    pred = np.array([[0.0, 0.0, 1.0], [0.2, 0.0, 1.0]])
    a = Identifier(2).assign(pred, [[0.15, 0.0, 1.0]])
    assert a.observation_for_drone == (None, 0)


def test_more_matches_beat_a_tighter_single_match() -> None:
    """The solver first maximises the number of matched drones."""
    pred = np.array([[0.0, 0.0, 1.0], [0.4, 0.0, 1.0]])
    observed = np.array([[0.2, 0.0, 1.0], [-0.25, 0.0, 1.0]])
    a = Identifier(2).assign(pred, observed)
    assert a.observation_for_drone == (1, 0)


def test_ids_force_the_match_even_when_positions_would_swap() -> None:
    """WhyCode ids override geometry: observations sit at the other drone's prediction."""
    pred = np.array([[0.0, 0.0, 1.0], [0.15, 0.0, 1.0]])
    observed = pred.copy()
    ident = Identifier(2, marker_ids=[4, 9])
    a = ident.assign(pred, observed, observed_ids=[9, 4])
    assert a.observation_for_drone == (1, 0)
    # Without ids the geometry decides.
    assert ident.assign(pred, observed).observation_for_drone == (0, 1)
    # An undecoded observation may still go to a drone with an id.
    b = ident.assign(pred, observed, observed_ids=[None, 4])
    assert b.observation_for_drone == (1, 0)


def test_id_mismatch_is_a_hard_constraint() -> None:
    """An observation whose id belongs to another drone, or to none, is not taken."""
    ident = Identifier(2, marker_ids=[1, None])
    pred = np.array([[0.0, 0.0, 1.0], [3.0, 0.0, 1.0]])
    # Id 7 belongs to nobody: drone 0 (id 1) may not take it, drone 1 is too far.
    assert ident.assign(pred, [[0.0, 0.0, 1.0]], observed_ids=[7]).observation_for_drone == (
        None,
        None,
    )
    # Id 1 belongs to drone 0: the unlabelled drone 1 may not take it even when close.
    pred2 = np.array([[3.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    assert ident.assign(pred2, [[0.0, 0.0, 1.0]], observed_ids=[1]).observation_for_drone == (
        None,
        None,
    )
    # Id 7 may go to the unlabelled drone.
    assert ident.assign(pred2, [[0.0, 0.0, 1.0]], observed_ids=[7]).observation_for_drone == (
        None,
        0,
    )


def test_ids_do_not_bypass_the_gate() -> None:
    """A matching id 1 m from the drone's prediction is still outside the gate."""
    ident = Identifier(1, marker_ids=[3])
    a = ident.assign([[0.0, 0.0, 1.0]], [[1.0, 0.0, 1.0]], observed_ids=[3])
    assert a.observation_for_drone == (None,)


def test_ten_drones_with_clutter_and_a_missing_one() -> None:
    """N = 10 on a grid 0.4 m apart, shuffled, 1 cm noise, one unseen, two clutter points."""
    rng = np.random.default_rng(42)
    grid = np.array([[0.4 * (k % 5), 0.4 * (k // 5), 1.0] for k in range(10)])
    pred = grid + rng.normal(0.0, 0.02, grid.shape)
    seen = [k for k in range(10) if k != 6]
    order = rng.permutation(seen).tolist()
    observed = np.vstack([grid[order] + rng.normal(0.0, 0.01, (9, 3)), [[5, 5, 0], [-3, 1, 2]]])
    a = Identifier(10).assign(pred, observed)
    _consistent(a, 10, 11)
    assert a.drone_for_observation == (*order, None, None)
    assert a.observation_for_drone[6] is None
    for j, drone in enumerate(order):
        assert a.observation_for_drone[drone] == j


def _brute_force(
    pred: np.ndarray,
    obs: np.ndarray,
    gate2: np.ndarray,
    drone_ids: list[int | None],
    obs_ids: list[int | None],
) -> tuple[int, int, float]:
    """Best (matches, id matches, −Σ d²/g²) over all partial assignments, for clarity."""
    n, m = len(pred), len(obs)
    known = {i for i in drone_ids if i is not None}

    def allowed(i: int, j: int) -> bool:
        d2 = float(np.sum((pred[i] - obs[j]) ** 2))
        if d2 > gate2[i]:
            return False
        oid, did = obs_ids[j], drone_ids[i]
        if oid is None:
            return True
        if did is None:
            return oid not in known
        return did == oid

    best = (-1, -1, -math.inf)
    options = [None, *range(m)]
    for choice in itertools.product(options, repeat=n):
        used = [j for j in choice if j is not None]
        if len(used) != len(set(used)):
            continue
        if any(j is not None and not allowed(i, j) for i, j in enumerate(choice)):
            continue
        pairs = [(i, j) for i, j in enumerate(choice) if j is not None]
        n_id = sum(1 for i, j in pairs if obs_ids[j] is not None and drone_ids[i] == obs_ids[j])
        cost = sum(float(np.sum((pred[i] - obs[j]) ** 2)) / gate2[i] for i, j in pairs)
        best = max(best, (len(pairs), n_id, -cost))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_matches_a_brute_force_reference(seed: int) -> None:
    """Random crowded scenes with ids and σ: same lexicographic optimum as brute force."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 5)), int(rng.integers(0, 5))
    pred = rng.uniform(-0.3, 0.3, (n, 3))
    obs = rng.uniform(-0.3, 0.3, (m, 3))
    sigma = rng.uniform(0.0, 0.05, n)
    drone_ids: list[int | None] = [int(k) if rng.random() < 0.5 else None for k in range(n)]
    obs_ids: list[int | None] = [
        int(rng.integers(0, n + 1)) if rng.random() < 0.5 else None for _ in range(m)
    ]
    ident = Identifier(n, gate_m=0.3, marker_ids=drone_ids)
    a = ident.assign(pred, obs, observed_ids=obs_ids, sigma_m=sigma)
    _consistent(a, n, m)
    gate2 = 0.09 + (3.0 * sigma) ** 2
    pairs = [(i, j) for i, j in enumerate(a.observation_for_drone) if j is not None]
    n_id = sum(1 for i, j in pairs if obs_ids[j] is not None and drone_ids[i] == obs_ids[j])
    cost = sum(float(np.sum((pred[i] - obs[j]) ** 2)) / gate2[i] for i, j in pairs)
    best = _brute_force(pred, obs, gate2, drone_ids, obs_ids)
    assert (len(pairs), n_id) == best[:2]
    assert -cost == pytest.approx(best[2], abs=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_drones": 0}, "n_drones"),
        ({"n_drones": 2.0}, "n_drones"),
        ({"gate_m": 0.0}, "gate_m"),
        ({"gate_m": math.nan}, "gate_m"),
        ({"gate_sigmas": -1.0}, "gate_sigmas"),
        ({"marker_ids": [1]}, "marker_ids"),
        ({"marker_ids": [1, 1]}, "marker_ids must be unique"),
        ({"marker_ids": [1, -2]}, "marker_ids"),
        ({"marker_ids": [1, "a"]}, "marker_ids"),
    ],
)
def test_identifier_rejects_bad_parameters(kwargs: dict[str, object], match: str) -> None:
    """Bad constructor arguments raise ValueError naming the parameter."""
    args: dict[str, object] = {"n_drones": 2}
    args.update(kwargs)
    n = args.pop("n_drones")
    with pytest.raises(ValueError, match=match):
        Identifier(n, **args)  # type: ignore[arg-type]


def test_assign_rejects_bad_arguments() -> None:
    """Wrong shapes, non-finite positions, bad ids or σ raise ValueError naming them."""
    ident = Identifier(2)
    pred = np.zeros((2, 3))
    with pytest.raises(ValueError, match="predicted_m"):
        ident.assign(np.zeros((3, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="observed_m"):
        ident.assign(pred, np.zeros((1, 2)))
    with pytest.raises(ValueError, match="observed_m must be finite"):
        ident.assign(pred, [[0.0, math.nan, 0.0]])
    with pytest.raises(ValueError, match="observed_ids"):
        ident.assign(pred, np.zeros((1, 3)), observed_ids=[1, 2])
    with pytest.raises(ValueError, match="sigma_m"):
        ident.assign(pred, np.zeros((1, 3)), sigma_m=[0.1])
    with pytest.raises(ValueError, match="sigma_m"):
        ident.assign(pred, np.zeros((1, 3)), sigma_m=[0.1, -0.1])
