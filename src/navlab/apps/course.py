"""The course as the camera sees it: survey the tags, build the planning world, judge a flight.

The paper located its hoops once from ArUco tags and planned in a copy of the scene.
Here the survey runs on camera frames taken while the drones are on the ground (any
frame source: a real camera, or the simulator's camera rendering the arena), each
bound tag is located on its plane and averaged (:class:`~navlab.estimate.landmarks.
LandmarkSurvey`), and the hoops and obstacles it locates replace the arena file's
declared poses in the :class:`~navlab.plan.PlanningWorld`. Objects whose tag was not
seen (or that carry none) keep their declared pose, and the survey says so.

The judge works on the simulator's truth only: a hoop is passed when the drone's
centre crosses its plane inside the opening minus the drone's radius; a collision is a
stretch of the flight where the drone's sphere (without the planning margin) touches a
hoop's frame or an obstacle.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from navlab.config import ArenaConfig
from navlab.course import HoopConfig, ObstacleConfig
from navlab.errors import InputError
from navlab.estimate.landmarks import LandmarkSurvey, LocatedObject, wrap_angle
from navlab.missions import CourseMission, FlightPath, FollowSpec, Gate, MissionSpec
from navlab.plan import (
    BoxObstacle,
    CylinderObstacle,
    HoopGeometry,
    HoopPlan,
    PlannerConfig,
    PlannerName,
    PlanningWorld,
    plan_hoops,
)
from navlab.plan.planner import PLANNERS
from navlab.runtime.realtime import hardware_source
from navlab.sim.render import Renderer
from navlab.sim.world import World
from navlab.vision.aruco import ArucoConfig, TagDetector
from navlab.vision.camera import CameraModel
from navlab.vision.sources import FrameSource
from navlab.viz.course_figures import CourseHoop, CourseObstacle, course_figure
from navlab.viz.figures import save_figure

__all__ = [
    "CoursePlanResult",
    "CourseSurvey",
    "FlightJudgement",
    "HoopPass",
    "PlannedCourse",
    "camera_shadows",
    "course_world",
    "hoops_figure",
    "hoops_path",
    "judge_flight",
    "plan_course",
    "plan_course_mission",
    "planner_name",
    "run_plan",
    "sim_survey_frames",
    "survey_course",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class CourseSurvey:
    """The hoops and obstacles as located from their tags (or as declared when unseen).

    Attributes
    ----------
    hoops : tuple of HoopConfig
        Every hoop of the arena, at its located pose where its tag was seen.
    obstacles : tuple of ObstacleConfig
        Every obstacle, likewise.
    located : dict of int to LocatedObject
        What each seen tag located, by tag id.
    frames : int
        Frames surveyed.
    unseen : tuple of int
        Bound tag ids never seen (their objects keep the declared pose).
    unbound : tuple of int
        Tag ids seen but bound to nothing in the arena file.
    """

    hoops: tuple[HoopConfig, ...]
    obstacles: tuple[ObstacleConfig, ...]
    located: dict[int, LocatedObject]
    frames: int
    unseen: tuple[int, ...]
    unbound: tuple[int, ...]

    def hoop_errors(self, truth: Iterable[HoopConfig]) -> tuple[list[float], list[float]]:
        """Per hoop: distance of the located centre from ``truth`` (m) and axis error (deg)."""
        dist, ang = [], []
        for got, want in zip(self.hoops, truth, strict=True):
            dist.append(math.dist(got.centre_m, want.centre_m))
            ang.append(abs(math.degrees(wrap_angle(got.yaw_rad - want.yaw_rad))))
        return dist, ang


def sim_survey_frames(
    arena: ArenaConfig, frames: int, *, seed: int = 0
) -> Iterator[NDArray[np.uint8]]:
    """``frames`` images of the simulated arena from its first camera, drones on the ground."""
    params = arena.sim_params()
    world = World(arena.world_spec(), params, seed=seed)
    renderer = Renderer(arena.camera_models()[0], arena.render_options())
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x73757276]))
    scene = world.scene()
    for _ in range(frames):
        yield renderer.render(scene, rng).image


def survey_course(
    arena: ArenaConfig, images: Iterable[NDArray[np.uint8]], camera: CameraModel
) -> CourseSurvey:
    """Locate the arena's tagged hoops and obstacles in ``images`` and average them.

    Parameters
    ----------
    arena : ArenaConfig
        The bindings (tag ids, mounts, plane heights) and the declared course.
    images : iterable of ndarray of shape (H, W) or (H, W, 3), uint8
        Frames with the drones on the ground.
    camera : CameraModel
        The calibrated camera with its world pose.
    """
    mounts = arena.tag_mounts()
    survey = LandmarkSurvey(mounts, camera, arena.tag_heights_m())
    detector = TagDetector(ArucoConfig(arena.aruco_dictionary), None)
    for image in images:
        survey.add(detector.detect(image))
    located = survey.freeze()
    hoops = list(arena.hoops)
    obstacles = list(arena.obstacles)
    for found in located.values():
        mount = found.mount
        if mount.kind == "hoop":
            hoops[mount.index] = hoops[mount.index].model_copy(
                update={"centre_m": found.position_m, "yaw_deg": math.degrees(found.yaw_rad)}
            )
        else:
            obstacles[mount.index] = obstacles[mount.index].model_copy(
                update={
                    "centre_m": found.position_m[:2],
                    "yaw_deg": math.degrees(found.yaw_rad),
                }
            )
    unseen = tuple(m.tag_id for m in mounts if m.tag_id not in located)
    unbound = tuple(sorted(survey.unbound))
    return CourseSurvey(tuple(hoops), tuple(obstacles), located, survey.frames, unseen, unbound)


def _hoop_geometry(k: int, hoop: HoopConfig) -> HoopGeometry:
    return HoopGeometry(
        centre_m=hoop.centre_m,
        normal=hoop.axis,
        inner_radius_m=hoop.inner_radius_m,
        tube_m=hoop.tube_m,
        id=k,
    )


def _obstacle_geometry(o: ObstacleConfig) -> BoxObstacle | CylinderObstacle:
    if o.shape == "cylinder":
        assert o.radius_m is not None
        return CylinderObstacle(o.centre_m, o.radius_m, 0.0, o.height_m)
    assert o.size_m is not None
    return BoxObstacle(
        (o.centre_m[0], o.centre_m[1], 0.5 * o.height_m),
        (o.size_m[0], o.size_m[1], o.height_m),
        math.radians(o.yaw_deg),
    )


def _tag_plates(hoops: Iterable[HoopConfig]) -> list[BoxObstacle]:
    """The plate of a hoop's tag mounted above the floor, a thin box not to hit either."""
    plates = []
    for hoop in hoops:
        mount = hoop.mount(0)
        if hoop.tag is None or mount is None or mount.plane_height_m(hoop.centre_m[2]) < 0.05:
            continue
        centre, yaw = mount.tag_pose(hoop.centre_m, hoop.yaw_rad)
        plates.append(BoxObstacle(centre, (hoop.tag.size_m, hoop.tag.size_m, 0.004), yaw))
    return plates


