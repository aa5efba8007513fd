"""The mission state machine, walked through synthetic flights of a kinematic drone."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest
from numpy.typing import NDArray

from navlab.missions import (
    Action,
    EventKind,
    FlightPath,
    Gate,
    MissionOutput,
    MissionRunner,
    MissionSpec,
    Phase,
    SafetyConfig,
    Waypoint,
)

DT = 0.125
"""Update period, s: a binary fraction, so times add up exactly."""


@dataclass
class FakeDrone:
    """Stands in for the firmware: climbs on take-off, flies straight, descends on land."""

    position: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    speed_m_s: float = 2.0
    takeoff_height_m: float = 1.2
    climbing: bool = False
    descending: bool = False
    takeoff_done: bool = False
    landed: bool = True

    def apply(self, out: MissionOutput) -> None:
        """Carry out one update's action for DT seconds."""
        if out.action is Action.TAKEOFF:
            self.climbing, self.landed = True, False
        elif out.action is Action.LAND:
            self.climbing, self.descending = False, True
        if self.climbing:
            self._move(np.array([*self.position[:2], self.takeoff_height_m]))
            if self.position[2] >= self.takeoff_height_m:
                self.climbing, self.takeoff_done = False, True
        elif self.descending:
            self._move(np.array([*self.position[:2], 0.0]))
            if self.position[2] <= 0.0:
                self.descending, self.landed = False, True
        elif out.action is Action.CONTROL:
            assert out.setpoint_m is not None
            self._move(out.setpoint_m)

    def _move(self, target: NDArray[np.float64]) -> None:
        step = target - self.position
        distance = float(np.linalg.norm(step))
        if distance <= self.speed_m_s * DT:
            self.position = target.copy()
        else:
            self.position = self.position + step * (self.speed_m_s * DT / distance)


@dataclass
class Flight:
    """What a flight produced: each update's time and output."""

    log: list[tuple[float, MissionOutput]]

    @property
    def events(self) -> list[tuple[float, str, str]]:
        """(t, kind, detail) of every event, in order."""
        return [(e.t_s, e.kind, e.detail) for _, out in self.log for e in out.events]

    def kinds(self) -> list[str]:
        """Kinds of every event, in order."""
        return [kind for _, kind, _ in self.events]

    def when(self, kind: str, detail: str | None = None) -> float:
        """Time of the first event of that kind (and detail)."""
        return next(t for t, k, d in self.events if k == kind and detail in (None, d))

    def detail(self, kind: str) -> str:
        """Detail of the first event of that kind."""
        return next(d for _, k, d in self.events if k == kind)

    def actions(self) -> list[Action]:
        """Every update's action."""
        return [out.action for _, out in self.log]


def fly(
    runner: MissionRunner,
    drone: FakeDrone,
    *,
    until_s: float = 200.0,
    hidden: Callable[[float], bool] = lambda t: False,
    battery: Callable[[float], float | None] = lambda t: 4.0,
    place: Callable[[float, NDArray[np.float64]], NDArray[np.float64]] | None = None,
) -> Flight:
    """Run the runner against the fake drone until done or ``until_s``."""
    log: list[tuple[float, MissionOutput]] = []
    last_seen = -math.inf
    k = 0
    while (t := k * DT) <= until_s and not runner.done:
        if place is not None:
            drone.position = place(t, drone.position)
        if not hidden(t):
            last_seen = t
        out = runner.update(
            t,
            position_m=drone.position.copy(),  # the estimator coasts while the marker is hidden
            since_camera_s=t - last_seen,
            takeoff_done=drone.takeoff_done,
            landed=drone.landed,
            battery_v=battery(t),
        )
        log.append((t, out))
        drone.apply(out)
        k += 1
    return Flight(log)


def runner_for(spec: MissionSpec, safety: SafetyConfig | None = None) -> MissionRunner:
    return MissionRunner(spec, safety or SafetyConfig(), start_m=(0.0, 0.0, 0.0))


