"""The drift demo: a drone without external control leaves a 0.5 m radius within 10 s."""

from __future__ import annotations

from navlab.apps.drift_demo import run_drift_demo
from navlab.sim import SimParams


def test_most_seeds_leave_half_a_metre_within_ten_seconds() -> None:
    """With default parameters at least 8 of 10 seeds drift beyond 0.5 m within 10 s."""
    left = [run_drift_demo(seconds=10.0, seed=seed).left_radius_s for seed in range(10)]
    assert sum(t is not None and t <= 10.0 for t in left) >= 8


def test_perfect_sensors_do_not_drift() -> None:
    """With no level error and no noise the same hover stays put."""
    result = run_drift_demo(seconds=5.0, seed=0, params=SimParams().noise_free())
    assert result.max_drift_m < 0.01
    assert result.left_radius_s is None