SHADOW_BAND_M = 0.2
"""Height of each vertical cylinder that stands for a slice of a blind spot, m."""


def camera_shadows(
    obstacles: Iterable[ObstacleConfig], camera_m: FloatArray, floor_m: float
) -> list[CylinderObstacle]:
    """The camera's blind spots below the obstacles' tops, as stacks of vertical cylinders.

    Seen from the camera at ``camera_m``, an obstacle's top (its footprint's circle, or
    its tag's if larger) hides a cone below it that leans away from the camera; a drone
    inside it loses its marker. Each slice of :data:`SHADOW_BAND_M` between ``floor_m``
    and the top is covered by a cylinder holding the cone's cross-sections in it.
    """
    cx, cy, cz = (float(v) for v in camera_m)
    out = []
    for o in obstacles:
        top = o.height_m
        if top <= floor_m or top >= cz:
            continue
        r0 = 0.5 * math.hypot(*o.footprint_m) if o.shape == "box" else float(o.radius_m or 0.0)
        if o.tag is not None:
            r0 = max(r0, o.tag.size_m / math.sqrt(2.0))
        ox, oy = o.centre_m
        z_hi = top
        while z_hi > floor_m + 1e-9:
            z_lo = max(z_hi - SHADOW_BAND_M, floor_m)
            k_lo, k_hi = (cz - z_lo) / (cz - top), (cz - z_hi) / (cz - top)
            ax, ay = cx + (ox - cx) * k_lo, cy + (oy - cy) * k_lo
            bx, by = cx + (ox - cx) * k_hi, cy + (oy - cy) * k_hi
            mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
            radius = r0 * k_lo + 0.5 * math.hypot(ax - bx, ay - by)
            out.append(CylinderObstacle((mx, my), radius, z_lo, z_hi))
            z_hi = z_lo
    return out


def course_world(
    arena: ArenaConfig,
    survey: CourseSurvey | None = None,
    *,
    camera: CameraModel | None = None,
    margin_m: float | None = None,
    unbounded: bool = False,
    judge: bool = False,
) -> PlanningWorld:
    """The :class:`~navlab.plan.PlanningWorld` of the arena's course.

    Parameters
    ----------
    arena : ArenaConfig
        Bounds, drone radius and margin (``plan:``), the declared course.
    survey : CourseSurvey, optional
        Located hoops and obstacles to use instead of the declared ones.
    camera : CameraModel, optional
        The camera whose blind spots to keep out of (default: the arena's first, with
        calibration files relative to the working directory).
    margin_m : float, optional
        Override the planning margin, m (0 to judge collisions of the drone itself).
    unbounded : bool
        Replace the flyable box by a huge one (judging a flight that takes off and
        lands below the planning floor).
    judge : bool
        Only the solid course: leave out the camera's blind spots (``plan.keep_visible``
        adds them for planning, :func:`camera_shadows`).
    """
    hoops = arena.hoops if survey is None else survey.hoops
    obstacles = arena.obstacles if survey is None else survey.obstacles
    plan = arena.plan
    shadows = []
    if plan.keep_visible and not judge:
        eye = (camera or arena.camera_models()[0]).position_m
        shadows = camera_shadows(obstacles, eye, plan.bounds_min_m[2])
    lo, hi = (
        ((-1e3, -1e3, -1e3), (1e3, 1e3, 1e3))
        if unbounded
        else (plan.bounds_min_m, plan.bounds_max_m)
    )
    return PlanningWorld(
        bounds_min_m=lo,
        bounds_max_m=hi,
        hoops=tuple(_hoop_geometry(k, h) for k, h in enumerate(hoops)),
        obstacles=(*(_obstacle_geometry(o) for o in obstacles), *_tag_plates(hoops), *shadows),
        drone_radius_m=plan.drone_radius_m,
        margin_m=plan.margin_m if margin_m is None else margin_m,
        approach_m=plan.approach_m,
    )


def plan_course(
    arena: ArenaConfig,
    survey: CourseSurvey | None,
    config: PlannerConfig,
    *,
    start_m: tuple[float, float, float],
    camera: CameraModel | None = None,
) -> HoopPlan:
    """Plan the arena's hoops in order (``plan.order``) from ``start_m``, back to it.

    ``camera`` as in :func:`course_world`.

    Raises
    ------
    UnreachableError
        A leg had no path within the budget (the message names it).
    """
    world = course_world(arena, survey, camera=camera)
    order = arena.plan.order or tuple(range(len(arena.hoops)))
    return plan_hoops(world, start_m, order, config, end_m=start_m)


def hoops_path(
    plan: HoopPlan, arena: ArenaConfig, survey: CourseSurvey | None, follow: FollowSpec
) -> FlightPath:
    """The planned path as a :class:`~navlab.missions.FlightPath` with a gate per hoop.

    Each gate's usable radius is the opening minus the drone's radius.
    """
    hoops = arena.hoops if survey is None else survey.hoops
    gates = []
    for leg in plan.legs:
        if leg.leg != "through":
            continue
        hoop = hoops[leg.hoop]
        gates.append(
            Gate(
                centre_m=hoop.centre_m,
                normal=hoop.axis,
                radius_m=hoop.inner_radius_m - arena.plan.drone_radius_m,
                id=leg.hoop,
            )
        )
    points = plan.points_m
    keep = np.concatenate(([True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-6))
    return FlightPath(points[keep], tuple(gates), follow)


def hoops_figure(
    arena: ArenaConfig, plan: HoopPlan, flown_m: FloatArray | None, *, view: str = "top"
) -> Figure:
    """The plan and the flight among the arena's (true) hoops and obstacles."""
    hoops = [
        CourseHoop(
            h.centre_m,
            h.axis,
            h.inner_radius_m,
            h.outer_radius_m,
            f"hoop {k}",
        )
        for k, h in enumerate(arena.hoops)
    ]
    obstacles = []
    for o in arena.obstacles:
        if o.shape == "cylinder":
            t = np.linspace(0.0, 2.0 * np.pi, 48)
            r = float(o.radius_m or 0.0)
            poly = np.column_stack((o.centre_m[0] + r * np.cos(t), o.centre_m[1] + r * np.sin(t)))
        else:
            sx, sy = o.footprint_m
            c, s = math.cos(math.radians(o.yaw_deg)), math.sin(math.radians(o.yaw_deg))
            corners = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) / 2.0
            poly = corners @ np.array([[c, s], [-s, c]]) + np.asarray(o.centre_m)
        obstacles.append(CourseObstacle(poly, o.height_m))
    legs = [(leg.leg, leg.path.points_m) for leg in plan.legs]
    return course_figure(
        legs, hoops, obstacles, flown_m=flown_m, view="side" if view == "side" else "top"
    )


