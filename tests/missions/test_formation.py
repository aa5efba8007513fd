"""Formations: the paper's definitions exactly, separation proven, timed missions, files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from navlab.errors import InputError
from navlab.missions import (
    PATTERNS,
    Action,
    FormationError,
    FormationSpec,
    MissionOutput,
    MissionRunner,
    MissionSpec,
    Phase,
    SafetyConfig,
    Waypoint,
    load_flight,
    transition_separation,
)
from navlab.sim.fleet import grid_positions

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _starts(n: int) -> np.ndarray:
    return grid_positions(n, spacing_m=0.6)


def test_rotation_is_the_papers_formula() -> None:
    """X = r·sin(a·10° + 120°·w), y = r·cos(a·10° + 120°·w) for w = 0, 1, 2."""
    plan = FormationSpec("rotation", radius_m=0.7, seconds=20.0).plan(_starts(3))
    r = 0.7
    slots = [step.slots_m for step in plan.steps]
    # which drone took which wc_id at the first step
    first = slots[0]
    roles = []
    for k in range(3):
        angles = [math.radians(120.0 * w) for w in range(3)]
        d = [np.hypot(first[k, 0] - r * math.sin(a), first[k, 1] - r * math.cos(a)) for a in angles]
        roles.append(int(np.argmin(d)))
    assert sorted(roles) == [0, 1, 2]
    for a, s in enumerate(slots):
        for k, w in enumerate(roles):
            ang = math.radians(a * 10.0 + 120.0 * w)
            assert s[k, 0] == pytest.approx(r * math.sin(ang), abs=1e-9)
            assert s[k, 1] == pytest.approx(r * math.cos(ang), abs=1e-9)
            assert s[k, 2] == pytest.approx(1.0)


def test_circle_with_one_drone_is_the_papers_traversal() -> None:
    """dist_apart = wc_id = 0: 36 setpoints 10° apart, x = r sin(a·10°), y = r cos(a·10°)."""
    plan = FormationSpec("circle", radius_m=0.5, move_s=1.0, hold_s=1.0, seconds=80.0).plan(
        _starts(1)
    )
    xy = np.array([s.slots_m[0, :2] for s in plan.steps[:36]])
    a = np.radians(10.0 * np.arange(36))
    np.testing.assert_allclose(xy, np.column_stack([0.5 * np.sin(a), 0.5 * np.cos(a)]), atol=1e-9)


def test_square_two_opposite_vertices_and_a_centre() -> None:
    plan = FormationSpec("square", radius_m=0.7, seconds=20.0).plan(_starts(3))
    h = 0.7 / math.sqrt(2.0)
    for step in plan.steps:
        xy = step.slots_m[:, :2]
        norms = sorted(np.linalg.norm(xy, axis=1).tolist())
        assert norms[0] == pytest.approx(0.0, abs=1e-9)  # one holds the centre
        assert norms[1:] == pytest.approx([0.7, 0.7])
        movers = xy[np.linalg.norm(xy, axis=1) > 0.1]
        np.testing.assert_allclose(movers[0], -movers[1], atol=1e-9)  # opposite vertices
        assert np.allclose(np.abs(movers), h)


@pytest.mark.parametrize("pattern", PATTERNS)
def test_every_pattern_keeps_its_separation_on_every_glide(pattern: str) -> None:
    """The plan's separation holds at every slot and all along every synchronised glide."""
    n = {"circle": 1, "rotation": 3, "square": 3}.get(pattern, 6)
    spec = FormationSpec(pattern, spacing_m=0.45, radius_m=0.7, seconds=20.0)  # type: ignore[arg-type]
    plan = spec.plan(_starts(n), bounds_min_m=(-2, -1.6, -0.2), bounds_max_m=(2, 1.6, 2.5))
    need = spec.min_separation_m + spec.tracking_margin_m
    prev = plan.setpoints_m(0.0)
    for step in plan.steps:
        assert transition_separation(prev, step.slots_m) >= need - 1e-9
        prev = step.slots_m
    # sampled on the shared clock as well
    for t in np.arange(0.0, plan.duration_s, 0.05):
        sp = plan.setpoints_m(float(t))
        if n > 1:
            d = np.linalg.norm(sp[:, None] - sp[None], axis=2) + np.eye(n) * 9
            assert d.min() >= min(need, 0.6) - 1e-9


def test_glide_speed_is_bounded() -> None:
    plan = FormationSpec("crossing", seconds=20.0).plan(_starts(10))
    for step in plan.steps:
        assert step.move_s >= 2.0
    prev = plan.setpoints_m(0.0)
    t = np.arange(0.0, plan.duration_s, 0.01)
    for k in range(1, len(t)):
        sp = plan.setpoints_m(float(t[k]))
        v = np.linalg.norm(sp - prev, axis=1).max() / 0.01
        assert v <= 0.5 + 1e-6
        prev = sp


def test_crossing_rows_swap_sides_between_each_other() -> None:
    plan = FormationSpec("crossing", seconds=20.0).plan(_starts(10))
    a, b = plan.steps[0].slots_m, plan.steps[1].slots_m
    np.testing.assert_allclose(b[:, 1], -a[:, 1])  # every drone changes sides
    np.testing.assert_allclose(b[:, 0], a[:, 0])  # straight across, no re-assignment


