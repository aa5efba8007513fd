"""The mission state machine: from a :class:`MissionSpec` to setpoints, actions and events.

One :class:`MissionRunner` flies one mission on one drone (a fleet runs one runner per
drone, each with its own spec, e.g. :meth:`MissionSpec.offset`). The runtime calls
:meth:`MissionRunner.update` once per camera frame with what it knows and carries out
the :class:`Action` it gets back; the runner never sends anything itself and keeps
no clock (times are passed in).

Phases::

    WAIT ──marker seen, preflight OK──▶ TAKEOFF ──take-off done / timeout──▶ FLY ⇄ HOLD
      │ (refused / time limit)             │                                  │
      ▼                                    └──────── safety LAND, time limit, ┤
    DONE ◀──landed / land timeout── LAND ◀───────── abort, last hold done ─────┘

- ``WAIT``: sticks idle until the marker is seen and
  :meth:`~navlab.missions.safety.SafetyMonitor.preflight` passes (a drone that
  starts outside the arena or on a flat battery never takes off).
- ``TAKEOFF``: the take-off command once, then neutral sticks while the firmware climbs.
- ``FLY``: the position controller flies to each waypoint in turn. The setpoint is the
  waypoint itself, a pure step (the paper measures step responses; no ramp). A waypoint
  is reached within its tolerance; its ``hold_s`` counts from then, then the next.
- ``FLY`` of a ``path`` mission: its waypoint 0 is the path's start; once it is held
  the :class:`~navlab.missions.path.PathFollower` (:attr:`MissionRunner.path`) moves the
  setpoint along the path with its velocity fed forward (``setpoint_velocity_m_s``),
  one ``gate`` event per gate crossed (or missed), until the drone is at the path's end,
  waypoint 1, which is then held and landed at as any last waypoint.
- ``HOLD``: marker lost (a ``HOLD`` verdict): neutral sticks with altitude hold. When
  the marker returns the mission goes back to ``FLY`` at the same waypoint. The hold
  timer *pauses* while lost: time spent blind does not count as holding the point.
- ``LAND``: the land command once, then neutral sticks until the drone reports it
  landed; then ``DONE`` (sticks idle, disarmed). Every way out of the air passes here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from navlab.estimate.platform import PlatformState
from navlab.missions.landing import LandingGuide, LandingSpec, LandingStage
from navlab.missions.path import PathFollower
from navlab.missions.safety import SafetyConfig, SafetyMonitor, SafetyStatus, Verdict
from navlab.missions.spec import MissionSpec, smoothstep

__all__ = [
    "Action",
    "EventKind",
    "MissionEvent",
    "MissionOutput",
    "MissionRunner",
    "Phase",
]

_EPS_S = 1e-9
"""Slack on hold timers so sums of frame periods reach whole seconds."""


class Phase(StrEnum):
    """Where a mission is."""

    WAIT = "wait"
    """On the ground, before take-off."""
    TAKEOFF = "takeoff"
    """The firmware's take-off is climbing."""
    FLY = "fly"
    """Position control toward the current waypoint."""
    HOLD = "hold"
    """Marker lost: neutral sticks with altitude hold."""
    LAND = "land"
    """The firmware's landing is descending."""
    DONE = "done"
    """Landed (or never took off); nothing more to do."""


class Action(StrEnum):
    """What the runtime must do with the drone's link this update."""

    IDLE = "idle"
    """Stream disarmed, idle sticks."""
    TAKEOFF = "takeoff"
    """Send the take-off command (given once)."""
    CONTROL = "control"
    """Run the position controller toward ``setpoint_m`` and send its sticks."""
    NEUTRAL = "neutral"
    """Armed, centred sticks, altitude hold."""
    LAND = "land"
    """Send the land command (given once); neutral sticks follow."""
    CUT = "cut"
    """Disarm at once (ARM box off): the touchdown on a landing platform."""


