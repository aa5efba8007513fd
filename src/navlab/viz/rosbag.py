"""Record a flight as a ROS 2 bag: a rosbag2 directory, MCAP storage, CDR messages.

:class:`RosbagRecorder` is a :class:`~navlab.runtime.observe.FlightObserver` (it matches
the protocol by shape, without importing ``runtime``: ``viz`` sits below it), written
with the pure-Python `rosbags <https://gitlab.com/ternaris/rosbags>`_ library, so no
ROS installation is needed. The loop hands it each step and each RC frame, which costs
a queue append; a thread of its own builds the messages, serialises them (CDR) and
writes them. :meth:`RosbagRecorder.close` drains both queues and writes the index and
``metadata.yaml`` (rosbag2 format version 9: storage ``mcap``, serialisation ``cdr``,
each topic's ``type_description_hash``), so ``ros2 bag info`` and ``ros2 bag play``
read the directory with only the standard message packages installed.

Messages are the standard types of ROS 2 Kilted (the same definitions and RIHS01 hashes
as Jazzy). Frames: ``world`` (navlab's world frame, z up), ``camera`` (the camera's
optical frame: x right, y down, z along the optical axis) and ``drone<i>`` (the drone's
marker, x along its nose: its start heading turned by its heading telemetry).

================================  =================================  =========================
topic                             type                               rate
================================  =================================  =========================
``/drone<i>/pose``                geometry_msgs/msg/PoseStamped      every step, ``world``
``/drone<i>/odometry``            nav_msgs/msg/Odometry              every step (see below)
``/drone<i>/setpoint``            geometry_msgs/msg/PointStamped     every step with a setpoint
``/drone<i>/rc``                  std_msgs/msg/UInt16MultiArray      every RC frame sent, µs
``/camera/image_raw/compressed``  sensor_msgs/msg/CompressedImage    every frame, JPEG
``/camera/image_raw``             sensor_msgs/msg/Image              every frame, mono8 (opt-in)
``/camera/camera_info``           sensor_msgs/msg/CameraInfo         1 Hz
``/tf``                           tf2_msgs/msg/TFMessage             every step: world→camera,
                                                                     world→drone<i>
``/tf_static``                    tf2_msgs/msg/TFMessage             once: world→camera
``/events``                       rcl_interfaces/msg/Log             every mission event
================================  =================================  =========================

- Stamps: a step at ``t_s`` on the run's clock is stamped ``t0 + t_s`` (header stamp and
  bag time alike), ``t0`` the wall clock (Unix time) when the recorder was made.
- ``/drone<i>/odometry``: the pose as on ``/drone<i>/pose`` with the estimator's
  position covariance (m²); the twist's linear velocity in the ``drone<i>`` frame (as ROS
  asks: ``child_frame_id``'s axes), m/s, with its covariance turned alike (m²/s²).
  Orientation and angular velocity are not estimated: variance 1e6 on their diagonal.
- ``/drone<i>/rc``: the eight channels in wire order, µs; one layout dimension of size
  8 labelled ``roll,pitch,throttle,yaw,aux1,aux2,aux3,aux4``.
- ``/camera/camera_info``: K, D (zeros for an undistorted model), R identity,
  P = [K | 0], the distortion model's ROS name; images and info in frame ``camera``.
- ``/events``: level INFO, name ``navlab``, text ``drone <i>: <kind> (<detail>)`` (no
  parentheses when the event has no detail).
- ``/tf_static`` is offered as transient-local (latched); every other topic reliable,
  volatile, keep-last 10.

The bag's ``custom_data`` (``metadata.yaml``) holds ``navlab.version``,
``navlab.drones`` and the flight's configuration and missions as navlab JSON
(:mod:`navlab.viz.codec`).
"""

from __future__ import annotations

import collections
import json
import logging
import math
import queue
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, Protocol

import cv2
import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores import ros2_kilted as _ros

import navlab
from navlab.errors import InputError
from navlab.estimate import DroneState
from navlab.missions import MissionEvent, MissionSpec
from navlab.msp import RcCommand, Telemetry
from navlab.vision.camera import CameraModel
from navlab.vision.sources import Frame
from navlab.viz.codec import to_json
from navlab.viz.pose import HeadingTracker, quaternion_from_matrix, yaw_quaternion

__all__ = ["RC_LABEL", "STORE", "RosbagRecorder", "camera_info"]

