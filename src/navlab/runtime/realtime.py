"""Fly missions in real time: frame source → :class:`Pipeline` → TCP :class:`DroneLink` s.

``navlab fly CONFIG.yaml`` runs this against the hardware the arena file describes (a
camera, drones at their Wi-Fi addresses); with ``--sim`` the same code flies the
virtual drones: the arena's world is simulated in real time behind ``navlab sim
serve``'s :class:`~navlab.sim.server.PlutoServer` (in-process, 127.0.0.1 ports), and a
:class:`SimulatedCamera` renders what the overhead camera would see. Only the frame
source and the address of each link differ between the two.

Every link is closed with the safe sequence (neutral, land, disarm) however the run
ends: mission done, Ctrl-C, an exception. What happens when things go wrong:

* **a camera that hangs**: frames are grabbed in their own thread
  (:class:`~navlab.vision.sources.FrameGrabber`); while none arrives the loop keeps
  running every ``tick_s`` without one (:meth:`Pipeline.coast`): the drones hold,
  then land by the safety rules (marker lost), and ``stop`` is still honoured, so
  Ctrl-C lands them within a bounded time. A stall beyond ``camera_timeout_s`` is
  reported (``camera_stalled``, ``camera_back``);
* **a link that dies**: each :class:`DroneLink` notices silence, resets and reconnects
  (``link_lost``, ``link_back``); meanwhile the drone's telemetry ages and its mission's
  safety lands it if the outage outlasts the telemetry timeout;
* **an internal link fault** is reported (``link_fault``) and lands that drone;
* **emergency stop** (``emergency`` set: a second Ctrl-C, the ``e`` key, SIGUSR1): every
  link cuts its motors at once (disarm), even while the run is landing or closing.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from navlab.config import ArenaConfig
from navlab.errors import InputError
from navlab.missions import Action, EventKind, MissionEvent, MissionSpec
from navlab.msp import DroneLink, LinkConfig, LinkHealth, RcCommand, Telemetry
from navlab.runtime.flight import flight_config, flight_link_config
from navlab.runtime.observe import FlightObserver, Step
from navlab.runtime.pipeline import (
    COMPUTE_STAGES,
    DroneController,
    FlightConfig,
    Pipeline,
    deliver,
)
from navlab.runtime.realtime_record import RealtimeResult, Record
from navlab.runtime.sim_camera import SimulatedCamera
from navlab.sim.render import Renderer
from navlab.sim.server import PlutoServer
from navlab.sim.world import World
from navlab.vision.sources import Frame, FrameGrabber, FrameSource, open_source

__all__ = ["LAND_GRACE_S", "RealtimeResult", "SimulatedCamera", "fly_realtime", "hardware_source"]

FloatArray = NDArray[np.float64]


def hardware_source(arena: ArenaConfig) -> FrameSource:
    """Open the arena's first camera (``cameras.0.source``) with its configured settings."""
    cam = arena.cameras[0]
    if cam.source is None:
        raise InputError("cameras.0.source: the camera to read (index, /dev/videoN or a video)")
    return open_source(
        cam.source,
        fps=cam.fps,
        width=cam.width,
        height=cam.height,
        mjpg=cam.mjpg,
        exposure=cam.exposure,
    )


