"""Recording a real-time flight: replayed with 0 differences, and readable after a kill."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.slow  # end to end, real time

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _arena(tmp_path: Path) -> tuple[Path, Path]:
    """examples/sim.yaml filmed at 30 fps (a small recording) and a 1 s hover."""
    arena = yaml.safe_load((EXAMPLES / "sim.yaml").read_text())
    arena["cameras"][0]["fps"] = 30
    path = tmp_path / "arena.yaml"
    path.write_text(yaml.safe_dump(arena))
    mission = yaml.safe_load((EXAMPLES / "missions" / "hover.yaml").read_text())
    mission["hover_s"] = 1.0  # raw frames are 350 kB each: a short flight
    (tmp_path / "hover.yaml").write_text(yaml.safe_dump(mission))
    return path, tmp_path / "hover.yaml"


def _navlab(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "navlab", *args],
        capture_output=True, text=True, timeout=timeout, check=False, cwd=cwd,
    )  # fmt: skip


def test_a_recorded_sim_flight_replays_with_zero_differences(tmp_path: Path) -> None:
    arena, mission = _arena(tmp_path)
    run = tmp_path / "flight.mcap"
    fly = _navlab("fly", str(arena), "--sim", "--mission", str(mission), "--record", str(run),
                  "--record-frames", "--json", cwd=tmp_path)  # fmt: skip
    assert fly.returncode == 0, fly.stderr[-3000:]
    flown = json.loads(fly.stdout)
    assert flown["recording"] == str(run)
    assert flown["recording_dropped_steps"] == 0
    replay = _navlab("replay", str(run), "--json", cwd=tmp_path)
    assert replay.returncode == 0, replay.stderr[-3000:]
    result = json.loads(replay.stdout)
    assert result["source"] == "frames"
    assert result["frames"] >= flown["frames"]  # the loop's own steps without a frame aside
    assert result["differences"] == 0, result["first_difference"]
    assert result["differences_by_stage"] == {"detect": 0, "estimate": 0, "control": 0}
    assert result["loc_err_mean_m"] is not None
    assert result["loc_err_mean_m"] < 0.02


def test_a_flight_killed_mid_air_leaves_a_readable_recording(tmp_path: Path) -> None:
    arena, mission = _arena(tmp_path)
    run = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-m", "navlab", "fly", str(arena), "--sim", "--mission", str(mission),
         "--record", str(run)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60.0
        assert proc.stderr is not None
        for line in proc.stderr:  # killed once airborne: in the middle of the flight
            if "airborne" in line or time.monotonic() > deadline:
                break
        time.sleep(1.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if proc.stderr is not None:
            proc.stderr.close()
    assert run.stat().st_size > 0
    replay = _navlab("replay", str(run), "--json", cwd=tmp_path)
    assert replay.returncode == 0, replay.stderr[-3000:]
    result = json.loads(replay.stdout)
    assert result["complete"] is False
    assert result["steps"] > 30
    assert result["differences"] == 0
    report = _navlab("report", str(run), "--out", str(tmp_path / "report"), "--json", cwd=tmp_path)
    assert report.returncode == 0, report.stderr[-3000:]
    assert (tmp_path / "report" / "trajectory.png").is_file()
