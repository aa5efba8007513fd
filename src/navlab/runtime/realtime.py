"""Fly missions in real time: frame source → :class:`Pipeline` → TCP :class:`DroneLink` s.

``navlab fly CONFIG.yaml`` runs this against the hardware the arena file describes (a
camera, drones at their Wi-Fi addresses); with ``--sim`` the same code flies the
virtual drones: the arena's world is simulated in real time behind ``navlab sim
serve``'s :class:`~navlab.sim.server.PlutoServer` (in-process, 127.0.0.1 ports), and a
:class:`SimulatedCamera` renders what the overhead camera would see. Only the frame
source and the address of each link differ between the two.

Every link is closed with the safe sequence (neutral, land, disarm) however the run
ends: mission done, Ctrl-C, an exception.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from navlab.config import ArenaConfig
from navlab.control.response import rms
from navlab.errors import InputError
from navlab.missions import EventKind, MissionEvent, MissionSpec
from navlab.msp import DroneLink, LinkConfig, Telemetry
from navlab.runtime.flight import flight_config, flight_link_config
from navlab.runtime.flight_metrics import hold_mask
from navlab.runtime.pipeline import (
    COMPUTE_STAGES,
    DroneCommand,
    DroneController,
    FlightConfig,
    Pipeline,
    deliver,
)
from navlab.sim.render import Renderer
from navlab.sim.server import PlutoServer
from navlab.sim.world import World
from navlab.vision.sources import Frame, FrameSource, open_source

__all__ = ["RealtimeResult", "SimulatedCamera", "fly_realtime"]

FloatArray = NDArray[np.float64]


class SimulatedCamera:
    """A frame source that renders a real-time simulated world at the camera's rate.

    Frames are stamped with ``time.monotonic()`` at the instant the scene is taken (the
    clock the TCP links stamp telemetry with), and carry the world's truth for
    evaluation (:attr:`last_truth`).

    Parameters
    ----------
    world : World
        Advanced in real time by a :class:`PlutoServer`.
    lock : threading.Lock
        The server's lock around the world.
    renderer : Renderer
    seed : int
        Camera noise seed.
    """

    def __init__(
        self, world: World, lock: threading.Lock, renderer: Renderer, *, seed: int = 0
    ) -> None:
        self.world = world
        self.lock = lock
        self.renderer = renderer
        self.period_s = 1.0 / renderer.camera.fps
        self._rng = np.random.default_rng(seed)
        self._seq = 0
        self._next = time.monotonic()
        self._dropped = 0
        self.last_truth: FloatArray = np.zeros((world.n, 3))
        self.last_sim_time_s = 0.0

    @property
    def dropped(self) -> int:
        """Frame periods skipped because the loop fell behind."""
        return self._dropped

    def read(self) -> Frame | None:
        """Wait for the next frame period, then take the scene and render it."""
        now = time.monotonic()
        if now < self._next:
            time.sleep(self._next - now)
        else:
            late = int((now - self._next) / self.period_s)
            self._dropped += late
            self._seq += late
            self._next += late * self.period_s
        self._next += self.period_s
        with self.lock:
            t = time.monotonic()
            scene = self.world.scene()
            self.last_truth = self.world.marker_positions().copy()
            self.last_sim_time_s = self.world.time_s
        image = self.renderer.render(scene, self._rng).image
        frame = Frame(image, self._seq, t, "simulated camera")
        self._seq += 1
        return frame

    def close(self) -> None:
        """Nothing to release."""

    def __iter__(self) -> Iterator[Frame]:
        """Frames forever."""
        while True:
            frame = self.read()
            if frame is None:
                return
            yield frame


@dataclass(frozen=True, slots=True, eq=False)
class RealtimeResult:
    """What a real-time flight recorded.

    Attributes
    ----------
    seconds : float
        Wall-clock duration, s.
    frames : int
    dropped : int
        Frames the source dropped or the loop skipped.
    t_s : ndarray of shape (F,)
        Frame times since the start, s.
    estimate_m, setpoint_m : ndarray of shape (F, N, 3)
        Estimates and setpoints (NaN: none), m.
    truth_m : ndarray of shape (F, N, 3) or None
        The simulated truth (``--sim`` only), m.
    phase : ndarray of shape (F, N), object
    compute_s : ndarray of shape (F, 5)
        Wall-clock time of each compute stage, s.
    events : tuple of (drone, MissionEvent)
    link_lost : tuple of bool
        Each link ended disconnected or without telemetry.
    landed : tuple of bool
        Each drone reported disarmed at the end.
    """

    seconds: float
    frames: int
    dropped: int
    t_s: FloatArray
    estimate_m: FloatArray
    setpoint_m: FloatArray
    truth_m: FloatArray | None
    phase: NDArray[np.object_]
    compute_s: FloatArray
    events: tuple[tuple[int, MissionEvent], ...]
    link_lost: tuple[bool, ...]
    landed: tuple[bool, ...]

    def hold_rms_m(self, drone: int = 0, settle_s: float = 3.0) -> tuple[float, float]:
        """RMS hold error (horizontal, vertical), m.

        The truth (on hardware: the estimate) against setpoints held ``settle_s`` or longer
        (:func:`~navlab.runtime.flight_metrics.hold_mask`); NaN without a hold.
        """
        pos = (self.truth_m if self.truth_m is not None else self.estimate_m)[:, drone]
        sp = self.setpoint_m[:, drone]
        held = hold_mask(self.t_s, sp, self.phase[:, drone] == "fly", settle_s)
        if not held.any():
            return float("nan"), float("nan")
        err = pos[held] - sp[held]
        return rms(np.hypot(err[:, 0], err[:, 1])), rms(err[:, 2])

    def to_json(self) -> dict[str, Any]:
        """JSON-ready summary."""
        med = np.median(self.compute_s, axis=0) if len(self.compute_s) else np.zeros(5)
        hold_xy, hold_z = self.hold_rms_m()
        loc = None
        if self.truth_m is not None:
            airborne = np.isin(self.phase[:, 0], ("fly", "hold"))
            err = np.linalg.norm(self.estimate_m[airborne, 0] - self.truth_m[airborne, 0], axis=1)
            loc = round(float(err.mean()), 4) if err.size else None
        return {
            "seconds": round(self.seconds, 2),
            "frames": self.frames,
            "dropped": self.dropped,
            "hold_rms_xy_m": None if not np.isfinite(hold_xy) else round(hold_xy, 4),
            "hold_rms_z_m": None if not np.isfinite(hold_z) else round(hold_z, 4),
            "loc_err_mean_m": loc,
            "compute_ms": {
                s: round(1e3 * float(v), 4) for s, v in zip(COMPUTE_STAGES, med, strict=True)
            },
            "events": [
                {"drone": i, "t_s": round(e.t_s, 3), "kind": e.kind, "detail": e.detail}
                for i, e in self.events
            ],
            "link_lost": list(self.link_lost),
            "landed": list(self.landed),
        }


def _hardware_source(arena: ArenaConfig) -> FrameSource:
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
    progress: Callable[[float], None] | None = None,
    link_config: LinkConfig | None = None,
    controllers: Sequence[DroneController] | None = None,
    on_event: Callable[[int, MissionEvent], None] | None = None,
) -> RealtimeResult:
    """Fly ``missions`` (one per drone) in real time, then land every drone.

    The flight ends when the missions do, when ``stop`` is set, or after ``max_seconds``.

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
    progress : callable, optional
        Called with the elapsed wall-clock time after each frame.
    link_config : LinkConfig, optional
    controllers : sequence of DroneController, optional
        Replace the position controllers (one per drone), e.g. with a relay experiment.
    on_event : callable, optional
        Called with (drone index, event) as each event happens: the missions' own, and
        ``armed``, ``disarmed``, ``link_lost``, ``link_back`` seen on the links.

    Raises
    ------
    InputError
        A drone without an address, no camera source, an unreachable drone.
    """
    stop = stop or threading.Event()
    link_config = link_config or flight_link_config()
    with contextlib.ExitStack() as stack:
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
            source: FrameSource | SimulatedCamera = SimulatedCamera(
                world, server.lock, Renderer(cfg.camera, render), seed=seed
            )
        else:
            missing = [i for i, d in enumerate(arena.drones) if d.address is None]
            if missing:
                raise InputError(
                    f"drones.{missing[0]}.address: needed to fly real drones (or use --sim)"
                )
            addresses = [str(d.address) for d in arena.drones]
            source = _hardware_source(arena)
            cam = arena.cameras[0]
            cfg = flight_config(
                arena, link=link_config, base_dir=base_dir, exposure_s=cam.exposure or 0.008
            )
        stack.callback(source.close)
        links: list[DroneLink] = []
        for addr in addresses:
            link = DroneLink(addr, link_config)
            link.open()
            links.append(link)
            stack.callback(link.close)
        return _loop(
            cfg,
            missions=missions,
            source=source,
            links=links,
            stop=stop,
            max_seconds=max_seconds,
            progress=progress,
            sim=sim,
            controllers=controllers,
            on_event=on_event,
        )
    raise AssertionError("unreachable")  # pragma: no cover


def _loop(
    cfg: FlightConfig,
    *,
    missions: Sequence[MissionSpec],
    source: FrameSource | SimulatedCamera,
    links: list[DroneLink],
    stop: threading.Event,
    max_seconds: float,
    progress: Callable[[float], None] | None,
    sim: bool,
    controllers: Sequence[DroneController] | None,
    on_event: Callable[[int, MissionEvent], None] | None,
) -> RealtimeResult:
    pipeline = Pipeline(cfg, missions, controllers=controllers)
    t0 = time.monotonic()
    times: list[float] = []
    est: list[FloatArray] = []
    sps: list[FloatArray] = []
    truth: list[FloatArray] = []
    phases: list[list[str]] = []
    compute: list[list[float]] = []
    events: list[tuple[int, MissionEvent]] = []
    nan3 = np.full(3, np.nan)
    frames = 0
    aborted = False

    def send(i: int, command: DroneCommand) -> None:
        deliver(links[i], command)

    connected = [True] * len(links)
    armed: list[bool | None] = [None] * len(links)

    def note(i: int, event: MissionEvent) -> None:
        events.append((i, event))
        if on_event is not None:
            on_event(i, event)

    def watch_links(t_s: float) -> None:
        """Events for the links' state changes: connection and the armed flag."""
        for i, link in enumerate(links):
            up = link.health.connected
            if up != connected[i]:
                connected[i] = up
                note(i, MissionEvent(t_s, EventKind.LINK_BACK if up else EventKind.LINK_LOST))
            now = link.telemetry.armed
            if now is not None and now != armed[i]:
                if now or armed[i] is not None:
                    note(i, MissionEvent(t_s, EventKind.ARMED if now else EventKind.DISARMED))
                armed[i] = now

    # Pipeline times are relative to the start (missions start at cfg.mission_start_s).
    while True:
        frame = source.read()
        if frame is None:
            break
        elapsed = frame.t_s - t0
        if (stop.is_set() or elapsed > max_seconds) and not aborted:
            for i, c in enumerate(pipeline.abort(elapsed, "stopped" if stop.is_set() else "time")):
                send(i, c)
            aborted = True
        local = Frame(frame.image, frame.seq, elapsed, frame.source)
        telemetry = [_relative(link.telemetry, t0) for link in links]
        result = pipeline.process(local, telemetry, now_s=time.monotonic() - t0)
        for i, d in enumerate(result.drones):
            send(i, d.command)
            for e in d.events:
                note(i, e)
        watch_links(elapsed)
        frames += 1
        times.append(elapsed)
        est.append(np.array([d.state.position_m for d in result.drones]))
        sps.append(
            np.array([nan3 if d.setpoint_m is None else d.setpoint_m for d in result.drones])
        )
        if isinstance(source, SimulatedCamera):
            truth.append(source.last_truth)
        phases.append([str(d.phase) for d in result.drones])
        compute.append([result.timing_s[s] for s in COMPUTE_STAGES])
        if progress is not None:
            progress(elapsed)
        if pipeline.done or (aborted and elapsed > max_seconds + 15.0):
            break
    n = cfg.n
    health = [link.health for link in links]
    telemetry = [link.telemetry for link in links]
    return RealtimeResult(
        seconds=time.monotonic() - t0,
        frames=frames,
        dropped=source.dropped,
        t_s=np.asarray(times),
        estimate_m=np.asarray(est).reshape(-1, n, 3),
        setpoint_m=np.asarray(sps).reshape(-1, n, 3),
        truth_m=np.asarray(truth).reshape(-1, n, 3) if sim else None,
        phase=np.asarray(phases, dtype=object).reshape(-1, n),
        compute_s=np.asarray(compute).reshape(-1, len(COMPUTE_STAGES)),
        events=tuple(events),
        link_lost=tuple(not h.connected for h in health),
        landed=tuple(t.armed is False for t in telemetry),
    )


def _relative(telemetry: Telemetry, t0: float) -> Telemetry:
    """Telemetry with its timestamps moved to the run's clock (seconds since ``t0``)."""
    changes: dict[str, Any] = {}
    for f in fields(telemetry):
        sample = getattr(telemetry, f.name)
        if sample is not None:
            changes[f.name] = replace(sample, t_s=sample.t_s - t0)
    return replace(telemetry, **changes)
