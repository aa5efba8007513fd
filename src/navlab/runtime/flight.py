"""Fly missions in lockstep with the simulator: virtual camera, the real pipeline, real MSP bytes.

The simulator's clock drives everything (``../shared/DESIGN.md``, Runtimes): physics
at its own step, a frame rendered by the virtual camera at every camera period, the
:class:`~navlab.runtime.pipeline.Pipeline` run on it, and its commands handed — after
the modelled capture and compute delay — to :class:`~navlab.runtime.lockstep.SimTimeLink`,
which streams them through the MSP codec and the modelled Wi-Fi into the virtual firmware.
Deterministic for a seed; faster than real time.

Faults for tests and demos: a marker hidden from the camera, a link cut, a push.
"""

from __future__ import annotations

import dataclasses
import functools
import heapq
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from navlab.config import ArenaConfig
from navlab.estimate import PlatformConfig
from navlab.missions import MissionEvent, MissionSpec
from navlab.msp import LinkConfig, MspId
from navlab.runtime.lockstep import SimTimeLink
from navlab.runtime.observe import FlightObserver, Step
from navlab.runtime.pipeline import (
    COMPUTE_STAGES,
    DroneCommand,
    DroneController,
    FlightConfig,
    FrameResult,
    Pipeline,
    deliver,
)
from navlab.sim.params import SimParams
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.world import ROBOT_MARKER_LIFT_M, World
from navlab.vision.sources import Frame

__all__ = [
    "FLIGHT_TELEMETRY",
    "LATENCY_STAGES",
    "Fault",
    "FlightLog",
    "capture_latency_s",
    "flight_config",
    "flight_link_config",
    "fly_lockstep",
    "platform_config",
]

FloatArray = NDArray[np.float64]

#: Stages of ``latency_ms`` (the ``--json`` contract), in order.
LATENCY_STAGES = ("capture", *COMPUTE_STAGES, "link", "total")

#: Compute time granted to the pipeline in simulated time before its command is handed
#: to the link, s (the measured wall-clock compute is reported, but using it would make
#: runs depend on the machine).
COMPUTE_ALLOWANCE_S = 0.001


@dataclass(frozen=True, slots=True)
class Fault:
    """Something that goes wrong during a lockstep flight.

    Attributes
    ----------
    kind : {"occlude", "cut_link", "push"}
        ``occlude``: the drone's marker is hidden from the camera; ``cut_link``: its Wi-Fi
        link stops both ways (the firmware's failsafe must land it); ``push``: its
        velocity jumps by ``velocity_m_s`` (a gust, a collision).
    drone : int
    start_s : float
        Simulation time it begins, s.
    duration_s : float
        How long it lasts, s (``occlude``; ``cut_link`` is permanent by default).
    velocity_m_s : tuple of float
        Velocity change of a push, world frame, m/s.
    """

    kind: Literal["occlude", "cut_link", "push"]
    drone: int = 0
    start_s: float = 0.0
    duration_s: float = math.inf
    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def active(self, t_s: float) -> bool:
        """Whether the fault is in effect at ``t_s``."""
        return self.start_s <= t_s < self.start_s + self.duration_s