def fly_realtime(
    arena: ArenaConfig,
    missions: Sequence[MissionSpec],
    *,
    sim: bool,
    base_dir: Path | None = None,
    seed: int = 0,
    max_seconds: float = 300.0,
    stop: threading.Event | None = None,
    emergency: threading.Event | None = None,
    progress: Callable[[float], None] | None = None,
    link_config: LinkConfig | None = None,
    controllers: Sequence[DroneController] | None = None,
    on_event: Callable[[int, MissionEvent], None] | None = None,
    camera_timeout_s: float = 0.5,
    sim_camera_stall_s: float | None = None,
    source: FrameSource | None = None,
    observer: FlightObserver | None = None,
) -> RealtimeResult:
    """Fly ``missions`` (one per drone) in real time, then land every drone.

    The flight ends when the missions do, when ``stop`` is set (every drone lands; the
    run ends at most ``LAND_GRACE_S`` later), after ``max_seconds``, or at once when
    ``emergency`` is set (every drone disarms where it is).

    Parameters
    ----------
    arena : ArenaConfig
    missions : sequence of MissionSpec
    sim : bool
        Fly the arena's virtual drones over TCP (True) or the real ones (False: every
        drone needs an ``address`` and the first camera a ``source``).
    base_dir : Path, optional
        Directory the arena file's relative paths start from.
    seed : int
        Simulator seed (``sim`` only).
    max_seconds : float
        Wall-clock limit, s.
    stop : threading.Event, optional
        Set it (e.g. on Ctrl-C) to land and end.
    emergency : threading.Event, optional
        Set it (a second Ctrl-C, the ``e`` key, SIGUSR1) to cut every drone's motors.
    progress : callable, optional
        Called with the elapsed wall-clock time after each frame.
    link_config : LinkConfig, optional
    controllers : sequence of DroneController, optional
        Replace the position controllers (one per drone), e.g. with a relay experiment.
    on_event : callable, optional
        Called with (drone index, event) as each event happens: the missions' own, and
        ``armed``, ``disarmed``, ``link_lost``, ``link_back``, ``link_fault``,
        ``camera_stalled``, ``camera_back``, ``emergency`` seen by the runtime.
    camera_timeout_s : float
        No frame for this long is reported as a camera stall, s (the safety rules act
        on the missing marker by themselves: hold after 0.2 s, land after 2.5 s).
    sim_camera_stall_s : float, optional
        ``sim`` only: the simulated camera hangs this long after the start, s (to
        rehearse a camera that stops delivering frames).
    source : FrameSource, optional
        Frames from here instead of the arena's camera (or the simulated one).
    observer : FlightObserver, optional
        Shown every step of the loop and every RC frame the links send (a recorder,
        the live view); it must not block.

    Raises
    ------
    InputError
        A drone without an address, no camera source, an unreachable drone.
    """
    stop = stop or threading.Event()
    emergency = emergency or threading.Event()
    link_config = link_config or flight_link_config()
    done = threading.Event()
    links: list[DroneLink] = []

    def cut_motors_on_emergency() -> None:
        while not done.is_set():
            if emergency.wait(0.02):
                for link in list(links):
                    link.emergency_stop()
                return

    guard = threading.Thread(target=cut_motors_on_emergency, name="emergency stop", daemon=True)
    guard.start()
    with contextlib.ExitStack() as stack:
        stack.callback(guard.join, 1.0)
        stack.callback(done.set)
        camera: FrameSource | SimulatedCamera
        if sim:
            params = arena.sim_params()
            render = arena.render_options()
            world = World(arena.world_spec(), params, seed=seed)
            server = stack.enter_context(PlutoServer(world, base_port=0))
            addresses = [f"127.0.0.1:{p}" for p in server.ports]
            cfg = flight_config(
                arena,
                link=link_config,
                link_latency_s=params.link.latency_s,
                exposure_s=render.exposure_s,
                base_dir=base_dir,
            )
            camera = SimulatedCamera(
                world,
                server.lock,
                Renderer(cfg.camera, render),
                seed=seed,
                stall_after_s=sim_camera_stall_s,
            )
        else:
            missing = [i for i, d in enumerate(arena.drones) if d.address is None]
            if missing:
                raise InputError(
                    f"drones.{missing[0]}.address: needed to fly real drones (or use --sim)"
                )
            addresses = [str(d.address) for d in arena.drones]
            camera = hardware_source(arena) if source is None else source
            cam = arena.cameras[0]
            cfg = flight_config(
                arena, link=link_config, base_dir=base_dir, exposure_s=cam.exposure or 0.008
            )
        if source is not None:
            camera = source
        grabber = FrameGrabber(camera, name="simulated camera" if sim else "camera")
        stack.callback(grabber.close)
        for addr in addresses:
            link = DroneLink(addr, link_config)
            link.open()
            links.append(link)
            stack.callback(link.close)
        return _Loop(
            cfg,
            missions=missions,
            grabber=grabber,
            links=links,
            stop=stop,
            emergency=emergency,
            max_seconds=max_seconds,
            progress=progress,
            controllers=controllers,
            on_event=on_event,
            camera_timeout_s=camera_timeout_s,
            observer=observer,
        ).run()
    raise AssertionError("unreachable")  # pragma: no cover


LAND_GRACE_S = 15.0
"""After a stop, the run ends when every mission has landed or this long later, s."""


