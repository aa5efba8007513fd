"""End to end in real time: `navlab fly examples/sim.yaml --sim` hovers over TCP.

The virtual drones run behind their MSP server in the same process, the simulated
camera renders at 120 fps on the wall clock, and the pipeline talks to each drone
through a real TCP DroneLink — the hardware code path without hardware.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # end to end, real time: `pytest -m "not slow"` skips

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

#: Lockstep hold error of the same set-up (README table, `navlab demo hover`), m.
LOCKSTEP_HOLD_RMS_XY_M = 0.025


def test_fly_sim_hovers_twenty_seconds_over_tcp(tmp_path: Path) -> None:
    """20 s hover at 1 m in real time: hold within 2× the lockstep figure, lands, link fine.

    Recorded as every flight is by default (navlab-out/flight-*.mcap), which the loop
    must afford.
    """
    proc = subprocess.run(
        [sys.executable, "-m", "navlab", "fly", str(EXAMPLES / "sim.yaml"), "--sim", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    kinds = [e["kind"] for e in result["events"]]
    link = {"armed", "disarmed", "link_lost", "link_back"}
    assert [k for k in kinds if k not in link] == [
        "takeoff", "airborne", "goto", "reached", "held", "land", "done"
    ]  # fmt: skip
    # the link's own observations: armed once after the take-off command, disarmed at the end
    assert [k for k in kinds if k in link] == ["armed", "disarmed"]
    assert kinds.index("armed") > kinds.index("takeoff")
    held = next(e for e in result["events"] if e["kind"] == "held")
    reached = next(e for e in result["events"] if e["kind"] == "reached")
    assert held["t_s"] - reached["t_s"] >= 19.9
    assert result["hold_rms_xy_m"] <= 2.0 * LOCKSTEP_HOLD_RMS_XY_M
    assert result["landed"] == [True]
    assert result["link_lost"] == [False]
    # On a loaded machine the camera drops frames (counted), as a real one would; the loop
    # must still have run at a useful rate.
    assert result["frames"] > 20 * 20
    recording = Path(result["recording"])
    assert recording.parent == tmp_path / "navlab-out"
    assert recording.stat().st_size > 0


def test_fly_sim_lands_on_the_moving_robot_over_tcp() -> None:
    """`navlab fly examples/landing.yaml --sim`: the same code lands on the moving virtual robot."""
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "navlab",
            "fly",
            str(EXAMPLES / "landing.yaml"),
            "--sim",
            "--json",
            "--no-record",
        ],
        capture_output=True,
        text=True,
        timeout=150,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    kinds = [e["kind"] for e in result["events"]]
    assert "touchdown" in kinds, kinds
    assert kinds.index("touchdown") > kinds.index("descend")
    assert result["land_reason"] == ["landed on the platform"]
    assert result["landed"] == [True]
    assert result["completed"] == [True]


def test_fly_sim_flies_the_planned_path_through_the_hoops_over_tcp() -> None:
    """`navlab fly examples/hoops.yaml --sim`: survey the tags, plan, fly every hoop, land."""
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "navlab",
            "fly",
            str(EXAMPLES / "hoops.yaml"),
            "--sim",
            "--json",
            "--no-record",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout)
    assert "planned 9 legs through 3 hoops" in proc.stderr
    gates = [e["detail"] for e in result["events"] if e["kind"] == "gate"]
    assert [g.split(":")[0] for g in gates] == ["gate 0", "gate 1", "gate 2"], gates
    assert not any("missed" in g for g in gates)
    assert result["landed"] == [True]
    assert result["completed"] == [True]
    assert result["land_reason"] == ["mission complete"]