@dataclass(frozen=True, slots=True)
class HoopPass:
    """How the drone crossed one hoop's plane (truth).

    Attributes
    ----------
    hoop : int
    passed : bool
        It crossed inside the opening minus the drone's radius.
    offset_m : float or None
        Distance of the closest crossing from the hoop's centre, m (None: it never
        crossed the plane near the hoop).
    t_s : float or None
        When, s.
    """

    hoop: int
    passed: bool
    offset_m: float | None
    t_s: float | None


@dataclass(frozen=True, slots=True)
class FlightJudgement:
    """A flight through the course judged from the truth.

    Attributes
    ----------
    passes : tuple of HoopPass
    collisions : int
        Separate stretches of the flight in contact with a hoop or an obstacle.
    min_clearance_m : float
        Smallest distance between the drone's sphere and the course while airborne, m.
    """

    passes: tuple[HoopPass, ...]
    collisions: int
    min_clearance_m: float

    @property
    def hoops_passed(self) -> int:
        """Number of hoops passed."""
        return sum(p.passed for p in self.passes)


def judge_flight(
    arena: ArenaConfig, t_s: FloatArray, centre_m: FloatArray, *, airborne: NDArray[np.bool_]
) -> FlightJudgement:
    """Judge a flight from the truth (the arena's declared course is the real one).

    Parameters
    ----------
    arena : ArenaConfig
    t_s : ndarray of shape (F,)
        Times, s.
    centre_m : ndarray of shape (F, 3)
        The drone's true centre, world frame, m.
    airborne : ndarray of shape (F,), bool
        Samples to judge for collisions (off the ground).
    """
    radius = arena.plan.drone_radius_m
    passes = []
    for k, hoop in enumerate(arena.hoops):
        c = np.asarray(hoop.centre_m)
        axis = np.array(hoop.axis)
        d = (centre_m - c) @ axis
        best: tuple[float, float] | None = None
        for i in np.flatnonzero(np.sign(d[:-1]) * np.sign(d[1:]) < 0):
            f = d[i] / (d[i] - d[i + 1])
            p = centre_m[i] + f * (centre_m[i + 1] - centre_m[i])
            off = float(np.linalg.norm(p - c))
            if off < 2.0 * hoop.outer_radius_m and (best is None or off < best[0]):
                best = (off, float(t_s[i] + f * (t_s[i + 1] - t_s[i])))
        if best is None:
            passes.append(HoopPass(k, False, None, None))
        else:
            passes.append(HoopPass(k, best[0] < hoop.inner_radius_m - radius, best[0], best[1]))
    world = course_world(arena, margin_m=0.0, unbounded=True, judge=True)
    clear = np.array([world.clearance_m(*map(float, p)) for p in centre_m[airborne]])
    touching = clear < 0.0
    collisions = int(touching[0]) + int(np.sum(touching[1:] & ~touching[:-1])) if len(clear) else 0
    return FlightJudgement(
        tuple(passes), collisions, float(clear.min()) if len(clear) else math.inf
    )


def planner_name(name: str) -> PlannerName:
    """``name`` as an OMPL planner's name, or an InputError naming ``--planner``."""
    for known in PLANNERS:
        if name == known:
            return known
    raise InputError(f"--planner must be rrtstar, informed or bitstar, got {name!r}")


@dataclass(frozen=True, slots=True)
class CoursePlanResult:
    """What ``navlab plan`` prints: the plan of the declared course and its figures."""

    plan: HoopPlan
    figures: tuple[Path, ...]

    def to_json(self) -> dict[str, Any]:
        """``hoops``, ``paths`` (per leg: ``hoop``, ``leg``, ``points``, ...), ``plan_time_s``."""
        return {**self.plan.to_json(), "figures": [str(p) for p in self.figures]}


