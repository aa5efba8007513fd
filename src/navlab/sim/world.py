"""The simulated arena: drones, a ground robot on its line, hoops, obstacles, floor markers.

:class:`World` owns a :class:`~navlab.sim.fleet.Fleet` and the objects around it and
advances them together in simulated time. Timed events (MSP frames crossing the
modelled Wi-Fi link, see :mod:`navlab.sim.link_model`) run at their exact physics
step: :meth:`World.run_until` advances the numba kernel in batches between events.
A world is a :class:`~navlab.sim.server.SteppedBackend`, so virtual Plutos can serve
it over TCP in real time as well.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from navlab.lines import ClosedPath
from navlab.sim.backend import DroneReadout
from navlab.sim.fleet import Fleet
from navlab.sim.params import SimParams
from navlab.sim.scene import (
    DiscMarker,
    FloorParams,
    Hoop,
    MarkerKind,
    Scene,
    TexturedPatch,
    aruco_patch,
    rotation_from_normal,
)

__all__ = [
    "OBSTACLE_TOP_DROP_M",
    "REFERENCE_MARKER_ID0",
    "ROBOT_MARKER_ID",
    "ROBOT_MARKER_LIFT_M",
    "ClosedPath",
    "GroundRobot",
    "HoopSpec",
    "MarkerSpec",
    "ObstacleSpec",
    "ReferenceMarkerSpec",
    "RobotSpec",
    "SpeedProfile",
    "TagSpec",
    "World",
    "WorldSpec",
]


ROBOT_MARKER_ID = 100
"""Marker id of the ground robot's deck marker in scenes and render truth."""
ROBOT_MARKER_LIFT_M = 0.001
"""Height of the robot's marker above its deck (the print's thickness), m."""
REFERENCE_MARKER_ID0 = 200
"""Marker id of the first floor reference marker."""


def _deck_texture() -> NDArray[np.uint8]:
    """A mid-grey deck with a darker rim, 64 × 64."""
    tex = np.full((64, 64), 150, np.uint8)
    tex[:4, :] = tex[-4:, :] = tex[:, :4] = tex[:, -4:] = 60
    return tex


_BODY_TEXTURE = np.full((8, 8), 120, np.uint8)
_BOX_TEXTURE = np.full((8, 8), 70, np.uint8)

OBSTACLE_TOP_DROP_M = 0.001
"""An obstacle's top is drawn this far below its height, m, so its tag lies on top of it."""
"""A drone's frame and props from above: uniform mid grey (albedo 0.43).

Not darker: a dark body right around a marker printed with its 15 mm margin (1.5 px at
3 m) merges with the black ring in the blur, and the ring's apparent size, hence its
range, comes out about 3 % short (9 cm too high at 3 m in the landing demo); mount
markers on a light plate."""


def _disc_texture() -> NDArray[np.uint8]:
    """A dark disc on a transparent-looking floor-grey square (the top of a pole), 64 × 64."""
    yy, xx = np.mgrid[0:64, 0:64]
    inside = (xx - 31.5) ** 2 + (yy - 31.5) ** 2 <= 31.5**2
    return np.where(inside, 40, 115).astype(np.uint8)


@dataclass(frozen=True, slots=True)
class MarkerSpec:
    """A circular WhyCon marker: black ring of ``outer_m`` with a white disc of ``inner_m``.

    The paper used 55/20 mm; WhyCon's default is 122/50 mm.
    """

    outer_m: float = 0.055
    inner_m: float = 0.020


