r"""Formations: the paper's three and general N-drone patterns, on one shared clock.

A :class:`FormationSpec` names a pattern and its sizes; :meth:`FormationSpec.plan`
turns it, for the drones' start positions, into a :class:`FormationPlan`: a sequence
of *steps*, each a slot per drone, a move time and a hold time. Every drone flies the
same timeline (:class:`~navlab.missions.spec.MissionSpec` of kind ``timed``): all
setpoints leave their slots together and arrive together, each on a straight line with
the same smooth time-scaling :math:`s(\tau) = 3\tau^2 - 2\tau^3`.

Slots are assigned to drones to minimise the total squared travel (the linear
assignment of Turpin, Michael and Kumar's CAPT): with every drone on a straight line
and one common time-scaling, such paths do not cross, and the plan checks the
separation along them exactly: the distance between two drones moving together from
:math:`a_i, a_j` to :math:`b_i, b_j` is :math:`|p + s q|` with :math:`p = a_i - a_j`,
:math:`q = (b_i - b_j) - p`, minimal at :math:`s^* = \mathrm{clip}(-p \cdot q / q
\cdot q, 0, 1)`. A plan whose separation anywhere is below ``min_separation_m``, or
whose slots leave the arena, is refused with a :class:`FormationError`.

Patterns (``pattern``):

- ``circle``: the paper's circular traversal. 36 setpoints 10° apart on a circle of
  radius ``r``: :math:`x = r \sin(a \cdot 10° + d \cdot w)`,
  :math:`y = r \cos(a \cdot 10° + d \cdot w)` with ``dist_apart`` :math:`d = 0` and
  ``wc_id`` :math:`w = 0` for the paper's one drone; with N drones :math:`d = 360°/N`,
  :math:`w = 0 … N-1`.
- ``rotation``: the paper's rotation formation: the same traversal with three drones,
  :math:`d = 120°`, :math:`w = 0, 1, 2` (N drones: :math:`d = 360°/N`).
- ``square``: the paper's square traversal: two drones at opposite vertices of a square
  (inscribed in the circle of radius ``r``) move vertex to vertex; a third holds the
  centre.
- ``line``, ``grid``, ``v``: N drones ``spacing_m`` apart; the pattern then turns by 45°
  about its centre and back, slots re-assigned at each turn to minimise travel. A pattern
  too big to turn inside the arena, or whose turn would pass two drones too close,
  contracts to 80 % about its centre and expands back instead (every pair's distance
  then changes monotonically along the straight glides, so it never dips below the
  smaller of its two ends).
- ``crossing``: two staggered rows face each other and swap sides through the centre
  line at one height, and back: each drone passes between two of the other row, half a
  spacing from each (the hard case for identities). Roles are fixed: no re-assignment.

Take-off is in sequence (drone ``k`` after ``k · takeoff_gap_s``), the formation starts
when all are up, and landing is in sequence too (drone ``k`` holds its last slot
``k · land_gap_s`` longer).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field
from scipy.optimize import linear_sum_assignment

from navlab.errors import InputError
from navlab.files import read_yaml, validate_file
from navlab.missions.course import CourseMission, load_course_mission
from navlab.missions.spec import MissionSpec, Waypoint, load_mission, smoothstep

__all__ = [
    "PATTERNS",
    "FormationError",
    "FormationPlan",
    "FormationSpec",
    "FormationStep",
    "Pattern",
    "grid_layout",
    "load_flight",
    "min_pairwise_separation",
    "transition_separation",
]

FloatArray = NDArray[np.float64]

Pattern = Literal["rotation", "circle", "square", "line", "grid", "v", "crossing"]
PATTERNS: tuple[str, ...] = get_args(Pattern)

#: Default drone count per pattern: the paper's set-ups, ten for the general ones.
DEFAULT_DRONES = {
    "rotation": 3,
    "circle": 1,
    "square": 3,
    "line": 5,
    "grid": 9,
    "v": 5,
    "crossing": 10,
}

_STEP_DEG = 10.0
_TRAVERSAL_STEPS = 36
_CONTRACTION = 0.8
"""Scale of the contracted pattern (the transition of patterns too big to turn)."""
_PEAK_SPEED_FACTOR = 1.5
"""Peak speed of the smooth time-scaling over the mean speed (ds/dτ at τ = ½)."""


class FormationError(ValueError):
    """A formation that cannot be flown as asked (separation, arena, drone count)."""


@dataclass(frozen=True, slots=True)
class FormationStep:
    """One step of a formation: every drone's slot, reached together.

    Attributes
    ----------
    slots_m : ndarray of shape (N, 3)
        Slot of each drone (in drone order), world frame, m.
    move_s : float
        Time to move there from the previous step's slots, s.
    hold_s : float
        Time to hold there, s.
    """

    slots_m: FloatArray
    move_s: float
    hold_s: float


@dataclass(frozen=True, slots=True)
class FormationPlan:
    """A formation planned for given drones: its steps and the numbers that prove it safe.

    Attributes
    ----------
    spec : FormationSpec
    starts_m : ndarray of shape (N, 3)
        Where the drones stand, m.
    steps : tuple of FormationStep
        The timeline after take-off; the first step moves from the take-off points.
    schedule_start_s : float
        When the first step's move starts, from the missions' start, s.
    min_separation_m : float
        Smallest distance between two drones' setpoints anywhere on the plan, m.
    """

    spec: FormationSpec
    starts_m: FloatArray
    steps: tuple[FormationStep, ...]
    schedule_start_s: float
    min_separation_m: float

    @property
    def n(self) -> int:
        """Number of drones."""
        return int(self.starts_m.shape[0])

    @property
    def formed_s(self) -> float:
        """When the first slots are reached, from the missions' start, s."""
        return self.schedule_start_s + self.steps[0].move_s

    @property
    def duration_s(self) -> float:
        """When the last drone starts landing, from the missions' start, s."""
        total = sum(s.move_s + s.hold_s for s in self.steps)
        return self.schedule_start_s + total + (self.n - 1) * self.spec.land_gap_s

    def missions(self) -> list[MissionSpec]:
        """One ``timed`` mission per drone, in drone order."""
        out = []
        spec = self.spec
        for k in range(self.n):
            waypoints = [
                Waypoint(
                    tuple(float(v) for v in step.slots_m[k]),  # type: ignore[arg-type]
                    tolerance_m=0.05,
                    hold_s=step.hold_s,
                    move_s=step.move_s,
                )
                for step in self.steps
            ]
            last = waypoints[-1]
            waypoints[-1] = replace(last, hold_s=last.hold_s + k * spec.land_gap_s)
            out.append(
                MissionSpec(
                    name=f"{spec.name} #{k}",
                    kind="timed",
                    waypoints=tuple(waypoints),
                    takeoff_height_m=spec.height_m,
                    land_at_end=True,
                    max_duration_s=self.duration_s + 60.0,
                    takeoff_delay_s=k * spec.takeoff_gap_s,
                    schedule_start_s=self.schedule_start_s,
                )
            )
        return out

    def setpoints_m(self, t_s: float) -> FloatArray:
        """Every drone's scheduled setpoint at ``t_s`` after the missions' start, shape (N, 3).

        Before the schedule: the take-off points.
        """
        prev = _takeoff_points(self.starts_m, self.spec.height_m)
        t = t_s - self.schedule_start_s
        for step in self.steps:
            if t < step.move_s:
                return prev + smoothstep(max(t, 0.0) / step.move_s) * (step.slots_m - prev)
            t -= step.move_s + step.hold_s
            prev = step.slots_m
            if t < 0.0:
                return prev.copy()
        return prev.copy()


