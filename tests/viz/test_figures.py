"""The report figures say what they show: legends, units, the hold window, the Ku used.

Synthetic data, no flights: each figure function is called on arrays whose content is
known, and the drawn artists (lines, limits, texts) are checked.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from navlab.runtime.flight_metrics import hold_mask
from navlab.viz.figures import (
    drift_figure,
    figure_spec,
    gain_units,
    hold_figure,
    relay_figure,
    save_figure,
    steps_figure,
    tune_step_figure,
)

T = np.arange(0.0, 30.0, 0.01)
UNIT = re.compile(r"\((?:[^()]|\([^()]*\))+\)$")  # "... (cm)", "... ((m/s)/m)"


def _phase(t: np.ndarray) -> np.ndarray:
    """Phases: wait < 0.5 s ≤ takeoff < 2.5 s ≤ fly < 27 s ≤ land."""
    out = np.full(len(t), "fly", dtype=object)
    out[t < 2.5] = "takeoff"
    out[t < 0.5] = "wait"
    out[t >= 27.0] = "land"
    return out


def _setpoint(t: np.ndarray) -> np.ndarray:
    """1 m up from take-off on; x steps to 1 m at 10 s; none while landing."""
    sp = np.zeros((len(t), 3))
    sp[:, 2] = 1.0
    sp[t >= 10.0, 0] = 1.0
    sp[t >= 27.0] = np.nan
    return sp


def _truth(t: np.ndarray) -> np.ndarray:
    """The setpoint plus a 2 cm wobble and a 20 cm take-off transient that decays."""
    sp = np.nan_to_num(_setpoint(t))
    wobble = 0.02 * np.sin(np.outer(t, [1.3, 1.7, 2.9]))
    return np.asarray(sp + wobble + 0.2 * np.exp(-np.clip(t - 2.5, 0.0, None))[:, None])


def _hold_fig() -> Figure:
    fly = _phase(T) == "fly"
    sp = _setpoint(T)
    return hold_figure(T, _truth(T) - sp, hold_mask(T, sp, fly, 3.0))


def _steps_fig() -> Figure:
    est = _truth(T) + 0.003
    return steps_figure(T, _truth(T), _setpoint(T), estimate_m=est, phase=_phase(T))


def _relay_fig() -> Figure:
    t = T[:2000]
    return relay_figure(
        t, 0.3 * np.sin(2.5 * t), 100.0 * np.sign(np.sin(2.5 * t)), ku=591.234, tu_s=2.53,
        hysteresis=0.02, axis="x", source="model", ku_describing=359.5, tu_describing_s=3.25,
        cycles_s=(5.0, 15.0),
    )  # fmt: skip


def _tune_step_fig(axis: int = 2, unit: str = "m/s") -> Figure:
    u = np.sin(T)
    return tune_step_figure(
        T, _truth(T), _setpoint(T), T, u, axis=axis, title="z step", phase=_phase(T),
        output_unit=unit,
    )  # fmt: skip


def _drift_fig() -> Figure:
    err = np.column_stack([0.1 * T, -0.05 * T, 0.01 * np.sin(T)])
    return drift_figure(T, err, radius_m=0.5)


FIGURES: dict[str, Callable[[], Figure]] = {
    "hold": _hold_fig,
    "steps": _steps_fig,
    "relay": _relay_fig,
    "tune_step": _tune_step_fig,
    "drift": _drift_fig,
}


def legend_labels(ax: Axes) -> list[str]:
    """The entries of ``ax``'s legend (it must have one)."""
    legend = ax.get_legend()
    assert legend is not None, f"no legend on {ax.get_title()!r}"
    return [t.get_text() for t in legend.get_texts()]


