"""Arena files: loading, validation messages, and what they build."""

from __future__ import annotations

from pathlib import Path

import pytest

from navlab.config import load_arena
from navlab.errors import InputError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_example_arena_loads_and_builds() -> None:
    """The shipped simulator arena loads and builds its world, params and cameras."""
    cfg = load_arena(EXAMPLES / "arena_sim.yaml")
    spec = cfg.world_spec()
    assert len(spec.drone_starts_m) == 3
    assert spec.robot is not None
    assert len(spec.reference_markers) == 4
    assert cfg.sim_params().sensors.acc_level_sigma_rad == pytest.approx(0.01745)
    (camera,) = cfg.camera_models()
    assert (camera.width, camera.height) == (640, 480)
    assert camera.world_T_camera[2, 3] == pytest.approx(3.0)


def test_flight_examples_load(tmp_path: Path) -> None:
    """The simulator flight arena and the hardware arena (with its calibration files) load."""
    sim = load_arena(EXAMPLES / "sim.yaml")
    assert len(sim.drones) == 1
    assert sim.safety_config().lost_land_s == pytest.approx(2.5)
    hw = load_arena(EXAMPLES / "hardware.yaml")
    assert hw.drones[0].address is not None
    assert hw.cameras[0].source == "/dev/video0"
    (camera,) = hw.camera_models(EXAMPLES)
    assert camera.world_T_camera[2, 3] == pytest.approx(3.0)
    assert camera.fps == pytest.approx(120.0)
    # gains written to a file come back (what `navlab tune --save` relies on)
    gains = tmp_path / "gains.yaml"
    gains.write_text("control:\n  x: {kp: 111.0, ki: 22.0}\n")
    cfg = load_arena(gains).controller_config()
    assert (cfg.x.kp, cfg.x.ki) == (111.0, 22.0)
    assert cfg.y == sim.controller_config().y


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("drones:\n  - start_m: [0, 0]\n", "drones.0.start_m"),
        ("cameras:\n  - widht: 640\n", "cameras.0.widht"),
        ("sim:\n  sensors:\n    bogus: 1\n", "sim.*sensors.bogus"),
        ("render:\n  noise_sigma_dn: loud\n", "render.*noise_sigma_dn"),
        ("marker: {outer_m: 0.02, inner_m: 0.05}\n", "inner_m"),
        ("- just\n- a list\n", "top level must be a mapping"),
        ("drones: [\n", "not valid YAML"),
        ("control:\n  z: {ki: -x}\n", "control.*z.ki"),
        ("estimate:\n  gate_chi2: big\n", "estimate.*gate_chi2"),
        ("safety:\n  lost_land: 3\n", "safety.*lost_land"),
        ("cameras:\n  - calibration: nowhere.yaml\n", "nowhere.yaml"),
    ],
)
def test_bad_files_name_the_field(tmp_path: Path, text: str, message: str) -> None:
    """Every bad file gives one InputError that names the file and the field."""
    path = tmp_path / "arena.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        load_arena(path)
    assert str(path) in str(info.value)


def test_missing_file() -> None:
    """A missing file is an InputError naming it."""
    with pytest.raises(InputError, match=r"cannot read arena file .*nope\.yaml"):
        load_arena("nope.yaml")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "drones:\n  - adress: 10.0.0.2\n",
            "unknown field 'drones.0.adress'; did you mean 'address'?",
        ),
        ("dornes: []\n", "unknown field 'dornes'; did you mean 'drones'?"),
        ("cameras:\n  - widht: 640\n", "unknown field 'cameras.0.widht'; did you mean 'width'?"),
        (
            "robot:\n  path: {circle_radius: 1.0}\n",
            "unknown field 'robot.path.circle_radius'; did you mean 'circle_radius_m'?",
        ),
        (
            "reference_markers:\n  - position_m: [0, 0]\n    marker: {outer: 0.1}\n",
            "unknown field 'reference_markers.0.marker.outer'; did you mean 'outer_m'?",
        ),
        (
            "drones:\n  - zzz: 1\n",
            "unknown field 'drones.0.zzz' (known: address, heading_deg, marker_id, name, start_m)",
        ),
    ],
)
def test_unknown_keys_get_a_suggestion(tmp_path: Path, text: str, message: str) -> None:
    """An unknown key names its dotted path and the closest field at its own level."""
    path = tmp_path / "arena.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_arena(path)
    assert str(info.value) == f"{path}: {message}"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("drones: [\n", ":2:1: not valid YAML: expected the node content, but found the end"),
        ("drones:\n  - start_m: [0, 0, 0]\n   heading_deg: 3\n", ":3:4: not valid YAML: "),
        ("drones:\n\t- start_m: [0, 0, 0]\n", ":2:1: not valid YAML: .*spaces, not tabs"),
        ("name: a: b\n", ":1:8: not valid YAML: mapping values are not allowed"),
        ("name: a\ncameras 2\ndrones: []\n", r":3:1: .*':' after the key on line 2"),
    ],
)
def test_yaml_errors_name_the_file_line_and_column(tmp_path: Path, text: str, message: str) -> None:
    """A YAML syntax error names the file (not ``<unicode string>``), the line and column."""
    path = tmp_path / "arena.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        load_arena(path)
    assert str(info.value).startswith(f"{path}:")
    assert "unicode string" not in str(info.value)
    assert "\n" not in str(info.value)


def test_other_kinds_of_file_are_named(tmp_path: Path) -> None:
    """A camera_info or mission file given as the arena says what it looks like."""
    with pytest.raises(InputError, match="looks like a ROS camera_info file"):
        load_arena(EXAMPLES / "camera.yaml")
    with pytest.raises(InputError, match=r"not an arena file: looks like a mission file"):
        load_arena(EXAMPLES / "missions" / "hover.yaml")


def test_lists_of_the_wrong_length_say_how_many(tmp_path: Path) -> None:
    """A position with 2 or 4 numbers says that it needs 3, at the field (not its item)."""
    path = tmp_path / "arena.yaml"
    for values, got in (("[0, 0]", 2), ("[0, 0, 0, 1]", 4)):
        path.write_text(f"drones:\n  - start_m: {values}\n")
        with pytest.raises(InputError) as info:
            load_arena(path)
        assert str(info.value) == f"{path}: field 'drones.0.start_m': needs 3 values, got {got}"
