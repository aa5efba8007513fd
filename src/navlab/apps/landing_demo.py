"""``navlab demo landing``: land on a ground robot driving its line, trial after trial.

The paper's camera (640×480 at 120 fps, 3 m up, 95° lens, 55/20 mm drone markers; a
2 ms exposure, see :data:`EXPOSURE_S`); a robot carrying a 0.36 × 0.26 m deck 0.12 m up,
with its own 80 mm marker 13 cm behind the deck's centre, drives a printed ellipse or
figure-8 (or circle) at a constant or varying speed; the drone takes off beside the
line, follows the robot and lands on the deck's centre
(:mod:`navlab.missions.landing`). Everything is judged from the simulator's truth:
where the drone's body came to rest on the deck, relative to the deck's centre.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.figure import Figure

from navlab.apps.flight_demo import paper_arena
from navlab.config import (
    PLUTO_TOP_SPEED_M_S,
    ArenaConfig,
    MarkerConfig,
    PathConfig,
    RobotConfig,
    SpeedConfig,
)
from navlab.errors import InputError
from navlab.missions import LandingSpec, MissionSpec, Waypoint
from navlab.runtime.flight import FlightLog, fly_lockstep
from navlab.sim.params import SimParams
from navlab.viz.figures import landing_profile_figure, landing_top_figure, save_figure

__all__ = [
    "PATHS",
    "LandingDemoResult",
    "LandingTrial",
    "landing_arena",
    "landing_figures",
    "landing_mission",
    "run_landing_demo",
    "trial_outcome",
]

PathName = Literal["circle", "ellipse", "figure8"]
PATHS: tuple[PathName, ...] = ("circle", "ellipse", "figure8")

_LINES: dict[str, PathConfig] = {
    "circle": PathConfig(circle_radius_m=0.7),
    "ellipse": PathConfig(ellipse_m=(0.9, 0.6)),
    "figure8": PathConfig(figure8_m=(0.9, 0.45)),
}

DRONE_START_M = (0.0, -1.0, 0.0)
"""Where the drone waits, outside every demo line, m."""

DECK_SIZE_M = (0.36, 0.26)
"""The robot's deck, m: room for the drone (0.12 m) and, behind it, the robot's marker."""

ROBOT_MARKER_M = 0.08
"""Outer diameter of the robot's marker, m (8 px across from 3 m)."""

ROBOT_MARKER_OFFSET_M = -0.13
"""The robot's marker behind the deck's centre, m: a drone landing on the centre leaves
it in view (but its parallax shadow may still pass over it on the way down)."""

EXPOSURE_S = 0.002
"""The camera's exposure in the landing demo, s (a bright lab; the renderer's default is
8 ms). A drone following the robot moves at its speed, and over 8 ms at 0.3 m/s its
55 mm marker, 5.5 px across from 3 m, is stretched by 0.24 px: its range comes out
about 4 % short, 10 cm of height (the detector does not undo motion blur)."""

DRONE_BODY_M = 0.12
"""Side of the Pluto's body drawn under its marker (it hides the robot's marker), m."""


def landing_arena(
    path: PathName, speed: SpeedConfig, *, start_s_m: float = 0.0, base: ArenaConfig | None = None
) -> ArenaConfig:
    """The paper's arena with the robot on ``path`` driving at ``speed``."""
    if path not in _LINES:
        raise InputError(f"--path must be one of {', '.join(PATHS)}, got {path!r}")
    arena = base or paper_arena(1)
    drone = arena.drones[0].model_copy(update={"start_m": DRONE_START_M})
    ratio = arena.marker.inner_m / arena.marker.outer_m
    robot = RobotConfig(
        path=_LINES[path],
        speed=speed,
        start_s_m=start_s_m,
        deck_size_m=DECK_SIZE_M,
        marker=MarkerConfig(outer_m=ROBOT_MARKER_M, inner_m=ROBOT_MARKER_M * ratio),
        marker_offset_m=ROBOT_MARKER_OFFSET_M,
    )
    render = {"exposure_s": EXPOSURE_S, **arena.render}
    return arena.model_copy(
        update={
            "drones": (drone,),
            "robot": robot,
            "drone_body_m": DRONE_BODY_M,
            "render": render,
        }
    )


