"""The ROS 2 bag recorder: a simulated hover recorded and read back with rosbags."""

from __future__ import annotations

import math
import re
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore

from navlab.apps.flight_demo import paper_arena
from navlab.errors import InputError
from navlab.missions import MissionSpec
from navlab.msp import RcCommand
from navlab.runtime.flight import FlightLog, flight_config, fly_lockstep
from navlab.runtime.observe import FlightObserver, Step
from navlab.runtime.pipeline import FlightConfig
from navlab.viz.pose import quaternion_from_matrix
from navlab.viz.rosbag import RC_LABEL, STORE, RosbagRecorder
from tests.recordings import small_arena

SECONDS = 3.0  # simulated s: 91 frames at 30 fps (raw frames kept small), ~135 RC frames
LINK_HZ = 45.0
TS = get_typestore(STORE)


@dataclass
class _Tee:
    """Hands the flight to several recorders and keeps what it saw."""

    observers: Sequence[FlightObserver]
    config: FlightConfig | None = None
    rc: list[tuple[int, float, RcCommand]] = field(default_factory=list)
    setpoints: int = 0
    events: int = 0
    first_image: np.ndarray | None = None

    def begin(self, config: FlightConfig, missions: Sequence[MissionSpec]) -> None:
        self.config = config
        for o in self.observers:
            o.begin(config, missions)

    def step(self, step: Step) -> None:
        if self.first_image is None and step.frame is not None:
            self.first_image = step.frame.image.copy()
        self.setpoints += sum(d.setpoint_m is not None for d in step.result.drones)
        self.events += sum(len(d.events) for d in step.result.drones)
        for o in self.observers:
            o.step(step)

    def rc_sent(self, drone: int, t_s: float, rc: RcCommand) -> None:
        self.rc.append((drone, t_s, rc))
        for o in self.observers:
            o.rc_sent(drone, t_s, rc)


@dataclass
class _Flight:
    log: FlightLog
    tee: _Tee
    bags: dict[bool, Path]  # frames → bag
    recorders: dict[bool, RosbagRecorder]


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> _Flight:
    """One seeded hover recorded twice at once: with and without raw frames."""
    root = tmp_path_factory.mktemp("rosbag")
    bags = {True: root / "frames", False: root / "plain"}
    recs = {k: RosbagRecorder(p, frames=k, block=True) for k, p in bags.items()}
    tee = _Tee([recs[True], recs[False]])
    mission = MissionSpec.hover((0.0, 0.0, 1.0), seconds=1.0)
    log = fly_lockstep(small_arena(), [mission], seed=1, observer=tee, max_seconds=SECONDS)
    for rec in recs.values():
        rec.close()
    return _Flight(log, tee, bags, recs)


def _read(bag: Path, topic: str) -> list[tuple[int, Any]]:
    """(bag time, message) of every message on ``topic``, in bag-time order."""
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        out = [(t, TS.deserialize_cdr(raw, c.msgtype)) for c, t, raw in reader.messages(conns)]
    return sorted(out, key=lambda m: m[0])


def _first(bag: Path, topic: str) -> Any:
    """The first message written on ``topic`` (without reading the rest of the bag)."""
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        c, _, raw = next(iter(reader.messages(conns)))
        return TS.deserialize_cdr(raw, c.msgtype)


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def test_topics_types_and_counts(flight: _Flight) -> None:
    """Each topic has its standard type and one message per frame, RC frame or second."""
    frames = len(flight.log.t_s)
    duration = float(flight.log.t_s[-1] - flight.log.t_s[0])
    expected = {
        "/drone0/pose": ("geometry_msgs/msg/PoseStamped", frames),
        "/drone0/odometry": ("nav_msgs/msg/Odometry", frames),
        "/drone0/setpoint": ("geometry_msgs/msg/PointStamped", flight.tee.setpoints),
        "/drone0/rc": ("std_msgs/msg/UInt16MultiArray", len(flight.tee.rc)),
        "/camera/image_raw/compressed": ("sensor_msgs/msg/CompressedImage", frames),
        "/camera/image_raw": ("sensor_msgs/msg/Image", frames),
        "/camera/camera_info": ("sensor_msgs/msg/CameraInfo", math.floor(duration) + 1),
        "/tf": ("tf2_msgs/msg/TFMessage", frames),
        "/tf_static": ("tf2_msgs/msg/TFMessage", 1),
        "/events": ("rcl_interfaces/msg/Log", flight.tee.events),
    }
    for with_frames, bag in flight.bags.items():
        rec = flight.recorders[with_frames]
        assert (rec.recorded_steps, rec.dropped_steps, rec.failed_steps) == (frames, 0, 0)
        with Reader(bag) as reader:
            got = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        want = dict(expected)
        if not with_frames:
            del want["/camera/image_raw"]
        assert got == want
    assert 0 < flight.tee.setpoints < frames
    assert flight.tee.events == len(flight.log.events) > 0
    assert abs(len(flight.tee.rc) - LINK_HZ * duration) <= 3


