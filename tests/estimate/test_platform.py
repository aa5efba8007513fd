"""The platform track: on its line through a blackout, free on the floor, size gating."""

from __future__ import annotations

import numpy as np
import pytest

from navlab.estimate import PlatformConfig, PlatformTracker
from navlab.lines import ClosedPath
from navlab.sim.world import GroundRobot, RobotSpec, SpeedProfile

LINE = ClosedPath.ellipse(0.9, 0.6)


def _run(line: ClosedPath | None, blind: tuple[float, float], seed: int = 0) -> list[float]:
    """Errors of the deck-centre estimate during a blackout, m."""
    rng = np.random.default_rng(seed)
    speed = SpeedProfile("varying", min_m_s=0.1, max_m_s=0.3, period_s=8.0)
    offset = -0.13 if line is not None else 0.0  # without the line, no heading: no offset
    robot = GroundRobot(RobotSpec(path=LINE, speed=speed, marker_offset_m=offset))
    tracker = PlatformTracker(PlatformConfig(line=line, marker_offset_m=offset))
    dt = 1.0 / 30.0
    errors = []
    for k in range(int(12.0 / dt)):
        t = k * dt
        x, y, yaw = robot.pose()
        marker = np.array([x, y]) + offset * np.array([np.cos(yaw), np.sin(yaw)])
        if blind[0] <= t < blind[1]:
            state = tracker.predict(t)
            assert state is not None
            errors.append(float(np.hypot(state.position_m[0] - x, state.position_m[1] - y)))
        else:
            tracker.update(t, marker + rng.normal(0, 0.002, 2), np.eye(2) * 0.002**2)
        robot.advance(dt)
    return errors


def test_on_its_line_the_platform_is_predicted_through_a_blackout() -> None:
    errors = _run(LINE, (8.0, 8.5))
    assert max(errors) < 0.02


def test_the_line_predicts_better_than_free_motion() -> None:
    on_line = np.mean([max(_run(LINE, (8.0, 9.0), seed)) for seed in range(3)])
    free = np.mean([max(_run(None, (8.0, 9.0), seed)) for seed in range(3)])
    assert on_line < free


def test_sigma_grows_while_hidden() -> None:
    tracker = PlatformTracker(PlatformConfig(line=LINE))
    for k in range(30):
        tracker.update(k / 30, np.array([0.9, 0.005 * k]), np.eye(2) * 1e-6)
    seen = tracker.predicted(1.0)
    hidden = tracker.predicted(2.0)
    assert seen is not None
    assert hidden is not None
    assert hidden.sigma_m > 3 * seen.sigma_m
    assert hidden.since_seen_s == pytest.approx(1.0 + 1 / 30, abs=1e-6)


def test_claim_takes_only_a_marker_of_the_platform_size() -> None:
    tracker = PlatformTracker(PlatformConfig(marker_outer_m=0.08))
    cov = np.eye(2) * 1e-6
    drone = (np.array([0.0, 0.0]), 0.055, cov)
    robot = (np.array([0.5, 0.0]), 0.082, cov)
    assert tracker.claim(0.0, [drone, robot]) == 1
    assert tracker.claim(0.0, [drone]) is None


def test_an_outlier_is_rejected_and_a_jump_restarts_the_filter() -> None:
    tracker = PlatformTracker(PlatformConfig(restart_after=3))
    cov = np.eye(2) * 1e-6
    for k in range(10):
        assert tracker.update(k / 30, np.array([0.0, 0.0]), cov)
    assert not tracker.update(10 / 30, np.array([1.0, 0.0]), cov)
    assert not tracker.update(11 / 30, np.array([1.0, 0.0]), cov)
    assert tracker.update(12 / 30, np.array([1.0, 0.0]), cov)  # third in a row: restart
    state = tracker.predicted(12 / 30)
    assert state is not None
    assert state.position_m[0] == pytest.approx(1.0, abs=1e-3)


def test_an_offset_marker_needs_the_line() -> None:
    with pytest.raises(ValueError, match="needs the line"):
        PlatformConfig(marker_offset_m=-0.1)