def run_plan(
    arena: ArenaConfig,
    *,
    planner: str | None = None,
    budget_s: float | None = None,
    seed: int | None = None,
    out: Path | None = None,
    base_dir: Path | None = None,
) -> CoursePlanResult:
    """Plan through the arena's hoops as declared (``plan:`` settings, overridden here).

    The path starts at the first drone's take-off point (1 m above its start) and
    returns there. Figures ``plan_top.png`` and ``plan_side.png`` go to ``out``; the
    camera's calibration files are read relative to ``base_dir``.

    Raises
    ------
    InputError
        No hoops, a bad planner name or budget, a course that cannot be flown, or the
        ``plan`` extra missing.
    UnreachableError
        A leg had no path within the budget (the message names it).
    """
    if not arena.hoops:
        raise InputError("the arena has no hoops: nothing to plan (add a hoops: section)")
    if budget_s is not None and not (math.isfinite(budget_s) and budget_s > 0.0):
        raise InputError(f"--budget must be > 0 s, got {budget_s}")
    settings = arena.plan
    config = PlannerConfig(
        planner=planner_name(planner or settings.planner),
        budget_s=settings.budget_s if budget_s is None else budget_s,
        seed=settings.seed if seed is None else seed,
    )
    start = arena.drones[0].start_m
    takeoff = (start[0], start[1], start[2] + 1.0)
    camera = arena.camera_models(base_dir)[0]
    plan = plan_course(arena, None, config, start_m=takeoff, camera=camera)
    figures: list[Path] = []
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        for view in ("top", "side"):
            fig = hoops_figure(arena, plan, None, view=view)
            figures.append(save_figure(fig, out / f"plan_{view}.png"))
    return CoursePlanResult(plan, tuple(figures))


@dataclass(frozen=True, slots=True)
class PlannedCourse:
    """A hoops mission made flyable: the survey, the plan and the ``path`` mission."""

    survey: CourseSurvey
    plan: HoopPlan
    mission: MissionSpec


def _camera_images(source: FrameSource, frames: int) -> Iterator[NDArray[np.uint8]]:
    try:
        for _ in range(frames):
            frame = source.read()
            if frame is None:
                return
            yield frame.image
    finally:
        source.close()


def plan_course_mission(
    arena: ArenaConfig,
    course: CourseMission,
    *,
    sim: bool,
    base_dir: Path | None = None,
    seed: int = 0,
) -> PlannedCourse:
    """Survey the tags, plan through the hoops from the first drone's take-off point, back.

    The survey reads ``course.survey_frames`` frames from the arena's camera (the
    simulator's camera with ``sim``), before anything flies.

    Raises
    ------
    InputError
        No hoops, a tag never seen, no camera source on hardware, a course that cannot
        be flown, the ``plan`` extra missing.
    UnreachableError
        A leg could not be planned within the budget (named).
    """
    if not arena.hoops:
        raise InputError("a hoops mission needs hoops: the arena has no hoops: section")
    if len(arena.drones) != 1:
        raise InputError(f"a hoops mission flies one drone; the arena has {len(arena.drones)}")
    camera = arena.camera_models(base_dir)[0]
    images = (
        sim_survey_frames(arena, course.survey_frames, seed=seed)
        if sim
        else _camera_images(hardware_source(arena), course.survey_frames)
    )
    survey = survey_course(arena, images, camera)
    hoop_tags = [m.tag_id for m in arena.tag_mounts() if m.kind == "hoop"]
    missing = [t for t in survey.unseen if t in hoop_tags]
    if missing:
        raise InputError(
            f"tag {missing[0]} (bound to a hoop) was not seen in {survey.frames} frames: "
            "check that it lies in the camera's view, face up, and is printed at size_m"
        )
    settings = arena.plan
    start = arena.drones[0].start_m
    takeoff = (start[0], start[1], start[2] + course.takeoff_height_m)
    config = PlannerConfig(planner=settings.planner, budget_s=settings.budget_s, seed=settings.seed)
    plan = plan_course(arena, survey, config, start_m=takeoff, camera=camera)
    path = hoops_path(plan, arena, survey, course.follow)
    return PlannedCourse(survey, plan, course.mission(path))