@dataclass(frozen=True, slots=True)
class SpeedProfile:
    """How fast a ground robot drives along its line over time.

    Attributes
    ----------
    kind : {"constant", "varying", "stop_and_go"}
        ``constant``: ``speed_m_s`` throughout; ``varying``: a sinusoid between
        ``min_m_s`` and ``max_m_s`` with period ``period_s`` starting at phase
        ``phase_rad``; ``stop_and_go``: ``speed_m_s`` for ``period_s − stop_s``, then
        stopped for ``stop_s``, each change of speed eased over ``ramp_s``.
    speed_m_s : float
        Cruising speed, m/s.
    min_m_s, max_m_s : float
        Bounds of a ``varying`` speed, m/s.
    period_s : float
        Period of the variation or of one drive-and-stop cycle, s.
    stop_s : float
        Time stopped per cycle (``stop_and_go``), s.
    ramp_s : float
        Time to speed up or slow down (``stop_and_go``), s.
    phase_rad : float
        Phase of the ``varying`` sinusoid at t = 0, rad.
    """

    kind: Literal["constant", "varying", "stop_and_go"] = "constant"
    speed_m_s: float = 0.1
    min_m_s: float = 0.1
    max_m_s: float = 0.3
    period_s: float = 10.0
    stop_s: float = 2.0
    ramp_s: float = 0.5
    phase_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("constant", "varying", "stop_and_go"):
            raise ValueError(f"kind must be constant, varying or stop_and_go, got {self.kind!r}")
        if min(self.speed_m_s, self.min_m_s) < 0.0 or self.max_m_s < self.min_m_s:
            raise ValueError("speeds must be >= 0 with min_m_s <= max_m_s")
        if self.period_s <= 0.0 or self.ramp_s < 0.0 or not 0.0 <= self.stop_s < self.period_s:
            raise ValueError("need period_s > 0, ramp_s >= 0 and 0 <= stop_s < period_s")

    @classmethod
    def constant(cls, speed_m_s: float) -> SpeedProfile:
        """``speed_m_s`` throughout."""
        return cls("constant", speed_m_s=speed_m_s)

    @property
    def max_speed_m_s(self) -> float:
        """The fastest the robot ever drives, m/s."""
        return self.max_m_s if self.kind == "varying" else self.speed_m_s

    @property
    def mean_speed_m_s(self) -> float:
        """Average speed over a period, m/s."""
        if self.kind == "varying":
            return 0.5 * (self.min_m_s + self.max_m_s)
        if self.kind == "stop_and_go":
            ramp = min(self.ramp_s, 0.5 * (self.period_s - self.stop_s))
            # each smoothstep ramp covers half its time at full speed
            return self.speed_m_s * (self.period_s - self.stop_s - ramp) / self.period_s
        return self.speed_m_s

    def speed_at(self, t_s: float) -> float:
        """Speed along the line at time ``t_s``, m/s."""
        if self.kind == "varying":
            mid = 0.5 * (self.min_m_s + self.max_m_s)
            amp = 0.5 * (self.max_m_s - self.min_m_s)
            return mid + amp * math.sin(2.0 * math.pi * t_s / self.period_s + self.phase_rad)
        if self.kind == "stop_and_go":
            tau = t_s % self.period_s
            drive = self.period_s - self.stop_s
            if tau >= drive:
                return 0.0
            ramp = min(self.ramp_s, 0.5 * drive)
            if ramp <= 0.0:
                return self.speed_m_s
            up = min(tau / ramp, 1.0)
            down = min((drive - tau) / ramp, 1.0)
            u = min(up, down)
            return self.speed_m_s * u * u * (3.0 - 2.0 * u)
        return self.speed_m_s


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """A ground robot that follows a printed closed line and carries a landing deck.

    Attributes
    ----------
    path : ClosedPath
    speed : SpeedProfile
        Speed along the line over time.
    deck_size_m : tuple of float
        Deck length and width, m.
    deck_height_m : float
        Deck height above the floor, m.
    marker : MarkerSpec
        The robot's own marker, on the deck's centre line.
    start_s_m : float
        Start position along the line, m.
    marker_offset_m : float
        Where the marker sits ahead of the deck's centre along the robot's heading, m
        (negative: behind; 0: on the centre, as in the paper). The deck's centre, the
        landing spot, is what follows the line.
    """

    path: ClosedPath = field(default_factory=lambda: ClosedPath.circle(0.8))
    speed: SpeedProfile = field(default_factory=SpeedProfile)
    deck_size_m: tuple[float, float] = (0.30, 0.25)
    deck_height_m: float = 0.12
    marker: MarkerSpec = field(default_factory=lambda: MarkerSpec(0.122, 0.050))
    start_s_m: float = 0.0
    marker_offset_m: float = 0.0


@dataclass(frozen=True, slots=True)
class TagSpec:
    """An ArUco tag lying face up where the world puts it (on a hoop, an obstacle, the floor).

    Attributes
    ----------
    id : int
        Id in ``dictionary``.
    size_m : float
        Side of the black square, m.
    centre_m : tuple of 3 float
        Centre of the tag, world frame, m.
    yaw_rad : float
        Direction of the tag's x axis (right on the printed tag), rad from world +x.
    dictionary : str
        OpenCV's dictionary name without ``DICT_`` (``"4X4_50"``).
    """

    id: int
    size_m: float
    centre_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    dictionary: str = "4X4_50"