@dataclass(frozen=True, slots=True, eq=False)
class FlightLog:
    """Everything recorded on every frame of a flight (F frames, N drones).

    Attributes
    ----------
    t_s : ndarray of shape (F,)
        Frame capture times, s.
    truth_m : ndarray of shape (F, N, 3)
        True marker centres, world frame, m.
    estimate_m : ndarray of shape (F, N, 3)
        Filter estimates at the frame time, m.
    sigma_m : ndarray of shape (F, N, 3)
        Their 1σ, m.
    observed_m : ndarray of shape (F, N, 3)
        Raw camera positions (NaN when not seen), m.
    setpoint_m : ndarray of shape (F, N, 3)
        Mission setpoints (NaN when none), m.
    rc : ndarray of shape (F, N, 4), int
        Roll, pitch, throttle, yaw streamed after the frame, µs.
    phase : ndarray of shape (F, N), object
        Mission phase names.
    compute_s : ndarray of shape (F, 5)
        Wall-clock time of each of :data:`~navlab.runtime.pipeline.COMPUTE_STAGES`, s.
    capture_s : float
        Modelled capture latency (exposure midpoint to frame in memory), s.
    link_wait_s : ndarray of shape (F,)
        Time the command waited for the RC writer, s (simulated).
    link_latency_s : float
        Modelled one-way Wi-Fi latency, s.
    events : tuple of (drone, MissionEvent)
    armed_end : tuple of bool
        Each drone armed at the end (truth).
    crashed : tuple of bool
    seconds : float
        Simulated duration, s.
    observations : tuple of ndarray, length F
        Every marker located in each frame, each of shape (M, 3), m: another identity
        method can be replayed on them.
    body_m : ndarray of shape (F, N, 3)
        True positions of the drones' bodies (their feet), m.
    on_deck : ndarray of shape (F, N), bool
        Each drone resting on the robot's deck (truth).
    platform_truth : ndarray of shape (F, 3)
        The robot's true deck centre x, y (m) and heading (rad); NaN without a robot.
    platform_estimate_m : ndarray of shape (F, 3)
        The loop's estimate of the platform's deck centre (z: the marker's plane), m
        (NaN: none yet).
    platform_sigma_m : ndarray of shape (F,)
        Its 1σ along the worst direction, m.
    platform_observed_m : ndarray of shape (F, 3)
        The platform's marker as located in the frame, m (NaN: not seen).
    """

    t_s: FloatArray
    truth_m: FloatArray
    estimate_m: FloatArray
    sigma_m: FloatArray
    observed_m: FloatArray
    setpoint_m: FloatArray
    rc: NDArray[np.int64]
    phase: NDArray[np.object_]
    compute_s: FloatArray
    capture_s: float
    link_wait_s: FloatArray
    link_latency_s: float
    events: tuple[tuple[int, MissionEvent], ...]
    armed_end: tuple[bool, ...]
    crashed: tuple[bool, ...]
    seconds: float
    observations: tuple[FloatArray, ...] = ()
    body_m: FloatArray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    on_deck: NDArray[np.bool_] = field(default_factory=lambda: np.zeros((0, 0), bool))
    platform_truth: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    platform_estimate_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    platform_sigma_m: FloatArray = field(default_factory=lambda: np.zeros(0))
    platform_observed_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def n(self) -> int:
        """Number of drones."""
        return int(self.truth_m.shape[1])

    def latency_ms(self) -> dict[str, float]:
        """Median latency per stage, ms (``capture`` and ``link`` modelled, compute measured)."""
        out = {"capture": 1e3 * self.capture_s}
        med = np.median(self.compute_s, axis=0) if len(self.compute_s) else np.zeros(5)
        for name, value in zip(COMPUTE_STAGES, med, strict=True):
            out[name] = 1e3 * float(value)
        wait = float(np.median(self.link_wait_s)) if len(self.link_wait_s) else 0.0
        out["link"] = 1e3 * (wait + self.link_latency_s)
        out["total"] = sum(out.values())
        return {k: round(v, 4) for k, v in out.items()}


#: Telemetry polled while flying: altitude for the estimator, STATUS for arming and
#: landing, COMMAND for the end of the take-off, ANALOG for the battery.
FLIGHT_TELEMETRY = (
    MspId.ALTITUDE,
    MspId.STATUS,
    MspId.ALTITUDE,
    MspId.COMMAND,
    MspId.ALTITUDE,
    MspId.ATTITUDE,
    MspId.ALTITUDE,
    MspId.ANALOG,
)


def flight_link_config(rate_hz: float = 45.0) -> LinkConfig:
    """The link configuration the runners fly with (:data:`FLIGHT_TELEMETRY` polled)."""
    return LinkConfig(rate_hz=rate_hz, telemetry=FLIGHT_TELEMETRY)


def capture_latency_s(fps: float, exposure_s: float) -> float:
    """Exposure midpoint to frame in memory: half the exposure plus one frame transfer, s."""
    return 0.5 * exposure_s + 1.0 / fps