def test_poses_are_the_estimates_stamped_on_the_run_clock(flight: _Flight) -> None:
    """Pose k is the log's estimate k exactly; header stamp = bag time = t0 + t_s."""
    log = flight.log
    rec = flight.recorders[False]
    poses = _read(flight.bags[False], "/drone0/pose")
    got = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in poses])
    np.testing.assert_array_equal(got, log.estimate_m[:, 0])
    stamps = np.array([_ns(m.header.stamp) for _, m in poses])
    assert [t for t, _ in poses] == stamps.tolist()
    assert np.all(np.diff(stamps) > 0)
    np.testing.assert_array_equal(stamps, [rec.t0_ns + round(t * 1e9) for t in log.t_s])
    assert {m.header.frame_id for _, m in poses} == {"world"}
    q = poses[0][1].pose.orientation
    assert (q.x, q.y, q.z, q.w) == pytest.approx((0.0, 0.0, 0.0, 1.0))  # heading 0


def test_odometry_carries_the_covariances(flight: _Flight) -> None:
    """Position block from the filter, orientation unknown, twist in the drone's frame."""
    odom = _read(flight.bags[False], "/drone0/odometry")
    poses = _read(flight.bags[False], "/drone0/pose")
    for (_, o), (_, p) in zip(odom[::50], poses[::50], strict=True):
        assert (o.header.frame_id, o.child_frame_id) == ("world", "drone0")
        assert o.pose.pose.position == p.pose.position
        pc = o.pose.covariance.reshape(6, 6)
        tc = o.twist.covariance.reshape(6, 6)
        for c in (pc, tc):
            np.testing.assert_array_equal(c, c.T)
            assert np.all(np.diag(c)[:3] > 0.0)
            assert np.all(np.diag(c)[3:] == 1e6)
            assert np.all(c[:3, 3:] == 0.0)
    sigma = np.sqrt(np.diag(odom[-1][1].pose.covariance.reshape(6, 6))[:3])
    np.testing.assert_allclose(sigma, flight.log.sigma_m[-1, 0], rtol=1e-12)


def test_rc_frames_as_sent(flight: _Flight) -> None:
    """Every RC frame: its eight channels, one labelled dimension, stamped at its send time."""
    rc = _read(flight.bags[False], "/drone0/rc")
    t0 = flight.recorders[False].t0_ns
    sent = sorted(flight.tee.rc, key=lambda r: r[1])
    assert len(rc) == len(sent)
    for (t, m), (_, t_s, cmd) in zip(rc, sent, strict=True):
        assert t == t0 + round(t_s * 1e9)
        assert m.data.tolist() == list(cmd.channels)
        assert [(d.label, d.size, d.stride) for d in m.layout.dim] == [(RC_LABEL, 8, 8)]


def test_camera_topics(flight: _Flight) -> None:
    """JPEG and raw frames decode to the camera's image; calibration and transforms match."""
    assert flight.tee.config is not None
    assert flight.tee.first_image is not None
    cam = flight.tee.config.camera
    jpeg = _first(flight.bags[True], "/camera/image_raw/compressed")
    assert (jpeg.format, jpeg.header.frame_id) == ("jpeg", "camera")
    decoded = cv2.imdecode(jpeg.data, cv2.IMREAD_GRAYSCALE)
    assert decoded is not None
    assert decoded.shape == (cam.height, cam.width)
    assert np.mean(np.abs(decoded.astype(float) - flight.tee.first_image)) < 3.0
    raw = _first(flight.bags[True], "/camera/image_raw")
    assert (raw.encoding, raw.width, raw.height, raw.step) == ("mono8", 640, 480, 640)
    np.testing.assert_array_equal(raw.data.reshape(480, 640), flight.tee.first_image)
    info = _first(flight.bags[False], "/camera/camera_info")
    assert (info.width, info.height, info.distortion_model) == (640, 480, "plumb_bob")
    np.testing.assert_array_equal(info.k.reshape(3, 3), cam.camera_matrix)
    np.testing.assert_array_equal(info.d, cam.coefficients)
    np.testing.assert_array_equal(info.r, np.eye(3).ravel())
    np.testing.assert_array_equal(info.p.reshape(3, 4)[:, :3], cam.camera_matrix)
    for topic in ("/tf_static", "/tf"):
        tf = _first(flight.bags[False], topic).transforms
        assert (tf[0].header.frame_id, tf[0].child_frame_id) == ("world", "camera")
        t, q = tf[0].transform.translation, tf[0].transform.rotation
        np.testing.assert_allclose([t.x, t.y, t.z], cam.position_m)
        np.testing.assert_allclose(_matrix(q.x, q.y, q.z, q.w), cam.world_T_camera[:3, :3],
                                   atol=1e-12)  # fmt: skip
    last = _read(flight.bags[False], "/tf")[-1][1].transforms
    assert [x.child_frame_id for x in last] == ["camera", "drone0"]
    p = last[1].transform.translation
    np.testing.assert_array_equal([p.x, p.y, p.z], flight.log.estimate_m[-1, 0])


