"""End to end: a Foxglove client watches `navlab fly examples/sim.yaml --sim --live` as it flies.

The flight runs in its own process, serving the live view on a loopback port; the
test connects like Foxglove does (the ``foxglove.sdk.v1`` subprotocol), waits for the
channels the flight advertises as it logs them, subscribes and decodes camera images,
scene updates and the drone's state, then lets the flight land and exit.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
import yaml

from navlab.viz.ws_client import FoxgloveClient, FoxgloveConnectionError, Message

pytestmark = pytest.mark.slow  # end to end, real time (like test_fly_sim): ~15 s

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
TOPICS = ["/camera/image", "/scene", "/drone0/state"]
STATES = 10  # /drone0/state messages to see


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _connect(url: str, proc: subprocess.Popen[bytes], err: Path, timeout_s: float) -> Any:
    """A client of the flight's live view, once it serves (fails at once if the flight died)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return FoxgloveClient(url, timeout_s=0.5)
        except FoxgloveConnectionError:
            if proc.poll() is not None:
                pytest.fail(f"navlab fly exited ({proc.returncode}): {err.read_text()}")
            if time.monotonic() > deadline:
                raise


def _drone_in_scene(messages: list[Message]) -> bool:
    return any(e.id == "drone0" for m in messages for e in m.data.entities)


def _enough(got: dict[str, list[Message]]) -> bool:
    return (
        len(got["/camera/image"]) >= 1
        and _drone_in_scene(got["/scene"])
        and len(got["/drone0/state"]) >= STATES
    )


def test_a_foxglove_client_watches_a_simulated_flight(tmp_path: Path) -> None:
    """serverInfo, the advertised channels, then decoded images, scenes and states; exit 0."""
    arena = yaml.safe_load((EXAMPLES / "sim.yaml").read_text(encoding="utf-8"))
    size = (arena["cameras"][0]["height"], arena["cameras"][0]["width"])
    port = _free_port()
    out, err = tmp_path / "stdout.json", tmp_path / "stderr.txt"
    live = f"127.0.0.1:{port}"
    cmd = [sys.executable, "-m", "navlab", "fly", str(EXAMPLES / "sim.yaml"), "--sim",
           "--live", live, "--no-record", "--json", "--max-seconds", "8"]  # fmt: skip
    with out.open("wb") as stdout, err.open("wb") as stderr:
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=stdout, stderr=stderr)
    try:
        with _connect(f"ws://127.0.0.1:{port}", proc, err, timeout_s=30.0) as client:
            assert client.subprotocol == "foxglove.sdk.v1"
            assert client.server_info["name"] == "navlab"
            chans = client.wait_for(TOPICS, timeout_s=15.0)
            assert (chans["/camera/image"].encoding, chans["/camera/image"].schema_name) == (
                "protobuf",
                "foxglove.CompressedImage",
            )
            assert (chans["/scene"].encoding, chans["/scene"].schema_name) == (
                "protobuf",
                "foxglove.SceneUpdate",
            )
            assert chans["/drone0/state"].encoding == "json"
            got = client.collect(TOPICS, until=_enough, timeout_s=10.0)
        rc = proc.wait(timeout=30.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10.0)
    assert rc == 0, err.read_text()

    for msg in got["/camera/image"]:
        assert msg.data.format == "jpeg"
        assert msg.data.frame_id == "camera"
        image = cv2.imdecode(np.frombuffer(msg.data.data, np.uint8), cv2.IMREAD_UNCHANGED)
        assert image is not None
        assert image.shape[:2] == size
    assert _drone_in_scene(got["/scene"])
    states = [m.data for m in got["/drone0/state"]]
    assert len(states) >= STATES
    for s in states:
        assert len(s["position_m"]) == 3
        assert all(isinstance(v, float) for v in s["position_m"])
        assert isinstance(s["phase"], str)
        assert s["phase"]
    times = [s["t_s"] for s in states]
    assert times == sorted(times)

    result = json.loads(out.read_text())
    assert result["landed"] == [True]
    assert result["recording"] is None