def landing_mission(landing: LandingSpec | None = None) -> MissionSpec:
    """Take off, wait 1 s above the start, then land on the robot (60 s at most)."""
    x, y, _ = DRONE_START_M
    return MissionSpec(
        name="landing",
        kind="landing",
        waypoints=(Waypoint((x, y, 0.7), tolerance_m=0.1, hold_s=1.0),),
        max_duration_s=60.0,
        landing=landing,
    )


@dataclass(frozen=True, slots=True)
class LandingTrial:
    """One trial (``to_json`` field names are a contract).

    Attributes
    ----------
    seed : int
    speed_m_s : float
        The robot's mean speed, m/s.
    speed_range_m_s : tuple of float
        Its slowest and fastest, m/s.
    path : str
    landed : bool
        Disarmed and resting on the deck at the end (truth).
    touchdown_err_m : float or None
        Drone body to deck centre, horizontally, when it came to rest on the deck, m.
    time_s : float or None
        Take-off finished → touchdown, s.
    aborts : int
        Aborted attempts (each climbed back and tried again).
    crashed : bool
        The drone crashed (tilt, collision) or struck the robot's side.
    rode_m : float
        How far the drone travelled on the deck after touchdown (it rides it), m.
    deck_touches : int
        Times the drone touched the deck before the touchdown (a descent that went
        lower than its height estimate said, then climbed off again).
    """

    seed: int
    speed_m_s: float
    speed_range_m_s: tuple[float, float]
    path: str
    landed: bool
    touchdown_err_m: float | None
    time_s: float | None
    aborts: int
    crashed: bool
    rode_m: float
    deck_touches: int = 0

    def to_json(self) -> dict[str, Any]:
        """The trial's fields, rounded."""
        return {
            "seed": self.seed,
            "speed_m_s": round(self.speed_m_s, 4),
            "speed_range_m_s": [round(v, 4) for v in self.speed_range_m_s],
            "path": self.path,
            "landed": self.landed,
            "touchdown_err_m": None
            if self.touchdown_err_m is None
            else round(self.touchdown_err_m, 4),
            "time_s": None if self.time_s is None else round(self.time_s, 2),
            "aborts": self.aborts,
            "crashed": self.crashed,
            "rode_m": round(self.rode_m, 3),
            "deck_touches": self.deck_touches,
        }


@dataclass(frozen=True, slots=True)
class LandingDemoResult:
    """All trials and their summary (``to_json`` field names are a contract).

    ``log`` is the first trial's flight log (its figures are drawn from it).
    """

    runs: tuple[LandingTrial, ...]
    figures: tuple[Path, ...]
    log: FlightLog | None = None

    def to_json(self) -> dict[str, Any]:
        """``trials``, ``success_rate``, touchdown errors, ``time_to_land_s``, ``runs``..."""
        runs = self.runs
        errs = np.array(
            [r.touchdown_err_m for r in runs if r.landed and r.touchdown_err_m is not None]
        )
        times = [r.time_s for r in runs if r.landed and r.time_s is not None]
        n = len(runs)
        return {
            "trials": n,
            "success_rate": round(sum(r.landed for r in runs) / n, 4) if n else 0.0,
            "touchdown_err_mean_m": round(float(errs.mean()), 4) if len(errs) else None,
            "touchdown_err_p95_m": round(float(np.percentile(errs, 95)), 4) if len(errs) else None,
            "touchdown_err_max_m": round(float(errs.max()), 4) if len(errs) else None,
            "time_to_land_s": round(float(np.median(times)), 2) if times else None,
            "aborts": sum(r.aborts for r in runs),
            "crashes": sum(r.crashed for r in runs),
            "deck_touches": sum(r.deck_touches for r in runs),
            "runs": [r.to_json() for r in runs],
            "figures": [str(p) for p in self.figures],
        }


