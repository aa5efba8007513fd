"""The Foxglove WebSocket client against an in-process foxglove-sdk server."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import foxglove
import pytest
from foxglove.channels import PoseInFrameChannel
from foxglove.messages import Pose, PoseInFrame, Quaternion, Vector3

from navlab.viz.ws_client import FoxgloveClient, FoxgloveConnectionError, Message

T0_NS = 1_700_000_000_000_000_000  # log time of message k: T0_NS + k


def _json(k: int) -> dict[str, Any]:
    return {"k": k, "name": "navlab", "values": [1.0, -2.5, None], "nested": {"ok": k % 2 == 0}}


@dataclass
class Server:
    """The fixture's server."""

    url: str
    server: Any
    context: Any
    late_after: int  # /late is created after this many messages


@pytest.fixture
def server() -> Iterator[Server]:
    """A server logging a pose and a JSON dict every 10 ms; /late appears after 20 of them."""
    ctx = foxglove.Context()
    srv = foxglove.start_server(name="navlab-test", host="127.0.0.1", port=0, context=ctx)
    pose = PoseInFrameChannel("/pose", context=ctx)
    data = foxglove.Channel("/json", schema={"type": "object"}, context=ctx)
    stop = threading.Event()

    def publish() -> None:
        late = None
        k = 0
        while not stop.wait(0.01):
            p = PoseInFrame(frame_id="world", pose=Pose(
                position=Vector3(x=1.5, y=-2.0, z=0.25 * k),
                orientation=Quaternion(x=0.0, y=0.0, z=0.6, w=0.8)))  # fmt: skip
            pose.log(p, log_time=T0_NS + k)
            data.log(_json(k), log_time=T0_NS + k)
            if k == 20:
                late = foxglove.Channel("/late", context=ctx)
            if late is not None:
                late.log({"late": k}, log_time=T0_NS + k)
            k += 1

    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    try:
        yield Server(f"ws://127.0.0.1:{srv.port}", srv, ctx, 20)
    finally:
        stop.set()
        thread.join(2.0)
        srv.stop()


def test_serverinfo_advertisements_and_decoded_messages(server: Server) -> None:
    """serverInfo, the schemas, then poses and dicts decoded exactly; /late subscribed late."""
    with FoxgloveClient(server.url, timeout_s=3.0) as client:
        assert client.subprotocol == "foxglove.sdk.v1"
        assert client.server_info["name"] == "navlab-test"
        chans = client.wait_for(["/pose", "/json"], timeout_s=2.0)
        assert "/late" not in client.topics  # not created yet: the client subscribes ahead
        assert (chans["/pose"].encoding, chans["/pose"].schema_name) == (
            "protobuf",
            "foxglove.PoseInFrame",
        )
        assert chans["/pose"].schema_encoding == "protobuf"
        assert chans["/json"].encoding == "json"
        got = client.collect(
            ["/pose", "/json", "/late"],
            until=lambda m: len(m["/pose"]) >= 5 and len(m["/json"]) >= 5 and len(m["/late"]) >= 2,
            timeout_s=3.0,
        )
        assert client.topics["/late"].encoding == "json"
    for msg in got["/pose"]:
        k = msg.log_time_ns - T0_NS
        assert msg.data.frame_id == "world"
        p, q = msg.data.pose.position, msg.data.pose.orientation
        assert (p.x, p.y, p.z) == (1.5, -2.0, 0.25 * k)
        assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.6, 0.8)
        assert msg.size_bytes > 0
        assert msg.receive_time_ns > 0
    for msg in got["/json"]:
        assert msg.data == _json(msg.log_time_ns - T0_NS)
    ks = [m.data["k"] for m in got["/json"]]
    assert ks == sorted(ks)
    assert all(m.data["late"] > server.late_after - 1 for m in got["/late"])


def test_collect_times_out_and_returns_when_the_server_goes(server: Server) -> None:
    """An unmet condition fails within its timeout; without one, the server's close ends it."""
    with FoxgloveClient(server.url, timeout_s=3.0) as client:
        start = time.monotonic()
        with pytest.raises(TimeoutError, match=r"within 0.3 s: received \{'/pose': \d+"):
            client.collect(["/pose"], until=lambda m: False, timeout_s=0.3)
        assert time.monotonic() - start < 1.5
        timer = threading.Timer(0.3, server.server.stop)
        timer.start()
        try:
            got: dict[str, list[Message]] = client.collect(["/json"], timeout_s=5.0)
        finally:
            timer.join()
        assert time.monotonic() - start < 3.0
        assert got["/json"]
        with pytest.raises(FoxgloveConnectionError, match="closed"):
            client.receive(1.0)


def test_unadvertised_channels_are_forgotten(server: Server) -> None:
    """A channel the server closes leaves :attr:`channels`; the others keep coming."""
    extra = foxglove.Channel("/extra", context=server.context)
    extra.log({"x": 1})
    with FoxgloveClient(server.url, timeout_s=3.0) as client:
        client.wait_for(["/extra", "/json"], timeout_s=2.0)
        client.subscribe(["/extra", "/json"])
        extra.close()
        deadline = time.monotonic() + 2.0
        while "/extra" in client.topics and time.monotonic() < deadline:
            client.receive(0.1)
        assert "/extra" not in client.topics
        msg = client.receive(1.0)
        assert msg is not None
        assert msg.topic == "/json"


def test_a_closed_port_fails_clearly_within_the_timeout() -> None:
    """Nobody listening: FoxgloveConnectionError naming the URL, after about the timeout."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.monotonic()
    with pytest.raises(
        FoxgloveConnectionError, match=rf"no Foxglove server at ws://127.0.0.1:{port}"
    ):
        FoxgloveClient(f"ws://127.0.0.1:{port}", timeout_s=0.5)
    assert 0.3 < time.monotonic() - start < 2.0
