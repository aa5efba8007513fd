"""Coasting on the sticks sent: a hidden marker during a 1 m step, with and without the model.

The loop flies the paper's first step (A → B, 1 m along x) and the marker is hidden for
0.5 s while the drone accelerates; the safety rule keeps flying on the estimate for
0.5 s (the hoops demo's ``lost_hold_s``). A constant-velocity prediction ignores the
commands, so the controller chases it and the drone overshoots; with the command model
the prediction follows what the drone does. Seeded flights: deterministic.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from navlab.apps.flight_demo import paper_arena
from navlab.apps.hoops_demo import replace_arena
from navlab.missions import MissionSpec
from navlab.runtime.flight import Fault, FlightLog, flight_config, fly_lockstep

HIDDEN_S = 0.5
STEP_START_S = 4.32  # the goto of waypoint 1 (seed-independent: take-off and hold are timed)


def _fly(seed: int, t_hide: float, *, model: bool) -> FlightLog:
    arena = replace_arena(paper_arena(), safety={"lost_hold_s": HIDDEN_S})
    config = flight_config(arena)
    if not model:
        config = dataclasses.replace(config, command_model=None)
    return fly_lockstep(
        arena,
        [MissionSpec.paper_steps(hold_s=1.5)],
        seed=seed,
        config=config,
        max_seconds=t_hide + 1.5,
        faults=(Fault("occlude", 0, t_hide, HIDDEN_S),),
    )


def _blind_error_m(log: FlightLog, t_hide: float) -> float:
    """Largest horizontal estimate error while the marker is hidden, m."""
    blind = (log.t_s >= t_hide) & (log.t_s < t_hide + HIDDEN_S)
    assert np.isnan(log.observed_m[blind, 0, 0]).all()
    err = np.linalg.norm(log.estimate_m[blind, 0, :2] - log.truth_m[blind, 0, :2], axis=1)
    return float(err.max())


@pytest.mark.parametrize(("seed", "t_hide"), [(1, 4.8), (2, 4.4)])
def test_coasting_on_the_sticks_tracks_the_truth(seed: int, t_hide: float) -> None:
    """Blind for 0.5 s mid-step, the estimate stays with the truth and the drone at B.

    Measured: within 5–8 cm of the truth (constant velocity: 30–31 cm off), and the drone
    stops short of B (constant velocity: it runs 42–47 cm past B).
    """
    assert t_hide > STEP_START_S
    with_model = _fly(seed, t_hide, model=True)
    without = _fly(seed, t_hide, model=False)
    err_model = _blind_error_m(with_model, t_hide)
    err_cv = _blind_error_m(without, t_hide)
    assert err_model < 0.12
    assert err_model < 0.4 * err_cv
    after = with_model.t_s >= t_hide
    past_b = with_model.truth_m[after, 0, 0].max() - 1.0
    assert past_b < 0.1
    assert past_b < without.truth_m[without.t_s >= t_hide, 0, 0].max() - 1.0


def test_isolated_misses_fly_as_before() -> None:
    """The model only acts on a real coast (``coast_after_s``, 6 frames).

    With one detection in ten missing at random (the swarm acceptance flights' rate) the
    flight is the same, bit for bit, with and without it.
    """
    arena = paper_arena()
    config = flight_config(arena)
    mission = [MissionSpec.hover((0.0, 0.0, 1.0), seconds=1.0)]
    a = fly_lockstep(arena, mission, seed=4, config=config, max_seconds=4.0, dropout=0.1)
    b = fly_lockstep(
        arena,
        mission,
        seed=4,
        config=dataclasses.replace(config, command_model=None),
        max_seconds=4.0,
        dropout=0.1,
    )
    airborne = a.truth_m[:, 0, 2] > 0.3
    assert airborne.any()
    assert np.isnan(a.observed_m[airborne, 0, 0]).any()  # misses while flying
    np.testing.assert_array_equal(a.truth_m, b.truth_m)
    np.testing.assert_array_equal(a.estimate_m, b.estimate_m)