def test_events_are_logged(flight: _Flight) -> None:
    """Mission events as rcl_interfaces Log lines, INFO, name navlab, in order."""
    logs = _read(flight.bags[False], "/events")
    assert logs[0][1].msg.startswith("drone 0: ")
    for (_, m), (i, e) in zip(logs, flight.log.events, strict=True):
        assert (m.level, m.name) == (20, "navlab")
        assert m.msg.startswith(f"drone {i}: {e.kind}")


def test_metadata_is_rosbag2_v9_mcap_cdr(flight: _Flight) -> None:
    """metadata.yaml: version 9, mcap storage, cdr, a RIHS01 hash per topic (the store's)."""
    meta = yaml.safe_load((flight.bags[False] / "metadata.yaml").read_text(encoding="utf-8"))
    info = meta["rosbag2_bagfile_information"]
    assert (info["version"], info["storage_identifier"]) == (9, "mcap")
    assert info["relative_file_paths"] == ["plain.mcap"]
    assert info["custom_data"]["navlab.drones"] == "1"
    topics = info["topics_with_message_count"]
    assert len(topics) == 9
    for t in topics:
        md = t["topic_metadata"]
        assert md["serialization_format"] == "cdr"
        assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", md["type_description_hash"])
        assert md["type_description_hash"] == TS.hash_rihs01(md["type"])
        durability = "transient_local" if md["name"] == "/tf_static" else "volatile"
        assert [q["durability"] for q in md["offered_qos_profiles"]] == [durability]
    assert (flight.bags[False] / "plain.mcap").read_bytes()[:8] == b"\x89MCAP0\r\n"


def test_existing_or_unwritable_path_is_refused(tmp_path: Path) -> None:
    """A bag is never overwritten: an existing directory or file is an InputError."""
    (tmp_path / "old").mkdir()
    (tmp_path / "file").write_text("x", encoding="utf-8")
    for name in ("old", "file"):
        with pytest.raises(InputError, match=rf"--record .*{name}: exists"):
            RosbagRecorder(tmp_path / name)
    with pytest.raises(InputError, match=r"--record .*file.bag: cannot write"):
        RosbagRecorder(tmp_path / "file" / "bag")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "old"]


def test_rc_from_other_threads_and_a_flightless_close(tmp_path: Path) -> None:
    """RC frames from two threads all land; a bag closed without steps is still complete."""
    config = flight_config(paper_arena())
    rec: FlightObserver
    with RosbagRecorder(tmp_path / "bag") as rec:
        rec.begin(config, [])

        def send(drone: int) -> None:
            for k in range(200):
                rec.rc_sent(drone, k / LINK_HZ, RcCommand.disarmed())

        threads = [threading.Thread(target=send, args=(0,)) for _ in range(2)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    assert len(_read(tmp_path / "bag", "/drone0/rc")) == 400
    assert len(_read(tmp_path / "bag", "/drone0/pose")) == 0


def test_quaternion_from_matrix_round_trips() -> None:
    """Random rotations (and the w ≈ 0 branches) come back from their quaternion."""
    rng = np.random.default_rng(3)
    mats = [np.asarray(cv2.Rodrigues(rng.normal(size=3))[0], dtype=np.float64) for _ in range(50)]
    mats += [np.diag(d) for d in ([1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0])]
    for r in mats:
        q = quaternion_from_matrix(r)
        assert math.isclose(math.fsum(c * c for c in q), 1.0)
        assert q[3] >= 0.0
        np.testing.assert_allclose(_matrix(*q), r, atol=1e-12)


def _matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip
