"""``navlab demo hoops``: the paper's second application, through hoops located by ArUco tags.

The paper's set-up: hoops located once from ArUco tags seen by the overhead camera,
paths planned with OMPL's RRT* (three legs per hoop: to the entry point on the hoop's
axis, through, away), flown as waypoints. Here the tags are found in the rendered
camera (not read from the simulator's truth), the hoops and obstacles they locate make
the planning world, RRT* plans in it, and the drone follows the path in lockstep with
the simulator; the judge then reads the truth: hoops passed, collisions, clearance.

The arena is the paper's camera (640×480, 95° lens, 3 m up) over hoops of 25 cm
opening with their tags on the floor beside them, a tall pole and a low box in the way
(both tagged on top); each seed moves and turns the hoops a little (and seeds the camera
noise, the sensors and the planner).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from navlab.apps.course import (
    CourseSurvey,
    FlightJudgement,
    hoops_figure,
    hoops_path,
    judge_flight,
    plan_course,
    planner_name,
    sim_survey_frames,
    survey_course,
)
from navlab.apps.flight_demo import paper_arena
from navlab.apps.record import RecordChoice, publishing
from navlab.config import ArenaConfig, DroneConfig
from navlab.course import HoopConfig, ObstacleConfig, PlanSettings, TagConfig
from navlab.errors import InputError
from navlab.missions import FollowSpec, MissionSpec
from navlab.plan import HoopPlan, PlannerConfig
from navlab.runtime.flight import FlightLog, fly_lockstep
from navlab.viz.figures import save_figure

__all__ = ["HoopsDemoResult", "hoops_arena", "replace_arena", "run_hoops_demo"]

SURVEY_FRAMES = 30
"""Frames averaged by the survey with the drone on the ground (¼ s at 120 fps)."""

LONG_BUDGET_S = 2.0
"""Planning time per leg of the reference plan that ``path_len_ratio`` compares with, s."""

_SLOTS: tuple[tuple[float, float, float, float], ...] = (
    (-0.70, -0.55, 1.00, 0.0),
    (0.85, -0.10, 1.00, 80.0),
    (-0.20, 0.70, 1.00, 180.0),
    (0.95, 0.80, 1.10, 0.0),
    (-1.15, 0.25, 0.90, -90.0),
)
"""Hoop centres (x, y, z, m) and axis yaws (deg) of the demo's course, in flying order."""


LOST_HOLD_S = 0.5
"""The course's safety rule: a marker hidden up to this long keeps flying on the estimate,
s. Seen from above, the drone's marker crosses the outline of the hoop's frame as it
passes and is hidden for 0.3–0.6 s. Neutral sticks after the default 0.2 s let the drone
drift off the line right at the opening. While hidden the filter coasts on the sticks it
was sent (:mod:`navlab.estimate.command_model`); on a constant-velocity prediction
instead, 0.8 s ran away (the controller chased a prediction that ignored it). With the
model 0.8 s flew as well as 0.5 s; 0.5 s covers every hidden spell measured (≤ 0.58 s)
and keeps open-loop flight short."""

COURSE_FOLLOW = FollowSpec(gate_speed_m_s=0.35)
"""How the demo flies its path: through the hoops at 0.35 m/s, so the frame hides the
marker for a shorter time as it passes (examples/missions/hoops.yaml flies the same)."""

TAG_INWARD_M = 0.35
"""A demo hoop's tag lies on the floor this far from the hoop's foot towards the camera's
nadir, m: seen from above, a raised hoop's frame leans away from the nadir, and so never
covers the tag there."""


def inward_tag_offset(
    centre_m: tuple[float, float, float], yaw_deg: float
) -> tuple[float, float, float]:
    """The mount offset of a tag on the floor :data:`TAG_INWARD_M` inward of its hoop, m.

    The hoop's centre from the tag, in the tag's frame, for a tag lying from the hoop's
    foot towards the world origin (the nadir).
    """
    x, y, z = centre_m
    r = math.hypot(x, y)
    ux, uy = (x / r, y / r) if r > 1e-9 else (1.0, 0.0)
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    wx, wy = TAG_INWARD_M * ux, TAG_INWARD_M * uy  # from the tag to the foot, world frame
    return (round(c * wx + s * wy, 4), round(-s * wx + c * wy, 4), z)


