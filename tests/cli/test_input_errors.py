"""Bad input files and options: one ``error:`` line naming the file, field or option, exit 2."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

import navlab
from navlab.config import DRONE_MARKER, REFERENCE_MARKER, MarkerConfig
from tests.conftest import Ran

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def one_error(ran: Ran) -> str:
    """The single ``error:`` line of a run that exited 2 (its text after ``error: ``)."""
    assert ran.code == 2, ran.err
    lines = [line for line in ran.err.splitlines() if line.strip()]
    assert len(lines) == 1, ran.err
    assert lines[0].startswith("error: ")
    return lines[0].removeprefix("error: ")


@pytest.mark.parametrize(
    ("args", "says", "not_says"),
    [
        (("--outer", "-1"), "'--outer': must be a positive number, got -1", "--inner"),
        (("--inner", "-1"), "'--inner': must be a positive number, got -1", "--outer"),
        (("--outer", "0"), "'--outer'", "--inner"),
        (("--inner", "0.06"), "--inner (0.06 m) must be smaller than --outer (0.055 m)", "~"),
        (("--outer", "0.05", "--inner", "0.05"), "--inner (0.05 m) must be smaller", "~"),
        (("--bits", "1"), "--bits must be 0 (plain WhyCon) or 2..16, got 1", "~"),
        (("--frames", "0"), "--frames", "~"),
    ],
)
def test_detect_names_each_bad_size(
    navlab_main: Callable[..., Ran], args: tuple[str, ...], says: str, not_says: str
) -> None:
    """Each of --outer and --inner is checked and named on its own."""
    message = one_error(navlab_main("detect", "frame.png", *args))
    assert says in message
    assert not_says not in message


def test_detect_with_an_arena_file_as_calibration(
    navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    """--calib given an arena file says what the file looks like and what to pass."""
    arena = EXAMPLES / "sim.yaml"
    message = one_error(navlab_main("detect", "frame.png", "--calib", str(arena)))
    assert message == (
        f"{arena}: not a ROS camera_info file: looks like an arena file (has drones:); "
        "pass the camera_info YAML written by `navlab calibrate intrinsics`"
    )


def test_detect_with_a_broken_calibration(navlab_main: Callable[..., Ran], tmp_path: Path) -> None:
    """A YAML error names the file, line and column; a misspelt key gets a suggestion."""
    calib = tmp_path / "camera.yaml"
    text = (EXAMPLES / "camera.yaml").read_text()
    calib.write_text(text.replace("image_height: 480", "image_height 480"))
    message = one_error(navlab_main("detect", "frame.png", "--calib", str(calib)))
    assert message.startswith(f"{calib}:5:1: not valid YAML: ")
    calib.write_text(text.replace("distortion_model:", "distortion_modle:"))
    message = one_error(navlab_main("detect", "frame.png", "--calib", str(calib)))
    assert message == (
        f"{calib}: unknown field 'distortion_modle'; did you mean 'distortion_model'?"
    )


def test_arena_and_mission_typos_get_suggestions(
    navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    """An unknown key in an arena or mission file names the file and field, and a guess."""
    arena = tmp_path / "arena.yaml"
    arena.write_text("drones:\n  - start_m: [0, 0, 0]\n    adress: 10.0.0.2:23\n")
    message = one_error(navlab_main("sim", "render", "--config", str(arena)))
    assert message == f"{arena}: unknown field 'drones.0.adress'; did you mean 'address'?"
    arena.write_text("drones:\n  - start_m: [0, 0, 0]\n")
    mission = tmp_path / "mission.yaml"
    mission.write_text("kind: hover\nhover_sec: 5\nwaypoints: [{position_m: [0, 0, 1]}]\n")
    message = one_error(navlab_main("fly", str(arena), "--sim", "--mission", str(mission)))
    assert message == f"{mission}: unknown field 'hover_sec'; did you mean 'hover_s'?"


def test_calibrate_extrinsics_files(navlab_main: Callable[..., Ran], tmp_path: Path) -> None:
    """A bad reference marker file names its field; a camera_info file is not a mission."""
    refs = tmp_path / "refs.yaml"
    refs.write_text("reference_markers:\n  - {position_m: [0, 0]}\n  - {positon_m: [1, 0]}\n")
    args = ("calibrate", "extrinsics", "frames/", "-o", str(tmp_path / "pose.yaml"))
    calib = EXAMPLES / "camera.yaml"
    message = one_error(navlab_main(*args, "--calib", str(calib), "--markers", str(refs)))
    assert message == (
        f"{refs}: unknown field 'reference_markers.1.positon_m'; did you mean 'position_m'?"
    )
    message = one_error(navlab_main(*args, "--calib", str(refs), "--markers", str(refs)))
    assert "not a ROS camera_info file: looks like a reference markers file" in message


def test_zfit_with_a_camera_info_as_extrinsics(
    navlab_main: Callable[..., Ran], tmp_path: Path
) -> None:
    """--extrinsics given the camera_info file says so."""
    calib = EXAMPLES / "camera.yaml"
    ran = navlab_main(
        "calibrate",
        "zfit",
        "frames/",
        "--calib",
        str(calib),
        "--extrinsics",
        str(calib),
        "--height",
        "1",
        "-o",
        str(tmp_path / "z.yaml"),
    )
    assert one_error(ran) == (
        f"{calib}: not an extrinsics file: looks like a ROS camera_info file (has "
        "camera_matrix:); pass the world_T_camera YAML written by `navlab calibrate extrinsics`"
    )


def test_markers_make_names_the_bad_size(navlab_main: Callable[..., Ran], tmp_path: Path) -> None:
    """`navlab markers make --outer -1` blames --outer; --inner too big blames --inner."""
    out = str(tmp_path / "m.pdf")
    assert "'--outer'" in one_error(navlab_main("markers", "make", "-o", out, "--outer", "-1"))
    message = one_error(navlab_main("markers", "make", "-o", out, "--inner", "0.07"))
    assert message == "--inner (0.07 m) must be smaller than --outer (0.055 m)"


def _help(navlab_main: Callable[..., Ran], *command: str) -> str:
    ran = navlab_main(*command, "--help")
    assert ran.code == 0
    return " ".join(ran.out.split())  # unwrapped


@pytest.mark.parametrize(
    ("command", "marker"),
    [
        (("detect",), DRONE_MARKER),
        (("markers", "make"), DRONE_MARKER),
        (("calibrate", "zfit"), DRONE_MARKER),
        (("calibrate", "extrinsics"), REFERENCE_MARKER),
    ],
)
def test_help_shows_the_shared_marker_defaults(
    navlab_main: Callable[..., Ran], command: tuple[str, ...], marker: MarkerConfig
) -> None:
    """The defaults in the help are navlab.config's (the CLI cannot import them cheaply)."""
    text = _help(navlab_main, *command)
    outer = re.search(r"--outer <float> .*?\[default: ([0-9.]+),", text)
    inner = re.search(r"--inner <float> .*?\[default: ([0-9.]+),", text)
    assert outer is not None, text
    assert inner is not None, text
    assert float(outer.group(1)) == marker.outer_m
    assert float(inner.group(1)) == marker.inner_m


@pytest.mark.parametrize(
    "command",
    [("detect",), ("markers", "make"), ("calibrate", "intrinsics"), ("calibrate", "extrinsics")],
)
def test_flags_have_no_metavar(navlab_main: Callable[..., Ran], command: tuple[str, ...]) -> None:
    """Boolean flags show as plain flags: no ``<bool>``, no ``--x / --no-x`` pair."""
    text = _help(navlab_main, *command)
    assert "<bool>" not in text
    assert "--no-" not in text


@pytest.mark.parametrize(
    ("source", "says"),
    [("/nonexistent.png", "/nonexistent.png"), ("7", "camera 7")],
)
def test_opencv_log_does_not_leak(source: str, says: str) -> None:
    """A missing file or camera: navlab's one line naming it, none of OpenCV's ``[ WARN:``."""
    env = {k: v for k, v in os.environ.items() if k != "OPENCV_LOG_LEVEL"}
    env["PYTHONPATH"] = str(Path(navlab.__file__).resolve().parents[1])
    ran = subprocess.run(
        [sys.executable, "-m", "navlab", "detect", source],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert ran.returncode == 2
    lines = [line for line in ran.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, ran.stderr
    assert lines[0].startswith("error: ")
    assert says in lines[0]
