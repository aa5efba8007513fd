"""The closed loop of one camera, every stage timed.

Frame → detector → localizer → identities → estimators → missions → position
controllers → RC commands.

The same :class:`Pipeline` runs in simulated time (:mod:`navlab.runtime.flight`) and in
real time against TCP links (:mod:`navlab.runtime.realtime`); only the frame source and
the link differ. It never talks to a link itself: :meth:`Pipeline.process` returns one
:class:`DroneCommand` per drone and the runner hands it to that drone's link.

The loop's configuration lives in ``_flight_config`` and its interfaces to controllers and
links in ``_drone_command``, re-exported from this module.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from navlab.control import PositionController
from navlab.estimate import (
    CameraMeasurement,
    CommandModel,
    DroneEstimator,
    DroneState,
    NearestIdentifier,
    PlatformState,
    PlatformTracker,
    TrackAssociator,
    TrackStatus,
    bearing_sigma_rad,
    camera_measurement,
    locate_on_plane,
    measurement_covariances,
    predict_positions,
)
from navlab.missions import (
    Action,
    EventKind,
    MissionEvent,
    MissionOutput,
    MissionRunner,
    MissionSpec,
    Phase,
)
from navlab.msp import PlutoCommand, RcCommand, Telemetry
from navlab.msp.messages import rc_frame
from navlab.runtime._drone_command import CommandLink, DroneCommand, DroneController, deliver
from navlab.runtime._flight_config import FlightConfig
from navlab.vision.localize import MarkerLocalizer, MarkerObservation
from navlab.vision.sources import Frame
from navlab.vision.whycon import MarkerDetection, WhyconConfig, WhyconDetector

__all__ = [
    "COMPUTE_STAGES",
    "CommandLink",
    "DroneCommand",
    "DroneController",
    "FlightConfig",
    "FrameResult",
    "Pipeline",
    "deliver",
]

FloatArray = NDArray[np.float64]

_log = logging.getLogger(__name__)

COMMAND_RETRY_S = 0.5
"""A take-off or land command with no sign of it in telemetry this long after it was sent
(take-off: not armed and nothing running; land: armed and no land running) was lost on
the way (a lossy Wi-Fi bridge): it is sent again, s."""

COMMAND_RETRIES = 10
"""Resends of one take-off or land command at most."""

RESEED_AFTER = 5
"""Consecutive observations given to a drone by the tracker and rejected by its filter
after which the filter restarts at the observation."""

LAND_ON_DECK_M = 0.3
"""A landing mission's drone landing within this of the platform's centre (horizontally)
is held over the moving deck while it comes down, m."""

DRONE_CLAIM_M = 0.15
"""A marker located this close to a drone's predicted position is that drone's, never the
landing platform's, m."""

#: Stages timed on every frame (wall clock), in pipeline order.
COMPUTE_STAGES = ("detect", "identify", "estimate", "control", "encode")


@dataclass(frozen=True, slots=True)
class DroneFrame:
    """One drone's part of a processed frame.

    Attributes
    ----------
    observed_m : ndarray of shape (3,) or None
        Its marker as located in this frame, world frame, m (None: not seen).
    state : DroneState
        The filter's estimate at the frame time.
    control_state : DroneState
        The estimate predicted to the moment the command acts (what the controller saw).
    setpoint_m : ndarray of shape (3,) or None
    phase : Phase
    command : DroneCommand
    events : tuple of MissionEvent
        Events raised on this frame.
    track : TrackStatus
        Its identity track this frame (confirmed, coasting or lost).
    """

    observed_m: FloatArray | None
    state: DroneState
    control_state: DroneState
    setpoint_m: FloatArray | None
    phase: Phase
    command: DroneCommand
    events: tuple[MissionEvent, ...]
    track: TrackStatus = TrackStatus.CONFIRMED


