"""Flying a planned path through hoops: a reference point running along it, gate by gate.

A :class:`FlightPath` is a dense polyline (world frame, z up, m) with the :class:`Gate`
openings it passes through, in the order they are flown, and a :class:`FollowSpec` of
speeds and look-aheads. A :class:`PathFollower` turns it, update by update, into a
moving setpoint for the position controller:

- A *reference point* moves along the path's arc length ``s``. Its speed is limited by
  ``speed_m_s``; by ``gate_speed_m_s`` from ``slow_from_m`` before each gate until it is
  ``gate_clear_m`` past it *and* the drone's estimate has crossed the gate's plane; and
  by ``accel_m_s2``, both ways: it speeds up at most that fast and slows down early
  enough to meet every gate at the gate speed and to stop at the end,
  ``v(s) ≤ sqrt(v_c² + 2·a·(s_c − s))`` for each such constraint ``(s_c, v_c)`` ahead.
- The reference never runs more than the look-ahead ahead of the drone's projection
  on the path (``gate_lookahead_m`` near a gate, so the drone, pulled towards a point
  close ahead on the line, tracks the line through the centre; ``lookahead_m``
  elsewhere). The projection searches only from the drone's progress so far up to the
  look-ahead past the reference, so progress is monotone and never jumps to another
  branch of a path that crosses itself.
- The setpoint is the reference point; the velocity fed forward is the path's tangent
  there times the reference's speed (zero while it waits for the drone).
- A gate is *passed* when the estimated position crosses its plane (either way) near it
  on the path; the crossing point, interpolated between two estimates, gives the offset
  from the centre. A gate the drone's progress leaves more than ``slow_from_m`` behind
  without crossing its plane is *missed*.
- The follow is *done* once the reference has reached the end and the drone is within
  ``end_tolerance_m`` of it.

Time is passed in (``t_s``); nothing reads a clock. Gaps between updates longer than
:data:`MAX_STEP_S` (the mission held the drone while its marker was lost) advance the
reference by that much only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FlightPath", "FollowSpec", "FollowStep", "Gate", "GateCrossing", "PathFollower"]

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]

TURN_WINDOW_M = 0.15
"""Half-width of the arc over which a turn's curvature is measured, m."""

MAX_STEP_S = 0.25
"""Longest time one update may advance the reference, s (a camera at 4 fps or more runs
in real time; a longer gap, the mission holding the drone while its marker was lost,
counts as this much)."""

_MATCH_M = 1e-9
"""Arc lengths closer than this are the same point, m."""

MIN_INCIDENCE = 0.5
"""A path crosses a gate only at less than 60° from its normal (cosine at least this): one
grazing its plane edge-on does not go through the opening."""