def hoops_arena(hoops: int = 3, seed: int = 0) -> ArenaConfig:
    """The paper's camera over ``hoops`` tagged hoops, a tagged pole and a tagged box.

    Each seed moves every hoop by up to 8 cm and turns it by up to 15° (seeded).
    """
    if not 1 <= hoops <= len(_SLOTS):
        raise InputError(f"--hoops must be within 1..{len(_SLOTS)}, got {hoops}")
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x686F6F70]))
    course = []
    for k, (x, y, z, yaw) in enumerate(_SLOTS[:hoops]):
        dx, dy = rng.uniform(-0.08, 0.08, size=2)
        centre = (round(x + dx, 4), round(y + dy, 4), z)
        yaw_deg = round(yaw + float(rng.uniform(-15.0, 15.0)), 3)
        course.append(
            HoopConfig(
                centre_m=centre,
                yaw_deg=yaw_deg,
                inner_radius_m=0.25,
                tube_m=0.03,
                tag=TagConfig(id=k + 1, size_m=0.2, offset_m=inward_tag_offset(centre, yaw_deg)),
            )
        )
    base = paper_arena(1)
    return replace_arena(
        base,
        name="hoops",
        drones=(DroneConfig(start_m=(-1.3, 0.0, 0.0)),),
        hoops=tuple(course),
        obstacles=(
            ObstacleConfig(
                shape="cylinder",
                centre_m=(0.1, -0.45),
                radius_m=0.08,
                height_m=1.7,
                tag=TagConfig(id=10, size_m=0.15),
            ),
            ObstacleConfig(
                shape="box",
                centre_m=(0.48, 0.5),
                size_m=(0.2, 0.15),
                height_m=0.85,
                yaw_deg=20.0,
                tag=TagConfig(id=11, size_m=0.15),
            ),
        ),
        safety={"lost_hold_s": LOST_HOLD_S},
        plan=PlanSettings(
            bounds_min_m=(-1.7, -1.25, 0.4), bounds_max_m=(1.7, 1.25, 1.7), margin_m=0.08
        ),
    )


def replace_arena(arena: ArenaConfig, **fields: Any) -> ArenaConfig:
    """``arena`` with ``fields`` replaced, validated again."""
    return ArenaConfig.model_validate({**arena.model_dump(exclude_unset=True), **fields})


@dataclass(frozen=True, slots=True)
class HoopsDemoResult:
    """One flight through the course (``to_json`` field names are a contract).

    Attributes
    ----------
    seed : int
    planner : str
    survey : CourseSurvey
    plan : HoopPlan
    reference_length_m : float
        Length of the same legs planned with :data:`LONG_BUDGET_S` per leg, m.
    judgement : FlightJudgement
    hoop_pose_err_m, hoop_pose_err_deg : tuple of float
        Per hoop, the located centre's distance from the truth (m) and axis error (deg).
    flight_time_s : float
        From take-off to touchdown, s.
    log : FlightLog
    figures : tuple of Path
    """

    seed: int
    planner: str
    survey: CourseSurvey
    plan: HoopPlan
    reference_length_m: float
    judgement: FlightJudgement
    hoop_pose_err_m: tuple[float, ...]
    hoop_pose_err_deg: tuple[float, ...]
    flight_time_s: float
    log: FlightLog
    figures: tuple[Path, ...] = ()

    @property
    def ok(self) -> bool:
        """Every hoop passed and no collision."""
        j = self.judgement
        return j.hoops_passed == len(j.passes) and j.collisions == 0

    def to_json(self) -> dict[str, Any]:
        """``hoops``, ``hoops_passed``, ``collisions``, ``plan_time_s``, ``path_len_m``, ..."""
        j = self.judgement
        return {
            "seed": self.seed,
            "planner": self.planner,
            "hoops": len(j.passes),
            "hoops_passed": j.hoops_passed,
            "collisions": j.collisions,
            "plan_time_s": round(self.plan.plan_time_s, 4),
            "path_len_m": round(self.plan.length_m, 4),
            "reference_len_m": round(self.reference_length_m, 4),
            "path_len_ratio": round(self.plan.length_m / self.reference_length_m, 4),
            "min_clearance_m": round(j.min_clearance_m, 4),
            "planned_clearance_m": round(self.plan.min_clearance_m, 4),
            "flight_time_s": round(self.flight_time_s, 2),
            "hoop_pose_err_m": round(max(self.hoop_pose_err_m, default=0.0), 4),
            "hoop_pose_err_deg": round(max(self.hoop_pose_err_deg, default=0.0), 3),
            "survey_frames": self.survey.frames,
            "unseen_tags": list(self.survey.unseen),
            "passes": [
                {
                    "hoop": p.hoop,
                    "passed": p.passed,
                    "offset_m": None if p.offset_m is None else round(p.offset_m, 4),
                    "t_s": None if p.t_s is None else round(p.t_s, 2),
                }
                for p in j.passes
            ],
            "legs": [
                {
                    "hoop": leg.hoop,
                    "leg": leg.leg,
                    "length_m": round(leg.path.length_m, 4),
                    "plan_s": round(leg.path.plan_s, 4),
                }
                for leg in self.plan.legs
            ],
            "ok": self.ok,
            "figures": [str(p) for p in self.figures],
        }


