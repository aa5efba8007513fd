"""The relay experiment on a toy three-axis plant.

It finishes, respects its minimum run, falls back to its last consistent cycles at the
timeout, and aborts outside its box.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from navlab.control import ControllerConfig, PositionController
from navlab.control.experiments import ExperimentState, RelayExperiment, RelaySettings

H = 1.0 / 60.0
K_X, T_X, DELAY = 0.02, 1.8, 0.1  # m/s per µs, s, s: about the simulator's x


def fly(exp: RelayExperiment, seconds: float) -> float:
    """Close ``exp`` around the plant from rest at the setpoint; returns the time it ended."""
    sp = np.array([0.0, 0.0, 1.0])
    pos = np.array([0.01, 0.0, 1.0])
    vel = np.zeros(3)
    queue = [np.zeros(3)] * round(DELAY / H)
    a = math.exp(-H / T_X)
    for k in range(round(seconds / H)):
        t = k * H
        out = exp.update(sp, pos, vel, 0.0, t)
        if exp.state not in (ExperimentState.WARMUP, ExperimentState.RUNNING):
            return t
        queue.append(np.asarray(out.u_world, dtype=np.float64))
        u = queue.pop(0)
        target = np.array([K_X * u[0], K_X * u[1], u[2]])
        vel[:2] = target[:2] + (vel[:2] - target[:2]) * a
        vel[2] = target[2]
        pos = pos + vel * H
    return seconds


def relay(**kw: Any) -> RelayExperiment:
    settings = RelaySettings(100.0, hysteresis=0.02, box_m=1.0, timeout_s=40.0, **kw)
    return RelayExperiment(PositionController(ControllerConfig.default()), 0, settings)


def test_relay_finishes_and_keeps_running_for_min_run() -> None:
    """Consistent cycles end the relay; ``min_run_s`` keeps it going, then it ends too."""
    quick = relay()
    fly(quick, 60.0)
    assert quick.state is ExperimentState.DONE
    assert quick.result is not None
    assert quick.t_start_s is not None
    t, *_ = quick.record()
    quick_run = t[-1] - quick.t_start_s
    long = relay(min_run_s=20.0)
    fly(long, 60.0)
    assert long.state is ExperimentState.DONE
    assert long.result is not None
    assert long.t_start_s is not None
    t, *_ = long.record()
    assert quick_run < 20.0 <= t[-1] - long.t_start_s
    assert long.result.tu_s == pytest.approx(quick.result.tu_s, rel=0.05)


def test_relay_timeout_uses_the_last_consistent_cycles() -> None:
    """A minimum run beyond the timeout: the timeout ends it with a usable result."""
    exp = relay(min_run_s=100.0)
    fly(exp, 60.0)
    assert exp.state is ExperimentState.TIMEOUT
    assert exp.result is not None
    assert "consistent" in exp.reason


def test_relay_aborts_outside_its_box() -> None:
    """A box smaller than the limit cycle: aborted, no result, the PID has the axis back."""
    settings = RelaySettings(100.0, hysteresis=0.02, box_m=0.1, timeout_s=40.0)
    exp = RelayExperiment(PositionController(ControllerConfig.default()), 0, settings)
    fly(exp, 60.0)
    assert exp.state is ExperimentState.ABORTED
    assert exp.result is None
    assert "box" in exp.reason
    assert exp.inner.pids[0].gains == exp.pid_gains
