"""The command line: JSON contracts, exit codes and one-line errors."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from navlab import __version__
from navlab.cli import app
from navlab.sim import Fleet, PlutoServer
from tests.conftest import Ran, free_port

runner = CliRunner()


def test_version() -> None:
    """`navlab --version` prints the version."""
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert __version__ in result.output


def test_python_m_navlab_help() -> None:
    """`python -m navlab --help` lists the command groups."""
    out = subprocess.run(
        [sys.executable, "-m", "navlab", "--help"], capture_output=True, text=True, check=True
    )
    for group in ("demo", "sim", "drone", "bench"):
        assert group in out.stdout


def test_drone_status_json(served_fleet: tuple[Fleet, PlutoServer]) -> None:
    """`navlab drone status --json` reports firmware, state and attitude of a virtual Pluto."""
    fleet, server = served_fleet
    result = runner.invoke(app, ["drone", "status", f"127.0.0.1:{server.ports[1]}", "--json"])
    assert result.exit_code == 0, result.output
    status = json.loads(result.stdout)
    assert status["fc_variant"] == "MAGIS"
    assert status["variant"] == "magis"
    assert status["board"] == "PRIMUSX"
    assert status["armed"] is False
    assert 3.0 < status["battery_v"] <= 4.2
    assert abs(status["altitude_m"]) < 0.3  # on the floor; the baro estimate has a bias
    assert set(status["modes"]) == {"angle", "alt_hold", "mag_hold", "headfree"}
    with server.lock:
        assert int(fleet.rc_frames[1]) == 0  # status never commands the drone


def test_drone_status_refused_exits_2() -> None:
    """A port with nothing listening: one message naming the address, exit code 2."""
    port = free_port()
    result = runner.invoke(app, ["drone", "status", f"127.0.0.1:{port}", "--timeout", "1"])
    assert result.exit_code == 2
    assert f"127.0.0.1:{port}" in result.output
    assert "Traceback" not in result.output


def test_drone_status_bad_address_exits_2() -> None:
    """A malformed address is bad input."""
    result = runner.invoke(app, ["drone", "status", "ftp://x"])
    assert result.exit_code == 2
    assert "scheme 'ftp'" in result.output


def test_drone_status_non_msp_exits_2_within_timeout(silent_server: int) -> None:
    """A device that speaks no MSP: exit 2 within the timeout."""
    t0 = time.monotonic()
    result = runner.invoke(
        app, ["drone", "status", f"127.0.0.1:{silent_server}", "--timeout", "0.5"]
    )
    assert result.exit_code == 2
    assert "no MSP reply" in result.output
    assert time.monotonic() - t0 < 3.0


def test_drone_takeoff_and_land(
    served_fleet: tuple[Fleet, PlutoServer], navlab_main: Callable[..., Ran]
) -> None:
    """`navlab drone takeoff --seconds` says each state as it hovers, lands and disarms."""
    fleet, server = served_fleet
    ran = navlab_main("drone", "takeoff", f"127.0.0.1:{server.ports[0]}", "--seconds", "1.5")
    assert ran.code == 0, ran.err
    said = [line.split(": ", 1)[1] for line in ran.err.splitlines() if ": " in line]
    steps = ["connected", "take-off command sent", "armed", "airborne", "landing", "landed"]
    at = [next(i for i, line in enumerate(said) if line.startswith(s)) for s in steps]
    assert at == sorted(at), said
    airborne = re.search(r"airborne at ([0-9.]+) m", ran.err)
    assert airborne is not None
    assert float(airborne.group(1)) >= 0.3  # said once it has climbed, not at arming
    with server.lock:
        assert not fleet.readout(0).armed
        assert fleet.pos[0, 2] < 0.05


def test_bench_msp_json() -> None:
    """`navlab bench msp --json` prints the contract fields."""
    result = runner.invoke(app, ["bench", "msp", "--json", "--repeats", "1"])
    assert result.exit_code == 0, result.output
    figures = json.loads(result.stdout)
    assert {"encode_us", "parse_mb_s"} <= set(figures)
    assert figures["encode_us"] > 0.0
    assert figures["parse_mb_s"] > 0.0


def test_sim_serve_bad_port_exits_2() -> None:
    """An out-of-range base port is bad input."""
    result = runner.invoke(app, ["sim", "serve", "--base-port", "70000"])
    assert result.exit_code == 2
    assert "--base-port" in result.output


def test_demo_drift_json(tmp_path: Path) -> None:
    """`navlab demo drift --json` reports max_drift_m and writes the figure."""
    result = runner.invoke(
        app, ["demo", "drift", "--seconds", "5", "--seed", "2", "--json", "--out", str(tmp_path)]
    )
    assert result.exit_code == 0, result.output
    figures = json.loads(result.stdout)
    assert figures["max_drift_m"] > 0.5
    assert (tmp_path / "drift" / "drift.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "metrics.json").read_text())["drift"]["seed"] == 2


def test_demo_hover_json_contract(tmp_path: Path) -> None:
    """`navlab demo hover --json`: the metric fields, a figure and the per-frame log."""
    result = runner.invoke(
        app,
        ["demo", "hover", "--seconds", "6", "--seed", "1", "--json", "--out", str(tmp_path)],
    )
    assert result.exit_code == 0, result.output
    m = json.loads(result.stdout)
    for key in ("hold_rms_xy_m", "hold_rms_z_m", "loc_err_mean_m", "loc_err_p95_m"):
        assert isinstance(m[key], float), key
    assert list(m["latency_ms"]) == [
        "capture", "detect", "identify", "estimate", "control", "encode", "link", "total"
    ]  # fmt: skip
    assert "steps" not in m
    assert m["ok"] is True
    assert (tmp_path / "hover" / "hold.png").stat().st_size > 10_000
    header = (tmp_path / "hover" / "log.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,drone,phase,true_x")
    assert json.loads((tmp_path / "metrics.json").read_text())["hover"]["seed"] == 1


def test_demo_and_fly_reject_bad_configs(tmp_path: Path) -> None:
    """A bad gain, a missing file, a hardware arena without addresses: exit 2, one message."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("control:\n  x: {kp: fast}\n")
    result = runner.invoke(app, ["demo", "hover", "--config", str(bad)])
    assert result.exit_code == 2
    assert "control" in result.output
    assert "x.kp" in result.output
    result = runner.invoke(app, ["fly", str(tmp_path / "missing.yaml")])
    assert result.exit_code == 2
    assert "missing.yaml" in result.output
    no_address = tmp_path / "hw.yaml"
    no_address.write_text("drones:\n  - start_m: [0, 0, 0]\n")
    result = runner.invoke(app, ["fly", str(no_address)])
    assert result.exit_code == 2
    assert "drones.0.address" in result.output
    mission = tmp_path / "m.yaml"
    mission.write_text("kind: waypoints\nwaypoints: []\n")
    result = runner.invoke(app, ["fly", str(no_address), "--sim", "--mission", str(mission)])
    assert result.exit_code == 2
    assert "m.yaml" in result.output


