"""Mission descriptions: waypoints to fly and hold, and how they are read from YAML.

A :class:`MissionSpec` is a plain value: where to fly (world frame, z up, metres),
how long to hold each point (seconds), and the limits of the flight. It says nothing
about how the drone gets there; :class:`~navlab.missions.runner.MissionRunner` turns
it into setpoints and events, and the position controller flies them.

Mission files (YAML, or JSON, which is YAML too) hold the fields of
:class:`MissionSpec`; :func:`load_mission` validates them with a pydantic model and
fails with one :class:`~navlab.errors.InputError` naming the file and the field::

    name: paper steps            # optional, default the file name without suffix
    kind: waypoints              # or hover (one waypoint, held for hover_s)
    waypoints:
      - {position_m: [0.0, 0.0, 1.0], hold_s: 5.0}
      - {position_m: [1.0, 0.0, 1.0], hold_s: 5.0, tolerance_m: 0.05}
    land_at_end: true
    max_duration_s: 120.0

A ``path`` mission flies a planned polyline through hoops
(:mod:`navlab.missions.path`); its waypoints are the path's two ends and may be left
out (then: reach the start within 5 cm, settle 1 s, hold the end 3 s)::

    kind: path
    path:
      points_m: [[0.0, 0.0, 1.0], [0.02, 0.0, 1.0], ...]     # dense, >= 50 points a leg
      gates: [{centre_m: [1.0, 0.0, 1.0], normal: [1, 0, 0], radius_m: 0.1, id: 1}]
      follow: {speed_m_s: 0.5, gate_speed_m_s: 0.25}        # optional (FollowSpec)
    waypoints:                  # optional: [start, end] with their tolerances and holds
      - {position_m: [0.0, 0.0, 1.0], hold_s: 1.0}
      - {position_m: [3.0, 0.0, 1.0], hold_s: 3.0, tolerance_m: 0.06}
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from navlab.errors import InputError
from navlab.files import read_yaml, validate_file
from navlab.missions.landing import LandingSpec
from navlab.missions.path import FlightPath, FollowSpec, Gate

__all__ = ["MissionKind", "MissionSpec", "Waypoint", "load_mission", "smoothstep"]

MissionKind = Literal["hover", "waypoints", "timed", "landing", "path"]
"""What a mission does: hold one point (``hover``), visit points in order, each held once
reached (``waypoints``), fly its points on a fixed clock shared with other drones
(``timed``: formations), visit its points and then land on the moving platform
(``landing``, :mod:`navlab.missions.landing`), or fly a planned path through hoops
(``path``, :mod:`navlab.missions.path`)."""

_KINDS = ("hover", "waypoints", "timed", "landing", "path")

PATH_START_HOLD_S = 1.0
"""A path mission's default settling time at the path's start before following, s."""

PATH_END_HOLD_S = 3.0
"""A path mission's default hold at the path's end, s."""

_MATCH_M = 1e-6
"""A path mission's waypoints must lie this close to the path's ends, m."""


def smoothstep(tau: float) -> float:
    """The common time-scaling ``3τ² − 2τ³`` on [0, 1] (zero speed at both ends)."""
    x = min(max(tau, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True, slots=True)
class Waypoint:
    """One point to fly to and hold.

    Attributes
    ----------
    position_m : tuple of 3 float
        Target position (x, y, z) in the world frame, m; z up, above the floor.
    tolerance_m : float
        The waypoint counts as reached once the drone is within this 3D distance, m.
    hold_s : float
        Time to stay after reaching it, s, counted from the moment it is reached
        (overshoot after that does not restart the count); in a ``timed`` mission,
        from the end of its move.
    move_s : float
        ``timed`` missions: the setpoint glides here from the previous point over this
        time, s, with the time-scaling ``3τ² − 2τ³``; 0 jumps (other kinds: unused).
    """

    position_m: tuple[float, float, float]
    tolerance_m: float = 0.05
    hold_s: float = 3.0
    move_s: float = 0.0

    def __post_init__(self) -> None:
        position = tuple(float(v) for v in self.position_m)
        if len(position) != 3 or not all(math.isfinite(v) for v in position):
            raise ValueError(f"position_m must be 3 finite numbers, got {self.position_m!r}")
        if position[2] <= 0.0:
            raise ValueError(f"position_m z must be above the floor (> 0 m), got {position[2]}")
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m > 0.0):
            raise ValueError(f"tolerance_m must be > 0 m, got {self.tolerance_m}")
        if not (math.isfinite(self.hold_s) and self.hold_s >= 0.0):
            raise ValueError(f"hold_s must be >= 0 s, got {self.hold_s}")
        if not (math.isfinite(self.move_s) and self.move_s >= 0.0):
            raise ValueError(f"move_s must be >= 0 s, got {self.move_s}")
        object.__setattr__(self, "position_m", position)

    def shifted(self, dx_m: float, dy_m: float, dz_m: float) -> Waypoint:
        """The same waypoint moved by (dx, dy, dz), m."""
        x, y, z = self.position_m
        return replace(self, position_m=(x + dx_m, y + dy_m, z + dz_m))


@dataclass(frozen=True, slots=True)
class MissionSpec:
    """A mission for one drone: waypoints, holds and the limits of the flight.

    Attributes
    ----------
    name : str
        Shown in logs and reports.
    kind : {"hover", "waypoints"}
        ``hover`` is one waypoint whose ``hold_s`` equals ``hover_s``.
    waypoints : tuple of Waypoint
        Visited in order after take-off; at least one.
    takeoff_height_m : float
        Height the take-off is meant to reach, m. The firmware's take-off command
        climbs by itself (about 1.2 m on MagisV2); this is the setpoint reported
        during take-off, above the start position, before the first waypoint.
    land_at_end : bool
        Land after the last waypoint's hold; otherwise keep holding it until the
        time limit or an abort.
    hover_s : float
        Hold time of a hover mission, s.
    max_duration_s : float
        Time limit from the mission's first update, s; reaching it lands the drone.
    takeoff_timeout_s : float
        Longest wait for the drone to report its take-off finished, s; then the
        mission flies on to the first waypoint anyway.
    land_timeout_s : float
        Longest wait for the drone to report it has landed, s (MagisV2 disarms at
        the latest 30 s into a landing); then the mission ends anyway.
    takeoff_delay_s : float
        Wait this long after the mission's start before taking off, s (drones of a
        formation take off in sequence).
    schedule_start_s : float
        ``timed`` missions: when the first point's move starts, from the mission's
        start, s; until then the drone holds its take-off point.
    landing : LandingSpec or None
        ``landing`` missions: how to land on the platform (None: the defaults). The
        waypoints are flown first; after the last one's hold the drone follows the
        platform and lands on it, or, if it gives up, lands at the last waypoint.
    path : FlightPath or None
        ``path`` missions (required there, rejected elsewhere): the path to follow.
        Their waypoints are exactly the path's first and last points: the drone flies
        to the first after take-off (reached within its tolerance, then held its
        ``hold_s``), follows the path, then holds the last point (reached within its
        tolerance) for its ``hold_s`` and lands if ``land_at_end``.
        :meth:`along_path` derives them.
    """

    name: str
    kind: MissionKind
    waypoints: tuple[Waypoint, ...]
    takeoff_height_m: float = 1.0
    land_at_end: bool = True
    hover_s: float = 20.0
    max_duration_s: float = 120.0
    takeoff_timeout_s: float = 6.0
    land_timeout_s: float = 35.0
    takeoff_delay_s: float = 0.0
    schedule_start_s: float = 0.0
    landing: LandingSpec | None = None
    path: FlightPath | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "waypoints", tuple(self.waypoints))
        if not self.name:
            raise ValueError("name must not be empty")
        if self.kind not in _KINDS:
            raise ValueError(
                f"kind must be one of {', '.join(repr(k) for k in _KINDS)}, got {self.kind!r}"
            )
        if self.landing is not None and self.kind != "landing":
            raise ValueError(
                f"landing: only a 'landing' mission lands on the platform, not {self.kind!r}"
            )
        if not self.waypoints:
            raise ValueError("a mission needs at least one waypoint")
        self._check_path()
        for name in ("takeoff_height_m", "hover_s", "max_duration_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0, got {value}")
        for name in ("takeoff_timeout_s", "land_timeout_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0 s, got {value}")
        for name in ("takeoff_delay_s", "schedule_start_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be >= 0 s, got {value}")
        if self.kind == "hover":
            if len(self.waypoints) != 1:
                raise ValueError(
                    f"a hover mission has exactly one waypoint, got {len(self.waypoints)}"
                )
            if self.waypoints[0].hold_s != self.hover_s:
                raise ValueError(
                    f"a hover mission holds its waypoint for hover_s ({self.hover_s} s), "
                    f"not {self.waypoints[0].hold_s} s"
                )
        holds = sum(w.hold_s for w in self.waypoints)
        if self.kind == "timed":
            holds += self.schedule_start_s + sum(w.move_s for w in self.waypoints)
        what = "the holds"
        if self.path is not None:
            holds += self.path.duration_s()
            what = "the holds and the path"
        if holds >= self.max_duration_s:
            raise ValueError(
                f"max_duration_s ({self.max_duration_s} s) leaves no time beyond {what} "
                f"({holds:g} s)"
            )

    def _check_path(self) -> None:
        if self.path is not None and self.kind != "path":
            raise ValueError(f"path: only a 'path' mission follows a path, not {self.kind!r}")
        if self.kind != "path":
            return
        if not isinstance(self.path, FlightPath):
            raise ValueError("path: a 'path' mission needs its path (a FlightPath)")
        if len(self.waypoints) != 2:
            raise ValueError(
                "waypoints: a path mission has exactly two, the path's start and end, "
                f"got {len(self.waypoints)}"
            )
        for i, end in ((0, self.path.start_m), (1, self.path.end_m)):
            at = self.waypoints[i].position_m
            if math.dist(at, end) > _MATCH_M:
                which = "first" if i == 0 else "last"
                raise ValueError(
                    f"waypoints.{i}.position_m: a path mission's waypoint {i} is the path's "
                    f"{which} point ({end[0]:g}, {end[1]:g}, {end[2]:g}) m, got {at}"
                )

    def expected_duration_s(self) -> float:
        """A typical length of the whole mission, s: take-off, moves, holds and landing.

        About 8 s of take-off and settling, 4 s per move between waypoints, the holds,
        and 5 s of landing (10 s to reach the robot and land on it), the figures of the
        simulated Pluto; capped at ``max_duration_s``. For progress bars: a real flight
        may take longer or shorter.
        """
        if self.kind == "timed":
            flown = self.schedule_start_s + sum(w.move_s + w.hold_s for w in self.waypoints)
            return min(flown + 5.0, self.max_duration_s)
        typical = 8.0 + sum(w.hold_s + 4.0 for w in self.waypoints)
        if self.path is not None:  # the move to the end is the path at its speeds
            typical += self.path.duration_s() - 4.0
        if self.kind == "landing":  # reach the robot, follow, descend, touch down
            return min(typical + 10.0, self.max_duration_s)
        return min(typical + (5.0 if self.land_at_end else 0.0), self.max_duration_s)

    @classmethod
    def hover(
        cls,
        position_m: tuple[float, float, float] = (0.0, 0.0, 1.0),
        seconds: float = 20.0,
        *,
        name: str = "hover",
        tolerance_m: float = 0.05,
        land_at_end: bool = True,
        max_duration_s: float = 120.0,
    ) -> MissionSpec:
        """Hover at one point for ``seconds``, then land.

        Parameters
        ----------
        position_m : tuple of 3 float
            Hover position (x, y, z), world frame, m.
        seconds : float
            Hold time once the point is reached, s.
        name, tolerance_m, land_at_end, max_duration_s
            As the attributes of the same name (m, s).
        """
        return cls(
            name=name,
            kind="hover",
            waypoints=(Waypoint(position_m, tolerance_m, seconds),),
            hover_s=seconds,
            land_at_end=land_at_end,
            max_duration_s=max_duration_s,
        )

    @classmethod
    def paper_steps(
        cls,
        *,
        origin_m: tuple[float, float, float] = (0.0, 0.0, 1.0),
        step_m: float = 1.0,
        hold_s: float = 5.0,
        tolerance_m: float = 0.05,
        name: str = "paper steps",
        max_duration_s: float = 120.0,
    ) -> MissionSpec:
        """The paper's step changes A → B → C → A, one axis-aligned step of ``step_m`` each.

        A = origin, B = A + (step, 0, 0), C = B + (0, step, 0); the legs A→B and B→C
        are pure x and y steps (step responses per axis), C→A a diagonal return.
        With the defaults all points lie within ±1.2 m, inside a 640×480, 95° camera's
        footprint at 1 m altitude when the camera hangs 3 m above the origin.

        Parameters
        ----------
        origin_m : tuple of 3 float
            Point A, world frame, m.
        step_m : float
            Length of each step, m.
        hold_s : float
            Hold at each point, s (long enough for the step response to settle).
        tolerance_m : float
            Reach tolerance of each point, m.
        name, max_duration_s
            As the attributes of the same name.
        """
        x, y, z = origin_m
        points = ((x, y, z), (x + step_m, y, z), (x + step_m, y + step_m, z), (x, y, z))
        return cls(
            name=name,
            kind="waypoints",
            waypoints=tuple(Waypoint(p, tolerance_m, hold_s) for p in points),
            max_duration_s=max_duration_s,
        )

    @classmethod
    def along_path(
        cls,
        path: FlightPath,
        *,
        name: str = "path",
        tolerance_m: float = 0.05,
        start_hold_s: float = PATH_START_HOLD_S,
        hold_s: float = PATH_END_HOLD_S,
        land_at_end: bool = True,
        max_duration_s: float = 120.0,
        takeoff_height_m: float = 1.0,
    ) -> MissionSpec:
        """Fly a path: to its start, along it through its gates, hold its end, land.

        Parameters
        ----------
        path : FlightPath
            The path (from the planner), with its gates and follow settings.
        tolerance_m : float
            The start counts as reached within this distance, m; the end within the
            path's ``follow.end_tolerance_m``.
        start_hold_s : float
            Settling time at the start before following, s.
        hold_s : float
            Hold at the end, s.
        name, land_at_end, max_duration_s, takeoff_height_m
            As the attributes of the same name (m, s).
        """
        return cls(
            name=name,
            kind="path",
            waypoints=_path_waypoints(path, tolerance_m, start_hold_s, hold_s),
            land_at_end=land_at_end,
            max_duration_s=max_duration_s,
            takeoff_height_m=takeoff_height_m,
            path=path,
        )

    @property
    def positions_m(self) -> NDArray[np.float64]:
        """The waypoint positions, shape (K, 3), m."""
        return np.array([w.position_m for w in self.waypoints], dtype=np.float64)

    def offset(self, dx_m: float, dy_m: float = 0.0, dz_m: float = 0.0) -> MissionSpec:
        """The same mission moved by (dx, dy, dz), m: one copy per drone of a fleet.

        Parameters
        ----------
        dx_m, dy_m, dz_m : float
            Shift of every waypoint in the world frame, m.
        """
        return replace(
            self,
            waypoints=tuple(w.shifted(dx_m, dy_m, dz_m) for w in self.waypoints),
            path=None if self.path is None else self.path.shifted(dx_m, dy_m, dz_m),
        )

    def to_json(self) -> dict[str, Any]:
        """The mission as JSON-ready data (lists, numbers); :meth:`from_json` reads it back."""
        return {
            "name": self.name,
            "kind": self.kind,
            "waypoints": [
                {
                    "position_m": list(w.position_m),
                    "tolerance_m": w.tolerance_m,
                    "hold_s": w.hold_s,
                    "move_s": w.move_s,
                }
                for w in self.waypoints
            ],
            "takeoff_height_m": self.takeoff_height_m,
            "land_at_end": self.land_at_end,
            "hover_s": self.hover_s,
            "max_duration_s": self.max_duration_s,
            "takeoff_timeout_s": self.takeoff_timeout_s,
            "land_timeout_s": self.land_timeout_s,
            "takeoff_delay_s": self.takeoff_delay_s,
            "schedule_start_s": self.schedule_start_s,
            **(
                {}
                if self.landing is None
                else {
                    "landing": {f.name: getattr(self.landing, f.name) for f in fields(self.landing)}
                }
            ),
            **({} if self.path is None else {"path": self.path.to_json()}),
        }

    @classmethod
    def from_json(
        cls, data: object, *, source: str = "mission", default_name: str = "mission"
    ) -> MissionSpec:
        """Validate mission data (as in a mission file) into a :class:`MissionSpec`.

        Parameters
        ----------
        data : mapping
            The mission's fields, as :meth:`to_json` writes them.
        source : str
            Where the data came from, for error messages (a file name).
        default_name : str
            The name when the data has none.

        Raises
        ------
        InputError
            Not a mapping, another kind of file, or a bad or missing field; the message
            names ``source`` and the field (an unknown key with the closest known one).
        """
        model = validate_file(
            _MissionModel,
            data,
            source,
            what="a mission file",
            hint="pass a mission file (kind:, waypoints:; see examples/missions/hover.yaml)",
        )
        return model.spec(source, default_name)


_DEFAULT = MissionSpec.hover()
_DEFAULT_WAYPOINT = Waypoint((0.0, 0.0, 1.0))


def _path_waypoints(
    path: FlightPath, tolerance_m: float, start_hold_s: float, hold_s: float
) -> tuple[Waypoint, Waypoint]:
    """A path mission's waypoints: its start and its end."""
    return (
        Waypoint(path.start_m, tolerance_m, start_hold_s),
        Waypoint(path.end_m, path.follow.end_tolerance_m, hold_s),
    )


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class _WaypointModel(_Model):
    position_m: tuple[float, float, float]
    tolerance_m: float = Field(default=_DEFAULT_WAYPOINT.tolerance_m, gt=0.0)
    hold_s: float = Field(default=_DEFAULT_WAYPOINT.hold_s, ge=0.0)
    move_s: float = Field(default=0.0, ge=0.0)


