"""`navlab fly --sim` when things go wrong: a camera that hangs, Ctrl-C, the emergency stop.

Each test runs the real command in a subprocess, reads its event lines as they are
printed (stderr, one per event) and sends it signals as a user's terminal would.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # end to end, real time

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


class _Fly:
    """A running ``navlab fly --sim``: its stderr lines with their arrival times."""

    def __init__(self, *args: str, stdin: int = subprocess.DEVNULL) -> None:
        env = {**os.environ, "COLUMNS": "200"}
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "navlab",
                "fly",
                str(EXAMPLES / "sim.yaml"),
                "--sim",
                "--no-record",
                *args,
            ],
            stdin=stdin,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.lines: queue.Queue[tuple[float, str]] = queue.Queue()
        self.seen: list[tuple[float, str]] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.put((time.monotonic(), line.rstrip("\n")))

    def wait_for(self, text: str, timeout_s: float) -> float:
        """``time.monotonic()`` when a line containing ``text`` appeared."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                t, line = self.lines.get(timeout=0.05)
            except queue.Empty:
                continue
            self.seen.append((t, line))
            if text in line:
                return t
        out = "\n".join(line for _, line in self.seen)
        raise AssertionError(f"no line with {text!r} within {timeout_s} s; saw:\n{out}")

    def finish(self, timeout_s: float = 30.0) -> tuple[int, dict[str, object]]:
        stdout, _ = self.proc.communicate(timeout=timeout_s)
        return self.proc.returncode, json.loads(stdout)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def test_camera_stall_lands_within_the_safety_timeout() -> None:
    """The simulated camera hangs mid-hover: hold, land on the lost marker, exit 1."""
    fly = _Fly("--sim-camera-stall", "5", "--json")
    try:
        rc, result = fly.finish(timeout_s=60.0)
    finally:
        fly.kill()
    assert rc == 1  # the mission was cut short by a safety landing
    events = result["events"]
    assert isinstance(events, list)
    kinds = [e["kind"] for e in events]
    assert "camera_stalled" in kinds
    stall_t = next(e["t_s"] for e in events if e["kind"] == "camera_stalled")
    land_t = next(e["t_s"] for e in events if e["kind"] == "land")
    done_t = next(e["t_s"] for e in events if e["kind"] == "done")
    assert land_t - stall_t < 2.5  # lost_land_s after the last frame; the stall event is late
    assert done_t - land_t < 3.0
    assert result["landed"] == [True]
    assert result["camera_stalls"] == 1
    assert result["land_reason"] == ["marker lost for 2.5 s"]


def test_ctrl_c_during_a_camera_stall_lands_within_three_seconds() -> None:
    """Ctrl-C while the camera hangs: the loop still runs, the drone is down within 3 s; 130."""
    fly = _Fly("--sim-camera-stall", "4", "--json")
    try:
        fly.wait_for("reached", 30.0)
        fly.wait_for("camera stalled", 10.0)
        t_int = time.monotonic()
        fly.proc.send_signal(signal.SIGINT)
        fly.wait_for("landing every drone", 2.0)
        t_down = fly.wait_for("disarmed", 6.0)
        rc, result = fly.finish()
    finally:
        fly.kill()
    assert t_down - t_int < 3.0
    assert rc == 130
    assert result["interrupted"] is True
    assert result["landed"] == [True]


def _emergency(first_ctrl_c: bool, sig: signal.Signals) -> tuple[float, int, dict[str, object]]:
    """Fly, optionally Ctrl-C once (landing), then send ``sig``; seconds to disarmed, rc, JSON."""
    fly = _Fly("--json")
    try:
        fly.wait_for("reached", 30.0)
        if first_ctrl_c:
            fly.proc.send_signal(signal.SIGINT)
            fly.wait_for("landing every drone", 2.0)
        t_sig = time.monotonic()
        fly.proc.send_signal(sig)
        fly.wait_for("EMERGENCY STOP", 1.0)
        t_disarmed = fly.wait_for("disarmed", 3.0)
        rc, result = fly.finish()
    finally:
        fly.kill()
    return t_disarmed - t_sig, rc, result


def test_second_ctrl_c_cuts_the_motors_at_once() -> None:
    """Ctrl-C lands; a second Ctrl-C is the emergency stop: disarmed at once, exit 130."""
    seconds, rc, result = _emergency(True, signal.SIGINT)
    assert seconds < 1.0
    assert rc == 130
    assert result["emergency"] is True
    kinds = [e["kind"] for e in result["events"]]  # type: ignore[attr-defined]
    assert "emergency" in kinds


def test_sigusr1_is_an_emergency_stop() -> None:
    """``kill -USR1 PID`` (the documented signal) cuts the motors without a Ctrl-C first."""
    seconds, rc, result = _emergency(False, signal.SIGUSR1)
    assert seconds < 1.0
    assert rc == 130
    assert result["emergency"] is True


def test_the_e_key_is_an_emergency_stop() -> None:
    """In a terminal (a pseudo-terminal here), ``e`` cuts the motors; the mode is restored."""
    import pty
    import termios

    master, slave = pty.openpty()
    before = termios.tcgetattr(slave)
    fly = _Fly("--json", stdin=slave)
    try:
        fly.wait_for("reached", 30.0)
        time.sleep(0.3)
        t_key = time.monotonic()
        os.write(master, b"e")
        fly.wait_for("EMERGENCY STOP", 1.0)
        t_disarmed = fly.wait_for("disarmed", 3.0)
        rc, result = fly.finish()
        after = termios.tcgetattr(slave)
    finally:
        fly.kill()
        os.close(master)
        os.close(slave)
    assert t_disarmed - t_key < 1.0
    assert rc == 130
    assert result["emergency"] is True
    assert after[3] == before[3]  # local modes (echo, canonical) as they were
