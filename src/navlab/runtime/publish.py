"""Publish a flight as it happens: a Foxglove WebSocket server and an MCAP recording.

:class:`FlightPublisher` is a :class:`~navlab.runtime.observe.FlightObserver`: the loop
hands it each step and each RC frame, which costs a queue append; a thread of its own
turns them into Foxglove messages and logs them to its sinks. Two sinks, each with its
own channels (Foxglove's contexts), so the recording keeps every frame while the live
view gets images at ``image_hz``:

- the recording (:func:`foxglove.open_mcap`): every channel below, every step; raw
  frames too with ``raw_frames``; the flight's configuration and missions attached;
- the live server (:func:`foxglove.start_server`, 127.0.0.1 by default): the same
  channels but ``/camera/raw`` and ``/navlab/step``, images decimated.

=========================  ==========================  =====================================
topic                      schema                      rate
=========================  ==========================  =====================================
``/camera/image``          foxglove.CompressedImage    every frame (live: ``image_hz``), JPEG
``/camera/annotations``    foxglove.ImageAnnotations   with each image: detections, identities
``/camera/calibration``    foxglove.CameraCalibration  1 Hz
``/camera/raw``            foxglove.RawImage           every frame, mono8, lossless (opt-in)
``/scene``                 foxglove.SceneUpdate        ``scene_hz``; the still scene at 1 Hz
``/tf``                    foxglove.FrameTransforms    ``scene_hz``: world→camera, world→drone<i>
``/drone<i>/pose``         foxglove.PoseInFrame        every step
``/drone<i>/state``        JSON                        every step: estimate, setpoint, error
``/drone<i>/rc``           JSON                        every RC frame the link sends
``/drone<i>/telemetry``    JSON                        every step with new telemetry
``/drone<i>/link``         JSON                        every step (real time: link health)
``/latency``               JSON                        every step: compute per stage, ms
``/events``                foxglove.Log                every mission and runtime event
``/navlab/step``           JSON                        every step: inputs and outputs
=========================  ==========================  =====================================

``/navlab/step`` is what ``navlab replay`` runs again (see :mod:`navlab.viz.recording`).
"""

from __future__ import annotations

import collections
import json
import logging
import math
import queue
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import foxglove
import numpy as np
from foxglove.channels import (
    CameraCalibrationChannel,
    CompressedImageChannel,
    FrameTransformsChannel,
    ImageAnnotationsChannel,
    LogChannel,
    PoseInFrameChannel,
    RawImageChannel,
    SceneUpdateChannel,
)
from foxglove.messages import (
    CompressedImage,
    Log,
    LogLevel,
    Pose,
    PoseInFrame,
    Quaternion,
    RawImage,
    SceneUpdate,
    Vector3,
)

from navlab.errors import InputError
from navlab.missions import MissionSpec
from navlab.msp import RcCommand, Telemetry
from navlab.runtime.observe import Step
from navlab.runtime.pipeline import COMPUTE_STAGES, FlightConfig
from navlab.viz import scene
from navlab.viz.codec import to_json
from navlab.viz.pose import HeadingTracker, yaw_quaternion
from navlab.viz.recording import RECORDING_FORMAT

__all__ = ["FlightPublisher", "PublishOptions", "outputs_record", "step_record"]

_log = logging.getLogger(__name__)


def _json_schema(name: str, properties: dict[str, Any] | None = None) -> foxglove.Schema:
    """A named JSON schema (viewers show ``navlab.DroneState``, not a generated name)."""
    body: dict[str, Any] = {"type": "object", "title": name}
    if properties:
        body["properties"] = properties
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(body).encode())