def flight_config(
    arena: ArenaConfig,
    *,
    link: LinkConfig | None = None,
    link_latency_s: float = 0.04,
    exposure_s: float = 0.008,
    base_dir: Path | None = None,
    source: str = "arena",
) -> FlightConfig:
    """The closed loop's configuration from an arena file.

    The latency compensation horizon is the capture latency, the compute allowance,
    half the RC writer's period and the one-way link latency.
    """
    camera = arena.camera_models(base_dir)[0]
    link = link or flight_link_config()
    act = (
        capture_latency_s(camera.fps, exposure_s)
        + COMPUTE_ALLOWANCE_S
        + 0.5 / link.rate_hz
        + link_latency_s
    )
    return FlightConfig(
        camera=camera,
        marker_outer_m=arena.marker.outer_m,
        marker_inner_m=arena.marker.inner_m,
        starts_m=tuple(d.start_m for d in arena.drones),
        headings_rad=tuple(math.radians(d.heading_deg) for d in arena.drones),
        controller=arena.controller_config(source),
        estimator=arena.estimator_config(source),
        safety=arena.safety_config(source),
        tracker=arena.tracker_config(source),
        marker_ids=arena.marker_ids,
        act_delay_s=act,
        link_latency_s=link_latency_s,
        capture_latency_s=capture_latency_s(camera.fps, exposure_s),
        heading=link.heading,
        platform=platform_config(arena),
    )


def platform_config(arena: ArenaConfig) -> PlatformConfig | None:
    """The landing platform the loop tracks: the arena's robot, its marker and its line."""
    robot = arena.robot
    if robot is None:
        return None
    return PlatformConfig(
        marker_outer_m=robot.marker_for(arena.marker).outer_m,
        marker_height_m=robot.deck_height_m + ROBOT_MARKER_LIFT_M,
        line=robot.path.path(),
        marker_offset_m=robot.marker_offset_m,
    )


@dataclass(slots=True)
class _Recorder:
    n: int
    t: list[float] = field(default_factory=list)
    truth: list[FloatArray] = field(default_factory=list)
    est: list[FloatArray] = field(default_factory=list)
    sigma: list[FloatArray] = field(default_factory=list)
    obs: list[FloatArray] = field(default_factory=list)
    setpoint: list[FloatArray] = field(default_factory=list)
    rc: list[list[tuple[int, int, int, int]]] = field(default_factory=list)
    phase: list[list[str]] = field(default_factory=list)
    compute: list[list[float]] = field(default_factory=list)
    events: list[tuple[int, MissionEvent]] = field(default_factory=list)
    observations: list[FloatArray] = field(default_factory=list)
    body: list[FloatArray] = field(default_factory=list)
    on_deck: list[NDArray[np.bool_]] = field(default_factory=list)
    platform_truth: list[tuple[float, float, float]] = field(default_factory=list)
    platform_est: list[FloatArray] = field(default_factory=list)
    platform_sigma: list[float] = field(default_factory=list)
    platform_obs: list[FloatArray] = field(default_factory=list)


