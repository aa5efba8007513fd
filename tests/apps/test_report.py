"""``navlab report``: a recording's figures are the demo's figures (one implementation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from navlab.apps.flight_demo import flight_figures, run_flight_demo
from navlab.apps.record import RecordChoice
from navlab.apps.report import trace_from_recording, write_report
from navlab.errors import InputError
from navlab.viz.figures import figure_spec
from navlab.viz.report import FlightTrace, report_figures
from navlab.viz.report import flight_figures as trace_figures
from tests.recordings import small_arena


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    root = tmp_path_factory.mktemp("report")
    path = root / "hover.mcap"
    result = run_flight_demo(
        "hover", seed=2, arena=small_arena(), seconds=4.0, record=RecordChoice(record=path)
    )
    return path, result


def test_the_report_of_a_demo_s_recording_draws_the_demo_s_figure(
    demo: tuple[Path, object],
) -> None:
    path, result = demo
    from_demo = flight_figures("hover", result.log)  # type: ignore[attr-defined]
    from_file = trace_figures(trace_from_recording(path))
    assert list(from_demo) == list(from_file) == ["hold.png"]
    assert figure_spec(from_file["hold.png"]) == figure_spec(from_demo["hold.png"])


def test_the_report_s_hold_error_is_the_demo_s_metric(
    demo: tuple[Path, object], tmp_path: Path
) -> None:
    path, result = demo
    report = write_report(path, tmp_path)
    metrics = result.metrics[0]  # type: ignore[attr-defined]
    assert report.truth
    assert report.frames == len(result.log.t_s)  # type: ignore[attr-defined]
    assert report.hold_rms_xy_m[0] == pytest.approx(metrics.hold_rms_xy_m, abs=1e-4)
    assert report.hold_rms_z_m[0] == pytest.approx(metrics.hold_rms_z_m, abs=1e-4)
    names = sorted(p.name for p in report.figures)
    assert names == ["hold.png", "hold_histogram.png", "latency.png", "trajectory.png"]
    assert all(p.stat().st_size > 0 for p in report.figures)


def _trace(truth: bool) -> FlightTrace:
    t = np.arange(0.0, 10.0, 0.1)
    est = np.zeros((len(t), 1, 3))
    est[:, 0, 0] = 0.01 * np.sin(t)
    sp = np.zeros_like(est)
    phase = np.full((len(t), 1), "fly", dtype=object)
    hold = (t > 3.0)[:, None]
    return FlightTrace(
        kind="waypoints", t_s=t, estimate_m=est, setpoint_m=sp, phase=phase, hold=hold,
        truth_m=est + 0.001 if truth else None, compute_ms={"detect": np.full(len(t), 0.3)},
        capture_ms=12.0, link_ms=40.0,
    )  # fmt: skip


def test_without_truth_the_figures_say_the_error_is_the_estimate_s() -> None:
    figs = report_figures(_trace(truth=False))
    steps = figure_spec(figs["steps.png"])
    assert "estimate" in steps["axes"][0]["legend"]
    assert "true position" not in steps["axes"][0]["legend"]
    assert (
        figure_spec(figs["hold_histogram.png"])["axes"][0]["xlabel"] == "estimate − setpoint (mm)"
    )
    with_truth = figure_spec(report_figures(_trace(truth=True))["hold_histogram.png"])
    assert with_truth["axes"][0]["xlabel"] == "true position − setpoint (mm)"


def test_the_latency_figure_totals_its_stages() -> None:
    spec = figure_spec(report_figures(_trace(truth=True))["latency.png"])
    assert spec["title"].endswith("total median 52.3 ms")
    assert spec["axes"][0]["legend"] == ["median", "95th percentile"]


def test_a_recording_without_frames_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such recording"):
        write_report(tmp_path / "missing.mcap", tmp_path)