_NUM = {"type": "number"}
_VEC = {"type": "array", "items": _NUM}
_SCHEMAS: dict[str, tuple[str, dict[str, Any] | None]] = {
    "state": ("navlab.DroneState", {
        "t_s": _NUM, "position_m": _VEC, "velocity_m_s": _VEC, "sigma_m": _VEC,
        "setpoint_m": _VEC, "error_m": _VEC, "truth_m": _VEC, "truth_error_m": _VEC,
        "observed_m": _VEC, "phase": {"type": "string"}, "track": {"type": "string"},
        "action": {"type": "string"},
    }),
    "rc": ("navlab.RcCommand", dict.fromkeys(
        ("t_s", "roll", "pitch", "throttle", "yaw", "aux1", "aux2", "aux3", "aux4"), _NUM)),
    "telemetry": ("navlab.Telemetry", {
        "t_s": _NUM, "armed": {"type": ["boolean", "null"]}, "altitude_m": _NUM,
        "battery_v": _NUM, "roll_deg": _NUM, "pitch_deg": _NUM, "heading_deg": _NUM,
    }),
    "link": ("navlab.LinkHealth", None),
    "latency": ("navlab.Latency", None),
    "step": ("navlab.Step", None),
}  # fmt: skip

_WRITE_OPTIONS = foxglove.mcap.MCAPWriteOptions(
    chunk_size=256 * 1024, compression=foxglove.mcap.MCAPCompression.Lz4
)
"""LZ4 chunks of 256 kB: with raw frames zstd cost 3 ms a frame on the publishing thread
for 30 % less file (camera noise hardly compresses); small chunks lose little when a run
is killed."""


@dataclass(frozen=True, slots=True)
class PublishOptions:
    """What a :class:`FlightPublisher` sends and how often.

    Attributes
    ----------
    image_hz : float
        Live view: camera images (and their annotations) per second, Hz.
    scene_hz : float
        3D scene and transforms per second (both sinks), Hz.
    jpeg_quality : int
        Quality of the compressed images, 1..100.
    raw_frames : bool
        Record every frame losslessly on ``/camera/raw`` (640×480: 307 kB per frame
        before the recording's zstd; what ``navlab replay`` re-detects on).
    trail_s : float
        Length of each drone's trail in the scene, s.
    queue_steps : int
        Steps waiting for the publishing thread at most; beyond it steps are dropped
        (counted) unless ``block``.
    block : bool
        Wait for room in the queue instead of dropping (lockstep runs: the recording
        then has every step, and the loop waits for the publisher).
    pace : bool
        Hold each step until its time has come on the wall clock (a lockstep run,
        faster than real time, shown live at its real speed).
    """

    image_hz: float = 10.0
    scene_hz: float = 30.0
    jpeg_quality: int = 80
    raw_frames: bool = False
    trail_s: float = 3.0
    queue_steps: int = 256
    block: bool = False
    pace: bool = False

    def __post_init__(self) -> None:
        for name in ("image_hz", "scene_hz", "trail_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be > 0, got {v}")
        if not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality must be within 1..100, got {self.jpeg_quality}")
        if self.queue_steps < 1:
            raise ValueError(f"queue_steps must be >= 1, got {self.queue_steps}")


class _Channels:
    """One sink's channels (created on first use: a drone's topics when it first appears)."""

    def __init__(self, context: foxglove.Context, *, recording: bool) -> None:
        self.context = context
        self.recording = recording
        self._json: dict[str, foxglove.Channel] = {}
        self._poses: dict[int, PoseInFrameChannel] = {}
        self.image = CompressedImageChannel("/camera/image", context=context)
        self.annotations = ImageAnnotationsChannel("/camera/annotations", context=context)
        self.calibration = CameraCalibrationChannel("/camera/calibration", context=context)
        self.raw = RawImageChannel("/camera/raw", context=context) if recording else None
        self.scene = SceneUpdateChannel("/scene", context=context)
        self.tf = FrameTransformsChannel("/tf", context=context)
        self.events = LogChannel("/events", context=context)
        self.latency = self.json("/latency", "latency")
        self.step = self.json("/navlab/step", "step") if recording else None

    def json(self, topic: str, kind: str) -> foxglove.Channel:
        ch = self._json.get(topic)
        if ch is None:
            name, props = _SCHEMAS[kind]
            ch = foxglove.Channel(topic, schema=_json_schema(name, props), message_encoding="json",
                                  context=self.context)  # fmt: skip
            self._json[topic] = ch
        return ch

    def pose(self, i: int) -> PoseInFrameChannel:
        ch = self._poses.get(i)
        if ch is None:
            ch = self._poses[i] = PoseInFrameChannel(f"/drone{i}/pose", context=self.context)
        return ch


