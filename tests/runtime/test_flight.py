"""Closed-loop flights in lockstep: the demo's targets (loosely) and the fault behaviour.

Each flight is seeded, so the assertions are deterministic; they are set loosely around
the measured figures (README) so that a change of the random stream does not flip them,
while a broken loop (wrong sign, no integral, lost latency compensation) fails them.
"""

from __future__ import annotations

import numpy as np
import pytest

from navlab.apps.flight_demo import paper_arena, run_flight_demo
from navlab.missions import MissionSpec, SafetyConfig
from navlab.runtime.flight import Fault, FlightLog, flight_config, fly_lockstep
from navlab.runtime.flight_metrics import flight_metrics


def _kinds(log: FlightLog, drone: int = 0) -> list[str]:
    return [str(e.kind) for i, e in log.events if i == drone]


@pytest.fixture(scope="module")
def hover() -> FlightLog:
    """A 12 s hover at 1 m in the paper's set-up, seed 3."""
    return run_flight_demo("hover", seed=3, seconds=12.0).log


def test_hover_meets_the_targets(hover: FlightLog) -> None:
    """Hold ≤ 3 cm (asserted at 4 cm), localization ≤ 1 cm mean, the mission completes."""
    m = flight_metrics(hover)
    assert m.hold_s > 8.0
    assert m.hold_rms_xy_m < 0.04
    assert m.hold_rms_z_m < 0.03
    assert m.loc_err_mean_m < 0.01
    assert m.loc_err_mean_m < m.camera_err_mean_m  # the filter improves on the raw camera
    assert _kinds(hover) == ["takeoff", "airborne", "goto", "reached", "held", "land", "done"]
    assert hover.armed_end == (False,)
    assert hover.crashed == (False,)


def test_take_off_and_landing_stay_over_the_spot(hover: FlightLog) -> None:
    """The camera holds x/y while the firmware climbs and descends by itself."""
    rising = hover.phase[:, 0] == "takeoff"
    assert np.hypot(*hover.truth_m[rising, 0, :2].T).max() < 0.08
    assert np.hypot(*hover.truth_m[-1, 0, :2]) < 0.1
    assert hover.truth_m[-1, 0, 2] < 0.05


def test_hover_is_deterministic(hover: FlightLog) -> None:
    """The same seed flies the same flight (positions bit for bit)."""
    again = run_flight_demo("hover", seed=3, seconds=12.0).log
    np.testing.assert_array_equal(again.truth_m, hover.truth_m)


def test_latency_budget_is_reported(hover: FlightLog) -> None:
    """Every stage is present; modelled stages are what the set-up implies."""
    lat = hover.latency_ms()
    assert list(lat) == [
        "capture",
        "detect",
        "identify",
        "estimate",
        "control",
        "encode",
        "link",
        "total",
    ]
    assert lat["capture"] == pytest.approx(1e3 * (0.004 + 1.0 / 120.0), abs=1e-3)
    assert 40.0 <= lat["link"] <= 40.0 + 1e3 / 45.0 + 1.0
    assert lat["total"] == pytest.approx(sum(v for k, v in lat.items() if k != "total"), abs=1e-3)


def test_waypoint_steps_settle() -> None:
    """1 m steps settle within 5 cm in ≤ 2.5 s (median) with overshoot under 15 %.

    A gust may push one step out of the band after it settled, so the slowest is only
    bounded (5 s).
    """
    log = run_flight_demo("waypoints", seed=1).log
    steps = flight_metrics(log).steps
    assert {s.axis for s in steps} == {"x", "y"}
    assert len(steps) == 4
    settles = []
    for s in steps:
        assert s.metrics.overshoot_pct < 15.0
        assert s.metrics.settle_s is not None
        assert abs(s.size_m) == pytest.approx(1.0)
        settles.append(s.metrics.settle_s)
    assert float(np.median(settles)) <= 2.5
    assert max(settles) < 5.0


def _short_hover(seconds: float = 8.0) -> MissionSpec:
    return MissionSpec.hover((0.0, 0.0, 1.0), seconds=seconds)