def test_hover_timeline() -> None:
    """Take-off, fly to the point, hold hover_s, land, done: events and actions in order."""
    spec = MissionSpec.hover((0.0, 0.0, 1.0), seconds=20.0)
    runner = runner_for(spec)
    flight = fly(runner, FakeDrone())
    assert flight.kinds() == [
        "takeoff",
        "airborne",
        "goto",
        "reached",
        "held",
        "land",
        "done",
    ]
    assert flight.events[0] == (0.0, "takeoff", "")
    assert flight.when("held") - flight.when("reached") == pytest.approx(20.0)
    assert flight.when("land") == flight.when("held")
    assert flight.detail("land") == "mission complete"
    assert flight.detail("done") == "landed"
    actions = flight.actions()
    assert actions.count(Action.TAKEOFF) == 1
    assert actions[0] is Action.TAKEOFF
    assert actions.count(Action.LAND) == 1
    assert actions[-1] is Action.IDLE
    # between the commands: neutral while climbing, control while flying, neutral landing
    first_control = actions.index(Action.CONTROL)
    assert set(actions[1:first_control]) == {Action.NEUTRAL}
    land = actions.index(Action.LAND)
    assert set(actions[first_control:land]) == {Action.CONTROL}
    assert set(actions[land + 1 : -1]) == {Action.NEUTRAL}
    assert runner.done
    assert runner.phase is Phase.DONE
    assert runner.land_reason == "mission complete"
    assert [(e.t_s, e.kind, e.detail) for e in runner.events] == flight.events
    assert all(isinstance(e.kind, EventKind) for e in runner.events)


def test_outputs_carry_phase_setpoint_and_index() -> None:
    """Take-off reports the point above the start; flight the waypoint; landing none."""
    runner = MissionRunner(MissionSpec.hover(), SafetyConfig(), start_m=(0.3, -0.2, 0.0))
    drone = FakeDrone(position=np.array([0.3, -0.2, 0.0]))
    flight = fly(runner, drone)
    by_phase: dict[Phase, MissionOutput] = {}
    for _, out in flight.log:
        by_phase.setdefault(out.phase, out)
    takeoff = by_phase[Phase.TAKEOFF]
    assert takeoff.setpoint_m is not None
    np.testing.assert_allclose(takeoff.setpoint_m, [0.3, -0.2, 1.0])
    assert takeoff.waypoint_index is None
    fly_out = by_phase[Phase.FLY]
    assert fly_out.setpoint_m is not None
    np.testing.assert_allclose(fly_out.setpoint_m, [0.0, 0.0, 1.0])
    assert fly_out.waypoint_index == 0
    assert not fly_out.setpoint_m.flags.writeable
    assert by_phase[Phase.LAND].setpoint_m is None
    assert by_phase[Phase.DONE].setpoint_m is None


def test_waits_for_the_marker_before_take_off() -> None:
    """No take-off until the marker is seen; then the take-off command goes out."""
    runner = runner_for(MissionSpec.hover())
    out = runner.update(
        0.0, position_m=None, since_camera_s=math.inf, takeoff_done=False, landed=True
    )
    assert (out.phase, out.action, out.events) == (Phase.WAIT, Action.IDLE, ())
    out = runner.update(
        0.5, position_m=(0, 0, 0), since_camera_s=0.0, takeoff_done=False, landed=True
    )
    assert (out.phase, out.action) == (Phase.TAKEOFF, Action.TAKEOFF)


def test_refuses_to_take_off_outside_the_arena() -> None:
    """A drone that starts outside the arena never takes off; the mission ends."""
    runner = runner_for(MissionSpec.hover())
    out = runner.update(
        0.0, position_m=(2.5, 0, 0), since_camera_s=0.0, takeoff_done=False, landed=True
    )
    assert (out.phase, out.action) == (Phase.DONE, Action.IDLE)
    assert [(e.kind, e.detail) for e in out.events] == [
        ("abort", "outside the arena: x=2.50 m"),
        ("done", "never took off"),
    ]
    assert runner.land_reason == "outside the arena: x=2.50 m"