@dataclass(frozen=True, slots=True)
class FormationSpec:
    """A formation: its pattern, sizes and timing.

    Attributes
    ----------
    pattern : str
        One of :data:`PATTERNS`.
    name : str
    height_m : float
        Flying height of every slot, m (1.0).
    radius_m : float
        Circle radius of ``circle``, ``rotation`` and ``square``, m (0.6).
    spacing_m : float
        Neighbour distance of ``line``, ``grid``, ``v`` and ``crossing``, m (0.6).
    move_s, hold_s : float
        Time of each move and each hold, s (2.0, 2.0; a move is lengthened so that its
        peak speed stays below ``max_speed_m_s``).
    seconds : float
        How long the formation flies once formed, s (60): the pattern's steps repeat.
    min_separation_m : float
        Smallest allowed distance between two drones, m (0.25).
    tracking_margin_m : float
        Allowance for two drones' tracking errors together, m (0.07: √2 times the 5 cm
        p95 of one drone in the simulated formations): setpoints are kept
        ``min_separation_m`` plus this apart, so the drones themselves keep
        ``min_separation_m``.
    max_speed_m_s : float
        Peak setpoint speed, m/s (0.5).
    takeoff_gap_s, land_gap_s : float
        Interval between take-offs, between landings, s (1.0, 1.5).
    centre_m : tuple of 2 float
        Centre of the pattern on the floor, m (0, 0).
    """

    pattern: Pattern
    name: str = ""
    height_m: float = 1.0
    radius_m: float = 0.6
    spacing_m: float = 0.6
    move_s: float = 2.0
    hold_s: float = 2.0
    seconds: float = 60.0
    min_separation_m: float = 0.25
    tracking_margin_m: float = 0.07
    max_speed_m_s: float = 0.5
    takeoff_gap_s: float = 1.0
    land_gap_s: float = 1.5
    centre_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise FormationError(
                f"pattern must be one of {', '.join(PATTERNS)}, got {self.pattern!r}"
            )
        if not self.name:
            object.__setattr__(self, "name", self.pattern)
        for name in (
            "height_m",
            "radius_m",
            "spacing_m",
            "move_s",
            "seconds",
            "min_separation_m",
            "max_speed_m_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise FormationError(f"{name} must be > 0, got {value}")
        for name in ("hold_s", "takeoff_gap_s", "land_gap_s", "tracking_margin_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise FormationError(f"{name} must be >= 0, got {value}")

    # -- planning -------------------------------------------------------------------
    def plan(
        self,
        starts_m: ArrayLike,
        *,
        bounds_min_m: Sequence[float] | None = None,
        bounds_max_m: Sequence[float] | None = None,
        takeoff_settle_s: float = 4.0,
    ) -> FormationPlan:
        """Plan this formation for drones standing at ``starts_m`` (shape (N, 3), m).

        Parameters
        ----------
        starts_m : array_like of shape (N, 3)
        bounds_min_m, bounds_max_m : sequence of 3 float, optional
            The arena box every slot must stay inside (10 cm in from its faces).
        takeoff_settle_s : float
            Time from the last take-off to the first move, s.

        Raises
        ------
        FormationError
            Too few or too many drones for the pattern, slots outside the bounds, or
            a separation below ``min_separation_m`` (on the ground, at a slot or on
            the way); the message says which drones and where.
        """
        starts = np.asarray(starts_m, dtype=np.float64).reshape(-1, 3)
        n = starts.shape[0]
        gap = min_pairwise_separation(starts[:, :2])
        if n > 1 and gap < self.min_separation_m:
            raise FormationError(
                f"the drones' start positions are {gap:.2f} m apart at the closest, below "
                f"the minimum separation of {self.min_separation_m:g} m"
            )
        layouts, reassign = self._layouts(n)
        lift = _takeoff_points(starts, self.height_m)
        centre = np.array([*self.centre_m, 0.0])
        layouts = [np.column_stack([xy, np.full(n, self.height_m)]) + centre for xy in layouts]
        self._check_bounds(layouts[0], bounds_min_m, bounds_max_m)
        # fixed roles: the pattern's own steps; re-assigned: the turn by 45°, or (a pattern
        # too big to turn inside the arena or without a close pass) the contraction
        candidates = [layouts] if not reassign else [layouts[:2], [layouts[0], layouts[2]]]
        first_error: FormationError | None = None
        for sequence in candidates:
            try:
                for xy in sequence:
                    self._check_bounds(xy, bounds_min_m, bounds_max_m)
                steps = self._steps(sequence, lift, reassign=reassign)
                break
            except FormationError as err:
                first_error = first_error or err
        else:
            assert first_error is not None
            raise first_error
        froms = [lift] + [st.slots_m for st in steps[:-1]]
        separation = min(
            min_pairwise_separation(starts[:, :2]),
            *(transition_separation(a, st.slots_m) for a, st in zip(froms, steps, strict=True)),
        )
        start = (n - 1) * self.takeoff_gap_s + takeoff_settle_s
        return FormationPlan(self, starts, tuple(steps), start, separation)

    def _steps(
        self, layouts: list[FloatArray], lift: FloatArray, *, reassign: bool
    ) -> list[FormationStep]:
        """The timeline through ``layouts`` (repeated) for ``seconds``, each glide checked."""
        steps: list[FormationStep] = []
        prev = lift
        order: NDArray[np.intp] | None = None
        elapsed = 0.0
        k = 0
        while True:
            layout = layouts[k % len(layouts)]
            if order is None or reassign:
                order = _min_travel(prev, layout)
            slots = layout[order]
            self._check_transition(prev, slots, k)
            move = self._move_time(prev, slots)
            steps.append(FormationStep(slots, move, self.hold_s))
            # the formation flies from the end of the first glide: every hold counts,
            # every glide after the first
            elapsed += self.hold_s + (move if k > 0 else 0.0)
            prev = slots
            k += 1
            if elapsed >= self.seconds:
                return steps

    def _layouts(self, n: int) -> tuple[list[FloatArray], bool]:
        """The pattern's layouts, each (N, 2) in role order, m, and whether to re-assign.

        With re-assignment, slots go to drones anew at every step (least travel);
        without it, roles are fixed at the first step.
        """
        p = self.pattern
        if p in ("circle", "rotation"):
            apart = 360.0 / n
            offsets = np.radians(apart * np.arange(n))
            out = []
            for a in range(_TRAVERSAL_STEPS):
                ang = math.radians(a * _STEP_DEG) + offsets
                out.append(
                    np.column_stack([self.radius_m * np.sin(ang), self.radius_m * np.cos(ang)])
                )
            return out, False
        if p == "square":
            if n not in (2, 3):
                raise FormationError(f"the square traversal flies 2 or 3 drones, got {n}")
            h = self.radius_m / math.sqrt(2.0)
            v = np.array([[h, h], [-h, h], [-h, -h], [h, -h]])
            out = []
            for k in range(4):
                rows = [v[k], v[(k + 2) % 4]] + ([np.zeros(2)] if n == 3 else [])
                out.append(np.array(rows))
            return out, False
        if p == "crossing":
            if n < 2 or n % 2:
                raise FormationError(f"crossing needs an even number of drones (>= 2), got {n}")
            half = n // 2
            # each drone passes between two of the other row, half the row spacing from
            # each: that gap must keep the separation plus both drones' tracking error
            s = max(self.spacing_m, 2.0 * (self.min_separation_m + self.tracking_margin_m) + 0.06)
            xs = (np.arange(half) - (half - 1) / 2.0) * s
            d = max(s, self.min_separation_m * 2.0)
            row_a = np.column_stack([xs - s / 4.0, np.full(half, -d)])
            row_b = np.column_stack([xs + s / 4.0, np.full(half, d)])
            there = np.vstack([row_a, row_b])
            back = there * np.array([1.0, -1.0])
            return [there, back], False
        base = {"line": _line, "grid": grid_layout, "v": _vee}[p](n, self.spacing_m)
        base = base - 0.5 * (base.min(axis=0) + base.max(axis=0))  # centre its bounding box
        c, s_ = math.cos(math.pi / 4), math.sin(math.pi / 4)
        turned = base @ np.array([[c, s_], [-s_, c]])
        return [base, turned, _CONTRACTION * base], True

    def _move_time(self, a: FloatArray, b: FloatArray) -> float:
        far = float(np.max(np.linalg.norm(b - a, axis=1)))
        return max(self.move_s, _PEAK_SPEED_FACTOR * far / self.max_speed_m_s)

    def _check_bounds(
        self, slots: FloatArray, lo: Sequence[float] | None, hi: Sequence[float] | None
    ) -> None:
        margin = 0.1
        for name, bound, sign in (("bounds_min_m", lo, 1.0), ("bounds_max_m", hi, -1.0)):
            if bound is None:
                continue
            for axis in range(3):
                inner = bound[axis] + sign * margin
                outside = [bool(sign * (v - inner) < 0.0) for v in slots[:, axis].tolist()]
                if any(outside):
                    k = outside.index(True)
                    raise FormationError(
                        f"the {self.pattern} pattern puts a drone at "
                        f"({slots[k, 0]:.2f}, {slots[k, 1]:.2f}, {slots[k, 2]:.2f}) m, "
                        f"outside the arena ({name} {list(bound)} less {margin} m): "
                        "use fewer drones, a smaller spacing or radius"
                    )

    def _check_transition(self, a: FloatArray, b: FloatArray, k: int) -> None:
        n = a.shape[0]
        need = self.min_separation_m + self.tracking_margin_m
        for i in range(n):
            for j in range(i + 1, n):
                d = _pair_min_distance(a[i] - a[j], (b[i] - b[j]) - (a[i] - a[j]))
                if d < need - 1e-9:
                    where = "forming up" if k == 0 else f"step {k}"
                    raise FormationError(
                        f"the {self.pattern} pattern brings drones {i} and {j} within "
                        f"{d:.2f} m of each other ({where}), below the minimum separation "
                        f"of {self.min_separation_m:g} m plus the tracking margin of "
                        f"{self.tracking_margin_m:g} m: use a larger spacing or radius, "
                        "or fewer drones"
                    )

    # -- files ----------------------------------------------------------------------
    @classmethod
    def from_json(cls, data: object, *, source: str, default_name: str) -> FormationSpec:
        """Validate formation data (as in a mission file of ``kind: formation``)."""
        model = validate_file(
            _FormationModel,
            data,
            source,
            what="a formation mission file",
            hint="pass a formation file (kind: formation, pattern:; see examples/missions/)",
        )
        fields = model.model_dump(exclude={"kind"})
        fields["name"] = fields["name"] or default_name
        try:
            return cls(**fields)
        except FormationError as err:
            raise InputError(f"{source}: {err}") from err


class _FormationModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: Literal["formation"]
    pattern: Pattern
    name: str | None = Field(default=None, min_length=1)
    height_m: float = Field(default=1.0, gt=0.0)
    radius_m: float = Field(default=0.6, gt=0.0)
    spacing_m: float = Field(default=0.6, gt=0.0)
    move_s: float = Field(default=2.0, gt=0.0)
    hold_s: float = Field(default=2.0, ge=0.0)
    seconds: float = Field(default=60.0, gt=0.0)
    min_separation_m: float = Field(default=0.25, gt=0.0)
    tracking_margin_m: float = Field(default=0.07, ge=0.0)
    max_speed_m_s: float = Field(default=0.5, gt=0.0)
    takeoff_gap_s: float = Field(default=1.0, ge=0.0)
    land_gap_s: float = Field(default=1.5, ge=0.0)
    centre_m: tuple[float, float] = (0.0, 0.0)


def load_flight(path: str | Path) -> MissionSpec | FormationSpec | CourseMission:
    """Read a mission file: one drone's mission, a formation, or a course through hoops.

    ``kind: formation`` is a :class:`FormationSpec`, ``kind: hoops`` a
    :class:`~navlab.missions.course.CourseMission` (planned when flown).

    Raises
    ------
    InputError
        As :func:`~navlab.missions.spec.load_mission`, naming the file and the field.
    """
    p = Path(path)
    data = read_yaml(p, "mission file")
    if isinstance(data, dict) and data.get("kind") == "formation":
        return FormationSpec.from_json(data, source=str(p), default_name=p.stem)
    if isinstance(data, dict) and data.get("kind") == "hoops":
        return load_course_mission(data, str(p), p.stem)
    return load_mission(p)


# -- geometry -------------------------------------------------------------------------
def _takeoff_points(starts: FloatArray, height_m: float) -> FloatArray:
    out = starts.copy()
    out[:, 2] = starts[:, 2] + height_m
    return out


def _min_travel(a: FloatArray, b: FloatArray) -> NDArray[np.intp]:
    """Row order of ``b`` that minimises the total squared travel from ``a``."""
    cost = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)
    rows, cols = linear_sum_assignment(cost)
    order = np.empty(a.shape[0], dtype=np.intp)
    order[rows] = cols
    return order


def _pair_min_distance(p: FloatArray, q: FloatArray) -> float:
    qq = float(q @ q)
    s = 0.0 if qq <= 0.0 else min(max(-float(p @ q) / qq, 0.0), 1.0)
    return float(np.linalg.norm(p + s * q))


def min_pairwise_separation(points: ArrayLike) -> float:
    """Smallest distance between two of ``points`` (shape (N, D)), m; ``inf`` for one."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[0] < 2:
        return math.inf
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
    d[np.diag_indices(pts.shape[0])] = np.inf
    return float(d.min())


def transition_separation(a: ArrayLike, b: ArrayLike) -> float:
    """Smallest distance between two drones moving together from ``a`` to ``b``, m.

    ``a`` and ``b`` have shape (N, 3); every drone moves on its straight line with the
    same time-scaling.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    n = a.shape[0]
    if n < 2:
        return math.inf
    p = a[:, None, :] - a[None, :, :]
    q = (b[:, None, :] - b[None, :, :]) - p
    qq = (q * q).sum(axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(qq > 0.0, -(p * q).sum(axis=2) / qq, 0.0)
    s = np.clip(s, 0.0, 1.0)
    d = np.linalg.norm(p + s[:, :, None] * q, axis=2)
    d[np.diag_indices(n)] = np.inf
    return float(d.min())


def _line(n: int, s: float) -> FloatArray:
    return np.column_stack([np.arange(n) * s, np.zeros(n)])


def grid_layout(n: int, spacing_m: float) -> FloatArray:
    """``n`` points on a square grid ``spacing_m`` apart, rows filled in turn, shape (n, 2), m.

    ``ceil(√n)`` columns; the grid's bounding box is centred on the origin (a partly
    filled last row does not pull the others off centre).
    """
    cols = max(1, math.ceil(math.sqrt(n)))
    k = np.arange(n)
    xy = np.column_stack([(k % cols) * spacing_m, (k // cols) * spacing_m])
    centred: FloatArray = xy - 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    return centred


def _vee(n: int, s: float) -> FloatArray:
    pts = [(0.0, 0.0)]
    ang = math.radians(35.0)
    for k in range(1, n):
        arm = (k + 1) // 2
        side = 1.0 if k % 2 else -1.0
        pts.append((-arm * s * math.cos(ang), side * arm * s * math.sin(ang)))
    return np.array(pts)


def formation_json(plan: FormationPlan) -> dict[str, Any]:
    """A plan's summary as JSON-ready data."""
    return {
        "pattern": plan.spec.pattern,
        "drones": plan.n,
        "steps": len(plan.steps),
        "schedule_start_s": round(plan.schedule_start_s, 3),
        "duration_s": round(plan.duration_s, 3),
        "planned_min_separation_m": round(plan.min_separation_m, 4),
    }