# The messages (rosbags' dataclasses of the ROS 2 Kilted definitions).
Time = _ros.builtin_interfaces__msg__Time
Point = _ros.geometry_msgs__msg__Point
PointStamped = _ros.geometry_msgs__msg__PointStamped
Pose = _ros.geometry_msgs__msg__Pose
PoseStamped = _ros.geometry_msgs__msg__PoseStamped
PoseWithCovariance = _ros.geometry_msgs__msg__PoseWithCovariance
Quaternion = _ros.geometry_msgs__msg__Quaternion
Transform = _ros.geometry_msgs__msg__Transform
TransformStamped = _ros.geometry_msgs__msg__TransformStamped
Twist = _ros.geometry_msgs__msg__Twist
TwistWithCovariance = _ros.geometry_msgs__msg__TwistWithCovariance
Vector3 = _ros.geometry_msgs__msg__Vector3
Odometry = _ros.nav_msgs__msg__Odometry
Log = _ros.rcl_interfaces__msg__Log
CameraInfo = _ros.sensor_msgs__msg__CameraInfo
CompressedImage = _ros.sensor_msgs__msg__CompressedImage
Image = _ros.sensor_msgs__msg__Image
RegionOfInterest = _ros.sensor_msgs__msg__RegionOfInterest
Header = _ros.std_msgs__msg__Header
MultiArrayDimension = _ros.std_msgs__msg__MultiArrayDimension
MultiArrayLayout = _ros.std_msgs__msg__MultiArrayLayout
UInt16MultiArray = _ros.std_msgs__msg__UInt16MultiArray
TFMessage = _ros.tf2_msgs__msg__TFMessage

_log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

STORE = Stores.ROS2_KILTED
"""The ROS 2 distribution whose message definitions the bag declares."""

RC_LABEL = "roll,pitch,throttle,yaw,aux1,aux2,aux3,aux4"
"""The label of ``/drone<i>/rc``'s one layout dimension: the channels in wire order."""

UNKNOWN_VARIANCE = 1e6
"""Variance given to what is not estimated (orientation, angular velocity)."""

_POSE = "geometry_msgs/msg/PoseStamped"
_ODOM = "nav_msgs/msg/Odometry"
_POINT = "geometry_msgs/msg/PointStamped"
_RC = "std_msgs/msg/UInt16MultiArray"
_JPEG = "sensor_msgs/msg/CompressedImage"
_RAW = "sensor_msgs/msg/Image"
_INFO = "sensor_msgs/msg/CameraInfo"
_TF = "tf2_msgs/msg/TFMessage"
_LOG = "rcl_interfaces/msg/Log"


def _qos(durability: QosDurability) -> Qos:
    zero = QosTime(0, 0)  # unspecified: the middleware's default (infinite)
    return Qos(QosHistory.KEEP_LAST, 10 if durability == QosDurability.VOLATILE else 1,
               QosReliability.RELIABLE, durability, zero, zero, QosLiveliness.AUTOMATIC, zero,
               False)  # fmt: skip


_VOLATILE = _qos(QosDurability.VOLATILE)
_LATCHED = _qos(QosDurability.TRANSIENT_LOCAL)


# -- what the recorder reads of the loop's values (runtime's types match these) ---------
class _DroneFrame(Protocol):
    @property
    def state(self) -> DroneState: ...
    @property
    def setpoint_m(self) -> FloatArray | None: ...
    @property
    def events(self) -> Sequence[MissionEvent]: ...


class _Result(Protocol):
    @property
    def drones(self) -> Sequence[_DroneFrame]: ...


class _Step(Protocol):
    @property
    def frame(self) -> Frame | None: ...
    @property
    def t_s(self) -> float: ...
    @property
    def telemetry(self) -> Sequence[Telemetry | None]: ...
    @property
    def result(self) -> _Result: ...


class _Config(Protocol):
    @property
    def camera(self) -> CameraModel: ...
    @property
    def headings_rad(self) -> Sequence[float]: ...
    @property
    def n(self) -> int: ...