def _vec3(name: str, value: object) -> Vec3:
    try:
        v = tuple(float(x) for x in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        v = ()
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise ValueError(f"{name} must be 3 finite numbers, got {value!r}")
    return (v[0], v[1], v[2])


@dataclass(frozen=True, slots=True)
class Gate:
    """An opening the path passes through: a hoop, as the planner sees it.

    Attributes
    ----------
    centre_m : tuple of 3 float
        Centre of the opening, world frame, m.
    normal : tuple of 3 float
        Unit normal of the opening's plane (the way through, either sense); normalised
        on construction.
    radius_m : float
        Usable radius of the opening, m: the hoop's inner radius minus the drone's.
    id : int
        The hoop's id, for events and reports (need not be unique: a path may fly
        through the same hoop twice).
    """

    centre_m: Vec3
    normal: Vec3
    radius_m: float
    id: int

    def __post_init__(self) -> None:
        centre = _vec3("centre_m", self.centre_m)
        normal = _vec3("normal", self.normal)
        norm = math.hypot(*normal)
        if norm < 1e-9:
            raise ValueError(f"normal must not be zero, got {self.normal!r}")
        if not (math.isfinite(self.radius_m) and self.radius_m > 0.0):
            raise ValueError(f"radius_m must be > 0 m, got {self.radius_m}")
        if isinstance(self.id, bool) or not isinstance(self.id, int | np.integer):
            raise ValueError(f"id must be an integer, got {self.id!r}")
        object.__setattr__(self, "centre_m", centre)
        object.__setattr__(self, "normal", tuple(x / norm for x in normal))
        object.__setattr__(self, "radius_m", float(self.radius_m))
        object.__setattr__(self, "id", int(self.id))

    def signed_distance_m(self, point_m: ArrayLike) -> float:
        """Distance of a point from the gate's plane along the normal, m (signed)."""
        return float(np.dot(np.asarray(point_m, dtype=np.float64) - self.centre_m, self.normal))

    def offset_m(self, point_m: ArrayLike) -> float:
        """Distance of a point from the centre within the gate's plane, m."""
        rel = np.asarray(point_m, dtype=np.float64) - self.centre_m
        along = float(np.dot(rel, self.normal))
        return float(np.linalg.norm(rel - along * np.asarray(self.normal)))

    def shifted(self, dx_m: float, dy_m: float, dz_m: float) -> Gate:
        """The same gate moved by (dx, dy, dz), m."""
        x, y, z = self.centre_m
        return Gate((x + dx_m, y + dy_m, z + dz_m), self.normal, self.radius_m, self.id)


@dataclass(frozen=True, slots=True)
class GateCrossing:
    """The estimated position crossed a gate's plane.

    Attributes
    ----------
    gate : Gate
    t_s : float
        Time of the update that saw it, s.
    point_m : tuple of 3 float
        Where the estimated track crossed the plane (interpolated), world frame, m.
    offset_m : float
        Distance of that point from the gate's centre, m.
    """

    gate: Gate
    t_s: float
    point_m: Vec3
    offset_m: float

    @property
    def inside(self) -> bool:
        """The crossing was inside the usable opening (``offset_m ≤ radius_m``)."""
        return self.offset_m <= self.gate.radius_m


@dataclass(frozen=True, slots=True)
class FollowSpec:
    """How to fly a path.

    Attributes
    ----------
    speed_m_s : float
        Top speed of the reference point, m/s.
    gate_speed_m_s : float
        Speed through the gates, m/s (at most ``speed_m_s``).
    lookahead_m : float
        Farthest the reference point runs ahead of the drone's projection on the path, m.
    gate_lookahead_m : float
        The same near a gate, m (at most ``lookahead_m``).
    slow_from_m : float
        The gate speed (and look-ahead) start this far before each gate, m; the
        reference slows down at ``accel_m_s2`` before that to meet it.
    gate_clear_m : float
        They last until the reference is this far past the gate and the drone has
        crossed its plane, m.
    accel_m_s2 : float
        Largest change of the reference's speed, m/s², speeding up and slowing down.
    end_tolerance_m : float
        The follow is done when the drone is this close to the path's end, m.
    turn_accel_m_s2 : float
        Largest sideways acceleration asked in a turn, m/s²: the reference slows to
        ``sqrt(a / κ)`` where the path bends with curvature κ (measured over
        ±:data:`TURN_WINDOW_M`), so the drone does not swing wide out of a sharp turn.
    """

    speed_m_s: float = 0.5
    gate_speed_m_s: float = 0.25
    lookahead_m: float = 0.25
    gate_lookahead_m: float = 0.12
    slow_from_m: float = 0.6
    gate_clear_m: float = 0.15
    accel_m_s2: float = 0.5
    end_tolerance_m: float = 0.06
    turn_accel_m_s2: float = 0.3

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            positive = f.name not in ("slow_from_m", "gate_clear_m")
            if not math.isfinite(value) or value < 0.0 or (positive and value == 0.0):
                raise ValueError(f"{f.name} must be {'>' if positive else '>='} 0, got {value}")
        if self.gate_speed_m_s > self.speed_m_s:
            raise ValueError(
                f"gate_speed_m_s ({self.gate_speed_m_s}) must not exceed speed_m_s "
                f"({self.speed_m_s})"
            )
        if self.gate_lookahead_m > self.lookahead_m:
            raise ValueError(
                f"gate_lookahead_m ({self.gate_lookahead_m}) must not exceed lookahead_m "
                f"({self.lookahead_m})"
            )


@dataclass(frozen=True, slots=True, eq=False)
class FlightPath:
    """A polyline to fly, the gates it passes through, and how to fly it.

    Attributes
    ----------
    points_m : ndarray of shape (N, 3)
        The path, world frame, m, N ≥ 2, every point above the floor (z > 0), no two
        consecutive points equal. Read-only copy.
    gates : tuple of Gate
        In the order they are flown. Each must be crossed by the path inside its
        opening (within ``radius_m`` of its centre, less than 60° from its normal);
        gate k is the first such crossing after gate k − 1's.
    follow : FollowSpec
        Speeds and look-aheads.
    arc_m : ndarray of shape (N,)
        Arc length at each point, m (``arc_m[0] = 0``); derived, read-only.
    gate_arc_m : tuple of float
        Arc length where the path crosses each gate, m; derived.
    """

    points_m: FloatArray
    gates: tuple[Gate, ...] = ()
    follow: FollowSpec = FollowSpec()
    arc_m: FloatArray = field(init=False, repr=False)
    gate_arc_m: tuple[float, ...] = field(init=False, repr=False)
    _tangents: FloatArray = field(init=False, repr=False)
    _turn_cap: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        points = np.array(self.points_m, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
            raise ValueError(f"points_m must have shape (N, 3) with N >= 2, got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("points_m must be finite")
        low = int(np.argmin(points[:, 2]))
        if points[low, 2] <= 0.0:
            raise ValueError(f"points_m.{low}: z must be above the floor (> 0 m)")
        steps = np.diff(points, axis=0)
        lengths = np.linalg.norm(steps, axis=1)
        if np.any(lengths <= _MATCH_M):
            i = int(np.argmax(lengths <= _MATCH_M))
            raise ValueError(f"points_m.{i} and points_m.{i + 1} coincide")
        arc = np.concatenate(([0.0], np.cumsum(lengths)))
        units = steps / lengths[:, None]
        tangents = np.vstack((units[:1], units[:-1] + units[1:], units[-1:]))
        norms = np.linalg.norm(tangents, axis=1)
        hairpin = norms < 1e-9  # a path that turns straight back: the segment after
        tangents[hairpin] = np.vstack((units, units[-1:]))[hairpin]
        tangents /= np.linalg.norm(tangents, axis=1)[:, None]
        for a in (points, arc, tangents):
            a.flags.writeable = False
        gates = tuple(self.gates)
        if not all(isinstance(g, Gate) for g in gates):
            raise ValueError("gates must be Gate values")
        if not isinstance(self.follow, FollowSpec):
            raise ValueError("follow must be a FollowSpec")
        object.__setattr__(self, "points_m", points)
        object.__setattr__(self, "gates", gates)
        object.__setattr__(self, "arc_m", arc)
        object.__setattr__(self, "_tangents", tangents)
        gate_arcs: list[float] = []
        after = -math.inf
        for k, gate in enumerate(gates):
            after = _gate_arc(points, arc, gate, after, k)
            gate_arcs.append(after)
        object.__setattr__(self, "gate_arc_m", tuple(gate_arcs))
        object.__setattr__(self, "_turn_cap", self._turn_profile())

    def _turn_profile(self) -> FloatArray:
        """Speed limit at each point from the turns ahead, m/s (braking included).

        ``v_i = min(sqrt(a_turn / κ_i), sqrt(v_{i+1}² + 2·a·Δs))`` backwards from the
        end, κ the angle between the tangents :data:`TURN_WINDOW_M` before and after
        the point divided by the arc between them.
        """
        fs = self.follow
        n = len(self.arc_m)
        cap = np.full(n, fs.speed_m_s)
        for i, s_i in enumerate(self.arc_m):
            lo = max(float(s_i) - TURN_WINDOW_M, 0.0)
            hi = min(float(s_i) + TURN_WINDOW_M, self.length_m)
            if hi - lo <= _MATCH_M:
                continue
            cos = float(np.clip(self.tangent_at(lo) @ self.tangent_at(hi), -1.0, 1.0))
            kappa = math.acos(cos) / (hi - lo)
            if kappa > 1e-9:
                cap[i] = min(cap[i], math.sqrt(fs.turn_accel_m_s2 / kappa))
        for i in range(n - 2, -1, -1):
            step = float(self.arc_m[i + 1] - self.arc_m[i])
            cap[i] = min(cap[i], math.sqrt(cap[i + 1] ** 2 + 2.0 * fs.accel_m_s2 * step))
        cap.flags.writeable = False
        return cap

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FlightPath):
            return NotImplemented
        return (
            np.array_equal(self.points_m, other.points_m)
            and self.gates == other.gates
            and self.follow == other.follow
        )

    def __hash__(self) -> int:
        return hash((self.points_m.tobytes(), self.gates, self.follow))

    @property
    def length_m(self) -> float:
        """Arc length of the whole path, m."""
        return float(self.arc_m[-1])

    @property
    def start_m(self) -> Vec3:
        """The path's first point, m."""
        x, y, z = (float(v) for v in self.points_m[0])
        return (x, y, z)

    @property
    def end_m(self) -> Vec3:
        """The path's last point, m."""
        x, y, z = (float(v) for v in self.points_m[-1])
        return (x, y, z)

    def point_at(self, s_m: float) -> FloatArray:
        """The point at arc length ``s_m`` (clipped to the path), shape (3,), m."""
        i, f = self._locate(s_m)
        p = self.points_m
        return np.asarray(p[i] + f * (p[i + 1] - p[i]), dtype=np.float64)

    def tangent_at(self, s_m: float) -> FloatArray:
        """Unit tangent at arc length ``s_m``, shape (3,); smooth across the vertices."""
        i, f = self._locate(s_m)
        t = (1.0 - f) * self._tangents[i] + f * self._tangents[i + 1]
        norm = float(np.linalg.norm(t))
        if norm < 1e-9:
            d = self.points_m[i + 1] - self.points_m[i]
            return np.asarray(d / np.linalg.norm(d), dtype=np.float64)
        return np.asarray(t / norm, dtype=np.float64)

    def project(self, point_m: ArrayLike, s_from_m: float, s_to_m: float) -> tuple[float, float]:
        """The point of the path nearest ``point_m`` with arc length in [s_from, s_to].

        Returns
        -------
        s_m, distance_m : float
            Its arc length and its distance from ``point_m``, m (the earliest on a tie).
        """
        p = np.asarray(point_m, dtype=np.float64)
        length = self.length_m
        lo = min(max(s_from_m, 0.0), length)
        hi = min(max(s_to_m, lo), length)
        i0, _ = self._locate(lo)
        i1, _ = self._locate(hi)
        a = self.points_m[i0 : i1 + 1]
        d = self.points_m[i0 + 1 : i1 + 2] - a
        seg = self.arc_m[i0 + 1 : i1 + 2] - self.arc_m[i0 : i1 + 1]
        t = np.clip(np.einsum("ij,ij->i", p - a, d) / (seg * seg), 0.0, 1.0)
        s = np.clip(self.arc_m[i0 : i1 + 1] + t * seg, lo, hi)
        near = a + ((s - self.arc_m[i0 : i1 + 1]) / seg)[:, None] * d
        dist = np.linalg.norm(near - p, axis=1)
        k = int(np.argmin(dist))
        return float(s[k]), float(dist[k])

    def speed_cap_m_s(
        self, s_m: float, held: tuple[bool, ...] = (), *, end: bool = True, dt_s: float = 0.0
    ) -> float:
        """The reference's speed limit at arc length ``s_m``, m/s (see the module notes).

        ``held[k]`` keeps gate k's speed on past ``gate_clear_m`` (the drone has not
        crossed it yet); missing entries are False. ``end=False`` leaves out the stop at
        the end. With updates ``dt_s`` apart the braking curves are those of speed
        dropping by ``a·dt`` per update, ``v = sqrt((v_c + h)² + 2·a·x) − h``,
        ``h = a·dt/2``, ``x`` the distance to a constraint ``v_c``; 0 is the continuous
        ``sqrt(v_c² + 2·a·x)``.
        """
        fs = self.follow
        a2 = 2.0 * fs.accel_m_s2
        h = 0.5 * fs.accel_m_s2 * dt_s
        cap = min(fs.speed_m_s, float(np.interp(s_m, self.arc_m, self._turn_cap)))
        if end:
            cap = min(cap, math.sqrt(h * h + a2 * max(self.length_m - s_m, 0.0)) - h)
        for k, s_gate in enumerate(self.gate_arc_m):
            start = s_gate - fs.slow_from_m
            if s_m < start:
                cap = min(cap, math.sqrt((fs.gate_speed_m_s + h) ** 2 + a2 * (start - s_m)) - h)
            elif s_m <= s_gate + fs.gate_clear_m or (k < len(held) and held[k]):
                cap = min(cap, fs.gate_speed_m_s)
        return cap

    def near_gate(self, s_m: float, held: tuple[bool, ...] = ()) -> bool:
        """Arc length ``s_m`` lies in a gate's slow zone (``held`` as in :meth:`speed_cap_m_s`)."""
        fs = self.follow
        for k, s_gate in enumerate(self.gate_arc_m):
            if s_gate - fs.slow_from_m <= s_m and (
                s_m <= s_gate + fs.gate_clear_m or (k < len(held) and held[k])
            ):
                return True
        return False

    def duration_s(self) -> float:
        """Time to fly the path at its speed profile, s, from rest to rest.

        The reference's nominal time with the drone keeping up: a real follow waits for
        the drone and takes a little longer.
        """
        fs = self.follow
        length = self.length_m
        n = max(math.ceil(length / 0.005), 2)
        s = np.linspace(0.0, length, n + 1)
        a2 = 2.0 * fs.accel_m_s2
        gs2 = fs.gate_speed_m_s**2
        v = np.minimum(fs.speed_m_s, np.sqrt(a2 * s))
        v = np.minimum(v, np.sqrt(a2 * (length - s)))
        v = np.minimum(v, np.interp(s, self.arc_m, self._turn_cap))
        for s_gate in self.gate_arc_m:
            start, end = s_gate - fs.slow_from_m, s_gate + fs.gate_clear_m
            away = np.where(s < start, start - s, np.maximum(s - end, 0.0))
            v = np.minimum(v, np.sqrt(gs2 + a2 * away))
        mean = 0.5 * (v[1:] + v[:-1])
        return float(np.sum(np.diff(s) / np.maximum(mean, 1e-9)))

    def shifted(self, dx_m: float, dy_m: float, dz_m: float) -> FlightPath:
        """The same path and gates moved by (dx, dy, dz), m."""
        return FlightPath(
            self.points_m + np.array([dx_m, dy_m, dz_m]),
            tuple(g.shifted(dx_m, dy_m, dz_m) for g in self.gates),
            self.follow,
        )

    def to_json(self) -> dict[str, Any]:
        """The path as JSON-ready data, as a mission file's ``path:`` holds it."""
        return {
            "points_m": self.points_m.tolist(),
            "gates": [
                {
                    "centre_m": list(g.centre_m),
                    "normal": list(g.normal),
                    "radius_m": g.radius_m,
                    "id": g.id,
                }
                for g in self.gates
            ],
            "follow": {f.name: getattr(self.follow, f.name) for f in fields(self.follow)},
        }

    def _locate(self, s_m: float) -> tuple[int, float]:
        """Segment index and fraction along it of arc length ``s_m`` (clipped)."""
        arc = self.arc_m
        s = min(max(float(s_m), 0.0), float(arc[-1]))
        i = min(int(np.searchsorted(arc, s, side="right")) - 1, len(arc) - 2)
        return i, (s - float(arc[i])) / float(arc[i + 1] - arc[i])


def _gate_arc(points: FloatArray, arc: FloatArray, gate: Gate, after: float, k: int) -> float:
    """Arc length of the path's first crossing of ``gate``'s opening past ``after``."""
    d = (points - np.asarray(gate.centre_m)) @ np.asarray(gate.normal)
    d0, d1 = d[:-1], d[1:]
    steps = np.diff(points, axis=0)
    incidence = np.abs(steps @ np.asarray(gate.normal)) / np.linalg.norm(steps, axis=1)
    crossing = ((d0 <= 0.0) & (d1 > 0.0)) | ((d0 >= 0.0) & (d1 < 0.0))
    crossing &= incidence >= MIN_INCIDENCE
    closest = math.inf
    for i in np.flatnonzero(crossing):
        f = float(d0[i] / (d0[i] - d1[i]))
        s = float(arc[i] + f * (arc[i + 1] - arc[i]))
        if s <= after + _MATCH_M:
            continue
        offset = gate.offset_m(points[i] + f * (points[i + 1] - points[i]))
        if offset <= gate.radius_m:
            return s
        closest = min(closest, offset)
    where = f"gates.{k} (id {gate.id})"
    if math.isinf(closest):
        later = " after the previous gate" if k > 0 else ""
        raise ValueError(
            f"{where}: the path never crosses the gate's plane{later} "
            "(at under 60° from its normal)"
        )
    raise ValueError(
        f"{where}: the path passes {closest * 100:.1f} cm from the centre, outside the "
        f"opening ({gate.radius_m * 100:.1f} cm)"
    )


@dataclass(frozen=True, slots=True, eq=False)
class FollowStep:
    """What the follower asks for on one update.

    Attributes
    ----------
    setpoint_m : ndarray of shape (3,)
        The reference point, world frame, m. Read-only.
    velocity_m_s : ndarray of shape (3,)
        Velocity to feed forward: the tangent times the reference's speed, m/s. Read-only.
    progress_m : float
        Arc length of the drone's projection on the path, m (monotone).
    reference_m : float
        Arc length of the reference point, m (monotone).
    speed_m_s : float
        The reference's speed this update, m/s (0 while it waits for the drone).
    gate_passed : tuple of GateCrossing
        Gates whose plane the estimated position crossed this update, in order.
    gate_missed : tuple of Gate
        Gates left behind this update without a crossing.
    done : bool
        The reference is at the end and the drone within ``end_tolerance_m`` of it.
    """

    setpoint_m: FloatArray
    velocity_m_s: FloatArray
    progress_m: float
    reference_m: float
    speed_m_s: float
    gate_passed: tuple[GateCrossing, ...] = ()
    gate_missed: tuple[Gate, ...] = ()
    done: bool = False


class PathFollower:
    """Flies one :class:`FlightPath` (see the module notes); one per drone and flight.

    Parameters
    ----------
    path : FlightPath
    """

    def __init__(self, path: FlightPath) -> None:
        self.path = path
        self._last_t: float | None = None
        self._last_pos: FloatArray | None = None
        self._progress = 0.0
        self._ref = 0.0
        self._speed = 0.0
        self._next_gate = 0
        self._crossings: list[GateCrossing] = []
        self._missed: list[Gate] = []
        self._done = False
        self._setpoint = _frozen(path.point_at(0.0))

    @property
    def progress_m(self) -> float:
        """Arc length of the drone's projection on the path, m."""
        return self._progress

    @property
    def reference_m(self) -> float:
        """Arc length of the reference point, m."""
        return self._ref

    @property
    def setpoint_m(self) -> FloatArray:
        """The current reference point, shape (3,), m. Read-only."""
        return self._setpoint

    @property
    def crossings(self) -> tuple[GateCrossing, ...]:
        """Every gate crossing so far, in order."""
        return tuple(self._crossings)

    @property
    def missed(self) -> tuple[Gate, ...]:
        """Every gate missed so far, in order."""
        return tuple(self._missed)

    @property
    def next_gate(self) -> Gate | None:
        """The next gate to pass (None once all are passed or missed)."""
        gates = self.path.gates
        return gates[self._next_gate] if self._next_gate < len(gates) else None

    @property
    def done(self) -> bool:
        """The follow is over (see :class:`FollowStep`)."""
        return self._done

    def update(self, t_s: float, position_m: ArrayLike | None) -> FollowStep:
        """One update at time ``t_s`` with the drone's estimated position (None: unknown).

        Parameters
        ----------
        t_s : float
            Time, s; never decreasing.
        position_m : array_like of shape (3,) or None
            Estimated position, world frame, m.

        Returns
        -------
        FollowStep
        """
        if not math.isfinite(t_s):
            raise ValueError(f"t_s must be finite, got {t_s}")
        if self._last_t is not None and t_s < self._last_t:
            raise ValueError(f"time went backwards: {t_s} s after {self._last_t} s")
        dt = 0.0 if self._last_t is None else min(t_s - self._last_t, MAX_STEP_S)
        self._last_t = t_s
        path, fs = self.path, self.path.follow
        length = path.length_m
        passed: list[GateCrossing] = []
        missed: list[Gate] = []
        pos = None if position_m is None else np.asarray(position_m, dtype=np.float64)
        if pos is not None:
            if pos.shape != (3,):
                raise ValueError(f"position_m must have shape (3,), got {pos.shape}")
            reach = self._ref + self._lookahead(self._ref)
            s, _ = path.project(pos, self._progress, reach)
            self._progress = max(self._progress, s)
            self._resolve_gates(t_s, pos, passed, missed)
            self._last_pos = pos.copy()
        if self._done:
            return self._step(0.0, passed, missed)
        held = self._held()
        v = min(self._speed + fs.accel_m_s2 * dt, path.speed_cap_m_s(self._ref, held, dt_s=dt))
        ahead = min(self._ref + v * dt, length)
        v = min(v, path.speed_cap_m_s(ahead, held, end=False, dt_s=dt))  # not into a gate
        target = min(self._ref + v * dt, length)
        target = min(target, self._progress + self._lookahead(target))
        new = max(self._ref, target)
        speed = (new - self._ref) / dt if dt > 0.0 else 0.0
        self._ref, self._speed = new, speed
        self._setpoint = _frozen(path.point_at(new))
        at_end = self._ref >= length - _MATCH_M
        end = np.asarray(path.end_m)
        if at_end and pos is not None and np.linalg.norm(pos - end) <= fs.end_tolerance_m:
            self._done = True
            while self._next_gate < len(path.gates):
                missed.append(path.gates[self._next_gate])
                self._missed.append(path.gates[self._next_gate])
                self._next_gate += 1
            return self._step(0.0, passed, missed)
        return self._step(speed, passed, missed)

    def _held(self) -> tuple[bool, ...]:
        return tuple(k >= self._next_gate for k in range(len(self.path.gates)))

    def _lookahead(self, s_m: float) -> float:
        fs = self.path.follow
        near = self.path.near_gate(s_m, self._held())
        return fs.gate_lookahead_m if near else fs.lookahead_m

    def _resolve_gates(
        self, t_s: float, pos: FloatArray, passed: list[GateCrossing], missed: list[Gate]
    ) -> None:
        """Crossings of the next gates' planes between the last estimate and this one."""
        path, fs = self.path, self.path.follow
        last = self._last_pos
        while self._next_gate < len(path.gates):
            gate = path.gates[self._next_gate]
            s_gate = path.gate_arc_m[self._next_gate]
            if last is not None and self._progress >= s_gate - fs.slow_from_m:
                d0, d1 = gate.signed_distance_m(last), gate.signed_distance_m(pos)
                if (d0 <= 0.0 < d1) or (d0 >= 0.0 > d1):
                    point = last + (d0 / (d0 - d1)) * (pos - last)
                    x, y, z = (float(v) for v in point)
                    crossing = GateCrossing(gate, t_s, (x, y, z), gate.offset_m(point))
                    passed.append(crossing)
                    self._crossings.append(crossing)
                    self._next_gate += 1
                    continue
            if self._progress > s_gate + fs.slow_from_m:
                missed.append(gate)
                self._missed.append(gate)
                self._next_gate += 1
                continue
            return

    def _step(self, speed: float, passed: list[GateCrossing], missed: list[Gate]) -> FollowStep:
        velocity = _frozen(self.path.tangent_at(self._ref) * speed)
        return FollowStep(
            self._setpoint,
            velocity,
            self._progress,
            self._ref,
            speed,
            tuple(passed),
            tuple(missed),
            self._done,
        )


def _frozen(v: FloatArray) -> FloatArray:
    v = np.array(v, dtype=np.float64)
    v.flags.writeable = False
    return v