_LANDING = LandingSpec()


class _LandingModel(_Model):
    follow_height_m: float = Field(default=_LANDING.follow_height_m, gt=0.0)
    align_tolerance_m: float = Field(default=_LANDING.align_tolerance_m, gt=0.0)
    settle_s: float = Field(default=_LANDING.settle_s, ge=0.0)
    descent_speed_m_s: float = Field(default=_LANDING.descent_speed_m_s, gt=0.0)
    cone_slope: float = Field(default=_LANDING.cone_slope, ge=0.0)
    flare_height_m: float = Field(default=_LANDING.flare_height_m, gt=0.0)
    touchdown_tolerance_m: float = Field(default=_LANDING.touchdown_tolerance_m, gt=0.0)
    touchdown: Literal["cut", "land"] = _LANDING.touchdown
    abort_after_s: float = Field(default=_LANDING.abort_after_s, gt=0.0)
    max_sigma_m: float = Field(default=_LANDING.max_sigma_m, gt=0.0)
    retries: int = Field(default=_LANDING.retries, ge=0)
    marker_height_m: float = Field(default=_LANDING.marker_height_m, ge=0.0)
    search_timeout_s: float = Field(default=_LANDING.search_timeout_s, gt=0.0)


_FOLLOW = FollowSpec()


