"""``navlab bench live``: what the live view and the recording cost the loop, per frame.

A seeded hover is flown in lockstep once to capture real frames and telemetry. Then the
loop is run again on them at the camera's rate (frame time on the wall clock, as a
camera delivers them), three ways side by side, interleaved in blocks so a busy machine
hurts all alike: without an observer, with the live view (a Foxglove server on
127.0.0.1, with a viewer subscribed to every channel when ``websockets`` is installed),
and with the MCAP recording (what ``navlab fly`` does by default). The viewer runs in a
process of its own, as the Foxglove app does. For each frame the loop's own time is
measured (the pipeline's step plus handing the step to the observer): what the
publishing thread's work (encoding images, building the scene, on another thread but
under the same interpreter lock) adds to it is the cost, quoted as the difference of
the medians and of the 95th percentiles against the run without.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from navlab.apps.flight_demo import paper_arena
from navlab.missions import MissionSpec
from navlab.msp import RcCommand
from navlab.runtime.flight import fly_lockstep
from navlab.runtime.observe import FlightObserver, Step
from navlab.runtime.pipeline import FlightConfig, Pipeline
from navlab.runtime.publish import FlightPublisher, PublishOptions
from navlab.vision.sources import Frame

__all__ = ["LiveBench", "bench_live"]

TARGET_MS = 0.2
"""The live view may add at most this to the loop per frame (median), ms."""

VARIANTS = ("off", "live", "record")


@dataclass(frozen=True, slots=True)
class LiveBench:
    """Results of :func:`bench_live` (field names are a JSON contract).

    Attributes
    ----------
    fps : float
        Camera rate the loop ran at, Hz.
    frames : int
        Frames per variant (all repeats).
    loop_ms : dict of str to dict
        Per variant (``off``, ``live``, ``record``): the loop's time per frame,
        ``median`` and ``p95``, ms.
    cost_ms : dict of str to dict
        ``live`` and ``record`` minus ``off``: ``median`` and ``p95``, ms.
    subscribed : bool
        A viewer was subscribed to every live channel (else the server had no client).
    messages : int
        Messages the viewer received.
    dropped_steps : int
        Steps the publishers dropped (their thread behind).
    """

    fps: float
    frames: int
    loop_ms: dict[str, dict[str, float]]
    cost_ms: dict[str, dict[str, float]]
    subscribed: bool
    messages: int
    dropped_steps: int

    def to_json(self) -> dict[str, Any]:
        """JSON-ready figures."""
        return {
            "fps": self.fps,
            "frames": self.frames,
            "loop_ms": self.loop_ms,
            "cost_ms": self.cost_ms,
            "target_ms": TARGET_MS,
            "subscribed": self.subscribed,
            "messages": self.messages,
            "dropped_steps": self.dropped_steps,
        }


class _Capture:
    """Keeps the steps of a lockstep flight while the drone flies."""

    def __init__(self) -> None:
        self.steps: list[Step] = []
        self.config: FlightConfig | None = None
        self.missions: tuple[MissionSpec, ...] = ()

    def begin(self, config: FlightConfig, missions: Any) -> None:
        self.config = config
        self.missions = tuple(missions)

    def step(self, step: Step) -> None:
        self.steps.append(step)

    def rc_sent(self, drone: int, t_s: float, rc: RcCommand) -> None:
        pass


_VIEWER = """
import sys
from navlab.viz.ws_client import FoxgloveClient
topics = sys.argv[2].split(",")
with FoxgloveClient(sys.argv[1], timeout_s=10.0) as client:
    client.subscribe(topics)
    print("subscribed", flush=True)
    n = 0
    try:
        while True:
            if client.receive(0.5) is not None:
                n += 1
    except Exception:
        pass
    print(n, flush=True)