def test_waypoints_in_order_with_pure_step_setpoints() -> None:
    """Each waypoint is reached, held hold_s, then the next; setpoints are the points."""
    spec = MissionSpec.paper_steps()
    flight = fly(runner_for(spec), FakeDrone())
    reached = [d for _, k, d in flight.events if k == "reached"]
    assert reached == [f"waypoint {i}" for i in range(4)]
    gotos = [d for _, k, d in flight.events if k == "goto"]
    assert gotos[1] == "waypoint 1 at (1.00, 0.00, 1.00) m"
    for i in range(4):
        held = flight.when("held", f"waypoint {i}") - flight.when("reached", f"waypoint {i}")
        assert held == pytest.approx(5.0)
    targets = {
        tuple(out.setpoint_m)
        for _, out in flight.log
        if out.action is Action.CONTROL and out.setpoint_m is not None
    }
    assert targets == {w.position_m for w in spec.waypoints}
    indices = [out.waypoint_index for _, out in flight.log if out.phase is Phase.FLY]
    assert None not in indices
    assert indices == sorted(i for i in indices if i is not None)
    assert flight.kinds()[-2:] == ["land", "done"]


def test_tolerance_decides_when_a_waypoint_is_reached() -> None:
    """Parked 6 cm off a 5 cm-tolerance point never reaches it; 4 cm off does."""
    spec = MissionSpec("t", "waypoints", (Waypoint((0.0, 0.0, 1.0), tolerance_m=0.05, hold_s=1.0),))

    def parked(offset_m: float) -> Flight:
        drone = FakeDrone(speed_m_s=0.0, takeoff_done=True)
        return fly(
            runner_for(spec),
            drone,
            until_s=20.0,
            place=lambda t, p: np.array([offset_m, 0.0, 1.0 if t > 0 else 0.0]),
        )

    assert "reached" not in parked(0.06).kinds()
    near = parked(0.04)
    assert near.kinds()[:5] == ["takeoff", "airborne", "goto", "reached", "held"]


def test_hold_counts_from_reaching_even_through_overshoot() -> None:
    """Leaving the tolerance after reaching does not restart the hold."""
    spec = MissionSpec("o", "waypoints", (Waypoint((0.0, 0.0, 1.0), hold_s=2.0),))

    def overshoot(t: float, p: NDArray[np.float64]) -> NDArray[np.float64]:
        if t < 1.0:
            return np.array([0.0, 0.0, 0.0])
        return np.array([0.0 if t < 1.5 else 0.3, 0.0, 1.0])  # reached at 1.0, then off by 0.3 m

    flight = fly(runner_for(spec), FakeDrone(speed_m_s=0.0, takeoff_done=True), place=overshoot)
    assert flight.when("reached") == 1.0
    assert flight.when("held") == 3.0


def test_short_occlusion_holds_then_flies_on() -> None:
    """Marker hidden 1 s during a hold: HOLD with neutral sticks, back to FLY, hold paused."""
    spec = MissionSpec.hover(seconds=10.0)
    hidden_from = 8.0
    flight = fly(runner_for(spec), FakeDrone(), hidden=lambda t: hidden_from <= t < hidden_from + 1)
    kinds = flight.kinds()
    assert kinds == [
        "takeoff",
        "airborne",
        "goto",
        "reached",
        "lost",
        "recovered",
        "held",
        "land",
        "done",
    ]
    lost, back = flight.when("lost"), flight.when("recovered")
    assert lost == hidden_from + 0.125  # first update more than lost_hold_s (0.2 s) blind
    assert back == hidden_from + 1.0
    held_outputs = [out for t, out in flight.log if lost <= t < back]
    assert {(o.phase, o.action) for o in held_outputs} == {(Phase.HOLD, Action.NEUTRAL)}
    assert all(o.waypoint_index == 0 for o in held_outputs)
    # the hold timer paused while blind
    assert flight.when("held") - flight.when("reached") == pytest.approx(10.0 + (back - lost))
    assert flight.detail("land") == "mission complete"


