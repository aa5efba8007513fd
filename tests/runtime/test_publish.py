"""The flight publisher: what a recording holds, and the live server's guard rails."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from navlab.errors import InputError
from navlab.runtime.flight import FlightLog
from navlab.runtime.publish import FlightPublisher, PublishOptions
from tests.recordings import record_hover


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, FlightLog]:
    path = tmp_path_factory.mktemp("rec") / "hover.mcap"
    log, pub = record_hover(path, frames=True, max_seconds=3.5)  # raw frames: keep the file small
    assert pub.dropped_steps == 0
    assert pub.failed_steps == 0
    return path, log


def _summary(path: Path) -> tuple[dict[str, tuple[str, str]], dict[str, int]]:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert summary.statistics is not None
    topics = {
        c.topic: (summary.schemas[c.schema_id].name, c.message_encoding)
        for c in summary.channels.values()
    }
    counts = {
        summary.channels[cid].topic: n
        for cid, n in summary.statistics.channel_message_counts.items()
    }
    return topics, counts


def test_the_recording_has_every_channel_with_its_standard_schema(
    recorded: tuple[Path, FlightLog],
) -> None:
    topics, _ = _summary(recorded[0])
    expected = {
        "/camera/image": ("foxglove.CompressedImage", "protobuf"),
        "/camera/annotations": ("foxglove.ImageAnnotations", "protobuf"),
        "/camera/calibration": ("foxglove.CameraCalibration", "protobuf"),
        "/camera/raw": ("foxglove.RawImage", "protobuf"),
        "/scene": ("foxglove.SceneUpdate", "protobuf"),
        "/tf": ("foxglove.FrameTransforms", "protobuf"),
        "/drone0/pose": ("foxglove.PoseInFrame", "protobuf"),
        "/events": ("foxglove.Log", "protobuf"),
    }
    for topic, schema in expected.items():
        assert topics[topic] == schema, topic
    for topic in ("/drone0/state", "/drone0/rc", "/drone0/telemetry", "/latency", "/navlab/step"):
        assert topics[topic][1] == "json", topic


def test_one_image_state_pose_and_step_per_frame_and_rc_at_the_link_rate(
    recorded: tuple[Path, FlightLog],
) -> None:
    path, log = recorded
    _, counts = _summary(path)
    frames = len(log.t_s)
    for topic in ("/camera/image", "/camera/raw", "/drone0/state", "/drone0/pose",
                  "/navlab/step", "/latency"):  # fmt: skip
        assert counts[topic] == frames, topic
    # the link streams RC at 45 Hz from the start to the end of the simulation
    assert counts["/drone0/rc"] == pytest.approx(45.0 * log.seconds, abs=3)
    assert counts["/events"] == len(log.events)


def test_the_recorded_states_are_the_flight_log_s(recorded: tuple[Path, FlightLog]) -> None:
    path, log = recorded
    with path.open("rb") as f:
        states = [
            json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/drone0/state"])
        ]
    est = np.array([s["position_m"] for s in states])
    np.testing.assert_array_equal(est, log.estimate_m[:, 0])
    truth = np.array([s["truth_m"] for s in states])
    np.testing.assert_array_equal(truth, log.truth_m[:, 0])
    assert [s["phase"] for s in states] == list(log.phase[:, 0])


def test_the_configuration_and_missions_are_attached(recorded: tuple[Path, FlightLog]) -> None:
    with recorded[0].open("rb") as f:
        reader = make_reader(f)
        names = {a.name for a in reader.iter_attachments()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert {"flight_config.json", "missions.json"} <= names
    assert meta["navlab"]["format"] == "navlab.recording/1"
    assert meta["navlab"]["drones"] == "1"


def test_a_port_in_use_is_one_clear_error() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(InputError, match=f"--live 127.0.0.1:{port}: cannot serve there"):
            FlightPublisher(PublishOptions(), live=("127.0.0.1", port))


def test_a_recording_that_cannot_be_written_is_one_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(InputError, match="--record"):
        FlightPublisher(PublishOptions(), record=blocker / "run.mcap")


def test_the_live_server_binds_to_loopback_on_the_port_asked() -> None:
    pub = FlightPublisher(PublishOptions(), live=("127.0.0.1", 0))
    try:
        assert pub.port is not None
        assert pub.port > 0
        assert pub.live_host == "127.0.0.1"
    finally:
        pub.close()


@pytest.mark.parametrize(
    ("field", "value"),
    [("image_hz", 0.0), ("scene_hz", -1.0), ("jpeg_quality", 0), ("queue_steps", 0)],
)
def test_bad_options_are_refused(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        PublishOptions(**{field: value})  # type: ignore[arg-type]