class _Loop:
    """One real-time run: frames (or their absence) → pipeline → links, with the watchdogs."""

    def __init__(
        self,
        cfg: FlightConfig,
        *,
        missions: Sequence[MissionSpec],
        grabber: FrameGrabber,
        links: list[DroneLink],
        stop: threading.Event,
        emergency: threading.Event,
        max_seconds: float,
        progress: Callable[[float], None] | None,
        controllers: Sequence[DroneController] | None,
        on_event: Callable[[int, MissionEvent], None] | None,
        camera_timeout_s: float,
        observer: FlightObserver | None = None,
    ) -> None:
        self.cfg = cfg
        self.observer = observer
        self.pipeline = Pipeline(cfg, missions, controllers=controllers)
        self.grabber = grabber
        self.links = links
        self.stop = stop
        self.emergency = emergency
        self.max_seconds = max_seconds
        self.progress = progress
        self.on_event = on_event
        self.camera_timeout_s = camera_timeout_s
        self.events: list[tuple[int, MissionEvent]] = []
        self._connected = [True] * len(links)
        self._armed: list[bool | None] = [None] * len(links)
        self._faults = [0] * len(links)

    def note(self, i: int, event: MissionEvent) -> None:
        self.events.append((i, event))
        if self.on_event is not None:
            self.on_event(i, event)

    def watch_links(self, t_s: float, healths: Sequence[LinkHealth]) -> None:
        """Events for the links' state changes (connection, faults, the armed flag).

        ``healths`` is each link's :attr:`DroneLink.health`, read once per tick.
        """
        for i, (link, health) in enumerate(zip(self.links, healths, strict=True)):
            if health.connected != self._connected[i]:
                self._connected[i] = health.connected
                kind = EventKind.LINK_BACK if health.connected else EventKind.LINK_LOST
                self.note(i, MissionEvent(t_s, kind))
            if health.faults > self._faults[i]:
                if self._faults[i] == 0:
                    self.note(i, MissionEvent(t_s, EventKind.LINK_FAULT, health.fault or ""))
                self._faults[i] = health.faults
            now = link.telemetry.armed
            if now is not None and now != self._armed[i]:
                if now or self._armed[i] is not None:
                    kind = EventKind.ARMED if now else EventKind.DISARMED
                    self.note(i, MissionEvent(t_s, kind))
                self._armed[i] = now

    def _cut_motors(self, t0: float) -> None:
        """Emergency stop: disarm every link now; report until each says it is disarmed."""
        for i, link in enumerate(self.links):
            link.emergency_stop()
            self.note(i, MissionEvent(time.monotonic() - t0, EventKind.EMERGENCY, "motors cut"))
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            self.watch_links(time.monotonic() - t0, [link.health for link in self.links])
            if all(link.telemetry.armed is not True for link in self.links):
                break
            time.sleep(0.01)

    def run(self) -> RealtimeResult:
        cfg, pipeline, links = self.cfg, self.pipeline, self.links
        t0 = time.monotonic()
        tick_s = min(0.05, 2.0 / max(cfg.camera.fps, 1.0))
        rec = Record(cfg.n, len(COMPUTE_STAGES))
        nan3 = np.full(3, np.nan)
        frames = stalls = 0
        aborted_at: float | None = None  # elapsed s
        stalled = False
        last_frame_t = t0
        last_t = -math.inf
        camera = self.grabber.source
        faulty: set[int] = set()
        observer = self.observer
        if observer is not None:
            observer.begin(cfg, pipeline.specs)
            for i, link in enumerate(links):
                link.set_rc_listener(_shifted(observer, i, t0))
        while True:
            frame = self.grabber.get(tick_s)
            now = time.monotonic()
            if frame is None and self.grabber.ended:
                break
            if self.emergency.is_set():
                self._cut_motors(t0)
                break
            # The pipeline's clock: the frame's capture time, or now when coasting; never
            # backwards (a frame captured before the last coasting tick is stamped with it).
            t_s = (now if frame is None else frame.t_s) - t0
            t_s = last_t = max(t_s, last_t)
            elapsed = now - t0
            aborts: list[tuple[int, str]] = []
            if (self.stop.is_set() or elapsed > self.max_seconds) and aborted_at is None:
                why = "stopped" if self.stop.is_set() else "time"
                for i, c in enumerate(pipeline.abort(t_s, why)):
                    deliver(links[i], c)
                aborted_at = elapsed
                aborts.append((-1, why))
            healths = [link.health for link in links]  # one snapshot per link and tick
            for i, link in enumerate(links):
                if healths[i].faults and i not in faulty and aborted_at is None:
                    faulty.add(i)  # the link cannot be trusted: land that drone, end its mission
                    deliver(link, pipeline.abort_drone(i, t_s, "link fault"))
                    aborts.append((i, "link fault"))
            telemetry = [_relative(link.telemetry, t0) for link in links]
            if frame is None:
                if not stalled and now - last_frame_t > self.camera_timeout_s:
                    stalled = True
                    stalls += 1
                    detail = f"no frame for {now - last_frame_t:.1f} s"
                    for i in range(len(links)):
                        self.note(i, MissionEvent(t_s, EventKind.CAMERA_STALLED, detail))
                local: Frame | None = None
                now_s = elapsed
                result = pipeline.coast(t_s, telemetry, now_s=now_s)
            else:
                if stalled:
                    stalled = False
                    for i in range(len(links)):
                        self.note(i, MissionEvent(t_s, EventKind.CAMERA_BACK))
                last_frame_t = now
                local = Frame(frame.image, frame.seq, t_s, frame.source)
                now_s = max(elapsed, t_s)
                result = pipeline.process(local, telemetry, now_s=now_s)
                frames += 1
            for i, d in enumerate(result.drones):
                if i not in faulty or d.command.action != Action.CONTROL:
                    deliver(links[i], d.command)
                for e in d.events:
                    self.note(i, e)
            self.watch_links(t_s, healths)
            latency: list[float | None] = [None] * len(links)
            for i, h in enumerate(healths):
                if h.rtt_s is not None:
                    latency[i] = one_way = 0.5 * h.rtt_s
                    pipeline.set_link_latency(i, one_way)
            truth = camera.last_truth if isinstance(camera, SimulatedCamera) else None
            if observer is not None:
                observer.step(
                    Step(
                        local,
                        t_s,
                        now_s,
                        tuple(telemetry),
                        result,
                        aborts=tuple(aborts),
                        latency_after_s=tuple(latency),
                        truth_m=truth,
                        link_health=tuple(healths),
                    )
                )
            rec.add(
                result.t_s,
                est=[d.state.position_m for d in result.drones],
                sp=[nan3 if d.setpoint_m is None else d.setpoint_m for d in result.drones],
                truth=truth,
                phases=[str(d.phase) for d in result.drones],
                compute=[result.timing_s[s] for s in COMPUTE_STAGES],
            )
            if self.progress is not None:
                self.progress(elapsed)
            if pipeline.done or (aborted_at is not None and elapsed > aborted_at + LAND_GRACE_S):
                break
        health = [link.health for link in links]
        tel = [link.telemetry for link in links]
        t_arr, est, sps, truth, phases, compute = rec.arrays()
        return RealtimeResult(
            seconds=time.monotonic() - t0,
            frames=frames,
            dropped=self.grabber.dropped,
            t_s=t_arr,
            estimate_m=est,
            setpoint_m=sps,
            truth_m=truth,
            phase=phases,
            compute_s=compute,
            events=tuple(self.events),
            link_lost=tuple(not h.connected for h in health),
            landed=tuple(t.armed is False for t in tel),
            interrupted=self.stop.is_set(),
            emergency=self.emergency.is_set(),
            camera_stalls=stalls,
            completed=tuple(m.completed for m in pipeline.missions),
            link_health=tuple(health),
            land_reason=tuple(m.land_reason for m in pipeline.missions),
        )


def _shifted(observer: FlightObserver, i: int, t0: float) -> Callable[[float, RcCommand], None]:
    """Drone ``i``'s RC frames to the observer, on the run's clock."""

    def sent(t_s: float, rc: RcCommand) -> None:
        observer.rc_sent(i, t_s - t0, rc)

    return sent


def _relative(telemetry: Telemetry, t0: float) -> Telemetry:
    """Telemetry with its timestamps moved to the run's clock (seconds since ``t0``)."""
    changes: dict[str, Any] = {}
    for f in fields(telemetry):
        sample = getattr(telemetry, f.name)
        if sample is not None:
            changes[f.name] = replace(sample, t_s=sample.t_s - t0)
    return replace(telemetry, **changes)