def test_long_occlusion_lands_and_stays_landing() -> None:
    """Marker hidden 5 s: HOLD, then LAND after lost_land_s, latched when it comes back."""
    spec = MissionSpec.hover(seconds=30.0)
    hidden_from = 8.0
    flight = fly(runner_for(spec), FakeDrone(), hidden=lambda t: hidden_from <= t < hidden_from + 5)
    assert flight.kinds() == ["takeoff", "airborne", "goto", "reached", "lost", "land", "done"]
    assert flight.when("land") == hidden_from + 2.5  # first update lost > 2.5 s (2.625 s)
    land_detail = flight.detail("land")
    assert land_detail == "marker lost for 2.6 s"
    after = [out for t, out in flight.log if t >= flight.when("land")]
    assert after[0].action is Action.LAND
    assert all(o.phase in (Phase.LAND, Phase.DONE) for o in after)
    assert sum(o.action is Action.LAND for o in after) == 1
    assert "recovered" not in flight.kinds()


def test_out_of_bounds_lands() -> None:
    """Leaving the arena box lands the drone with a reason naming the axis."""
    spec = MissionSpec("far", "waypoints", (Waypoint((1.9, 0.0, 1.0)),))
    safety = SafetyConfig(bounds_max_m=(1.5, 1.6, 2.5))
    flight = fly(runner_for(spec, safety), FakeDrone())
    assert "reached" not in flight.kinds()
    t_land = flight.when("land")
    detail = flight.detail("land")
    assert detail.startswith("outside the arena: x=1.")
    assert [out.setpoint_m for t, out in flight.log if t == t_land] == [None]
    assert flight.kinds()[-1] == "done"


def test_low_battery_is_debounced() -> None:
    """A 0.5 s sag keeps flying; a sustained low battery lands after the debounce."""
    spec = MissionSpec.hover(seconds=30.0)

    def sag(t: float) -> float:
        return 3.1 if 6.0 <= t < 6.5 else (3.2 if t >= 12.0 else 3.9)

    flight = fly(runner_for(spec), FakeDrone(), battery=sag)
    assert flight.when("land") == 13.0
    assert flight.detail("land") == "battery low: 3.20 V"


def test_abort_lands_once_then_finishes() -> None:
    """abort() in flight sends LAND once; the next updates wait for the landing."""
    runner = runner_for(MissionSpec.hover())
    drone = FakeDrone()
    flight = fly(runner, drone, until_s=6.0)
    assert runner.phase is Phase.FLY
    out = runner.abort(6.1, "interrupted (Ctrl-C)")
    assert (out.phase, out.action) == (Phase.LAND, Action.LAND)
    assert [(e.kind, e.detail) for e in out.events] == [
        ("abort", "interrupted (Ctrl-C)"),
        ("land", "interrupted (Ctrl-C)"),
    ]
    drone.apply(out)
    again = runner.abort(6.2, "second Ctrl-C")
    assert again.action is Action.NEUTRAL
    assert [e.kind for e in again.events] == ["abort"]
    t = 6.25
    while not runner.done:
        out = runner.update(
            t, position_m=drone.position, since_camera_s=0.0, takeoff_done=True, landed=drone.landed
        )
        drone.apply(out)
        t += DT
        assert out.action in (Action.NEUTRAL, Action.IDLE)
    assert runner.land_reason == "interrupted (Ctrl-C)"
    assert runner.abort(t, "late").events == ()
    assert flight.kinds()[0] == "takeoff"


def test_abort_before_take_off_ends_without_landing() -> None:
    """abort() on the ground ends the mission at once with idle sticks."""
    runner = runner_for(MissionSpec.hover())
    out = runner.abort(0.0, "user quit")
    assert (out.phase, out.action) == (Phase.DONE, Action.IDLE)
    assert [e.kind for e in out.events] == ["abort", "done"]


def test_time_limit_lands() -> None:
    """Reaching max_duration_s lands, even when the waypoint is never reached."""
    spec = MissionSpec.hover(seconds=5.0, max_duration_s=15.0)
    drone = FakeDrone(speed_m_s=0.0, takeoff_done=True)  # stuck 0.5 m off the point
    flight = fly(runner_for(spec), drone, place=lambda t, p: np.array([0.0, 0.5, 1.0]))
    assert flight.when("land") == 15.0
    assert flight.detail("land") == "time limit of 15.0 s reached"


def test_take_off_timeout_flies_on() -> None:
    """If the drone never reports its take-off finished, the mission flies on after the timeout."""
    spec = MissionSpec.hover()
    runner = runner_for(spec)
    flight = fly(runner, FakeDrone(speed_m_s=0.1, takeoff_height_m=5.0), until_s=7.0)
    t_air = flight.when("airborne")
    assert t_air == spec.takeoff_timeout_s
    assert flight.detail("airborne") == ("take-off not reported within 6.0 s")


def test_stale_take_off_report_is_ignored_on_the_first_update() -> None:
    """takeoff_done already true when the command goes out does not skip the climb."""
    runner = runner_for(MissionSpec.hover())
    out = runner.update(
        0.0, position_m=(0, 0, 0), since_camera_s=0.0, takeoff_done=True, landed=True
    )
    assert out.phase is Phase.TAKEOFF
    out = runner.update(
        0.1, position_m=(0, 0, 0.1), since_camera_s=0.0, takeoff_done=True, landed=False
    )
    assert out.phase is Phase.FLY


def test_keep_holding_when_not_landing_at_the_end() -> None:
    """land_at_end=False keeps control at the last waypoint until the time limit."""
    spec = MissionSpec.hover(seconds=5.0, land_at_end=False, max_duration_s=30.0)
    flight = fly(runner_for(spec), FakeDrone())
    assert "complete" in flight.kinds()
    t_complete, t_land = flight.when("complete"), flight.when("land")
    between = [out for t, out in flight.log if t_complete <= t < t_land]
    assert {(o.phase, o.action) for o in between} == {(Phase.FLY, Action.CONTROL)}
    assert t_land == 30.0


def test_land_timeout_ends_the_mission() -> None:
    """A landing never confirmed ends after land_timeout_s."""
    spec = MissionSpec.hover(seconds=2.0)
    drone = FakeDrone()
    drone_apply = drone.apply

    def never_lands(out: MissionOutput) -> None:
        drone_apply(out)
        drone.landed = False

    drone.apply = never_lands  # type: ignore[method-assign]
    flight = fly(runner_for(spec), drone)
    assert flight.when("done") - flight.when("land") == spec.land_timeout_s
    assert flight.events[-1][2] == "landing not confirmed within 35.0 s"


def test_time_must_not_go_backwards() -> None:
    """An update earlier than the previous one is a ValueError."""
    runner = runner_for(MissionSpec.hover())
    runner.update(1.0, position_m=None, since_camera_s=math.inf, takeoff_done=False, landed=True)
    with pytest.raises(ValueError, match="backwards"):
        runner.update(
            0.5, position_m=None, since_camera_s=math.inf, takeoff_done=False, landed=True
        )


def test_two_drones_fly_their_own_offset_missions() -> None:
    """One runner per drone, each with an offset copy of the mission, fly independently."""
    base = MissionSpec.hover(seconds=3.0)
    flights = []
    for dx in (0.0, 0.6):
        runner = MissionRunner(base.offset(dx), SafetyConfig(), start_m=(dx, 0.0, 0.0))
        flights.append(fly(runner, FakeDrone(position=np.array([dx, 0.0, 0.0]))))
    for dx, flight in zip((0.0, 0.6), flights, strict=True):
        assert flight.kinds()[-1] == "done"
        goto = flight.detail("goto")
        assert goto == f"waypoint 0 at ({dx:.2f}, 0.00, 1.00) m"


def _hoops_spec(**kwargs: float) -> MissionSpec:
    """3 m along x at 1 m height through hoops 1 and 2 at x = -0.5 and x = 0.5."""
    points = np.c_[np.linspace(-1.5, 1.5, 151), np.zeros(151), np.ones(151)]
    gates = (Gate((-0.5, 0.0, 1.0), (1, 0, 0), 0.1, 1), Gate((0.5, 0.0, 1.0), (1, 0, 0), 0.1, 2))
    return MissionSpec.along_path(FlightPath(points, gates), **kwargs)  # type: ignore[arg-type]