def _line(ax: Axes, label: str) -> Line2D:
    (line,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
    return line


@pytest.mark.parametrize("name", FIGURES)
def test_every_line_has_a_legend_entry(name: str) -> None:
    """Each panel has a legend, and every line drawn on it is named there."""
    fig = FIGURES[name]()
    for ax in fig.axes:
        legend = ax.get_legend()
        assert legend is not None, f"{name}: a panel without a legend"
        entries = {t.get_text() for t in legend.get_texts()}
        for line in ax.get_lines():
            assert not str(line.get_label()).startswith("_"), f"{name}: an unlabelled line"
            assert line.get_label() in entries


@pytest.mark.parametrize("name", FIGURES)
def test_axis_labels_carry_units(name: str) -> None:
    """Every y label, and the x label of the bottom panel, ends with its unit in brackets."""
    fig = FIGURES[name]()
    for ax in fig.axes:
        assert UNIT.search(ax.get_ylabel()), f"{name}: {ax.get_ylabel()!r} has no unit"
    bottom = fig.axes[-1].get_xlabel()
    assert UNIT.search(bottom), f"{name}: {bottom!r} has no unit"


@pytest.mark.parametrize("name", FIGURES)
def test_figures_are_titled(name: str) -> None:
    """Every figure has a title."""
    assert FIGURES[name]().get_suptitle()


def test_hold_figure_shows_the_hold_window_only() -> None:
    """The x range is the hold window of ``hold_mask``; the take-off transient is not drawn."""
    fly = _phase(T) == "fly"
    sp = _setpoint(T)
    hold = hold_mask(T, sp, fly, 3.0)
    fig = hold_figure(T, _truth(T) - sp, hold)
    window = T[hold]
    assert fig.axes[-1].get_xlim() == pytest.approx((window[0], window[-1]))
    for k, ax in enumerate(fig.axes):
        (line,) = [ln for ln in ax.get_lines() if "error" in str(ln.get_label())]
        y = np.asarray(line.get_ydata(), dtype=float)
        assert np.all(np.isnan(y[~hold]))
        assert np.nanmax(np.abs(y)) < 3.0, f"axis {k}: the 20 cm transient is drawn"  # cm
    # x steps at 10 s: the 3 s after it are left out too
    assert not hold[(T >= 10.0) & (T < 13.0)].any()


def test_hold_title_states_the_error_and_the_metrics_rms() -> None:
    """The title says error = true position − setpoint and gives the RMS the metrics use."""
    fly = _phase(T) == "fly"
    sp = _setpoint(T)
    hold = hold_mask(T, sp, fly, 3.0)
    err = _truth(T) - sp
    title = hold_figure(T, err, hold).get_suptitle()
    assert "true position − setpoint" in title
    rms_xy = np.sqrt(np.mean(np.hypot(err[hold, 0], err[hold, 1]) ** 2))
    rms_z = np.sqrt(np.mean(err[hold, 2] ** 2))
    assert f"horizontal {100 * rms_xy:.2f} cm" in title
    assert f"vertical {100 * rms_z:.2f} cm" in title


def test_hold_figure_without_a_hold_says_so() -> None:
    """No frame holds: the figure still draws, and says there is no window."""
    fig = hold_figure(T, np.zeros((len(T), 3)), np.zeros(len(T), dtype=bool))
    assert "no hold window" in fig.get_suptitle()


def test_steps_figure_draws_the_estimate_dashed_over_a_thin_truth() -> None:
    """Estimate dashed and above the truth; a last panel shows estimate − truth in mm."""
    fig = _steps_fig()
    for ax in fig.axes[:3]:
        est, truth = _line(ax, "estimate"), _line(ax, "true position")
        assert est.get_linestyle() == "--"
        assert est.get_zorder() > truth.get_zorder()
        assert truth.get_linewidth() <= 1.0
        assert _line(ax, "setpoint")
    diff = np.asarray(_line(fig.axes[3], "z").get_ydata(), dtype=float)
    np.testing.assert_allclose(diff, 3.0)  # mm
    assert fig.axes[3].get_ylabel() == "estimate − truth (mm)"


def test_firmware_phases_are_shaded() -> None:
    """Take-off and land are shaded and named in the legend of every panel."""
    fig = _steps_fig()
    for ax in fig.axes:
        assert "firmware take-off / land" in legend_labels(ax)
        assert len(ax.patches) == 2  # take-off and land


def test_relay_title_gives_the_ku_passed_with_units() -> None:
    """The first Ku in the title is the one passed (the rules'), with its unit; Tu too."""
    title = _relay_fig().get_suptitle()
    found = re.search(r"Ku = ([\d.]+) µs/m, Tu = ([\d.]+) s", title)
    assert found is not None, title
    ku, tu = found.groups()
    assert float(ku) == pytest.approx(591.234, rel=1e-3)
    assert float(tu) == pytest.approx(2.53, rel=1e-3)
    assert "fitted model" in title.splitlines()[0]
    assert "describing function alone: Ku = 359.5 µs/m" in title


def test_relay_figure_of_altitude_hold_z_is_in_m_per_s() -> None:
    """With a climb-rate output the output axis is m/s and Ku is (m/s)/m."""
    t = T[:500]
    fig = relay_figure(
        t, np.sin(t), np.sign(np.sin(t)), ku=9.0, tu_s=0.7, hysteresis=0.01, axis="z",
        source="relay", output_unit="m/s",
    )  # fmt: skip
    assert "Ku = 9 (m/s)/m" in fig.get_suptitle()
    assert "describing function" in fig.get_suptitle()
    assert fig.axes[1].get_ylabel() == "relay output (m/s)"


def test_tune_step_legends_name_their_own_axis() -> None:
    """Each position panel's legend names that panel's axis (not the first panel's)."""
    fig = _tune_step_fig(axis=2)
    for k, ax in enumerate(fig.axes[:3]):
        entries = legend_labels(ax)
        name = "xyz"[k]
        assert f"{name} setpoint" in entries
        assert f"{name} true position" in entries
    assert fig.axes[3].get_ylabel() == "z demand (m/s)"


def test_z_demand_is_not_drawn_while_the_firmware_takes_off_or_lands() -> None:
    """z: the demand is NaN in take-off and land (throttle held centred), drawn elsewhere."""
    fig = _tune_step_fig(axis=2)
    (line,) = fig.axes[3].get_lines()
    y = np.asarray(line.get_ydata(), dtype=float)
    firmware = np.isin(_phase(T).astype(str), ["takeoff", "land"])
    assert np.all(np.isnan(y[firmware]))
    np.testing.assert_allclose(y[~firmware], np.sin(T)[~firmware])
    legend = legend_labels(fig.axes[3])
    assert "firmware take-off / land: z demand not in force" in legend


def test_x_demand_is_drawn_throughout() -> None:
    """The x demand is drawn throughout: the camera keeps x, y under control in take-off/land."""
    fig = _tune_step_fig(axis=0, unit="µs")
    (line,) = fig.axes[3].get_lines()
    assert np.all(np.isfinite(np.asarray(line.get_ydata(), dtype=float)))
    assert fig.axes[3].get_ylabel() == "x demand (µs)"


def test_drift_title_says_when_the_radius_was_left() -> None:
    """Horizontal speed ≈ 0.112 m/s: it leaves 0.5 m at about 4.47 s."""
    title = _drift_fig().get_suptitle()
    t_left = T[np.hypot(0.1 * T, 0.05 * T) > 0.5][0]
    assert f"after {t_left:.2f} s" in title
    assert "true position −" in title


def test_gain_units_follow_the_controllers_convention() -> None:
    """Gains: kp per m, ki per (m·s), kd per (m/s); a compound output unit is bracketed."""
    assert gain_units("µs") == ("µs/m", "µs/(m·s)", "µs/(m/s)")
    assert gain_units("m/s") == ("(m/s)/m", "(m/s)/(m·s)", "(m/s)/(m/s)")


def test_figure_spec_reads_back_titles_labels_and_legends() -> None:
    """The spec holds the title, each panel's labels, x range and legend entries."""
    fig = _drift_fig()
    spec = figure_spec(fig)
    assert spec["title"] == fig.get_suptitle()
    (panel,) = spec["axes"]
    assert panel["xlabel"] == "time since take-off finished (s)"
    assert panel["legend"] == ["x", "y", "z", "horizontal ‖(x, y)‖", "0.5 m radius"]
    assert panel["xlim"] == [0.0, 29.99]


def test_save_figure_writes_a_png(tmp_path: Path) -> None:
    """save_figure writes the file atomically (no temporary left behind)."""
    path = save_figure(_drift_fig(), tmp_path / "drift.png")
    assert path.read_bytes().startswith(b"\x89PNG")
    assert [p.name for p in tmp_path.iterdir()] == ["drift.png"]