def fly_lockstep(
    arena: ArenaConfig,
    missions: Sequence[MissionSpec],
    *,
    seed: int = 0,
    params: SimParams | None = None,
    render: RenderOptions | None = None,
    config: FlightConfig | None = None,
    faults: Sequence[Fault] = (),
    max_seconds: float = 300.0,
    progress: Callable[[float], None] | None = None,
    controllers: Sequence[DroneController] | None = None,
    on_event: Callable[[int, MissionEvent], None] | None = None,
    dropout: float = 0.0,
    linger_s: float = 0.0,
    observer: FlightObserver | None = None,
) -> FlightLog:
    """Fly ``missions`` (one per drone) in the simulated arena until they end.

    Parameters
    ----------
    arena : ArenaConfig
        Drones, camera (the first one), world.
    missions : sequence of MissionSpec
    seed : int
        Seeds the world (sensor errors, link model) and the camera noise.
    params, render : optional
        Simulator and renderer settings (default: the arena's ``sim:`` and ``render:``).
    config : FlightConfig, optional
        Override the loop's configuration (default :func:`flight_config`).
    faults : sequence of Fault
    max_seconds : float
        Stop after this much simulated time even if a mission has not finished, s.
    progress : callable, optional
        Called with the simulation time after each frame.
    controllers : sequence of DroneController, optional
        Replace the position controllers (one per drone), e.g. with a relay experiment.
    on_event : callable, optional
        Called with (drone index, event) as each mission event happens.
    dropout : float
        Probability that a drone's marker is hidden from the camera in a frame, each
        drone and frame drawn apart (seeded): occlusions and missed detections.
    linger_s : float
        Keep filming and recording this long after every mission has ended, s (a
        drone landed on the robot rides its deck meanwhile).
    observer : FlightObserver, optional
        Shown every step (frame, telemetry, result, truth) and every RC frame the
        links send (a recorder, the live view).
    """
    params = params or arena.sim_params()
    render = render or arena.render_options()
    link_config = flight_link_config()
    cfg = config or flight_config(
        arena, link=link_config, link_latency_s=params.link.latency_s, exposure_s=render.exposure_s
    )
    world = World(arena.world_spec(), params, seed=seed)
    camera = cfg.camera
    renderer = Renderer(camera, render)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x6E61766C]))
    drop_rng = np.random.default_rng(np.random.SeedSequence([seed, 0x64726F70]))
    if not 0.0 <= dropout < 1.0:
        raise ValueError(f"dropout must be within [0, 1), got {dropout}")
    links = [SimTimeLink(world, i, link_config) for i in range(cfg.n)]
    if observer is not None:
        for i, link in enumerate(links):
            link.session.rc_listener = functools.partial(observer.rc_sent, i)
    pipeline = Pipeline(cfg, missions, controllers=controllers)
    if observer is not None:
        observer.begin(cfg, missions)
    capture = capture_latency_s(camera.fps, render.exposure_s)
    period = 1.0 / camera.fps
    pending: list[tuple[float, int, int, DroneCommand]] = []
    order = itertools.count()
    rec = _Recorder(cfg.n)
    waits: list[float] = []
    pushes = sorted((f for f in faults if f.kind == "push"), key=lambda f: f.start_s)
    for f in pushes:
        world.schedule(f.start_s, _push(world, f))

    def cut(i: int) -> bool:
        return any(f.kind == "cut_link" and f.drone == i and f.active(world.time_s) for f in faults)

    def apply(i: int, command: DroneCommand) -> None:
        if cut(i):
            return
        link = links[i]
        deliver(link, command)
        if i == 0:
            waits.append(max(0.0, link.next_send_s() - world.time_s))

    def advance_to(t_s: float) -> None:
        while True:
            live = [link.next_send_s() for i, link in enumerate(links) if not cut(i)]
            nxt = min([t_s, *live, *(p[0] for p in pending[:1])])
            world.run_until(nxt)
            while pending and pending[0][0] <= world.time_s + world.time_tolerance_s:
                _, _, i, command = heapq.heappop(pending)
                apply(i, command)
            for i, link in enumerate(links):
                if not cut(i):
                    link.pump()
            if nxt >= t_s - world.time_tolerance_s:
                return

    k = 0
    done_at: float | None = None
    while True:
        t_frame = k * period
        if t_frame > max_seconds:
            break
        advance_to(t_frame)
        scene = world.scene()
        hidden = {f.drone for f in faults if f.kind == "occlude" and f.active(t_frame)}
        if dropout > 0.0:
            hidden.update(np.nonzero(drop_rng.random(cfg.n) < dropout)[0].tolist())
        if hidden:
            scene = dataclasses.replace(
                scene, markers=tuple(m for m in scene.markers if m.id not in hidden)
            )
        truth = world.marker_positions().copy()
        _record_world(rec, world)
        image = renderer.render(scene, rng).image
        frame = Frame(image, k, t_frame, "sim")
        telemetry = [link.telemetry for link in links]
        result = pipeline.process(frame, telemetry)
        if observer is not None:
            observer.step(Step(frame, t_frame, None, tuple(telemetry), result, truth_m=truth))
        due = t_frame + capture + COMPUTE_ALLOWANCE_S
        for i, d in enumerate(result.drones):
            heapq.heappush(pending, (due, next(order), i, d.command))
            rec.events.extend((i, e) for e in d.events)
            if on_event is not None:
                for e in d.events:
                    on_event(i, e)
        _record(rec, t_frame, truth, result)
        if progress is not None:
            progress(t_frame)
        k += 1
        if pipeline.done:
            if done_at is None:
                done_at = t_frame
            if t_frame >= done_at + linger_s:
                advance_to(t_frame + 0.5)
                break
    readouts = [world.readout(i) for i in range(cfg.n)]
    return FlightLog(
        t_s=np.asarray(rec.t),
        truth_m=np.asarray(rec.truth).reshape(-1, cfg.n, 3),
        estimate_m=np.asarray(rec.est).reshape(-1, cfg.n, 3),
        sigma_m=np.asarray(rec.sigma).reshape(-1, cfg.n, 3),
        observed_m=np.asarray(rec.obs).reshape(-1, cfg.n, 3),
        setpoint_m=np.asarray(rec.setpoint).reshape(-1, cfg.n, 3),
        rc=np.asarray(rec.rc, dtype=np.int64).reshape(-1, cfg.n, 4),
        phase=np.asarray(rec.phase, dtype=object).reshape(-1, cfg.n),
        compute_s=np.asarray(rec.compute).reshape(-1, len(COMPUTE_STAGES)),
        capture_s=capture,
        link_wait_s=np.asarray(waits),
        link_latency_s=params.link.latency_s,
        events=tuple(rec.events),
        armed_end=tuple(r.armed for r in readouts),
        crashed=tuple(r.crashed for r in readouts),
        seconds=world.time_s,
        observations=tuple(rec.observations),
        body_m=np.asarray(rec.body).reshape(-1, cfg.n, 3),
        on_deck=np.asarray(rec.on_deck, dtype=bool).reshape(-1, cfg.n),
        platform_truth=np.asarray(rec.platform_truth, dtype=np.float64).reshape(-1, 3),
        platform_estimate_m=np.asarray(rec.platform_est).reshape(-1, 3),
        platform_sigma_m=np.asarray(rec.platform_sigma, dtype=np.float64),
        platform_observed_m=np.asarray(rec.platform_obs).reshape(-1, 3),
    )