class EventKind(StrEnum):
    """Kinds of :class:`MissionEvent` (strings, so ``event.kind == "reached"`` works)."""

    TAKEOFF = "takeoff"
    AIRBORNE = "airborne"
    GOTO = "goto"
    REACHED = "reached"
    HELD = "held"
    COMPLETE = "complete"
    LOST = "lost"
    RECOVERED = "recovered"
    LAND = "land"
    ABORT = "abort"
    DONE = "done"
    ARMED = "armed"
    """The drone's telemetry reports it armed (real-time runs)."""
    DISARMED = "disarmed"
    """The drone's telemetry reports it disarmed after being armed (real-time runs)."""
    LINK_LOST = "link_lost"
    """The drone's MSP link dropped (real-time runs)."""
    LINK_BACK = "link_back"
    """The drone's MSP link reconnected (real-time runs)."""
    LINK_FAULT = "link_fault"
    """The link's writer failed internally and streamed its last good command (real time)."""
    CAMERA_STALLED = "camera_stalled"
    """No frame from the camera for longer than its timeout (real-time runs)."""
    CAMERA_BACK = "camera_back"
    """Frames arrive again after a stall (real-time runs)."""
    EMERGENCY = "emergency"
    """Emergency stop: the motors were cut (disarm) wherever the drone was."""
    SEPARATION = "separation"
    """The separation guard sent the drone away from another one that came too close."""
    DESCEND = "descend"
    """Landing on the platform: aligned above it, the descent starts."""
    TOUCHDOWN = "touchdown"
    """Landing on the platform: the touchdown was made (motors cut or land command)."""
    LANDING_ABORT = "landing_abort"
    """Landing on the platform: the attempt was aborted, the drone climbs back."""
    GIVE_UP = "give_up"
    """Landing on the platform: abandoned; the drone lands at its waypoint instead."""
    GATE = "gate"
    """Path missions: the estimate crossed a gate's plane ("gate 3: 1.2 cm from the
    centre") or left it behind without crossing it ("gate 3: missed")."""


@dataclass(frozen=True, slots=True)
class MissionEvent:
    """Something that happened in a mission, for logs and reports.

    Attributes
    ----------
    t_s : float
        Time of the update that saw it, s.
    kind : EventKind
        ``takeoff`` (command sent), ``airborne`` (take-off over), ``goto`` (new
        waypoint), ``reached``, ``held`` (its hold is over), ``complete`` (last hold
        over, no landing asked), ``lost``, ``recovered``, ``land`` (landing started),
        ``abort`` (asked by the runtime), ``done``, ``gate`` (path missions: a gate
        crossed, with its offset, or missed); in real time the runtime adds
        ``armed``, ``disarmed``, ``link_lost`` and ``link_back`` from the link.
    detail : str
        Short human detail: "waypoint 2", "outside the arena: x=2.31 m", ...
        Waypoints are numbered from 0, as ``waypoint_index``.
    """

    t_s: float
    kind: EventKind
    detail: str = ""


@dataclass(frozen=True, slots=True, eq=False)
class MissionOutput:
    """What one update asks of the runtime (compared by identity: it holds an array).

    Attributes
    ----------
    phase : Phase
        The phase after this update.
    action : Action
        What to do with the drone's link now.
    setpoint_m : ndarray of shape (3,) or None
        Target position in the world frame, m: the take-off point during ``TAKEOFF``,
        the current waypoint during ``FLY`` and ``HOLD`` (a path mission: the point on
        the path while following it), else None. The controller runs only when
        ``action`` is ``CONTROL``. Read-only.
    waypoint_index : int or None
        Index of the current waypoint during ``FLY`` and ``HOLD``, else None.
    events : tuple of MissionEvent
        Events of this update only, in order.
    setpoint_velocity_m_s : ndarray of shape (3,) or None
        Velocity of a moving setpoint (a ``timed`` mission's glide, the point running
        along a path), m/s; None when the setpoint stands still. Read-only.
    """

    phase: Phase
    action: Action
    setpoint_m: NDArray[np.float64] | None
    waypoint_index: int | None
    events: tuple[MissionEvent, ...]
    setpoint_velocity_m_s: NDArray[np.float64] | None = None