class _FollowModel(_Model):
    speed_m_s: float = Field(default=_FOLLOW.speed_m_s, gt=0.0)
    gate_speed_m_s: float = Field(default=_FOLLOW.gate_speed_m_s, gt=0.0)
    lookahead_m: float = Field(default=_FOLLOW.lookahead_m, gt=0.0)
    gate_lookahead_m: float = Field(default=_FOLLOW.gate_lookahead_m, gt=0.0)
    slow_from_m: float = Field(default=_FOLLOW.slow_from_m, ge=0.0)
    gate_clear_m: float = Field(default=_FOLLOW.gate_clear_m, ge=0.0)
    accel_m_s2: float = Field(default=_FOLLOW.accel_m_s2, gt=0.0)
    end_tolerance_m: float = Field(default=_FOLLOW.end_tolerance_m, gt=0.0)
    turn_accel_m_s2: float = Field(default=_FOLLOW.turn_accel_m_s2, gt=0.0)


class _GateModel(_Model):
    centre_m: tuple[float, float, float]
    normal: tuple[float, float, float]
    radius_m: float = Field(gt=0.0)
    id: int


class _PathModel(_Model):
    points_m: tuple[tuple[float, float, float], ...] = Field(min_length=2)
    gates: tuple[_GateModel, ...] = ()
    follow: _FollowModel = _FollowModel()

    def path(self, source: str) -> FlightPath:
        """The :class:`FlightPath`; a bad value is an InputError naming its field."""
        gates: list[Gate] = []
        for k, g in enumerate(self.gates):
            try:
                gates.append(Gate(g.centre_m, g.normal, g.radius_m, g.id))
            except ValueError as err:
                raise InputError(f"{source}: field 'path.gates.{k}': {err}") from err
        try:
            follow = FollowSpec(**self.follow.model_dump())
        except ValueError as err:
            raise InputError(f"{source}: field 'path.follow': {err}") from err
        try:
            return FlightPath(np.array(self.points_m, dtype=np.float64), tuple(gates), follow)
        except ValueError as err:
            raise InputError(f"{source}: field 'path': {err}") from err


