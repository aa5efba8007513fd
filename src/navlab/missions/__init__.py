"""Missions: setpoint generators with events, and the safety supervisor they run under.

A :class:`MissionSpec` describes what to fly (hover, waypoints, a planned path through
hoops, a :class:`FlightPath` flown by a :class:`PathFollower`; :func:`load_mission`
reads one from YAML). A :class:`MissionRunner` turns it, update by update, into a
:class:`MissionOutput`: the phase, the :class:`Action` for the drone's link, the
setpoint for the position controller and the events. Every update passes through a
:class:`SafetyMonitor` (marker lost → hold, then land; outside the arena, low battery,
link lost → land), and every way out of the air goes through a landing.

One runner flies one drone; a fleet runs one runner per drone, each with its own spec
(:meth:`MissionSpec.offset`), or a formation (:class:`FormationSpec`, planned by
:meth:`FormationSpec.plan` into one ``timed`` spec per drone on a shared clock).
Nothing here imports the simulator or the runtime.
"""

from navlab.missions.course import CourseMission, load_course_mission
from navlab.missions.formation import (
    PATTERNS,
    FormationError,
    FormationPlan,
    FormationSpec,
    FormationStep,
    Pattern,
    load_flight,
    min_pairwise_separation,
    transition_separation,
)
from navlab.missions.landing import LandingGuide, LandingSpec, LandingStage, LandingStep
from navlab.missions.path import (
    FlightPath,
    FollowSpec,
    FollowStep,
    Gate,
    GateCrossing,
    PathFollower,
)
from navlab.missions.runner import (
    Action,
    EventKind,
    MissionEvent,
    MissionOutput,
    MissionRunner,
    Phase,
)
from navlab.missions.safety import SafetyConfig, SafetyMonitor, SafetyStatus, Verdict
from navlab.missions.spec import MissionKind, MissionSpec, Waypoint, load_mission

__all__ = [
    "PATTERNS",
    "Action",
    "CourseMission",
    "EventKind",
    "FlightPath",
    "FollowSpec",
    "FollowStep",
    "FormationError",
    "FormationPlan",
    "FormationSpec",
    "FormationStep",
    "Gate",
    "GateCrossing",
    "LandingGuide",
    "LandingSpec",
    "LandingStage",
    "LandingStep",
    "MissionEvent",
    "MissionKind",
    "MissionOutput",
    "MissionRunner",
    "MissionSpec",
    "PathFollower",
    "Pattern",
    "Phase",
    "SafetyConfig",
    "SafetyMonitor",
    "SafetyStatus",
    "Verdict",
    "Waypoint",
    "load_course_mission",
    "load_flight",
    "load_mission",
    "min_pairwise_separation",
    "transition_separation",
]