def _vec(a: Any) -> list[float | None] | None:
    """An array as a JSON list (NaN and the infinities as null)."""
    if a is None:
        return None
    return [x if math.isfinite(x) else None for x in np.asarray(a, dtype=np.float64).tolist()]


def step_record(step: Step) -> dict[str, Any]:
    """The ``/navlab/step`` message of a step: what replay needs, as JSON-ready data."""
    r = step.result
    return {
        "seq": r.seq,
        "t_s": step.t_s,
        "now_s": step.now_s,
        "coast": step.frame is None,
        "telemetry": to_json(step.telemetry),
        "aborts": to_json(step.aborts),
        "latency_after_s": to_json(step.latency_after_s),
        "outputs": outputs_record(r),
        "truth_m": None if step.truth_m is None else to_json(np.asarray(step.truth_m)),
    }


def outputs_record(r: Any) -> dict[str, Any]:
    """What replay compares, per stage, of a :class:`~navlab.runtime.pipeline.FrameResult`."""
    return {
        "detect": to_json(r.markers),
        "estimate": to_json(
            [(d.observed_m, d.state, d.control_state, str(d.track)) for d in r.drones]
            + [r.platform, r.platform_observed_m, r.observations_m, r.ambiguous]
        ),
        "control": to_json([(d.setpoint_m, str(d.phase), d.command, d.events) for d in r.drones]),
    }


