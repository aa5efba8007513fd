"""The simulator benchmark functions run and return sane figures (no timing targets here)."""

from __future__ import annotations

from navlab.bench.sim import bench_render, fleet_steps_per_s


def test_bench_render_runs() -> None:
    """bench_render returns a positive median in ms."""
    assert bench_render(160, 120, 3, 2) > 0.0


def test_fleet_steps_per_s_runs() -> None:
    """fleet_steps_per_s returns a positive rate."""
    assert fleet_steps_per_s(2, sim_seconds=0.2, repeats=1) > 0.0