@dataclass(frozen=True, slots=True)
class HoopSpec:
    """A vertical hoop to fly through, optionally carrying an ArUco tag.

    Attributes
    ----------
    centre_m : tuple of float
        Centre of the opening, world frame, m.
    yaw_rad : float
        Direction of the hoop's axis (the way through), rad from world +x.
    inner_radius_m : float
        Radius of the opening, m.
    tube_m : float
        Thickness of the frame, m.
    tag : TagSpec or None
        Its tag (the arena file's binding puts it, by default on the hoop's top).
    """

    centre_m: tuple[float, float, float]
    yaw_rad: float = 0.0
    inner_radius_m: float = 0.25
    tube_m: float = 0.03
    tag: TagSpec | None = None


@dataclass(frozen=True, slots=True)
class ObstacleSpec:
    """An obstacle standing on the floor: a vertical cylinder or a box.

    Attributes
    ----------
    centre_m : tuple of 2 float
        Centre of its base, m.
    height_m : float
        Height of its top, m.
    radius_m : float or None
        A cylinder's radius, m (None: a box).
    size_m : tuple of 2 float or None
        A box's sides along its x and y, m.
    yaw_rad : float
        A box's yaw, rad.
    tag : TagSpec or None
        Its tag (by default on the centre of its top).
    """

    centre_m: tuple[float, float]
    height_m: float
    radius_m: float | None = None
    size_m: tuple[float, float] | None = None
    yaw_rad: float = 0.0
    tag: TagSpec | None = None

    def __post_init__(self) -> None:
        if (self.radius_m is None) == (self.size_m is None):
            raise ValueError("an obstacle has either radius_m (cylinder) or size_m (box)")


@dataclass(frozen=True, slots=True)
class ReferenceMarkerSpec:
    """A marker lying on the floor at a measured position (extrinsic calibration)."""

    position_m: tuple[float, float]
    marker: MarkerSpec = field(default_factory=lambda: MarkerSpec(0.122, 0.050))


@dataclass(frozen=True, slots=True)
class WorldSpec:
    """What is in the arena.

    Attributes
    ----------
    drone_starts_m : tuple of (x, y, z)
        Start positions of the drones, m.
    drone_headings_rad : tuple of float or None
        Start headings (default: all facing world +x).
    drone_marker : MarkerSpec
        The marker every drone carries.
    drone_body_m : float or None
        Side of the square body drawn under each drone's marker (frame and props seen
        from above, mid grey), m: it hides what lies below, like the ground robot's
        marker under a drone about to land on it. None: only the marker is drawn.
    robot : RobotSpec or None
    hoops, obstacles, reference_markers : tuples
    tags : tuple of TagSpec
        Loose tags (on the floor, say), besides those of the hoops and obstacles.
    """

    drone_starts_m: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 0.0),)
    drone_headings_rad: tuple[float, ...] | None = None
    drone_marker: MarkerSpec = field(default_factory=MarkerSpec)
    drone_body_m: float | None = None
    robot: RobotSpec | None = None
    hoops: tuple[HoopSpec, ...] = ()
    obstacles: tuple[ObstacleSpec, ...] = ()
    reference_markers: tuple[ReferenceMarkerSpec, ...] = ()
    tags: tuple[TagSpec, ...] = ()


class GroundRobot:
    """A robot following its closed line with its speed profile (it is not commanded).

    ``s_m`` is the distance driven since the start (from ``start_s_m``), ``t_s`` the
    time since the start.
    """

    def __init__(self, spec: RobotSpec) -> None:
        self.spec = spec
        self.line = spec.path.geometry()
        self.s_m = spec.start_s_m
        self.t_s = 0.0

    @property
    def speed_m_s(self) -> float:
        """Current speed along the line, m/s."""
        return self.spec.speed.speed_at(self.t_s)

    def pose(self) -> tuple[float, float, float]:
        """Current (x, y, heading) on the line, m and rad."""
        return self.line.pose(self.s_m)

    def velocity(self) -> tuple[float, float]:
        """Current velocity (vx, vy), m/s."""
        _, _, yaw = self.pose()
        v = self.speed_m_s
        return v * math.cos(yaw), v * math.sin(yaw)

    def advance(self, dt_s: float) -> None:
        """Drive for ``dt_s`` seconds (midpoint rule on the speed profile)."""
        self.s_m += self.spec.speed.speed_at(self.t_s + 0.5 * dt_s) * dt_s
        self.t_s += dt_s

    def deck_row(self) -> list[float]:
        """The deck as a fleet surface row: x, y, vx, vy, yaw, half_x, half_y, z."""
        x, y, yaw = self.pose()
        vx, vy = self.velocity()
        lx, ly = self.spec.deck_size_m
        return [x, y, vx, vy, yaw, lx / 2, ly / 2, self.spec.deck_height_m]