def _push(world: World, fault: Fault) -> Callable[[], None]:
    def action() -> None:
        world.fleet.vel[fault.drone] += np.asarray(fault.velocity_m_s)

    return action


def _record_world(rec: _Recorder, world: World) -> None:
    """The truth a landing is judged by: bodies, who rests on the deck, the robot."""
    rec.body.append(world.fleet.pos.copy())
    robot = world.robot
    if robot is None:
        rec.on_deck.append(np.zeros(world.n, bool))
        rec.platform_truth.append((math.nan, math.nan, math.nan))
        return
    deck = robot.spec.deck_height_m
    rec.on_deck.append(world.fleet.on_ground & (np.abs(world.fleet.pos[:, 2] - deck) < 1e-3))
    rec.platform_truth.append(robot.pose())


def _record(rec: _Recorder, t_s: float, truth: FloatArray, result: FrameResult) -> None:
    nan3 = np.full(3, np.nan)
    platform = result.platform
    rec.platform_est.append(nan3 if platform is None else platform.position_m)
    rec.platform_sigma.append(math.nan if platform is None else platform.sigma_m)
    seen = result.platform_observed_m
    rec.platform_obs.append(nan3 if seen is None else seen)
    rec.t.append(t_s)
    rec.truth.append(truth)
    rec.observations.append(result.observations_m)
    rec.est.append(np.array([d.state.position_m for d in result.drones]))
    rec.sigma.append(np.array([d.state.position_sigma_m for d in result.drones]))
    rec.obs.append(
        np.array([nan3 if d.observed_m is None else d.observed_m for d in result.drones])
    )
    rec.setpoint.append(
        np.array([nan3 if d.setpoint_m is None else d.setpoint_m for d in result.drones])
    )
    rec.rc.append(
        [
            (d.command.rc.roll, d.command.rc.pitch, d.command.rc.throttle, d.command.rc.yaw)
            for d in result.drones
        ]
    )
    rec.phase.append([str(d.phase) for d in result.drones])
    rec.compute.append([result.timing_s[s] for s in COMPUTE_STAGES])