def test_path_mission_flies_the_gates_in_order_then_lands() -> None:
    """To the path's start, along it (gate events in order), hold its end, land."""
    spec = _hoops_spec()
    assert spec.path is not None
    follow = spec.path.follow
    assert runner_for(spec).path is None  # until it starts following
    runner = runner_for(spec)
    flight = fly(runner, FakeDrone())
    assert flight.kinds() == [
        "takeoff",
        "airborne",
        "goto",
        "reached",
        "held",
        "goto",
        "gate",
        "gate",
        "reached",
        "held",
        "land",
        "done",
    ]
    gates = [d for _, k, d in flight.events if k == "gate"]
    assert gates == ["gate 1: 0.0 cm from the centre", "gate 2: 0.0 cm from the centre"]
    assert flight.when(
        "goto", "waypoint 1 at (1.50, 0.00, 1.00) m along the path (3.00 m, 2 gates)"
    )
    assert flight.when("gate") < flight.when("reached", "waypoint 1")
    assert flight.when("held", "waypoint 1") - flight.when("reached", "waypoint 1") == 3.0
    assert flight.detail("land") == "mission complete"
    assert runner.completed
    assert runner.path is not None
    assert runner.path.done
    assert [c.gate.id for c in runner.path.crossings] == [1, 2]
    following = [
        out
        for t, out in flight.log
        if flight.when("held") < t < flight.when("reached", "waypoint 1")
    ]
    assert {(o.phase, o.action, o.waypoint_index) for o in following} == {
        (Phase.FLY, Action.CONTROL, 1)
    }
    for out in following:
        assert out.setpoint_m is not None
        assert out.setpoint_velocity_m_s is not None
        np.testing.assert_allclose(out.setpoint_m[1:], [0.0, 1.0])
        assert out.setpoint_velocity_m_s[0] <= follow.speed_m_s
    xs = [float(out.setpoint_m[0]) for out in following if out.setpoint_m is not None]
    assert xs == sorted(xs)
    assert xs[-1] == pytest.approx(1.5, abs=0.01)
    # the path took about its nominal time
    took = flight.when("reached", "waypoint 1") - flight.when("held")
    assert took == pytest.approx(spec.path.duration_s(), abs=0.5)


def test_marker_loss_on_the_path_holds_the_path_setpoint() -> None:
    """Lost mid-path: HOLD at the setpoint on the path; back: the path goes on from there."""
    spec = _hoops_spec()
    start = fly(runner_for(spec), FakeDrone()).when("held")
    hidden_from = start + 3.0
    runner = runner_for(spec)
    flight = fly(runner, FakeDrone(), hidden=lambda t: hidden_from <= t < hidden_from + 1.0)
    lost, back = flight.when("lost"), flight.when("recovered")
    held = [out for t, out in flight.log if lost <= t < back]
    assert {(o.phase, o.action, o.waypoint_index) for o in held} == {
        (Phase.HOLD, Action.NEUTRAL, 1)
    }
    before = next(out for t, out in reversed(flight.log) if t < lost)
    assert before.setpoint_m is not None
    for out in held:
        assert out.setpoint_m is not None
        np.testing.assert_array_equal(out.setpoint_m, before.setpoint_m)
    after = next(out for t, out in flight.log if t > back)
    assert after.setpoint_m is not None
    assert 0.0 <= after.setpoint_m[0] - before.setpoint_m[0] <= 0.13
    assert [d for _, k, d in flight.events if k == "gate"] == [
        "gate 1: 0.0 cm from the centre",
        "gate 2: 0.0 cm from the centre",
    ]
    assert flight.detail("land") == "mission complete"


def test_time_limit_on_the_path_lands_there() -> None:
    """Held back by a wall of wind at x = 0, the drone runs out of time and lands there."""
    spec = _hoops_spec(max_duration_s=20.0)
    flight = fly(
        runner_for(spec), FakeDrone(), place=lambda t, p: np.array([min(p[0], 0.0), *p[1:]])
    )
    assert flight.detail("land") == "time limit of 20.0 s reached"
    assert [d for _, k, d in flight.events if k == "gate"] == ["gate 1: 0.0 cm from the centre"]
    last = next(out for t, out in reversed(flight.log) if out.phase is Phase.FLY)
    assert last.setpoint_m is not None
    assert spec.path is not None
    assert last.setpoint_m[0] == pytest.approx(spec.path.follow.gate_lookahead_m)
    assert last.setpoint_velocity_m_s is not None
    np.testing.assert_array_equal(last.setpoint_velocity_m_s, np.zeros(3))  # waiting