def test_marker_occluded_for_one_second_holds_and_recovers() -> None:
    """Lost for 1 s: neutral alt-hold, then back to the hover without landing."""
    log = fly_lockstep(
        paper_arena(), [_short_hover(8.0)], seed=2, faults=(Fault("occlude", 0, 6.0, 1.0),)
    )
    kinds = _kinds(log)
    assert "lost" in kinds
    assert "recovered" in kinds
    assert kinds.index("recovered") > kinds.index("lost")
    lost = next(e for i, e in log.events if e.kind == "lost")
    assert 6.0 <= lost.t_s < 6.5
    land = next(e for i, e in log.events if e.kind == "land")
    assert land.detail == "mission complete"
    # it stayed near its spot while blind (neutral sticks drift, but not far in 1 s)
    blind = (log.t_s > 6.0) & (log.t_s < 7.0)
    drift = np.hypot(*(log.truth_m[blind, 0, :2] - [0.0, 0.0]).T)
    assert drift.max() < 0.3
    assert log.armed_end == (False,)


def test_marker_occluded_for_five_seconds_lands() -> None:
    """Lost longer than lost_land_s: the drone lands (and the mission says why)."""
    log = fly_lockstep(
        paper_arena(), [_short_hover(10.0)], seed=2, faults=(Fault("occlude", 0, 6.0, 5.0),)
    )
    land = next(e for i, e in log.events if e.kind == "land")
    assert "lost" in land.detail
    assert 8.0 < land.t_s < 9.5
    assert log.armed_end == (False,)
    assert log.truth_m[-1, 0, 2] < 0.1


def test_link_cut_failsafe_lands_and_is_reported() -> None:
    """Cut the Wi-Fi: the firmware's failsafe lands the drone; the runtime reports the link."""
    log = fly_lockstep(
        paper_arena(),
        [_short_hover(10.0)],
        seed=4,
        faults=(Fault("cut_link", 0, 6.0),),
        max_seconds=20.0,
    )
    land = next(e for i, e in log.events if e.kind == "land")
    assert "link" in land.detail
    assert log.armed_end == (False,)
    assert log.truth_m[-1, 0, 2] < 0.1


def test_drone_pushed_out_of_the_arena_lands() -> None:
    """A 2 m/s shove past tight bounds: the estimate leaves the arena and the drone lands."""
    arena = paper_arena().model_copy(
        update={"safety": {"bounds_min_m": [-0.5, -0.5, -0.2], "bounds_max_m": [0.5, 0.5, 2.0]}}
    )
    log = fly_lockstep(
        arena,
        [_short_hover(10.0)],
        seed=5,
        faults=(Fault("push", 0, 6.0, velocity_m_s=(2.0, 0.0, 0.0)),),
    )
    land = next(e for i, e in log.events if e.kind == "land")
    assert "outside" in land.detail
    assert land.t_s > 6.0
    assert log.armed_end == (False,)


def test_two_drones_fly_side_by_side() -> None:
    """Nothing assumes one drone: two hover 0.6 m apart, each holds its own setpoint."""
    result = run_flight_demo("hover", seed=6, drones=2, seconds=8.0)
    assert result.ok
    for m in result.metrics:
        assert m.hold_rms_xy_m < 0.05
    sp = result.log.setpoint_m
    both = np.all(result.log.phase == "fly", axis=1)
    assert both.sum() > 500
    offset = sp[both, 1] - sp[both, 0]
    np.testing.assert_allclose(offset, np.broadcast_to([0.6, 0.0, 0.0], offset.shape), atol=1e-9)


def test_flight_config_reads_the_arena_sections() -> None:
    """control:, estimate: and safety: sections reach the loop; omitted gains keep defaults."""
    arena = paper_arena().model_copy(
        update={"control": {"x": {"kp": 123.0}}, "safety": {"lost_land_s": 4.0}}
    )
    cfg = flight_config(arena)
    assert cfg.controller.x.kp == 123.0
    assert cfg.controller.y == flight_config(paper_arena()).controller.y
    assert cfg.safety == SafetyConfig(lost_land_s=4.0)
    assert cfg.act_delay_s == pytest.approx(0.004 + 1 / 120 + 0.001 + 0.5 / 45 + 0.04)