class MissionRunner:
    """Runs one mission for one drone under a safety monitor.

    Parameters
    ----------
    spec : MissionSpec
        The mission.
    safety : SafetyConfig
        Thresholds of the :class:`~navlab.missions.safety.SafetyMonitor` the runner owns.
    start_m : array_like of shape (3,)
        Where the drone stands before take-off, world frame, m; the take-off setpoint
        is ``takeoff_height_m`` above it.
    """

    def __init__(self, spec: MissionSpec, safety: SafetyConfig, *, start_m: ArrayLike) -> None:
        self._spec = spec
        self._monitor = SafetyMonitor(safety)
        start = _vector("start_m", start_m)
        self._takeoff_point = _frozen(start + np.array([0.0, 0.0, spec.takeoff_height_m]))
        self._waypoints = [_frozen(np.array(w.position_m)) for w in spec.waypoints]
        self._phase = Phase.WAIT
        self._t0_s: float | None = None
        self._last_t_s: float | None = None
        self._phase_t0_s = 0.0
        self._command_sent = False
        self._index = 0
        self._reached = False
        self._held_s = 0.0
        self._hold_from_s: float | None = None
        self._lost_at_s = 0.0
        self._complete = False
        self._timed_started = False
        self._plan_done = False
        self._land_reason: str | None = None
        self._guide: LandingGuide | None = None
        self._follower: PathFollower | None = None
        self._cut = False
        self._velocity: NDArray[np.float64] | None = None
        self._lead_s = 0.0
        self._landing_failed: str | None = None
        self._platform: PlatformState | None = None
        self._events: list[MissionEvent] = []
        self._new: list[MissionEvent] = []

    @property
    def spec(self) -> MissionSpec:
        """The mission."""
        return self._spec

    @property
    def phase(self) -> Phase:
        """The current phase."""
        return self._phase

    @property
    def completed(self) -> bool:
        """Every waypoint was reached and held (not cut short by safety, a stop or time)."""
        return self._plan_done

    @property
    def done(self) -> bool:
        """True once the mission is over (landed, or never took off)."""
        return self._phase is Phase.DONE

    @property
    def events(self) -> tuple[MissionEvent, ...]:
        """Every event so far, in order."""
        return tuple(self._events)

    @property
    def landing(self) -> LandingGuide | None:
        """The landing guide once a ``landing`` mission has started it (else None)."""
        return self._guide

    @property
    def path(self) -> PathFollower | None:
        """The path follower once a ``path`` mission has started following (else None)."""
        return self._follower

    @property
    def land_reason(self) -> str | None:
        """Why the drone landed or the mission ended early ("mission complete", ...)."""
        return self._land_reason

    def update(
        self,
        t_s: float,
        *,
        position_m: ArrayLike | None,
        since_camera_s: float,
        takeoff_done: bool,
        landed: bool,
        battery_v: float | None = None,
        link_ok: bool = True,
        link_latency_s: float | None = None,
        platform: PlatformState | None = None,
        velocity_m_s: ArrayLike | None = None,
        lead_s: float = 0.0,
    ) -> MissionOutput:
        """Advance the mission to time ``t_s``.

        Parameters
        ----------
        t_s : float
            Time, s; never decreasing from one call to the next.
        position_m : array_like of shape (3,) or None
            Estimated position, world frame, m; None when unknown.
        since_camera_s : float
            Time since a camera last saw the drone's marker, s (``inf`` if never).
        takeoff_done : bool
            The drone reports that the take-off command it was sent has finished.
        landed : bool
            The drone reports it is on the ground (land command finished, disarmed).
        battery_v : float or None
            Battery voltage, V, if a reading is available.
        link_ok : bool
            False when the command link to the drone is down.
        link_latency_s : float or None
            Measured one-way latency of the command link, s (None: not measured).
        platform : PlatformState or None
            The landing platform's estimate at ``t_s`` (``landing`` missions; None:
            not seen yet or no platform).
        velocity_m_s : array_like of shape (3,) or None
            Estimated velocity, m/s (``landing`` missions judge the touchdown with it).
        lead_s : float
            From the frame's capture to the moment a command acts, s.

        Returns
        -------
        MissionOutput
            Phase, action, setpoint and the events of this update.
        """
        self._tick(t_s)
        self._platform = platform
        self._velocity = None if velocity_m_s is None else _vector("velocity_m_s", velocity_m_s)
        self._lead_s = lead_s
        position = None if position_m is None else _vector("position_m", position_m)
        if self._phase is Phase.WAIT:
            status = self._monitor.preflight(
                since_camera_s=since_camera_s,
                position_m=position,
                battery_v=battery_v,
                link_ok=link_ok,
                link_latency_s=link_latency_s,
            )
            return self._wait(t_s, status)
        status = self._monitor.check(
            t_s,
            since_camera_s=since_camera_s,
            position_m=position,
            battery_v=battery_v,
            link_ok=link_ok,
            link_latency_s=link_latency_s,
        )
        if self._phase in (Phase.TAKEOFF, Phase.FLY, Phase.HOLD):
            if status.verdict is Verdict.LAND:
                self._begin_land(t_s, status.reason or "safety")
            elif t_s - self._start_s() >= self._spec.max_duration_s:
                self._begin_land(t_s, f"time limit of {self._spec.max_duration_s:.1f} s reached")
        if self._phase is Phase.TAKEOFF:
            out = self._takeoff(t_s, takeoff_done)
            if out is not None:
                return out
        if self._phase in (Phase.FLY, Phase.HOLD):
            out = self._fly(t_s, position, status)
            if out is not None:
                return out
        if self._phase is Phase.LAND:
            return self._land(t_s, landed)
        return self._output(Action.IDLE)

    def abort(self, t_s: float, reason: str) -> MissionOutput:
        """End the mission now (Ctrl-C, a runtime fault): land if airborne.

        Parameters
        ----------
        t_s : float
            Time, s.
        reason : str
            Why, for the events and the report.

        Returns
        -------
        MissionOutput
            ``LAND`` once if airborne (then keep calling :meth:`update` until done),
            ``IDLE`` if the drone never took off or the mission is already over.
        """
        self._tick(t_s)
        if self._phase is Phase.DONE:
            return self._output(Action.IDLE)
        self._event(t_s, EventKind.ABORT, reason)
        if self._phase is Phase.WAIT:
            return self._finish(t_s, "never took off", reason)
        if self._phase is not Phase.LAND:
            self._begin_land(t_s, reason)
        return self._land(t_s, landed=False)

    # phases ------------------------------------------------------------------------------

    def _wait(self, t_s: float, status: SafetyStatus) -> MissionOutput:
        waiting = t_s - self._start_s() < self._spec.takeoff_delay_s
        if status.verdict is Verdict.OK and not waiting:
            self._enter(Phase.TAKEOFF, t_s)
            self._command_sent = True
            self._event(t_s, EventKind.TAKEOFF)
            return self._output(Action.TAKEOFF, self._takeoff_point)
        reason = status.reason or ("waiting for its turn" if waiting else "not ready")
        if status.verdict is Verdict.LAND:
            self._event(t_s, EventKind.ABORT, reason)
            return self._finish(t_s, "never took off", reason)
        if t_s - self._start_s() >= self._spec.max_duration_s:
            limit = f"not ready within {self._spec.max_duration_s:.1f} s: {reason}"
            self._event(t_s, EventKind.ABORT, limit)
            return self._finish(t_s, "never took off", limit)
        return self._output(Action.IDLE)

    def _takeoff(self, t_s: float, takeoff_done: bool) -> MissionOutput | None:
        """Wait for the firmware's take-off; None once it hands over to ``FLY``."""
        waited_s = t_s - self._phase_t0_s
        if takeoff_done and waited_s > 0.0:
            detail = "take-off finished"
        elif waited_s >= self._spec.takeoff_timeout_s:
            detail = f"take-off not reported within {self._spec.takeoff_timeout_s:.1f} s"
        else:
            return self._output(Action.NEUTRAL, self._takeoff_point)
        self._event(t_s, EventKind.AIRBORNE, detail)
        self._enter(Phase.FLY, t_s)
        self._goto(t_s, 0)
        return None

    def _fly(
        self, t_s: float, position: NDArray[np.float64] | None, status: SafetyStatus
    ) -> MissionOutput | None:
        """Waypoints and marker loss; None when the mission turns to ``LAND``."""
        if status.verdict is Verdict.HOLD:
            if self._phase is Phase.FLY:
                self._pause_hold(t_s)
                self._lost_at_s = t_s
                self._enter(Phase.HOLD, t_s)
                self._event(t_s, EventKind.LOST, status.reason or "marker lost")
            return self._output(Action.NEUTRAL, self._hold_point(), self._index)
        if self._phase is Phase.HOLD:
            self._enter(Phase.FLY, t_s)
            self._event(
                t_s, EventKind.RECOVERED, f"marker back after {t_s - self._lost_at_s:.1f} s"
            )
            if self._reached and not self._complete:
                self._hold_from_s = t_s
        if self._spec.kind == "timed":
            return self._fly_timed(t_s, position)
        if self._guide is not None and self._landing_failed is None:
            return self._fly_landing(t_s, position)
        if self._follower is not None and not self._follower.done:
            out = self._fly_path(t_s, position)
            if out is not None:
                return out
        self._check_reached(t_s, position)
        if self._reached and not self._complete and self._hold_done(t_s):
            self._event(t_s, EventKind.HELD, f"waypoint {self._index}")
            if self._index + 1 < len(self._waypoints):
                self._goto(t_s, self._index + 1)
                if self._spec.path is not None:
                    self._follower = PathFollower(self._spec.path)
                    out = self._fly_path(t_s, position)
                    if out is not None:
                        return out
                self._check_reached(t_s, position)
            elif self._spec.kind == "landing" and self._landing_failed is not None:
                self._begin_land(t_s, self._landing_failed)
                return None
            elif self._spec.kind == "landing":
                self._guide = LandingGuide(self._spec.landing or LandingSpec())
                return self._fly_landing(t_s, position)
            elif self._spec.land_at_end:
                self._plan_done = True
                self._begin_land(t_s, "mission complete")
                return None
            else:
                self._plan_done = True
                self._complete = True
                self._hold_from_s = None
                self._event(t_s, EventKind.COMPLETE, f"holding at waypoint {self._index}")
        return self._output(Action.CONTROL, self._waypoints[self._index], self._index)

    def _fly_timed(self, t_s: float, position: NDArray[np.float64] | None) -> MissionOutput | None:
        """The setpoint on the shared clock; None when the mission turns to ``LAND``."""
        spec = self._spec
        if self._complete:
            return self._output(Action.CONTROL, self._waypoints[-1], len(self._waypoints) - 1)
        t = t_s - self._start_s() - spec.schedule_start_s
        if t < 0.0:
            return self._output(Action.CONTROL, self._takeoff_point)
        prev = self._takeoff_point
        for k, w in enumerate(spec.waypoints):
            target = self._waypoints[k]
            if k > self._index or (k == self._index and not self._timed_started):
                if k > self._index:
                    self._event(t_s, EventKind.HELD, f"waypoint {self._index}")
                self._goto(t_s, k)
                self._timed_started = True
            if k == self._index:
                self._check_reached(t_s, position)
            if t < w.move_s:
                tau = t / w.move_s
                sp = prev + smoothstep(tau) * (target - prev)
                v = 6.0 * tau * (1.0 - tau) / w.move_s * (target - prev)
                return self._output(Action.CONTROL, _frozen(sp), k, _frozen(v))
            t -= w.move_s
            if t < w.hold_s:
                return self._output(Action.CONTROL, target, k)
            t -= w.hold_s
            prev = target
        self._event(t_s, EventKind.HELD, f"waypoint {self._index}")
        self._plan_done = True
        if spec.land_at_end:
            self._begin_land(t_s, "mission complete")
            return None
        self._complete = True
        return self._output(Action.CONTROL, self._waypoints[-1], len(self._waypoints) - 1)

    def _fly_landing(
        self, t_s: float, position: NDArray[np.float64] | None
    ) -> MissionOutput | None:
        """Follow the platform down (:class:`LandingGuide`); None when it hands over to LAND."""
        guide = self._guide
        assert guide is not None
        step = guide.update(
            t_s, position, self._platform, velocity_m_s=self._velocity, lead_s=self._lead_s
        )
        kinds = {
            "descend": EventKind.DESCEND,
            "touchdown": EventKind.TOUCHDOWN,
            "abort": EventKind.LANDING_ABORT,
            "give_up": EventKind.GIVE_UP,
        }
        for kind, detail in step.events:
            self._event(t_s, kinds[kind], detail)
        if step.touchdown:
            self._plan_done = True
            spec = self._spec.landing or LandingSpec()
            self._begin_land(t_s, "landed on the platform")
            if spec.touchdown == "cut":
                self._command_sent = True
                self._cut = True
                return self._output(Action.CUT)
            return None
        if step.stage is LandingStage.GIVE_UP:
            reason = next((d for k, d in step.events if k == "give_up"), "landing abandoned")
            self._landing_failed = f"landing on the platform abandoned: {reason}"
            self._goto(t_s, self._index)
            return self._output(Action.CONTROL, self._waypoints[self._index], self._index)
        if step.setpoint_m is None:
            return self._output(Action.CONTROL, self._waypoints[self._index], self._index)
        return self._output(
            Action.CONTROL,
            _frozen(step.setpoint_m),
            self._index,
            None if step.velocity_m_s is None else _frozen(step.velocity_m_s),
        )

    def _fly_path(self, t_s: float, position: NDArray[np.float64] | None) -> MissionOutput | None:
        """Follow the path (:class:`PathFollower`); None once it is done."""
        follower = self._follower
        assert follower is not None
        step = follower.update(t_s, position)
        for crossing in step.gate_passed:
            offset_cm = crossing.offset_m * 100.0
            inside = "" if crossing.inside else ", outside the opening"
            detail = f"gate {crossing.gate.id}: {offset_cm:.1f} cm from the centre{inside}"
            self._event(t_s, EventKind.GATE, detail)
        for gate in step.gate_missed:
            self._event(t_s, EventKind.GATE, f"gate {gate.id}: missed")
        if step.done:
            return None
        return self._output(Action.CONTROL, step.setpoint_m, self._index, step.velocity_m_s)

    def _hold_point(self) -> NDArray[np.float64]:
        """Where the drone holds while its marker is lost: the setpoint it was flying to."""
        follower = self._follower
        if follower is not None and not follower.done:
            return follower.setpoint_m
        return self._waypoints[self._index]

    def _land(self, t_s: float, landed: bool) -> MissionOutput:
        if not self._command_sent:
            self._command_sent = True
            return self._output(Action.LAND)
        if landed:
            return self._finish(t_s, "landed")
        if t_s - self._phase_t0_s >= self._spec.land_timeout_s:
            limit = self._spec.land_timeout_s
            return self._finish(t_s, f"landing not confirmed within {limit:.1f} s")
        # after a touchdown by cutting the motors, the disarmed frame is streamed
        return self._output(Action.CUT if self._cut else Action.NEUTRAL)

    # helpers -----------------------------------------------------------------------------

    def _begin_land(self, t_s: float, reason: str) -> None:
        self._land_reason = reason
        self._enter(Phase.LAND, t_s)
        self._event(t_s, EventKind.LAND, reason)

    def _finish(self, t_s: float, detail: str, reason: str | None = None) -> MissionOutput:
        if reason is not None and self._land_reason is None:
            self._land_reason = reason
        self._enter(Phase.DONE, t_s)
        self._event(t_s, EventKind.DONE, detail)
        return self._output(Action.IDLE)

    def _goto(self, t_s: float, index: int) -> None:
        self._index = index
        self._reached = False
        self._held_s = 0.0
        self._hold_from_s = None
        x, y, z = self._spec.waypoints[index].position_m
        detail = f"waypoint {index} at ({x:.2f}, {y:.2f}, {z:.2f}) m"
        path = self._spec.path
        if path is not None and index == 1:
            detail += f" along the path ({path.length_m:.2f} m, {len(path.gates)} gates)"
        self._event(t_s, EventKind.GOTO, detail)

    def _check_reached(self, t_s: float, position: NDArray[np.float64] | None) -> None:
        if self._reached or position is None:
            return
        waypoint = self._spec.waypoints[self._index]
        if float(np.linalg.norm(position - self._waypoints[self._index])) <= waypoint.tolerance_m:
            self._reached = True
            self._held_s = 0.0
            self._hold_from_s = t_s
            self._event(t_s, EventKind.REACHED, f"waypoint {self._index}")

    def _pause_hold(self, t_s: float) -> None:
        if self._hold_from_s is not None:
            self._held_s += t_s - self._hold_from_s
            self._hold_from_s = None

    def _hold_done(self, t_s: float) -> bool:
        held = self._held_s + (0.0 if self._hold_from_s is None else t_s - self._hold_from_s)
        return held + _EPS_S >= self._spec.waypoints[self._index].hold_s

    def _enter(self, phase: Phase, t_s: float) -> None:
        self._phase = phase
        self._phase_t0_s = t_s
        if phase in (Phase.TAKEOFF, Phase.LAND):
            self._command_sent = False

    def _event(self, t_s: float, kind: EventKind, detail: str = "") -> None:
        event = MissionEvent(t_s, kind, detail)
        self._events.append(event)
        self._new.append(event)

    def _start_s(self) -> float:
        assert self._t0_s is not None  # set by _tick before any phase runs
        return self._t0_s

    def _tick(self, t_s: float) -> None:
        if not math.isfinite(t_s):
            raise ValueError(f"t_s must be finite, got {t_s}")
        if self._last_t_s is not None and t_s < self._last_t_s:
            raise ValueError(f"time went backwards: {t_s} s after {self._last_t_s} s")
        if self._t0_s is None:
            self._t0_s = t_s
        self._last_t_s = t_s

    def _output(
        self,
        action: Action,
        setpoint_m: NDArray[np.float64] | None = None,
        waypoint_index: int | None = None,
        setpoint_velocity_m_s: NDArray[np.float64] | None = None,
    ) -> MissionOutput:
        events = tuple(self._new)
        self._new.clear()
        return MissionOutput(
            self._phase, action, setpoint_m, waypoint_index, events, setpoint_velocity_m_s
        )


def _vector(name: str, value: ArrayLike) -> NDArray[np.float64]:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {v.shape}")
    return v


def _frozen(v: NDArray[np.float64]) -> NDArray[np.float64]:
    v = np.array(v, dtype=np.float64)
    v.flags.writeable = False
    return v