class World:
    """Drones and their surroundings, advanced together in simulated time.

    Parameters
    ----------
    spec : WorldSpec, optional
    params : SimParams, optional
    seed : int, optional
        Seed of the world's random generator (sensor errors, noise, link model).
    """

    def __init__(
        self, spec: WorldSpec | None = None, params: SimParams | None = None, *, seed: int = 0
    ) -> None:
        self.spec = spec or WorldSpec()
        self.params = params or SimParams()
        self.rng = np.random.default_rng(seed)
        headings = (
            None
            if self.spec.drone_headings_rad is None
            else np.asarray(self.spec.drone_headings_rad)
        )
        self.fleet = Fleet(
            np.asarray(self.spec.drone_starts_m, dtype=np.float64).reshape(-1, 3),
            self.params,
            headings=headings,
            rng=np.random.default_rng(self.rng.integers(2**63)),
        )
        self.link_rng = np.random.default_rng(self.rng.integers(2**63))
        self.robot = GroundRobot(self.spec.robot) if self.spec.robot is not None else None
        self._hoops, self._static_patches = self._course()
        self._events: list[tuple[float, int, Callable[[], None]]] = []
        self._seq = itertools.count()
        self._update_surfaces()

    # -- time ---------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of drones."""
        return self.fleet.n

    @property
    def time_s(self) -> float:
        """Simulation time, s."""
        return self.fleet.time_s

    @property
    def time_tolerance_s(self) -> float:
        """Times closer than this are the same instant (1e-9 of a physics step), s.

        Everything that compares a target with :attr:`time_s` must use it, or a target a
        hair ahead is neither reached nor stepped to.
        """
        return 1e-9 * self.params.dt_s

    def schedule(self, at_s: float, action: Callable[[], None]) -> None:
        """Run ``action`` when the simulation reaches ``at_s`` (s), at that physics step."""
        heapq.heappush(self._events, (at_s, next(self._seq), action))

    def _advance_fleet(self, n_steps: int) -> None:
        if n_steps <= 0:
            return
        self.fleet.advance(n_steps)
        if self.robot is not None:
            self.robot.advance(n_steps * self.params.dt_s)
            self._update_surfaces()

    def _update_surfaces(self) -> None:
        if self.robot is not None:
            self.fleet.set_surfaces([self.robot.deck_row()])

    def run_until(self, t_s: float) -> int:
        """Advance to ``t_s`` (s), running scheduled events at their step; returns steps taken."""
        dt = self.params.dt_s
        tol = self.time_tolerance_s
        steps = 0
        while True:
            due = self._events[0][0] if self._events else math.inf
            target = min(due, t_s)
            n = max(0, math.ceil((target - self.time_s - tol) / dt))
            self._advance_fleet(n)
            steps += n
            while self._events and self._events[0][0] <= self.time_s + tol:
                _, _, action = heapq.heappop(self._events)
                action()
            if due > t_s and self.time_s >= t_s - tol:
                return steps

    def step(self, dt_s: float) -> int:
        """Advance by ``dt_s`` seconds (the lockstep API); returns physics steps taken."""
        return self.run_until(self.time_s + dt_s)

    # -- truth ------------------------------------------------------------------------
    def marker_positions(self) -> NDArray[np.float64]:
        """True centres of the drones' markers (on top of each drone), world frame, m, (N, 3)."""
        up = self.fleet.world_R_body()[:, :, 2]
        out: NDArray[np.float64] = self.fleet.pos + self.params.marker_height_m * up
        return out

    def scene(self, *, floor_seed: int = 0) -> Scene:
        """What a camera sees now: markers, robot deck, hoops with their tags, obstacles.

        Marker ids: drones 0..N−1, the robot :data:`ROBOT_MARKER_ID`, floor references
        :data:`REFERENCE_MARKER_ID0` + k.
        """
        spec = self.spec
        rot = self.fleet.world_R_body()
        centres = self.marker_positions()
        vel = self.fleet.vel
        markers = [
            DiscMarker(
                id=i,
                position_m=centres[i],
                world_R_marker=rot[i],
                outer_m=spec.drone_marker.outer_m,
                inner_m=spec.drone_marker.inner_m,
                velocity_m_s=vel[i],
                kind=MarkerKind.DRONE,
            )
            for i in range(self.n)
        ]
        patches: list[TexturedPatch] = []
        if spec.drone_body_m is not None:
            below = self.fleet.pos + 0.5 * self.params.marker_height_m * rot[:, :, 2]
            patches.extend(
                TexturedPatch(
                    texture=_BODY_TEXTURE,
                    centre_m=below[i],
                    size_m=(spec.drone_body_m, spec.drone_body_m),
                    world_R_patch=rot[i],
                    velocity_m_s=vel[i],
                    name="drone body",
                )
                for i in range(self.n)
            )
        if self.robot is not None:
            x, y, yaw = self.robot.pose()
            vx, vy = self.robot.velocity()
            r = self.robot.spec
            up = rotation_from_normal((0.0, 0.0, 1.0), yaw_rad=yaw)
            patches.append(
                TexturedPatch(
                    texture=_deck_texture(),
                    centre_m=np.array([x, y, r.deck_height_m]),
                    size_m=r.deck_size_m,
                    world_R_patch=up,
                    velocity_m_s=np.array([vx, vy, 0.0]),
                    name="robot deck",
                )
            )
            markers.append(
                DiscMarker(
                    id=ROBOT_MARKER_ID,
                    position_m=np.array(
                        [
                            x + r.marker_offset_m * math.cos(yaw),
                            y + r.marker_offset_m * math.sin(yaw),
                            r.deck_height_m + ROBOT_MARKER_LIFT_M,
                        ]
                    ),
                    world_R_marker=up,
                    outer_m=r.marker.outer_m,
                    inner_m=r.marker.inner_m,
                    velocity_m_s=np.array([vx, vy, 0.0]),
                    kind=MarkerKind.ROBOT,
                )
            )
        for k, ref in enumerate(spec.reference_markers):
            markers.append(
                DiscMarker(
                    id=REFERENCE_MARKER_ID0 + k,
                    position_m=np.array([ref.position_m[0], ref.position_m[1], 0.0005]),
                    outer_m=ref.marker.outer_m,
                    inner_m=ref.marker.inner_m,
                    kind=MarkerKind.REFERENCE,
                )
            )
        patches.extend(self._static_patches)
        return Scene(tuple(markers), tuple(patches), self._hoops, FloorParams(seed=floor_seed))

    def _course(self) -> tuple[tuple[Hoop, ...], tuple[TexturedPatch, ...]]:
        """The hoops, and the obstacles' tops and tags: static, built once."""
        spec = self.spec
        patches: list[TexturedPatch] = []
        hoops = []
        for k, hoop in enumerate(spec.hoops):
            axis = (math.cos(hoop.yaw_rad), math.sin(hoop.yaw_rad), 0.0)
            hoops.append(
                Hoop(
                    centre_m=np.asarray(hoop.centre_m, dtype=np.float64),
                    inner_radius_m=hoop.inner_radius_m,
                    tube_m=hoop.tube_m,
                    world_R_hoop=rotation_from_normal(axis),
                    id=k,
                )
            )
        for obstacle in spec.obstacles:
            top = np.array([*obstacle.centre_m, obstacle.height_m - OBSTACLE_TOP_DROP_M])
            if obstacle.radius_m is not None:
                side = 2.0 * obstacle.radius_m
                texture, size = _disc_texture(), (side, side)
            else:
                assert obstacle.size_m is not None
                texture, size = _BOX_TEXTURE, obstacle.size_m
            patches.append(
                TexturedPatch(
                    texture=texture,
                    centre_m=top,
                    size_m=size,
                    world_R_patch=rotation_from_normal((0.0, 0.0, 1.0), yaw_rad=obstacle.yaw_rad),
                    name="obstacle",
                )
            )
        tags = [h.tag for h in spec.hoops] + [o.tag for o in spec.obstacles] + list(spec.tags)
        patches.extend(
            aruco_patch(
                f"DICT_{tag.dictionary}",
                tag.id,
                tag.size_m,
                tag.centre_m,
                rotation_from_normal((0.0, 0.0, 1.0), yaw_rad=tag.yaw_rad),
            )
            for tag in tags
            if tag is not None
        )
        return tuple(hoops), tuple(patches)

    # -- DroneBackend (delegated to the fleet) ------------------------------------------
    def receive_rc(self, index: int, channels: tuple[int, ...]) -> None:
        """A SET_RAW_RC frame reaching drone ``index`` now."""
        self.fleet.receive_rc(index, channels)

    def receive_command(self, index: int, code: int) -> bool:
        """MSP_SET_COMMAND reaching drone ``index`` now."""
        return self.fleet.receive_command(index, code)

    def calibrate_acc(self, index: int) -> bool:
        """MSP_ACC_CALIBRATION for drone ``index``."""
        return self.fleet.calibrate_acc(index)

    def set_acc_trim(self, index: int, pitch_dd: int, roll_dd: int) -> None:
        """MSP_SET_ACC_TRIM for drone ``index``, decidegrees."""
        self.fleet.set_acc_trim(index, pitch_dd, roll_dd)

    def readout(self, index: int) -> DroneReadout:
        """What drone ``index`` reports over MSP now."""
        return self.fleet.readout(index)