# -- message helpers ---------------------------------------------------------------------
def _time(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def _header(t_ns: int, frame_id: str) -> Header:
    return Header(stamp=_time(t_ns), frame_id=frame_id)


def _vector(v: FloatArray) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _yaw_quaternion(yaw_rad: float) -> Quaternion:
    x, y, z, w = yaw_quaternion(yaw_rad)
    return Quaternion(x=x, y=y, z=z, w=w)


def _covariances(state: DroneState, yaw_rad: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Odometry's pose covariance, body-frame velocity and twist covariance (6×6, ROS order)."""
    cov = np.asarray(state.covariance, dtype=np.float64)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    world_R_body = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pose = np.zeros((6, 6))
    pose[:3, :3] = cov[0:3, 0:3]
    pose[3:, 3:] = UNKNOWN_VARIANCE * np.eye(3)
    twist = np.zeros((6, 6))
    twist[:3, :3] = world_R_body.T @ cov[3:6, 3:6] @ world_R_body
    twist[3:, 3:] = UNKNOWN_VARIANCE * np.eye(3)
    velocity = world_R_body.T @ np.asarray(state.velocity_m_s, dtype=np.float64)
    return pose, velocity, twist


def camera_info(camera: CameraModel, t_ns: int) -> CameraInfo:
    """The camera's ``sensor_msgs/msg/CameraInfo`` (frame ``camera``).

    Parameters
    ----------
    camera : CameraModel
    t_ns : int
        The stamp, ns since the Unix epoch.

    Returns
    -------
    CameraInfo
        Size, K (3×3, px, row-major), D (the model's coefficients; zeros when the camera
        has none), R identity, P = [K | 0] (3×4) and the distortion model's ROS name.
    """
    k = camera.camera_matrix
    d = np.asarray(camera.coefficients or (0.0,) * camera.distortion.n_coefficients,
                   dtype=np.float64)  # fmt: skip
    p = np.zeros((3, 4))
    p[:, :3] = k
    return CameraInfo(
        header=_header(t_ns, "camera"), height=camera.height, width=camera.width,
        distortion_model=camera.distortion.value, d=d, k=k.ravel().copy(),
        r=np.eye(3).ravel(), p=p.ravel(), binning_x=0, binning_y=0,
        roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )  # fmt: skip


def _camera_transform(camera: CameraModel, t_ns: int) -> TransformStamped:
    x, y, z, w = quaternion_from_matrix(camera.world_T_camera[:3, :3])
    return TransformStamped(
        header=_header(t_ns, "world"), child_frame_id="camera",
        transform=Transform(translation=_vector(camera.position_m),
                            rotation=Quaternion(x=x, y=y, z=z, w=w)),
    )  # fmt: skip


class RosbagRecorder:
    """A flight to a new rosbag2 directory (see the module's notes for the topics).

    Parameters
    ----------
    path : Path or str
        The bag directory to create (it must not exist; its parents are made). The
        MCAP file inside is ``<name>/<name>.mcap``.
    frames : bool
        Record every frame losslessly on ``/camera/image_raw`` too (640×480: 307 kB per
        frame before compression).
    jpeg_quality : int
        Quality of ``/camera/image_raw/compressed``, 1..100.
    compress : bool
        zstd-compress the MCAP chunks (read by any MCAP reader, ``ros2 bag`` included;
        ``metadata.yaml`` then names no compression: it is the storage's own).
    queue_steps : int
        Steps waiting for the writing thread at most; beyond it steps are dropped
        (counted in :attr:`dropped_steps`) unless ``block``.
    block : bool
        Wait for room in the queue instead of dropping (lockstep runs: the bag then has
        every step, and the loop waits for the recorder).

    Raises
    ------
    InputError
        ``path`` exists (rosbags never overwrites a bag), or it cannot be created.
    ValueError
        ``jpeg_quality`` or ``queue_steps`` out of range.

    Notes
    -----
    :meth:`step` runs on the loop's thread and :meth:`rc_sent` on the link's thread (any
    thread): both only queue their values. Everything else happens on the recorder's
    thread, started by :meth:`begin`, and in :meth:`close`.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        frames: bool = False,
        jpeg_quality: int = 80,
        compress: bool = True,
        queue_steps: int = 256,
        block: bool = False,
    ) -> None:
        if not 1 <= jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality must be within 1..100, got {jpeg_quality}")
        if queue_steps < 1:
            raise ValueError(f"queue_steps must be >= 1, got {queue_steps}")
        self.path = Path(path)
        self.record_path = self.path
        """Where the bag is written (as a publisher's recording is named)."""
        self.frames = frames
        self.jpeg_quality = jpeg_quality
        self.block = block
        if self.path.exists():
            raise InputError(
                f"--record {self.path}: exists (a ROS 2 bag is a new directory and rosbags "
                "does not overwrite one; remove it or pick another name)"
            )
        self._typestore = get_typestore(STORE)
        try:
            self._writer: Writer | None = Writer(self.path, version=9,
                                                 storage_plugin=StoragePlugin.MCAP)  # fmt: skip
            if compress:
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except (OSError, WriterError) as err:
            raise InputError(f"--record {self.path}: cannot write a bag there ({err})") from None
        self._t0_ns = time.time_ns()
        self._connections: dict[str, Connection] = {}
        self._queue: queue.Queue[_Step | None] = queue.Queue(queue_steps)
        self._rc: collections.deque[tuple[int, float, RcCommand]] = collections.deque()
        self._thread: threading.Thread | None = None
        self._config: _Config | None = None
        self._closed = False
        self._last_info = -math.inf
        self._headings = HeadingTracker(())
        self.dropped_steps = 0
        """Steps dropped because the writing thread was behind."""
        self.recorded_steps = 0
        """Steps written."""
        self.failed_steps = 0
        """Steps whose writing raised (the first is logged)."""
        self.failed_rc = 0
        """RC frames whose writing raised (the first is logged)."""

    # -- the observer (loop's and link's threads) ----------------------------------------
    @property
    def t0_ns(self) -> int:
        """The stamp of ``t_s`` = 0 on the run's clock, ns since the Unix epoch."""
        return self._t0_ns

    def begin(self, config: _Config, missions: Sequence[MissionSpec]) -> None:
        """Declare the topics, write ``/tf_static``; start the writing thread."""
        if self._writer is None or self._thread is not None:
            return
        self._config = config
        self._headings = HeadingTracker(config.headings_rad)
        w = self._writer
        w.set_custom_data("navlab.version", navlab.__version__)
        w.set_custom_data("navlab.drones", str(config.n))
        w.set_custom_data("navlab.flight_config", _dumps(to_json(config)))
        w.set_custom_data("navlab.missions", _dumps(to_json(tuple(missions))))
        for i in range(config.n):
            for topic, msgtype in (
                (f"/drone{i}/pose", _POSE),
                (f"/drone{i}/odometry", _ODOM),
                (f"/drone{i}/setpoint", _POINT),
                (f"/drone{i}/rc", _RC),
            ):
                self._connection(topic, msgtype)  # fmt: skip
        self._connection("/camera/image_raw/compressed", _JPEG)
        if self.frames:
            self._connection("/camera/image_raw", _RAW)
        self._connection("/camera/camera_info", _INFO)
        self._connection("/tf", _TF)
        self._connection("/events", _LOG)
        static = TFMessage(transforms=[_camera_transform(config.camera, self._t0_ns)])
        self._write("/tf_static", _TF, static, self._t0_ns)
        self._thread = threading.Thread(target=self._run, name="rosbag recorder", daemon=True)
        self._thread.start()

    def step(self, step: _Step) -> None:
        """Queue a step (drops it, counted, when the thread is behind and not ``block``)."""
        if self._closed:
            return
        try:
            self._queue.put(step, block=self.block, timeout=5.0)
        except queue.Full:
            self.dropped_steps += 1

    def rc_sent(self, drone: int, t_s: float, rc: RcCommand) -> None:
        """Queue an RC frame sent to ``drone`` at ``t_s`` (run's clock, s); any thread."""
        if not self._closed:
            self._rc.append((drone, t_s, rc))

    def close(self) -> None:
        """Write what is queued, then the bag's index and ``metadata.yaml`` (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        self._flush_rc()
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> RosbagRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- the writing thread -----------------------------------------------------------
    def _ns(self, t_s: float) -> int:
        return self._t0_ns + round(t_s * 1e9)

    def _connection(self, topic: str, msgtype: str) -> Connection:
        conn = self._connections.get(topic)
        if conn is None:
            assert self._writer is not None
            qos = _LATCHED if topic == "/tf_static" else _VOLATILE
            conn = self._writer.add_connection(topic, msgtype, typestore=self._typestore,
                                               offered_qos_profiles=[qos])  # fmt: skip
            self._connections[topic] = conn
        return conn

    def _write(self, topic: str, msgtype: str, msg: object, t_ns: int) -> None:
        assert self._writer is not None
        data = self._typestore.serialize_cdr(msg, msgtype)
        self._writer.write(self._connection(topic, msgtype), t_ns, data)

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
                self._record(item)
                self.recorded_steps += 1
            except Exception:  # one bad message must not stop the recording of the rest
                self.failed_steps += 1
                if self.failed_steps == 1:
                    _log.exception("recording the step at t=%.3f s failed (further failures "
                                   "counted)", item.t_s)  # fmt: skip

    def _flush_rc(self) -> None:
        if self._writer is None:
            return
        dim = [MultiArrayDimension(label=RC_LABEL, size=8, stride=8)]
        while self._rc:
            i, t_s, rc = self._rc.popleft()
            msg = UInt16MultiArray(layout=MultiArrayLayout(dim=dim, data_offset=0),
                                   data=np.array(rc.channels, dtype=np.uint16))  # fmt: skip
            try:
                self._write(f"/drone{i}/rc", _RC, msg, self._ns(t_s))
            except Exception:  # the thread must go on (close() waits for it)
                self.failed_rc += 1
                if self.failed_rc == 1:
                    _log.exception("recording an RC frame failed (further failures counted)")

    def _record(self, step: _Step) -> None:
        assert self._config is not None
        cam = self._config.camera
        t_ns = self._ns(step.t_s)
        if step.frame is not None:
            self._record_frame(step.frame, t_ns)
        if step.t_s >= self._last_info + 1.0 - 1e-9:
            self._last_info = step.t_s
            self._write("/camera/camera_info", _INFO, camera_info(cam, t_ns), t_ns)
        yaws = self._headings.yaws(step.telemetry)
        transforms = [_camera_transform(cam, t_ns)]
        for i, d in enumerate(step.result.drones):
            p = np.asarray(d.state.position_m, dtype=np.float64)
            header = _header(t_ns, "world")
            pose = Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                        orientation=_yaw_quaternion(yaws[i]))  # fmt: skip
            self._write(f"/drone{i}/pose", _POSE, PoseStamped(header=header, pose=pose), t_ns)
            pose_cov, v_body, twist_cov = _covariances(d.state, yaws[i])
            odom = Odometry(
                header=header, child_frame_id=f"drone{i}",
                pose=PoseWithCovariance(pose=pose, covariance=pose_cov.ravel()),
                twist=TwistWithCovariance(
                    twist=Twist(linear=_vector(v_body), angular=Vector3(x=0.0, y=0.0, z=0.0)),
                    covariance=twist_cov.ravel(),
                ),
            )  # fmt: skip
            self._write(f"/drone{i}/odometry", _ODOM, odom, t_ns)
            if d.setpoint_m is not None:
                s = np.asarray(d.setpoint_m, dtype=np.float64)
                point = Point(x=float(s[0]), y=float(s[1]), z=float(s[2]))
                self._write(f"/drone{i}/setpoint", _POINT,
                            PointStamped(header=header, point=point), t_ns)  # fmt: skip
            transforms.append(TransformStamped(
                header=header, child_frame_id=f"drone{i}",
                transform=Transform(translation=_vector(p), rotation=pose.orientation),
            ))  # fmt: skip
            for e in d.events:
                text = f"drone {i}: {e.kind}" + (f" ({e.detail})" if e.detail else "")
                log = Log(stamp=_time(self._ns(e.t_s)), level=Log.INFO, name="navlab",
                          msg=text, file="", function="", line=0)  # fmt: skip
                self._write("/events", _LOG, log, t_ns)
        self._write("/tf", _TF, TFMessage(transforms=transforms), t_ns)

    def _record_frame(self, frame: Frame, t_ns: int) -> None:
        img = np.ascontiguousarray(frame.image)
        ok, jpeg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if ok:
            msg = CompressedImage(header=_header(t_ns, "camera"), format="jpeg",
                                  data=np.asarray(jpeg, dtype=np.uint8).ravel())  # fmt: skip
            self._write("/camera/image_raw/compressed", _JPEG, msg, t_ns)
        if self.frames:
            raw = Image(header=_header(t_ns, "camera"), height=img.shape[0],
                        width=img.shape[1], encoding="mono8", is_bigendian=0,
                        step=img.shape[1], data=img.reshape(-1))  # fmt: skip
            self._write("/camera/image_raw", _RAW, raw, t_ns)


def _dumps(data: Any) -> str:
    return json.dumps(data, separators=(",", ":"), allow_nan=False)