class _MissionModel(_Model):
    name: str | None = Field(default=None, min_length=1)
    kind: MissionKind
    waypoints: tuple[_WaypointModel, ...] = ()
    takeoff_height_m: float = Field(default=_DEFAULT.takeoff_height_m, gt=0.0)
    land_at_end: bool = _DEFAULT.land_at_end
    hover_s: float = Field(default=_DEFAULT.hover_s, gt=0.0)
    max_duration_s: float = Field(default=_DEFAULT.max_duration_s, gt=0.0)
    takeoff_timeout_s: float = Field(default=_DEFAULT.takeoff_timeout_s, gt=0.0)
    land_timeout_s: float = Field(default=_DEFAULT.land_timeout_s, gt=0.0)
    takeoff_delay_s: float = Field(default=0.0, ge=0.0)
    schedule_start_s: float = Field(default=0.0, ge=0.0)
    landing: _LandingModel | None = None
    path: _PathModel | None = None

    def spec(self, source: str, default_name: str) -> MissionSpec:
        """The :class:`MissionSpec`, after the checks that span several fields."""
        if self.path is not None and self.kind != "path":
            raise InputError(
                f"{source}: field 'path': only a 'path' mission follows a path, not {self.kind!r}"
            )
        if self.kind == "path" and self.path is None:
            raise InputError(f"{source}: field 'path': a path mission needs its path")
        if not self.waypoints and self.kind != "path":
            raise InputError(
                f"{source}: field 'waypoints': a {self.kind} mission needs at least one waypoint"
            )
        path = None if self.path is None else self.path.path(source)
        waypoints: list[Waypoint] = []
        for i, w in enumerate(self.waypoints):
            hold_s = w.hold_s
            if self.kind == "hover":
                if i > 0:
                    raise InputError(
                        f"{source}: field 'waypoints': a hover mission has exactly one "
                        f"waypoint, got {len(self.waypoints)}"
                    )
                if "hold_s" in w.model_fields_set and w.hold_s != self.hover_s:
                    raise InputError(
                        f"{source}: field 'waypoints.0.hold_s': a hover mission holds for "
                        f"hover_s ({self.hover_s} s); set hover_s and leave hold_s out"
                    )
                hold_s = self.hover_s
            try:
                waypoints.append(Waypoint(w.position_m, w.tolerance_m, hold_s, w.move_s))
            except ValueError as err:
                raise InputError(f"{source}: field 'waypoints.{i}.position_m': {err}") from err
        if path is not None and not waypoints:
            waypoints.extend(
                _path_waypoints(
                    path, _DEFAULT_WAYPOINT.tolerance_m, PATH_START_HOLD_S, PATH_END_HOLD_S
                )
            )
        try:
            return MissionSpec(
                name=self.name or default_name,
                kind=self.kind,
                waypoints=tuple(waypoints),
                takeoff_height_m=self.takeoff_height_m,
                land_at_end=self.land_at_end,
                hover_s=self.hover_s,
                max_duration_s=self.max_duration_s,
                takeoff_timeout_s=self.takeoff_timeout_s,
                land_timeout_s=self.land_timeout_s,
                takeoff_delay_s=self.takeoff_delay_s,
                schedule_start_s=self.schedule_start_s,
                landing=(
                    None if self.landing is None else LandingSpec(**self.landing.model_dump())
                ),
                path=path,
            )
        except ValueError as err:
            raise InputError(f"{source}: {err}") from err


def load_mission(path: str | Path) -> MissionSpec:
    """Read and validate a mission file (YAML or JSON).

    Parameters
    ----------
    path : str or Path
        The file; its name without suffix is the mission's name unless it sets one.

    Raises
    ------
    InputError
        Missing or unreadable file, bad YAML (``FILE:LINE:COLUMN: not valid YAML: ...``),
        or a bad field (the message names it, e.g. ``FILE: field 'waypoints.1.hold_s': ...``
        or ``FILE: unknown field 'waypoints.0.hold'; did you mean 'hold_s'?``).
    """
    p = Path(path)
    data = read_yaml(p, "mission file")
    if data is None:
        raise InputError(f"{p}: the mission file is empty")
    return MissionSpec.from_json(data, source=str(p), default_name=p.stem)