"""

#: What a viewer of one drone subscribes to: every live channel.
LIVE_TOPICS = (
    "/camera/image", "/camera/annotations", "/camera/calibration", "/scene", "/tf",
    "/drone0/pose", "/drone0/state", "/drone0/rc", "/drone0/telemetry", "/latency", "/events",
)  # fmt: skip


def _viewer(port: int) -> subprocess.Popen[str] | None:
    """A Foxglove viewer in its own process (as the app is), subscribed to every channel.

    None without ``websockets`` (the ``viz`` extra).
    """
    if importlib.util.find_spec("websockets") is None:
        return None
    proc = subprocess.Popen(
        [sys.executable, "-c", _VIEWER, f"ws://127.0.0.1:{port}", ",".join(LIVE_TOPICS)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )  # fmt: skip
    assert proc.stdout is not None
    line = proc.stdout.readline()  # "subscribed" once connected
    if line.strip() != "subscribed":
        proc.kill()
        proc.wait()
        return None
    return proc


def _messages(proc: subprocess.Popen[str] | None) -> int:
    """Stop the viewer (the server closing ends it) and return what it received."""
    if proc is None:
        return 0
    try:
        out, _ = proc.communicate(timeout=10.0)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    lines = out.split()
    return int(lines[-1]) if lines and lines[-1].isdigit() else 0


def _run_loop(
    cap: _Capture, observer: FlightObserver | None, frames: list[int], fps: float
) -> list[float]:
    """The loop on ``frames`` (indices of captured steps) at ``fps``; per-frame times, s."""
    assert cap.config is not None
    pipeline = Pipeline(cap.config, cap.missions)
    if observer is not None:
        observer.begin(cap.config, cap.missions)
    times = []
    t0 = time.perf_counter()
    for k, i in enumerate(frames):
        s = cap.steps[i]
        due = t0 + k / fps
        while (wait := due - time.perf_counter()) > 0:
            time.sleep(wait)
        assert s.frame is not None
        start = time.perf_counter()
        frame = Frame(s.frame.image, s.frame.seq, s.t_s, "bench")
        result = pipeline.process(frame, s.telemetry)
        if observer is not None:
            observer.step(Step(frame, s.t_s, None, s.telemetry, result, truth_m=s.truth_m))
        times.append(time.perf_counter() - start)
    return times


def bench_live(
    *, frames: int = 240, repeats: int = 3, seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> LiveBench:  # fmt: skip
    """Measure the loop per frame without and with the live view (see the module's notes).

    Raises
    ------
    ValueError
        ``frames`` or ``repeats`` below 1.
    """
    if frames < 1 or repeats < 1:
        raise ValueError(f"frames and repeats must be >= 1, got {frames}, {repeats}")
    if progress is not None:
        progress("capturing a hover's frames")
    cap = _Capture()
    fly_lockstep(paper_arena(), [MissionSpec.hover(seconds=frames / 120.0 + 1.0)], seed=seed,
                 observer=cap, max_seconds=frames / 120.0 + 12.0)  # fmt: skip
    assert cap.config is not None
    fps = cap.config.camera.fps
    flying = [i for i, s in enumerate(cap.steps) if str(s.result.drones[0].phase) == "fly"]
    chosen = (flying or list(range(len(cap.steps))))[:frames]
    loop: dict[str, list[float]] = {v: [] for v in VARIANTS}
    messages = dropped = 0
    subscribed = False
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            for variant in VARIANTS:
                if progress is not None:
                    progress(f"repeat {r + 1}/{repeats}: {variant}")
                if variant == "off":
                    loop[variant] += _run_loop(cap, None, chosen, fps)
                    continue
                if variant == "record":
                    pub = FlightPublisher(PublishOptions(), record=Path(tmp) / f"run{r}.mcap")
                else:
                    pub = FlightPublisher(PublishOptions(), live=("127.0.0.1", 0))
                viewer = None if pub.port is None else _viewer(pub.port)
                subscribed = subscribed or viewer is not None
                try:
                    loop[variant] += _run_loop(cap, pub, chosen, fps)
                finally:
                    pub.close()
                    messages += _messages(viewer)
                    dropped += pub.dropped_steps
    stats = {v: _stats(np.asarray(t)) for v, t in loop.items()}
    cost = {
        v: {k: round(stats[v][k] - stats["off"][k], 4) for k in ("median", "p95")}
        for v in VARIANTS[1:]
    }
    return LiveBench(fps, len(chosen) * repeats, stats, cost, subscribed, messages, dropped)


def _stats(t: np.ndarray) -> dict[str, float]:
    return {
        "median": round(1e3 * float(np.median(t)), 4),
        "p95": round(1e3 * float(np.percentile(t, 95)), 4),
    }