class FlightPublisher:
    """A flight to a recording and/or a live Foxglove view (see the module's notes).

    Parameters
    ----------
    options : PublishOptions
    record : Path, optional
        Write the MCAP recording here (overwritten).
    live : (host, port), optional
        Serve the live view here (port 0: one the system picks, see :attr:`port`).
    setup : SceneSetup, optional
        The still scene (default: the camera of the flight's configuration only).
    metadata : mapping of str to str
        Written to the recording's ``navlab`` metadata record (the version, the
        command, the seed, ...), beside ``format``.
    attachments : mapping of str to (media type, bytes)
        Files attached to the recording (the arena file, the calibration).

    Raises
    ------
    InputError
        The live port is in use, or the recording cannot be created.
    """

    def __init__(
        self,
        options: PublishOptions | None = None,
        *,
        record: Path | None = None,
        live: tuple[str, int] | None = None,
        setup: scene.SceneSetup | None = None,
        metadata: Mapping[str, str] | None = None,
        attachments: Mapping[str, tuple[str, bytes]] | None = None,
    ) -> None:
        self.options = options or PublishOptions()
        self.record_path = record
        self.live_host: str | None = None
        """The live server's host (None without ``live``)."""
        self._setup = setup
        self._t0_ns = time.time_ns()
        self._rec: _Channels | None = None
        self._live: _Channels | None = None
        self._writer: foxglove.MCAPWriter | None = None
        self._server: Any = None  # foxglove.WebSocketServer
        self._queue: queue.Queue[Step | None] = queue.Queue(self.options.queue_steps)
        self._rc: collections.deque[tuple[int, float, RcCommand]] = collections.deque()
        self._thread: threading.Thread | None = None
        self._config: FlightConfig | None = None
        self.dropped_steps = 0
        """Steps dropped because the publishing thread was behind."""
        self.published_steps = 0
        self.failed_steps = 0
        """Steps whose publishing raised (the first is logged)."""
        self._metadata = dict(metadata or {})
        self._attachments = dict(attachments or {})
        if record is not None:
            ctx = foxglove.Context()
            try:
                record.parent.mkdir(parents=True, exist_ok=True)
                self._writer = foxglove.open_mcap(
                    str(record),
                    allow_overwrite=True,
                    context=ctx,
                    writer_options=_WRITE_OPTIONS,
                )
            except (OSError, RuntimeError) as err:
                raise InputError(f"--record {record}: cannot write it ({err})") from None
            self._rec = _Channels(ctx, recording=True)
        if live is not None:
            ctx = foxglove.Context()
            host, port = live
            self.live_host = host
            try:
                self._server = foxglove.start_server(name="navlab", host=host, port=port,
                                                     context=ctx)  # fmt: skip
            except RuntimeError as err:
                self._close_writer()
                raise InputError(f"--live {host}:{port}: cannot serve there ({err})") from None
            self._live = _Channels(ctx, recording=False)
        self._last_image = -math.inf
        self._last_scene = -math.inf
        self._last_static = -math.inf
        self._trails: list[collections.deque[tuple[float, np.ndarray]]] = []
        self._headings = HeadingTracker(())
        self._tel_t: list[float] = []
        self._wall0: float | None = None

    # -- the observer (loop's and link's threads) ----------------------------------------
    @property
    def port(self) -> int | None:
        """The live server's port (None without ``live``)."""
        return None if self._server is None else int(self._server.port)

    def begin(self, config: FlightConfig, missions: Sequence[MissionSpec]) -> None:
        """Attach the configuration and missions; start the publishing thread."""
        self._config = config
        n = config.n
        self._trails = [collections.deque() for _ in range(n)]
        self._headings = HeadingTracker(config.headings_rad)
        self._tel_t = [-math.inf] * n
        if self._setup is None:
            self._setup = scene.SceneSetup(config.camera)
        if self._writer is not None:
            meta = {"format": RECORDING_FORMAT, "drones": str(n), **self._metadata}
            self._writer.write_metadata("navlab", meta)
            now = time.time_ns()
            files = {
                "flight_config.json": ("application/json", _dumps(to_json(config))),
                "missions.json": ("application/json", _dumps(to_json(tuple(missions)))),
                **self._attachments,
            }
            for name, (media, data) in files.items():
                self._writer.attach(log_time=now, create_time=now, name=name, media_type=media,
                                    data=data)  # fmt: skip
        self._thread = threading.Thread(target=self._run, name="foxglove publisher", daemon=True)
        self._thread.start()

    def step(self, step: Step) -> None:
        """Queue a step (drops it, counted, when the thread is behind and not ``block``)."""
        if self.options.pace:
            if self._wall0 is None:
                self._wall0 = time.monotonic() - step.t_s
            ahead = step.t_s - (time.monotonic() - self._wall0)
            if ahead > 0.0:
                time.sleep(ahead)
        try:
            self._queue.put(step, block=self.options.block, timeout=5.0)
        except queue.Full:
            self.dropped_steps += 1

    def rc_sent(self, drone: int, t_s: float, rc: RcCommand) -> None:
        """Queue an RC frame (any thread)."""
        self._rc.append((drone, t_s, rc))

    def close(self) -> None:
        """Publish what is queued, then close the recording and stop the server."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join(30.0)
            self._thread = None
        self._flush_rc()
        self._close_writer()
        if self._server is not None:
            self._server.stop()
            self._server = None

    def __enter__(self) -> FlightPublisher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _close_writer(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    # -- the publishing thread --------------------------------------------------------
    def _ns(self, t_s: float) -> int:
        return self._t0_ns + round(t_s * 1e9)

    def _run(self) -> None:
        while True:
            try:
                item = self._queue.get(timeout=0.05)
            except queue.Empty:
                self._flush_rc()
                continue
            self._flush_rc()
            if item is None:
                return
            try:
                self._publish(item)
                self.published_steps += 1
            except Exception:  # a bad message must not stop the recording of the rest
                self.failed_steps += 1
                if self.failed_steps == 1:
                    _log.exception("publishing step %d failed (further failures counted)",
                                   item.result.seq)  # fmt: skip

    def _sinks(self) -> list[_Channels]:
        return [c for c in (self._rec, self._live) if c is not None]

    def _flush_rc(self) -> None:
        while self._rc:
            i, t_s, rc = self._rc.popleft()
            msg = {"t_s": t_s, "roll": rc.roll, "pitch": rc.pitch, "throttle": rc.throttle,
                   "yaw": rc.yaw, "aux1": rc.aux1, "aux2": rc.aux2, "aux3": rc.aux3,
                   "aux4": rc.aux4}  # fmt: skip
            for sink in self._sinks():
                sink.json(f"/drone{i}/rc", "rc").log(msg, log_time=self._ns(t_s))

    def _views(self, step: Step, yaws: list[float], *, trails: bool = False) -> list[Any]:
        return [
            scene.DroneView(
                position_m=d.state.position_m,
                yaw_rad=yaws[i],
                setpoint_m=d.setpoint_m,
                label=f"{d.phase} · {d.track}",
                trail_m=[p for _, p in self._trails[i]] if trails else (),
                observed_m=d.observed_m,
            )
            for i, d in enumerate(step.result.drones)
        ]

    def _publish(self, step: Step) -> None:
        assert self._config is not None
        assert self._setup is not None
        cam = self._config.camera
        opts = self.options
        r = step.result
        t_ns = self._ns(step.t_s)
        ts = scene.stamp(t_ns)
        rec, live = self._rec, self._live
        yaws = self._headings.yaws(step.telemetry)
        if rec is not None and rec.step is not None:
            rec.step.log(_dumps(step_record(step)), log_time=t_ns)
        image_live = step.t_s >= self._last_image + 1.0 / opts.image_hz - 1e-9
        if step.frame is not None and (rec is not None or (live is not None and image_live)):
            ok, jpeg = cv2.imencode(".jpg", step.frame.image,
                                    [cv2.IMWRITE_JPEG_QUALITY, opts.jpeg_quality])  # fmt: skip
            if ok:
                msg = CompressedImage(timestamp=ts, frame_id="camera", data=jpeg.tobytes(),
                                      format="jpeg")  # fmt: skip
                ann = scene.image_annotations(cam, r.markers, self._views(step, yaws), t_ns)
                for sink in self._sinks():
                    if sink is rec or image_live:
                        sink.image.log(msg, log_time=t_ns)
                        sink.annotations.log(ann, log_time=t_ns)
            if image_live:
                self._last_image = step.t_s
            if rec is not None and rec.raw is not None and opts.raw_frames:
                img = np.ascontiguousarray(step.frame.image)
                rec.raw.log(
                    RawImage(timestamp=ts, frame_id="camera", width=img.shape[1],
                             height=img.shape[0], encoding="mono8", step=img.shape[1],
                             data=img.tobytes()),
                    log_time=t_ns,
                )  # fmt: skip
        if step.t_s >= self._last_static + 1.0 - 1e-9:
            self._last_static = step.t_s
            calib = scene.camera_calibration(cam, t_ns)
            still = SceneUpdate(entities=scene.static_entities(self._setup, t_ns))
            for sink in self._sinks():
                sink.calibration.log(calib, log_time=t_ns)
                sink.scene.log(still, log_time=t_ns)
        for i, d in enumerate(r.drones):
            trail = self._trails[i]
            trail.append((step.t_s, d.state.position_m))
            while trail and trail[0][0] < step.t_s - opts.trail_s:
                trail.popleft()
        if step.t_s >= self._last_scene + 1.0 / opts.scene_hz - 1e-9:
            self._last_scene = step.t_s
            views = self._views(step, yaws, trails=True)
            platform = None if r.platform is None else r.platform.position_m
            update = SceneUpdate(entities=scene.drone_entities(views, platform, t_ns))
            tf = scene.transforms(cam, views, t_ns)
            for sink in self._sinks():
                sink.scene.log(update, log_time=t_ns)
                sink.tf.log(tf, log_time=t_ns)
        self._publish_drones(step, yaws, t_ns)

    def _publish_drones(self, step: Step, yaws: list[float], t_ns: int) -> None:
        r = step.result
        ts = scene.stamp(t_ns)
        sinks = self._sinks()
        latency = {f"{s}_ms": 1e3 * r.timing_s[s] for s in COMPUTE_STAGES}
        latency["compute_ms"] = sum(latency.values())
        latency["t_s"] = step.t_s
        for sink in sinks:
            sink.latency.log(latency, log_time=t_ns)
        truth = None if step.truth_m is None else np.asarray(step.truth_m)
        for i, d in enumerate(r.drones):
            p = d.state.position_m
            qx, qy, qz, qw = yaw_quaternion(yaws[i])
            pose = PoseInFrame(
                timestamp=ts, frame_id="world",
                pose=Pose(position=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                          orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
            )  # fmt: skip
            state: dict[str, Any] = {
                "t_s": step.t_s,
                "position_m": _vec(p),
                "velocity_m_s": _vec(d.state.velocity_m_s),
                "sigma_m": _vec(d.state.position_sigma_m),
                "setpoint_m": _vec(d.setpoint_m),
                "error_m": None if d.setpoint_m is None else _vec(p - d.setpoint_m),
                "observed_m": _vec(d.observed_m),
                "phase": str(d.phase),
                "track": str(d.track),
                "action": str(d.command.action),
            }
            if truth is not None and i < len(truth):
                state["truth_m"] = _vec(truth[i])
                state["truth_error_m"] = _vec(p - truth[i])
            for sink in sinks:
                sink.pose(i).log(pose, log_time=t_ns)
                sink.json(f"/drone{i}/state", "state").log(state, log_time=t_ns)
            for e in d.events:
                log = Log(timestamp=scene.stamp(self._ns(e.t_s)), level=LogLevel.Info,
                          message=f"drone {i}: {e.kind}" + (f" ({e.detail})" if e.detail else ""),
                          name="navlab")  # fmt: skip
                for sink in sinks:
                    sink.events.log(log, log_time=t_ns)
            tel = step.telemetry[i] if i < len(step.telemetry) else None
            if tel is not None:
                self._publish_telemetry(i, tel, t_ns)
            if i < len(step.link_health):
                h = step.link_health[i]
                health = {"t_s": step.t_s, "connected": h.connected, "rtt_ms": None
                          if h.rtt_s is None else 1e3 * h.rtt_s, "frames_sent": h.frames_sent,
                          "frames_received": h.frames_received, "bad_frames": h.bad_frames,
                          "reconnects": h.reconnects, "silence_s": h.silence_s,
                          "dropped_commands": h.dropped_commands}  # fmt: skip
                for sink in sinks:
                    sink.json(f"/drone{i}/link", "link").log(health, log_time=t_ns)

    def _publish_telemetry(self, i: int, tel: Telemetry, t_ns: int) -> None:
        newest = max((s.t_s for s in (tel.attitude, tel.altitude, tel.analog, tel.status)
                      if s is not None), default=-math.inf)  # fmt: skip
        if newest <= self._tel_t[i]:
            return
        self._tel_t[i] = newest
        msg: dict[str, Any] = {"t_s": newest, "armed": tel.armed, "altitude_m": tel.altitude_m,
                               "battery_v": tel.battery_v}  # fmt: skip
        if tel.attitude is not None:
            a = tel.attitude.value
            msg.update(roll_deg=math.degrees(a.roll_rad), pitch_deg=math.degrees(a.pitch_rad),
                       heading_deg=math.degrees(a.heading_rad))  # fmt: skip
        for sink in self._sinks():
            sink.json(f"/drone{i}/telemetry", "telemetry").log(msg, log_time=t_ns)


def _dumps(data: Any) -> bytes:
    return json.dumps(data, separators=(",", ":"), allow_nan=False).encode()