def test_slots_are_assigned_for_least_travel() -> None:
    """From a grid to a line and back: no two glides cross (CAPT), total travel minimal."""
    plan = FormationSpec("line", spacing_m=0.45, seconds=10.0).plan(_starts(6))
    a, b = plan.steps[0].slots_m, plan.steps[1].slots_m
    travel = np.sum((b - a) ** 2)
    rng = np.random.default_rng(0)
    for _ in range(200):
        perm = rng.permutation(6)
        assert np.sum((b[perm] - a) ** 2) >= travel - 1e-9


@pytest.mark.parametrize(
    ("spec", "n", "match"),
    [
        (FormationSpec("square"), 5, "2 or 3 drones"),
        (FormationSpec("crossing"), 5, "even number"),
        (FormationSpec("line", spacing_m=0.6), 10, "outside the arena"),
        (FormationSpec("circle", radius_m=0.3), 10, "minimum separation"),
    ],
)
def test_infeasible_formations_are_refused(spec: FormationSpec, n: int, match: str) -> None:
    with pytest.raises(FormationError, match=match):
        spec.plan(
            grid_positions(n, spacing_m=0.6),
            bounds_min_m=(-2, -1.6, -0.2),
            bounds_max_m=(2, 1.6, 2.5),
        )


def test_start_positions_too_close_are_refused() -> None:
    with pytest.raises(FormationError, match="start positions"):
        FormationSpec("grid").plan(grid_positions(4, spacing_m=0.2))


def test_unknown_pattern() -> None:
    with pytest.raises(FormationError, match="pattern must be one of"):
        FormationSpec("spiral")  # type: ignore[arg-type]


def test_missions_take_off_and_land_in_sequence() -> None:
    plan = FormationSpec("grid", spacing_m=0.45, seconds=10.0).plan(_starts(4))
    missions = plan.missions()
    assert [m.takeoff_delay_s for m in missions] == [0.0, 1.0, 2.0, 3.0]
    last_holds = [m.waypoints[-1].hold_s for m in missions]
    assert np.diff(last_holds) == pytest.approx([1.5, 1.5, 1.5])
    assert all(m.kind == "timed" and m.schedule_start_s == plan.schedule_start_s for m in missions)


def _run(spec: MissionSpec, times: np.ndarray) -> list[MissionOutput]:
    runner = MissionRunner(spec, SafetyConfig(), start_m=(0.0, 0.0, 0.0))
    outs = []
    for t in times:
        pos = (0.0, 0.0, 1.0)
        outs.append(
            runner.update(
                float(t), position_m=pos, since_camera_s=0.0, takeoff_done=t > 1.0, landed=False
            )
        )
    return outs


def test_timed_mission_glides_on_the_clock() -> None:
    """The setpoint leaves at the scheduled time and glides with 3τ² − 2τ³; velocity fed."""
    spec = MissionSpec(
        name="t",
        kind="timed",
        waypoints=(Waypoint((1.0, 0.0, 1.0), hold_s=1.0, move_s=2.0),),
        schedule_start_s=4.0,
        takeoff_delay_s=0.5,
    )
    times = np.arange(0.0, 10.0, 0.05)
    outs = _run(spec, times)
    assert outs[0].action == Action.IDLE  # waiting for its turn
    assert any(o.action == Action.TAKEOFF for o in outs[10:12])
    at = {round(float(t), 2): o for t, o in zip(times, outs, strict=True)}
    assert at[3.5].setpoint_m is not None
    assert at[3.5].setpoint_m[0] == pytest.approx(0.0)
    half = at[5.0].setpoint_m
    assert half is not None
    assert half[0] == pytest.approx(0.5)  # half way at half time
    v = at[5.0].setpoint_velocity_m_s
    assert v is not None
    assert v[0] == pytest.approx(0.75)
    there = at[6.5].setpoint_m
    assert there is not None
    assert there[0] == pytest.approx(1.0)
    assert at[6.5].setpoint_velocity_m_s is None
    assert at[7.5].phase is Phase.LAND


def test_formation_files_load_and_bad_ones_name_the_field(tmp_path: Path) -> None:
    for path in sorted((EXAMPLES / "missions").glob("formation_*.yaml")):
        spec = load_flight(path)
        assert isinstance(spec, FormationSpec)
        assert path.stem.endswith(spec.pattern)
    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: formation\npattern: spiral\n")
    with pytest.raises(InputError, match="pattern"):
        load_flight(bad)
    bad.write_text("kind: formation\npattern: grid\nspacing: 0.5\n")
    with pytest.raises(InputError, match="spacing_m"):
        load_flight(bad)


def test_seconds_count_from_the_end_of_the_first_glide() -> None:
    spec = FormationSpec("grid", spacing_m=0.45, seconds=15.0)
    plan = spec.plan(_starts(4))
    flown = [s.hold_s for s in plan.steps] + [s.move_s for s in plan.steps[1:]]
    assert sum(flown) >= 15.0
    assert sum(flown) - plan.steps[-1].hold_s - plan.steps[-1].move_s < 15.0