def trial_outcome(
    log: FlightLog,
    *,
    seed: int,
    speed: SpeedConfig,
    path: str,
    robot: RobotConfig,
    params: SimParams,
) -> LandingTrial:
    """Judge one flight from the simulator's truth (drone 0)."""
    on_deck = log.on_deck[:, 0]
    body = log.body_m[:, 0]
    deck = log.platform_truth
    events = [e for i, e in log.events if i == 0]
    touch = next((e.t_s for e in events if e.kind == "touchdown"), None)
    airborne = next((e.t_s for e in events if e.kind == "airborne"), None)
    aborts = sum(e.kind == "landing_abort" for e in events)
    err: float | None = None
    rode = 0.0
    after = log.t_s >= (math.inf if touch is None else touch)
    rest = np.nonzero(on_deck & after)[0]
    touches = int(np.sum(np.diff(on_deck[~after].astype(np.int8)) == 1)) + int(
        bool(len(on_deck)) and bool(on_deck[0])
    )
    if len(rest):
        k = int(rest[0])
        err = float(np.hypot(*(body[k, :2] - deck[k, :2])))
        rode = (
            float(np.sum(np.hypot(*np.diff(body[k:, :2], axis=0).T))) if len(body) > k + 1 else 0.0
        )
    landed = bool(on_deck[-1]) and not log.armed_end[0] and touch is not None
    strike = _deck_strike(log, robot, params)
    profile = speed.profile()
    lo, hi = (
        (profile.min_m_s, profile.max_m_s)
        if profile.kind == "varying"
        else (0.0 if profile.kind == "stop_and_go" else profile.speed_m_s, profile.speed_m_s)
    )
    return LandingTrial(
        seed=seed,
        speed_m_s=profile.mean_speed_m_s,
        speed_range_m_s=(lo, hi),
        path=path,
        landed=landed,
        touchdown_err_m=err if landed else None,
        time_s=None if touch is None or airborne is None else touch - airborne,
        aborts=aborts,
        crashed=bool(log.crashed[0]) or strike,
        rode_m=rode,
        deck_touches=touches,
    )


def landing_figures(log: FlightLog) -> dict[str, Figure]:
    """The figures of one trial by file name: ``landing_top.png``, ``landing_profile.png``."""
    body = log.body_m[:, 0]
    deck = log.platform_truth
    touch_t = next((e.t_s for i, e in log.events if i == 0 and e.kind == "touchdown"), None)
    after = log.t_s >= (math.inf if touch_t is None else touch_t)
    rest = np.nonzero(log.on_deck[:, 0] & after)[0]
    touch_xy = body[int(rest[0]), :2] if len(rest) else None
    deck_z = (
        np.nanmax(log.platform_estimate_m[:, 2])
        if np.isfinite(log.platform_estimate_m[:, 2]).any()
        else 0.0
    )
    over = np.hypot(*(body[:, :2] - deck[:, :2]).T)
    return {
        "landing_top.png": landing_top_figure(
            body[:, :2], deck[:, :2], estimate_xy_m=log.platform_estimate_m[:, :2],
            touchdown_xy_m=touch_xy,
        ),
        "landing_profile.png": landing_profile_figure(
            log.t_s, body[:, 2] - deck_z, over,
            seen=np.isfinite(log.platform_observed_m[:, 0]), touchdown_s=touch_t,
        ),
    }  # fmt: skip


def _deck_strike(log: FlightLog, robot: RobotConfig, params: SimParams) -> bool:
    """The drone's body inside the robot's box (below the deck top) while not resting on it."""
    r = params.drone.radius_m
    hx, hy = robot.deck_size_m[0] / 2 + r, robot.deck_size_m[1] / 2 + r
    for k in range(len(log.t_s)):
        if log.on_deck[k, 0]:
            continue
        x, y, yaw = log.platform_truth[k]
        d = log.body_m[k, 0, :2] - (x, y)
        c, s = math.cos(yaw), math.sin(yaw)
        lx, ly = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        low = log.body_m[k, 0, 2] < robot.deck_height_m - 0.01
        if low and abs(lx) < hx and abs(ly) < hy:
            return True
    return False