@dataclass(frozen=True, slots=True)
class FrameResult:
    """The outcome of one frame.

    Attributes
    ----------
    seq : int
    t_s : float
        Capture time of the frame, s.
    drones : tuple of DroneFrame
        One per drone, in configuration order.
    detections : int
        Markers the detector found (drones, clutter and other markers).
    timing_s : dict of str to float
        Wall-clock time of each of :data:`COMPUTE_STAGES`, s.
    observations_m : ndarray of shape (M, 3)
        Every marker located in this frame (drones and others), world frame, m: what
        another identity method can be replayed on.
    ambiguous : int
        Observations given to no drone because two tracks could explain them.
    platform : PlatformState or None
        The landing platform's estimate at ``t_s`` (None: no platform, or not seen yet).
    platform_observed_m : ndarray of shape (3,) or None
        Its marker as located in this frame on the deck's plane, m (None: not seen).
    markers : tuple of MarkerDetection
        What the detector found in the frame, image pixels (``detections`` of them).
    """

    seq: int
    t_s: float
    drones: tuple[DroneFrame, ...]
    detections: int
    timing_s: dict[str, float]
    observations_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    ambiguous: int = 0
    platform: PlatformState | None = None
    platform_observed_m: FloatArray | None = None
    markers: tuple[MarkerDetection, ...] = ()