def test_sim_render_json(tmp_path: Path) -> None:
    """`navlab sim render --json` writes the frame and lists every marker's truth."""
    out = tmp_path / "frame.png"
    result = runner.invoke(app, ["sim", "render", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    truth = json.loads(result.stdout)
    assert out.stat().st_size > 10_000
    ids = [m["id"] for m in truth["markers"]]
    assert ids[:3] == [0, 1, 2]
    for m in truth["markers"]:
        assert len(m["center_px"]) == 2
        assert len(m["position_m"]) == 3


def test_sim_render_bad_config_exits_2(tmp_path: Path) -> None:
    """A config with an unknown field: one message naming it, exit 2."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("cameras:\n  - bogus: 1\n")
    result = runner.invoke(app, ["sim", "render", "--config", str(bad)])
    assert result.exit_code == 2
    assert "cameras.0.bogus" in result.output


def test_bench_sim_json() -> None:
    """`navlab bench sim --json --no-render` prints steps_per_s for 1, 10 and 50 drones."""
    result = runner.invoke(app, ["bench", "sim", "--json", "--no-render", "--repeats", "1"])
    assert result.exit_code == 0, result.output
    figures = json.loads(result.stdout)
    assert set(figures["steps_per_s"]) == {"1", "10", "50"}
    assert all(v > 0 for v in figures["steps_per_s"].values())


def test_markers_make(tmp_path: Path) -> None:
    """`navlab markers make` writes plain and WhyCode markers; --id without --bits is refused."""
    assert runner.invoke(app, ["markers", "make", "-o", str(tmp_path / "a.pdf")]).exit_code == 0
    result = runner.invoke(
        app, ["markers", "make", "-o", str(tmp_path / "b.png"), "--id", "2", "--bits", "6"]
    )
    assert result.exit_code == 0, result.output
    assert (tmp_path / "b.png").stat().st_size > 1000
    result = runner.invoke(app, ["markers", "make", "-o", str(tmp_path / "c.png"), "--id", "2"])
    assert result.exit_code == 2
    assert "--bits" in result.output


def test_calibrate_intrinsics_from_rendered_views(tmp_path: Path) -> None:
    """`navlab calibrate intrinsics` on rendered board views writes a camera_info file."""
    import cv2

    from navlab.vision.calibration import read_camera_info
    from tests.vision.test_calibration import render_board_views

    truth, images = render_board_views(10)
    for i, image in enumerate(images):
        cv2.imwrite(str(tmp_path / f"view_{i:02d}.png"), image)
    out = tmp_path / "camera.yaml"
    result = runner.invoke(
        app,
        [
            "calibrate",
            "intrinsics",
            str(tmp_path),
            "--board",
            "8x5",
            "--square",
            "0.04",
            "-o",
            str(out),
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    camera, _ = read_camera_info(out)
    assert camera.fx == pytest.approx(truth.fx, rel=0.01)
    bad = runner.invoke(
        app,
        [
            "calibrate",
            "intrinsics",
            str(tmp_path),
            "--board",
            "9",
            "--square",
            "0.04",
            "-o",
            str(out),
        ],
    )
    assert bad.exit_code == 2
    assert "COLSxROWS" in bad.output


@pytest.mark.slow
def test_tune_sim_z_pd_json_and_save(tmp_path: Path) -> None:
    """`navlab tune --sim --axis z --rule pd --json --save`: the contract; the file's gains fly."""
    from navlab.config import load_arena
    from navlab.runtime.flight import flight_config

    saved = tmp_path / "tuned.yaml"
    args = ["tune", "--sim", "--axis", "z", "--rule", "pd", "--seed", "0", "--json"]
    result = runner.invoke(app, [*args, "--save", str(saved)])
    assert result.exit_code == 0, result.output
    out = json.loads(result.stdout)
    z = out["axes"]["z"]
    assert z["ku"] > 0
    assert z["tu_s"] > 0
    pd = z["rules"]["pd"]
    assert {"kp", "ki", "kd", "hold_rms_m", "overshoot_pct", "settle_s", "iae"} <= set(pd)
    assert out["best"]["z"]["rule"] == "pd"
    arena = load_arena(saved)
    gains = arena.controller_config().z
    assert (gains.kp, gains.ki, gains.kd) == pytest.approx((pd["kp"], pd["ki"], pd["kd"]), abs=1e-3)
    assert flight_config(arena).controller.z == gains  # what `navlab demo --config` flies
    bad = runner.invoke(app, ["tune", "--sim", "--axis", "w"])
    assert bad.exit_code == 2


@pytest.mark.parametrize(
    ("rule", "says"), [("h2,bogus", "unknown rule 'bogus'"), (",", "name at least one rule")]
)
def test_tune_rejects_bad_rule_lists(rule: str, says: str) -> None:
    """A comma-separated --rule with an unknown or no name: exit 2, one message, no flight."""
    res = runner.invoke(app, ["tune", "--sim", "--axis", "z", "--rule", rule])
    assert res.exit_code == 2
    assert says in " ".join(res.output.split())
    assert "Traceback" not in res.output