def _trial_speed(
    rng: np.random.Generator, speed: float | None, speed_range: tuple[float, float]
) -> SpeedConfig:
    if speed is not None:
        return SpeedConfig(kind="constant", speed_m_s=speed)
    a, b = speed_range
    lo, hi = sorted(rng.uniform(a, b, 2))
    if hi - lo < 0.5 * (b - a):  # vary over at least half the range
        mid = 0.5 * (lo + hi)
        lo, hi = max(a, mid - 0.25 * (b - a)), min(b, mid + 0.25 * (b - a))
    return SpeedConfig(
        kind="varying",
        min_m_s=float(lo),
        max_m_s=float(hi),
        period_s=float(rng.uniform(6.0, 12.0)),
        phase_deg=float(rng.uniform(0.0, 360.0)),
    )


def run_landing_demo(
    *,
    trials: int = 10,
    speed: float | None = None,
    speed_range: tuple[float, float] = (0.1, 0.3),
    path: PathName | None = None,
    seed: int = 0,
    out: Path | None = None,
    landing: LandingSpec | None = None,
    base: ArenaConfig | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> LandingDemoResult:
    """Fly ``trials`` landings (seeds ``seed``, ``seed + 1``, ...); measure each.

    Parameters
    ----------
    trials : int
    speed : float, optional
        A constant robot speed, m/s (the paper's case); otherwise each trial's speed
        varies (a sinusoid with a period of 6–12 s) within a sub-range of
        ``speed_range`` drawn per trial, at least half of it wide.
    speed_range : tuple of float
        m/s.
    path : {"circle", "ellipse", "figure8"}, optional
        The line; default: ellipse and figure-8 in turn.
    seed : int
    out : Path, optional
        Directory for the figures of the first trial.
    landing : LandingSpec, optional
    base : ArenaConfig, optional
        The arena to put the robot in (default: the paper's).
    progress : callable, optional
        Called with (trials done, trials) after each trial.

    Raises
    ------
    InputError
        A bad number of trials, a speed the drone cannot follow, a bad range or path.
    """
    if not 1 <= trials <= 1000:
        raise InputError(f"--trials must be within 1..1000, got {trials}")
    speeds = [speed] if speed is not None else list(speed_range)
    if speed_range[0] > speed_range[1]:
        raise InputError(f"--speed-range: A must not exceed B, got {list(speed_range)}")
    for v in speeds:
        if not 0.0 <= v <= PLUTO_TOP_SPEED_M_S:
            raise InputError(
                f"--speed: {v:g} m/s is outside 0..{PLUTO_TOP_SPEED_M_S:g} m/s (a Pluto cannot "
                "follow a faster robot)"
            )
    if path is not None and path not in PATHS:
        raise InputError(f"--path must be one of {', '.join(PATHS)}, got {path!r}")
    mission = landing_mission(landing)
    runs: list[LandingTrial] = []
    first_log: FlightLog | None = None
    for k in range(trials):
        trial_seed = seed + k
        rng = np.random.default_rng(np.random.SeedSequence([trial_seed, 0x6C616E64]))
        line = path or ("ellipse", "figure8")[k % 2]
        profile = _trial_speed(rng, speed, speed_range)
        start = float(rng.uniform(0.0, 10.0))
        arena = landing_arena(line, profile, start_s_m=start, base=base)
        arena.check_robot()
        params = arena.sim_params()
        log = fly_lockstep(arena, [mission], seed=trial_seed, max_seconds=80.0, linger_s=2.0)
        assert arena.robot is not None
        runs.append(
            trial_outcome(
                log, seed=trial_seed, speed=profile, path=line, robot=arena.robot, params=params
            )
        )
        if first_log is None:
            first_log = log
        if progress is not None:
            progress(k + 1, trials)
    figures: list[Path] = []
    if out is not None and first_log is not None:
        out.mkdir(parents=True, exist_ok=True)
        for name, fig in landing_figures(first_log).items():
            figures.append(save_figure(fig, out / name))
    return LandingDemoResult(tuple(runs), tuple(figures), first_log)
