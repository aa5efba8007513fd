"""The apps hand the figures the right data: the Ku the rules used, the metrics' hold window.

Synthetic results (no flights): an :class:`AxisTune` whose model and describing-function
ultimate points differ, and a :class:`FlightLog` with a known take-off transient.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from navlab.apps.flight_demo import HOLD_SETTLE_S, flight_figures
from navlab.apps.tune import AxisTune, RelayRun, RuleFlight, output_unit, tune_figures
from navlab.control import ControllerConfig, PidGains, ThrottleMode
from navlab.control.autotune import RelayResult
from navlab.control.identify import PlantModel
from navlab.runtime.flight import FlightLog
from navlab.runtime.flight_metrics import flight_metrics
from tests.viz.test_figures import legend_labels

T = np.arange(0.0, 25.0, 1.0 / 120.0)


def _phase() -> np.ndarray:
    out = np.full(len(T), "fly", dtype=object)
    out[T < 2.0] = "takeoff"
    out[T < 0.3] = "wait"
    out[T >= 22.0] = "land"
    return out


def _setpoint() -> np.ndarray:
    sp = np.zeros((len(T), 3))
    sp[:, 2] = 1.0
    sp[T < 0.3] = np.nan
    sp[T >= 22.0] = np.nan
    return sp


def _truth() -> np.ndarray:
    wobble = 0.01 * np.sin(np.outer(T, [1.1, 1.9, 3.1]))
    climb = np.clip(T / 2.0, 0.0, 1.0) + 0.2 * np.exp(-np.clip(T - 2.0, 0.0, None))
    return np.column_stack([wobble[:, 0], wobble[:, 1], climb + wobble[:, 2]])


def _flight(name: str, gains: PidGains) -> RuleFlight:
    return RuleFlight(
        name, gains, None, 0.02, False, T, _truth(), _setpoint(), T, np.sin(T), _phase()
    )


def _axis_tune(axis: str) -> AxisTune:
    relay = RelayResult(
        ku=359.5, tu_s=3.25, amplitude=0.35, relay_amplitude=100.0, hysteresis=0.02,
        bias=-5.0, cycles=5, period_spread=0.1, amplitude_spread=0.1, t_start_s=5.0,
        t_end_s=20.0,
    )  # fmt: skip
    model = PlantModel(gain=0.02, lag_s=1.9, delay_s=0.08, rmse=0.01)
    run = RelayRun(relay, model, ku=591.0, tu_s=2.53, source="model")
    record = (T, 0.3 * np.sin(T), 100.0 * np.sign(np.sin(T)), 0.3 * np.sin(T))
    rules = {
        "pd": _flight("pd", PidGains(kp=473.0, kd=149.0)),
        "h2": _flight("h2", PidGains(kp=1542.0, ki=203.0, kd=551.0)),
    }
    default = _flight("default", PidGains(kp=1100.0, ki=330.0, kd=575.0))
    return AxisTune(axis, relay, model, record, rules, default, "h2", None, run)


def test_relay_figure_is_titled_with_the_ultimate_point_the_rules_used() -> None:
    """relay_x.png: Ku 591 (model, used), not the describing function's 359.5 first."""
    figs = tune_figures(_axis_tune("x"), ControllerConfig.default())
    title = figs["relay_x.png"].get_suptitle()
    first = re.search(r"Ku = ([\d.]+) (\S+),", title)
    assert first is not None
    assert float(first.group(1)) == pytest.approx(591.0)
    assert first.group(2) == "µs/m"
    assert "359.5" in title.splitlines()[1]


def test_step_figures_give_gains_with_units_and_where_they_came_from() -> None:
    """One figure per rule and the defaults; each title has kp/ki/kd with units."""
    figs = tune_figures(_axis_tune("x"), ControllerConfig.default())
    assert set(figs) == {"relay_x.png", "step_x_pd.png", "step_x_h2.png", "step_x_default.png"}
    pd = figs["step_x_pd.png"].get_suptitle()
    assert "Ku = 591 µs/m, Tu = 2.53 s (fitted model)" in pd
    assert "kp 473 µs/m, ki 0 µs/(m·s), kd 149 µs/(m/s)" in pd
    assert "designed on the model" in figs["step_x_h2.png"].get_suptitle()
    assert "shipped defaults" in figs["step_x_default.png"].get_suptitle()


def test_z_step_figure_in_altitude_hold_masks_the_firmware_phases() -> None:
    """ALT_HOLD z: demand in m/s, legends name their axes, NaN while the firmware flies."""
    config = ControllerConfig.default(ThrottleMode.ALT_HOLD)
    assert output_unit("z", config) == "m/s"
    assert output_unit("z", ControllerConfig.default(ThrottleMode.MANUAL)) == "µs"
    fig = tune_figures(_axis_tune("z"), config)["step_z_pd.png"]
    assert "kp 473 (m/s)/m" in fig.get_suptitle()
    legends = [legend_labels(ax) for ax in fig.axes]
    assert "x setpoint" in legends[0]
    assert "z true position" in legends[2]
    (demand,) = fig.axes[3].get_lines()
    y = np.asarray(demand.get_ydata(), dtype=float)
    firmware = np.isin(_phase().astype(str), ["takeoff", "land"])
    assert np.all(np.isnan(y[firmware]))
    assert np.all(np.isfinite(y[~firmware]))


def test_step_figure_on_hardware_says_it_shows_the_estimate() -> None:
    """Off the simulator the recorded positions are the estimate, and the legend says so."""
    fig = tune_figures(_axis_tune("x"), ControllerConfig.default(), sim=False)["step_x_h2.png"]
    assert "x estimate" in legend_labels(fig.axes[0])


def _log() -> FlightLog:
    n = len(T)
    truth = _truth()[:, None, :]
    return FlightLog(
        t_s=T, truth_m=truth, estimate_m=truth + 0.002, sigma_m=np.full((n, 1, 3), 0.01),
        observed_m=truth.copy(), setpoint_m=_setpoint()[:, None, :],
        rc=np.full((n, 1, 4), 1500, dtype=np.int64), phase=_phase()[:, None],
        compute_s=np.zeros((n, 5)), capture_s=0.012, link_wait_s=np.zeros(n),
        link_latency_s=0.04, events=(), armed_end=(False,), crashed=(False,), seconds=25.0,
    )  # fmt: skip


def test_hold_figure_of_the_demo_is_the_metrics_hold_window() -> None:
    """hold.png starts HOLD_SETTLE_S after take-off and its RMS is the metrics' RMS."""
    log = _log()
    fig = flight_figures("hover", log)["hold.png"]
    start, end = fig.axes[-1].get_xlim()
    first_fly = T[_phase() == "fly"][0]
    assert start == pytest.approx(first_fly + HOLD_SETTLE_S, abs=1.5 / 120.0)
    assert end == pytest.approx(T[T < 22.0][-1])
    m = flight_metrics(log, settle_s=HOLD_SETTLE_S)
    title = fig.get_suptitle()
    assert f"horizontal {100 * m.hold_rms_xy_m:.2f} cm" in title
    assert f"vertical {100 * m.hold_rms_z_m:.2f} cm" in title


def test_steps_figure_of_the_demo_draws_setpoint_truth_and_estimate() -> None:
    """steps.png: the three lines on every position panel and the estimate's error panel."""
    fig = flight_figures("waypoints", _log())["steps.png"]
    for ax in fig.axes[:3]:
        labels = {str(line.get_label()) for line in ax.get_lines()}
        assert {"setpoint", "true position", "estimate"} <= labels
    assert fig.axes[3].get_ylabel() == "estimate − truth (mm)"