def _flight_time(log: FlightLog) -> float:
    phases = log.phase[:, 0]
    flying = np.flatnonzero([str(p) not in ("wait", "done") for p in phases])
    return float(log.t_s[flying[-1]] - log.t_s[flying[0]]) if len(flying) else 0.0


def run_hoops_demo(
    *,
    hoops: int = 3,
    seed: int = 0,
    planner: str = "rrtstar",
    arena: ArenaConfig | None = None,
    follow: FollowSpec | None = None,
    out: Path | None = None,
    progress: Callable[[float, float], None] | None = None,
    record: RecordChoice | None = None,
) -> HoopsDemoResult:
    """Survey the tags, plan through the hoops, fly the path in lockstep, judge it.

    Parameters
    ----------
    hoops : int
        Hoops on the course (1..5), used when ``arena`` is None.
    seed : int
        Seeds the course's layout, the camera noise, the sensors and the planner.
    planner : {"rrtstar", "informed", "bitstar"}
    arena : ArenaConfig, optional
        Fly this arena's course instead of the demo's.
    follow : FollowSpec, optional
        Path-following speeds (default :data:`COURSE_FOLLOW`).
    out : Path, optional
        Directory for the figures (top and side views of the plan and the flight).
    progress : callable, optional
        Called with the simulated time after each frame and the expected duration, s.
    record : RecordChoice, optional
        Record the flight (``--record``) and/or show it live (``--live``).

    Raises
    ------
    InputError
        A bad hoop count or planner name, a course that cannot be flown.
    UnreachableError
        A leg could not be planned within the budget.
    """
    arena = arena or hoops_arena(hoops, seed)
    arena.check_course()
    camera = arena.camera_models()[0]
    survey = survey_course(arena, sim_survey_frames(arena, SURVEY_FRAMES, seed=seed), camera)
    dist, ang = survey.hoop_errors(arena.hoops)
    settings = arena.plan
    start = arena.drones[0].start_m
    takeoff = (start[0], start[1], start[2] + 1.0)
    config = PlannerConfig(planner=planner_name(planner), budget_s=settings.budget_s, seed=seed)
    plan = plan_course(arena, survey, config, start_m=takeoff, camera=camera)
    long_run = replace(config, budget_s=LONG_BUDGET_S, seed=seed + 1)
    reference = plan_course(arena, survey, long_run, start_m=takeoff, camera=camera)
    path = hoops_path(plan, arena, survey, follow or COURSE_FOLLOW)
    mission = MissionSpec.along_path(path, name="hoops", takeoff_height_m=1.0)
    expected = mission.expected_duration_s()
    with publishing(record, arena=arena, command="navlab demo hoops", seed=seed) as observer:
        log = fly_lockstep(
            arena,
            [mission],
            seed=seed,
            max_seconds=mission.max_duration_s,
            progress=None if progress is None else (lambda t: progress(t, expected)),
            observer=observer,
        )
    airborne = log.body_m[:, 0, 2] > 0.15
    judgement = judge_flight(arena, log.t_s, log.body_m[:, 0, :], airborne=airborne)
    figures: list[Path] = []
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        for view in ("top", "side"):
            fig = hoops_figure(arena, plan, log.body_m[:, 0, :], view=view)
            figures.append(save_figure(fig, out / f"hoops_{view}.png"))
    return HoopsDemoResult(
        seed,
        planner,
        survey,
        plan,
        reference.length_m,
        judgement,
        tuple(dist),
        tuple(ang),
        _flight_time(log),
        log,
        tuple(figures),
    )