class Pipeline:
    """The per-frame closed loop for every drone under one camera.

    Parameters
    ----------
    config : FlightConfig
    missions : sequence of MissionSpec
        One per drone.
    whycon : WhyconConfig, optional
        Detector options (default: the drones' diameter ratio).
    controllers : sequence of DroneController, optional
        One per drone (default: a :class:`PositionController` from ``config.controller``).
    """

    def __init__(
        self,
        config: FlightConfig,
        missions: Sequence[MissionSpec],
        *,
        whycon: WhyconConfig | None = None,
        controllers: Sequence[DroneController] | None = None,
    ) -> None:
        if len(missions) != config.n:
            raise ValueError(f"missions: need one per drone ({config.n}), got {len(missions)}")
        self.config = config
        cam = config.camera
        self.detector = WhyconDetector(
            whycon or WhyconConfig(outer_m=config.marker_outer_m, inner_m=config.marker_inner_m),
            image_shape=(cam.height, cam.width),
        )
        self.localizer = MarkerLocalizer(cam, config.marker_outer_m)
        self._world_R_camera = cam.world_T_camera[:3, :3].copy()
        self._bearing_sigma = bearing_sigma_rad(cam.fx, config.center_sigma_px)
        self.tracks = TrackAssociator(config.n, config.tracker, marker_ids=config.marker_ids)
        self.platform = None if config.platform is None else PlatformTracker(config.platform)
        self._camera_position = cam.world_T_camera[:3, 3].copy()
        self.nearest = (
            NearestIdentifier(config.starts_m) if config.tracker.method == "nearest" else None
        )
        self.estimators = [
            DroneEstimator(config.estimator, np.asarray(s, dtype=np.float64), 0.0)
            for s in config.starts_m
        ]
        if controllers is not None and len(controllers) != config.n:
            raise ValueError(
                f"controllers: need one per drone ({config.n}), got {len(controllers)}"
            )
        self.controllers: list[DroneController] = (
            list(controllers)
            if controllers is not None
            else [PositionController(config.controller, heading=config.heading) for _ in missions]
        )
        self.specs = tuple(missions)
        """The missions flown, one per drone."""
        self.missions = [
            MissionRunner(m, config.safety, start_m=np.asarray(s, dtype=np.float64))
            for m, s in zip(missions, config.starts_m, strict=True)
        ]
        self._last_alt_t = [-math.inf] * config.n
        self._last_action: list[Action | None] = [None] * config.n
        self._last_rc = [RcCommand.disarmed(heading=config.heading) for _ in missions]
        self._takeoff_sent_t = [math.inf] * config.n
        self._land_sent_t = [math.inf] * config.n
        self._retries = [0] * config.n
        self._act_delay_s = [config.act_delay_s] * config.n
        self._link_latency_s: list[float | None] = [None] * config.n
        self._heading0: list[float | None] = [None] * config.n
        self._spot: list[FloatArray | None] = [None] * config.n
        self._controlling = [False] * config.n
        self._pending_events: list[list[MissionEvent]] = [[] for _ in range(config.n)]
        self._rejected = [0] * config.n
        self._conflicts: set[tuple[int, int]] = set()
        mc = config.command_model
        self.command_models = (
            None if mc is None else [CommandModel(mc, 0.0) for _ in range(config.n)]
        )
        self._stick_yaw = list(config.headings_rad)

    @property
    def done(self) -> bool:
        """Every drone's mission has finished."""
        return all(m.done for m in self.missions)

    def set_link_latency(self, i: int, seconds: float) -> None:
        """Drone ``i``'s measured one-way link latency, s: its prediction horizon follows it.

        The horizon becomes ``act_delay_s`` with ``link_latency_s`` replaced by
        ``seconds`` (clamped to 0..0.5 s), so a slow or jittery Wi-Fi is compensated
        like any other delay of the loop.
        """
        cfg = self.config
        self._link_latency_s[i] = seconds
        measured = min(max(seconds, 0.0), 0.5)
        self._act_delay_s[i] = min(max(cfg.act_delay_s - cfg.link_latency_s + measured, 0.0), 1.0)

    def abort(self, t_s: float, reason: str) -> list[DroneCommand]:
        """Land every flying drone now (Ctrl-C, a fault); returns the commands to send.

        A drone still on the ground is left disarmed. The abort's events are reported with
        the next processed frame.
        """
        return [self.abort_drone(i, t_s, reason) for i in range(len(self.missions))]

    def abort_drone(self, i: int, t_s: float, reason: str) -> DroneCommand:
        """Land drone ``i`` now (its link is faulty, ...); its mission ends with ``reason``."""
        result = self.missions[i].abort(t_s, reason)
        self._pending_events[i].extend(result.events)
        if result.action == Action.LAND:
            self._land_sent_t[i] = t_s
            rc = self.controllers[i].neutral()
        else:
            rc = RcCommand.disarmed(heading=self.config.heading)
        self._last_action[i] = result.action
        self._last_rc[i] = rc
        self._sent(i, t_s, self._act_delay_s[i], DroneCommand(result.action, rc))
        return DroneCommand(result.action, rc)

    def process(
        self, frame: Frame, telemetry: Sequence[Telemetry | None], *, now_s: float | None = None
    ) -> FrameResult:
        """Run the loop on one frame.

        Parameters
        ----------
        frame : Frame
            The image and its capture time (``frame.t_s``, on the same clock as the
            telemetry timestamps).
        telemetry : sequence of Telemetry or None
            Each drone's latest telemetry (None: no link yet).
        now_s : float, optional
            Current time on that clock for link-health checks (default ``frame.t_s``).
        """
        t0 = time.perf_counter()
        detections = self.detector.detect(frame.image)
        return self._step(frame.t_s, frame.seq, detections, telemetry, now_s=now_s, t0=t0)

    def process_detections(
        self,
        t_s: float,
        seq: int,
        detections: Sequence[MarkerDetection],
        telemetry: Sequence[Telemetry | None],
        *,
        now_s: float | None = None,
    ) -> FrameResult:
        """Run the loop on a frame's detections (the detector already ran: a replay).

        The same as :meth:`process` after its detector stage, so a recording's
        detections give the same result as its frame did.
        """
        return self._step(
            t_s, seq, tuple(detections), telemetry, now_s=now_s, t0=time.perf_counter()
        )

    def coast(
        self, t_s: float, telemetry: Sequence[Telemetry | None], *, now_s: float | None = None
    ) -> FrameResult:
        """Run the loop without a frame (the camera is late or stalled).

        Estimators predict, missions and their safety rules run (a drone whose marker
        is not seen holds, then lands), commands are produced as after a frame without
        detections. ``seq`` of the result is -1.
        """
        return self._step(t_s, -1, (), telemetry, now_s=now_s, t0=time.perf_counter())

    def _step(
        self,
        t_s: float,
        seq: int,
        detections: tuple[MarkerDetection, ...],
        telemetry: Sequence[Telemetry | None],
        *,
        now_s: float | None,
        t0: float,
    ) -> FrameResult:
        cfg = self.config
        now = t_s if now_s is None else now_s
        observations = self.localizer.locate_all(detections)
        t1 = time.perf_counter()

        every = (
            np.array([o.position_world_m for o in observations])
            if observations
            else np.zeros((0, 3))
        )
        platform, platform_seen, k_platform = self._track_platform(t_s, observations)
        if k_platform is not None:
            observations = [o for k, o in enumerate(observations) if k != k_platform]
        observed = np.delete(every, k_platform, axis=0) if k_platform is not None else every
        chosen, status, ambiguous = self._identify(t_s, observations, observed, telemetry)
        t2 = time.perf_counter()

        states: list[DroneState] = []
        control_states: list[DroneState] = []
        observed_m: list[FloatArray | None] = []
        age = 0.0 if now_s is None else max(now - t_s - cfg.capture_latency_s, 0.0)
        for i, est in enumerate(self.estimators):
            tel = telemetry[i] if i < len(telemetry) else None
            if tel is not None and tel.altitude is not None and cfg.estimator.use_altitude:
                sample = tel.altitude
                if sample.t_s > self._last_alt_t[i]:
                    self._last_alt_t[i] = sample.t_s
                    if self._airborne(i):
                        est.update_altitude(t_s, sample.value.altitude_m)
            k = chosen[i]
            if k is not None:
                measurement = self._measurement(t_s, observations[k])
                if est.update_camera(measurement):
                    self._rejected[i] = 0
                else:
                    self._reseed_if_diverged(i, measurement)
                observed_m.append(observations[k].position_world_m)
            else:
                before = est.state()
                since = before.since_camera_s + (t_s - before.t_s)
                est.predict(t_s, self._command_accel(i, before.t_s, t_s, before, since))
                observed_m.append(None)
                self._rejected[i] = 0  # only consecutive rejections restart the filter
            state = est.state()
            states.append(state)
            lead = t_s + self._act_delay_s[i] + age
            accel = self._command_accel(i, t_s, lead, state, state.since_camera_s)
            control_states.append(est.predicted(lead, accel))
        t3 = time.perf_counter()

        drones: list[DroneFrame] = []
        commands: list[DroneCommand] = []
        away = self._separation_guard(t_s, control_states)
        for i, mission in enumerate(self.missions):
            tel = telemetry[i] if i < len(telemetry) else None
            command, out = self._command(
                i,
                t_s,
                now=now,
                state=states[i],
                control_state=control_states[i],
                tel=tel,
                away_m=away[i],
                platform=platform,
                lead_s=self._act_delay_s[i] + age,
            )
            commands.append(command)
            self._sent(i, t_s, self._act_delay_s[i] + age, command)
            drones.append(
                DroneFrame(
                    observed_m=observed_m[i],
                    state=states[i],
                    control_state=control_states[i],
                    setpoint_m=None if out is None else out.setpoint_m,
                    phase=mission.phase,
                    command=command,
                    events=self._take_events(i, out),
                    track=status[i],
                )
            )
        t4 = time.perf_counter()
        for c in commands:
            rc_frame(c.rc)
        t5 = time.perf_counter()
        timing = {
            "detect": t1 - t0,
            "identify": t2 - t1,
            "estimate": t3 - t2,
            "control": t4 - t3,
            "encode": t5 - t4,
        }
        return FrameResult(
            seq,
            t_s,
            tuple(drones),
            len(detections),
            timing,
            every,
            ambiguous,
            platform,
            platform_seen,
            tuple(detections),
        )

    # -- internals ---------------------------------------------------------------------
    def _track_platform(
        self, t_s: float, observations: Sequence[MarkerObservation]
    ) -> tuple[PlatformState | None, FloatArray | None, int | None]:
        """Pick the platform's marker out of the frame and update its track.

        Every located marker is put on the deck's plane (its bearing meets the plane);
        the diameter it would have there tells the platform's marker (of its own size)
        from the drones'. Returns the estimate at ``t_s``, the marker's position on the
        plane (None: not seen) and its index among ``observations``.
        """
        tracker = self.platform
        if tracker is None:
            return None, None, None
        pc = tracker.config
        cam = self.config.camera
        candidates: list[tuple[FloatArray, float, FloatArray]] = []
        index: list[int] = []
        for k, o in enumerate(observations):
            bearing = self._world_R_camera @ o.bearing_cam
            hit = locate_on_plane(self._camera_position, bearing, pc.marker_height_m)
            if hit is None or o.range_m <= 0.0:
                continue
            point, dist = hit
            diameter = self.config.marker_outer_m * dist / o.range_m
            # the bearing's error on the plane, stretched along the ray's slant
            sigma = max(dist * self.config.center_sigma_px / cam.fx, 0.001)
            slant = 1.0 / max(abs(float(bearing[2])), 0.2)
            cov = np.diag([sigma * slant, sigma * slant]) ** 2
            candidates.append((point[:2], diameter, cov))
            index.append(k)
        # a marker a drone's track explains is that drone's, whatever its size says
        drones = predict_positions(self.estimators, t_s)[0] if self.estimators else None
        if drones is not None and candidates:
            keep = [
                j
                for j, k in enumerate(index)
                if float(np.min(np.linalg.norm(drones - observations[k].position_world_m, axis=1)))
                > DRONE_CLAIM_M
            ]
            candidates = [candidates[j] for j in keep]
            index = [index[j] for j in keep]
        pick = tracker.claim(t_s, candidates)
        if pick is None:
            return tracker.predict(t_s), None, None
        xy, _, cov = candidates[pick]
        if not tracker.update(t_s, xy, cov):  # not the platform after all: a drone's, maybe
            return tracker.predicted(t_s), None, None
        seen = np.array([xy[0], xy[1], pc.marker_height_m])
        return tracker.predicted(t_s), seen, index[pick]

    def _identify(
        self,
        t_s: float,
        observations: Sequence[MarkerObservation],
        observed: FloatArray,
        telemetry: Sequence[Telemetry | None],
    ) -> tuple[tuple[int | None, ...], tuple[TrackStatus, ...], int]:
        """Observation per drone, track status per drone, ambiguous observations."""
        cfg = self.config
        if self.nearest is not None:  # the paper's baseline
            chosen = self.nearest.assign(observed).observation_for_drone
            status = tuple(
                TrackStatus.COASTING if k is None else TrackStatus.CONFIRMED for k in chosen
            )
            return chosen, status, 0
        pos, cov, since, bias, bias_var = predict_positions(self.estimators, t_s)
        alt_z = np.full(cfg.n, np.nan)
        if cfg.tracker.use_altitude:
            max_age = cfg.tracker.altitude_max_age_s
            for i, tel in enumerate(telemetry[: cfg.n]):
                sample = None if tel is None else tel.altitude
                if sample is not None and self._airborne(i) and abs(t_s - sample.t_s) <= max_age:
                    alt_z[i] = sample.value.altitude_m - bias[i]
        bearings = np.array([o.bearing_cam for o in observations]).reshape(-1, 3)
        obs_cov = measurement_covariances(
            bearings @ self._world_R_camera.T,
            [o.range_m for o in observations],
            [o.range_sigma_m for o in observations],
            bearing_sigma_rad=self._bearing_sigma,
        )
        ids = [o.detection.id for o in observations]
        assoc = self.tracks.associate_arrays(
            pos,
            cov,
            observed,
            obs_cov,
            since_seen_s=since,
            altitude_z_m=alt_z,
            altitude_var_m2=cfg.estimator.altitude_sigma_m**2 + bias_var,
            observed_ids=ids if any(v is not None for v in ids) else None,
        )
        return assoc.assignment.observation_for_drone, assoc.status, len(assoc.ambiguous)

    def _measurement(self, t_s: float, obs: MarkerObservation) -> CameraMeasurement:
        bearing = self._world_R_camera @ obs.bearing_cam
        return camera_measurement(
            t_s,
            obs.position_world_m,
            bearing,
            obs.range_m,
            obs.range_sigma_m,
            bearing_sigma_rad=self._bearing_sigma,
        )

    def _separation_guard(
        self, t_s: float, states: Sequence[DroneState]
    ) -> list[FloatArray | None]:
        """Setpoints that part airborne drones closer than ``separation_guard_m``.

        Each drone of a conflicting pair is sent to its own position moved away from
        the other by half the shortfall plus 5 cm; a drone in several conflicts sums
        them. Returns per drone the override (None: no conflict). Events mark the start
        of each conflict.
        """
        guard = self.config.safety.separation_guard_m
        n = len(states)
        out: list[FloatArray | None] = [None] * n
        if guard <= 0.0 or n < 2:
            return out
        flying = [self._airborne(i) and self._controlling[i] for i in range(n)]
        pos = np.array([s.position_m for s in states])
        conflicts: set[tuple[int, int]] = set()
        for i in range(n):
            if not flying[i]:
                continue
            for j in range(i + 1, n):
                if not flying[j]:
                    continue
                d = pos[i] - pos[j]
                dist = float(np.linalg.norm(d))
                if dist >= guard:
                    continue
                conflicts.add((i, j))
                u = d / dist if dist > 1e-6 else np.array([1.0, 0.0, 0.0])
                push = 0.5 * (guard - dist) + 0.05
                for k, sign in ((i, 1.0), (j, -1.0)):
                    base = out[k] if out[k] is not None else pos[k]
                    out[k] = base + sign * push * u
                if (i, j) not in self._conflicts:
                    for k, other in ((i, j), (j, i)):
                        self._pending_events[k].append(
                            MissionEvent(
                                t_s,
                                EventKind.SEPARATION,
                                f"drone {other} {dist:.2f} m away (guard {guard:g} m)",
                            )
                        )
        self._conflicts = conflicts
        return out

    def _reseed_if_diverged(self, i: int, m: CameraMeasurement) -> None:
        """The tracker keeps giving drone ``i`` observations its filter rejects: restart it.

        A shove faster than the filter's process noise puts the marker outside the
        filter's own gate for good; the identity gate (which allows the drone's top
        speed) still follows it. After :data:`RESEED_AFTER` such frames the filter
        restarts at the observation.
        """
        self._rejected[i] += 1
        if self._rejected[i] < RESEED_AFTER:
            return
        _log.warning(
            "drone %d: its filter rejected %d observations in a row: restarted at (%.2f, %.2f, "
            "%.2f) m",
            i, self._rejected[i], *m.position_m.tolist(),
        )  # fmt: skip
        est = self.estimators[i]
        est.reset(m.position_m, m.t_s)
        est.update_camera(m)
        self._rejected[i] = 0

    def _command_accel(
        self, i: int, t0_s: float, t1_s: float, state: DroneState, since_camera_s: float
    ) -> FloatArray | None:
        """Drone ``i``'s mean acceleration over ``[t0_s, t1_s]`` from its sticks, m/s².

        The input of a coasting filter: the sticks sent, through the firmware's angle
        mode and the airframe's drag at the estimated velocity. None (constant velocity)
        without a command model, unless the drone is under position control (a drone on
        neutral sticks, holding for safety or in the firmware's own take-off and landing,
        moves with its trim and the air, which the model cannot see and the filter's
        velocity has measured), or until its marker has been missing for the model's
        ``coast_after_s`` (``since_camera_s``, s).
        """
        models = self.command_models
        if models is None or self._last_action[i] != Action.CONTROL:
            return None
        if not since_camera_s >= models[i].config.coast_after_s:
            return None
        return models[i].acceleration(t0_s, t1_s, state.velocity_m_s)

    def _sent(self, i: int, t_s: float, lead_s: float, command: DroneCommand) -> None:
        """Drone ``i``'s command computed on the frame at ``t_s``, acting ``lead_s`` later.

        Streamed sticks go to its command model; a take-off or land command leaves the
        link streaming the previous frame, so the model keeps that.
        """
        models = self.command_models
        if models is None:
            return
        model = models[i]
        model.advance(t_s)
        if command.action in (Action.TAKEOFF, Action.LAND):
            return
        rc = command.rc
        model.command(t_s + lead_s, roll_us=rc.roll, pitch_us=rc.pitch, yaw_rad=self._stick_yaw[i])

    def _take_events(self, i: int, out: MissionOutput | None) -> tuple[MissionEvent, ...]:
        pending = tuple(self._pending_events[i])
        self._pending_events[i].clear()
        return pending + (() if out is None else out.events)

    def _airborne(self, i: int) -> bool:
        return self._last_action[i] in (Action.CONTROL, Action.NEUTRAL, Action.LAND)

    def _yaw(self, i: int, tel: Telemetry | None) -> float:
        """The drone's world yaw, rad.

        Its configured heading plus how far its own heading (telemetry, clockwise) has
        turned since the first report.

        Plain WhyCon markers carry no yaw, and in the default AUX1 mode sticks act in the
        body frame, so the x/y → pitch/roll mapping must follow the drone's gyro/compass.
        """
        psi0 = self.config.headings_rad[i]
        if tel is None or tel.attitude is None:
            return psi0
        heading = tel.attitude.value.heading_rad
        first = self._heading0[i]
        if first is None:
            self._heading0[i] = first = heading
        turned = -(heading - first)
        return psi0 + math.atan2(math.sin(turned), math.cos(turned))

    def _command(
        self,
        i: int,
        t_s: float,
        *,
        now: float,
        state: DroneState,
        control_state: DroneState,
        tel: Telemetry | None,
        away_m: FloatArray | None = None,
        platform: PlatformState | None = None,
        lead_s: float | None = None,
    ) -> tuple[DroneCommand, MissionOutput | None]:
        cfg = self.config
        controller = self.controllers[i]
        if t_s < cfg.mission_start_s:
            rc = RcCommand.disarmed(heading=cfg.heading)
            self._last_rc[i] = rc
            return DroneCommand(Action.IDLE, rc), None
        takeoff_done = False
        landed = False
        battery = None
        link_ok = True
        resend: Action | None = None
        if tel is not None:
            cmd = tel.command
            st = tel.status
            # Replies requested after the take-off command reached the drone (one round
            # trip plus the writer's wait, well under 0.25 s): no command running any more
            # and the drone armed. Not armed and nothing running: the command was lost.
            sent = self._takeoff_sent_t[i]
            if cmd is not None and cmd.t_s > sent + 0.25 and not cmd.value.running:
                if st is not None and st.t_s > sent + 0.25 and st.value.armed:
                    takeoff_done = True
                elif st is not None and st.t_s > sent + 0.25 and now - sent > COMMAND_RETRY_S:
                    resend = Action.TAKEOFF
            sent = self._land_sent_t[i]
            if st is not None and st.t_s > sent + 0.3:
                landed = not st.value.armed
                landing = (
                    cmd is not None
                    and cmd.t_s > sent + 0.3
                    and cmd.value.command == PlutoCommand.LAND
                    and cmd.value.running
                )
                cut = self._last_action[i] == Action.CUT  # the disarmed frame is the command
                if (
                    st.value.armed
                    and cmd is not None
                    and cmd.t_s > sent + 0.3
                    and not landing
                    and not cut
                ):
                    resend = Action.LAND if now - sent > COMMAND_RETRY_S else None
            battery = tel.battery_v
            last = max(
                (s.t_s for s in (tel.status, tel.altitude, tel.attitude, tel.analog) if s),
                default=-math.inf,
            )
            link_ok = now - last <= cfg.telemetry_timeout_s or (last == -math.inf and now < 2.0)
        else:
            link_ok = now < 2.0
        out = self.missions[i].update(
            t_s,
            position_m=state.position_m,
            since_camera_s=state.since_camera_s,
            takeoff_done=takeoff_done,
            landed=landed,
            battery_v=battery,
            link_ok=link_ok,
            link_latency_s=self._link_latency_s[i],
            platform=platform,
            velocity_m_s=state.velocity_m_s,
            lead_s=self._act_delay_s[i] if lead_s is None else lead_s,
        )
        action = out.action
        phase = out.phase
        expected = Phase.TAKEOFF if resend == Action.TAKEOFF else Phase.LAND
        retry = resend is not None and phase is expected and action != resend
        if retry and resend is not None and self._retries[i] < COMMAND_RETRIES:
            self._retries[i] += 1
            _log.warning(
                "drone %d: no sign of the %s command after %.1f s: sending it again (%d/%d)",
                i, resend.value, COMMAND_RETRY_S, self._retries[i], COMMAND_RETRIES,
            )  # fmt: skip
            action = resend
        if out.setpoint_m is not None and phase in (Phase.TAKEOFF, Phase.FLY):
            self._spot[i] = np.asarray(out.setpoint_m, dtype=np.float64)
        spot_now = self._spot[i]
        if (
            phase is Phase.LAND
            and platform is not None
            and spot_now is not None
            and self.missions[i].landing is not None
            and float(np.hypot(*(spot_now[:2] - platform.position_m[:2]))) < LAND_ON_DECK_M
        ):
            # a land decided over the moving deck (the firmware's land command, a safety
            # or time-limit land) holds the drone over the deck, not where the deck was
            self._spot[i] = np.array([*platform.position_m[:2], spot_now[2]])
        # While the firmware climbs or descends by itself (take-off, land command) the
        # camera still holds the drone over its spot: x/y stay under control, throttle
        # stays centred so the firmware's own vertical command rules.
        spot = self._spot[i]
        hold_xy = (
            action in (Action.NEUTRAL, Action.LAND, Action.TAKEOFF)
            and phase in (Phase.TAKEOFF, Phase.LAND)
            and spot is not None
            and state.since_camera_s <= cfg.safety.lost_hold_s
        )
        if (action == Action.CONTROL and out.setpoint_m is not None) or hold_xy:
            if not self._controlling[i]:
                controller.reset(t_s)
            target = out.setpoint_m if action == Action.CONTROL else spot
            ffv = None if out is None or action != Action.CONTROL else out.setpoint_velocity_m_s
            if ffv is not None and target is not None:
                # the controller sees the state predicted to the moment its command acts:
                # lead a moving setpoint by the same horizon
                target = target + ffv * (self._act_delay_s[i] if lead_s is None else lead_s)
            if away_m is not None and action == Action.CONTROL:
                target, ffv = away_m, None
            assert target is not None
            yaw = self._stick_yaw[i] = self._yaw(i, tel)
            rc = controller.update(
                target,
                control_state.position_m,
                control_state.velocity_m_s,
                yaw,
                t_s,
                feedforward_velocity_m_s=ffv,
            ).rc
            if hold_xy:
                rc = rc.with_sticks(throttle=controller.neutral().throttle)
            self._controlling[i] = True
        elif action in (Action.IDLE, Action.CUT):
            rc = RcCommand.disarmed(heading=cfg.heading)
            self._controlling[i] = False
        else:
            rc = controller.neutral()
            self._controlling[i] = False
        if action == Action.TAKEOFF:
            self._takeoff_sent_t[i] = now
        if action == Action.LAND or (action == Action.CUT and self._last_action[i] != Action.CUT):
            self._land_sent_t[i] = now
        if action in (Action.TAKEOFF, Action.LAND) and resend is None:
            self._retries[i] = 0
        self._last_action[i] = action
        self._last_rc[i] = rc
        return DroneCommand(action, rc), out
