"""Mission descriptions: constructors, offsets, JSON round trip and mission files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from navlab.errors import InputError
from navlab.missions import FlightPath, FollowSpec, Gate, MissionSpec, Waypoint, load_mission

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "missions"


def test_hover_is_one_waypoint_held_for_hover_s() -> None:
    """MissionSpec.hover holds its single waypoint for exactly the hover time."""
    spec = MissionSpec.hover((0.5, -0.2, 1.2), seconds=12.0)
    assert spec.kind == "hover"
    (waypoint,) = spec.waypoints
    assert waypoint.position_m == (0.5, -0.2, 1.2)
    assert waypoint.hold_s == spec.hover_s == 12.0
    assert spec.land_at_end


def test_paper_steps_are_one_metre_axis_steps_inside_the_footprint() -> None:
    """A → B → C → A: a pure x step, a pure y step, then back, all within ±1.2 m."""
    spec = MissionSpec.paper_steps()
    p = spec.positions_m
    assert p.shape == (4, 3)
    np.testing.assert_array_equal(p[0], p[3])
    np.testing.assert_allclose(p[1] - p[0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(p[2] - p[1], [0.0, 1.0, 0.0])
    assert np.all(np.abs(p[:, :2]) <= 1.2)
    assert np.all(p[:, 2] == 1.0)
    assert all(w.hold_s >= 3.0 for w in spec.waypoints)


def test_offset_moves_every_waypoint_and_nothing_else() -> None:
    """offset() shifts positions for a second drone and keeps holds and limits."""
    spec = MissionSpec.paper_steps()
    moved = spec.offset(0.6, -0.1, 0.2)
    np.testing.assert_allclose(moved.positions_m - spec.positions_m, [[0.6, -0.1, 0.2]] * 4)
    assert [w.hold_s for w in moved.waypoints] == [w.hold_s for w in spec.waypoints]
    assert moved.max_duration_s == spec.max_duration_s
    assert spec.waypoints[1].position_m == (1.0, 0.0, 1.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"position_m": (0.0, 0.0)}, "3 finite numbers"),
        ({"position_m": (0.0, 0.0, float("nan"))}, "3 finite numbers"),
        ({"position_m": (0.0, 0.0, 0.0)}, "above the floor"),
        ({"position_m": (0.0, 0.0, 1.0), "tolerance_m": 0.0}, "tolerance_m"),
        ({"position_m": (0.0, 0.0, 1.0), "hold_s": -1.0}, "hold_s"),
    ],
)
def test_bad_waypoints_raise(kwargs: dict[str, object], message: str) -> None:
    """Waypoint checks its values and names the bad one."""
    with pytest.raises(ValueError, match=message):
        Waypoint(**kwargs)  # type: ignore[arg-type]


def test_bad_missions_raise() -> None:
    """MissionSpec checks the hover shape, empty missions and the time limit."""
    a, b = Waypoint((0.0, 0.0, 1.0), hold_s=20.0), Waypoint((1.0, 0.0, 1.0), hold_s=20.0)
    with pytest.raises(ValueError, match="exactly one waypoint"):
        MissionSpec("h", "hover", (a, b))
    with pytest.raises(ValueError, match="hover_s"):
        MissionSpec("h", "hover", (Waypoint((0.0, 0.0, 1.0), hold_s=3.0),))
    with pytest.raises(ValueError, match="at least one waypoint"):
        MissionSpec("w", "waypoints", ())
    with pytest.raises(ValueError, match="max_duration_s"):
        MissionSpec("w", "waypoints", (a, b), max_duration_s=30.0)


@pytest.mark.parametrize("spec", [MissionSpec.hover(), MissionSpec.paper_steps()])
def test_to_json_round_trip(spec: MissionSpec, tmp_path: Path) -> None:
    """to_json → JSON text → from_json, and → file → load_mission, give the same spec."""
    data = json.loads(json.dumps(spec.to_json()))
    assert MissionSpec.from_json(data) == spec
    path = tmp_path / "mission.json"
    path.write_text(json.dumps(spec.to_json()))
    assert load_mission(path) == spec
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(spec.to_json()))
    assert load_mission(path) == spec


def test_example_files_load() -> None:
    """The shipped examples are the hover and the paper's steps."""
    assert load_mission(EXAMPLES / "hover.yaml") == MissionSpec.hover()
    assert load_mission(EXAMPLES / "waypoints.yaml") == MissionSpec.paper_steps()


def test_name_defaults_to_the_file_name(tmp_path: Path) -> None:
    """A file without a name is named after the file."""
    path = tmp_path / "square.yaml"
    path.write_text("kind: waypoints\nwaypoints:\n  - position_m: [0, 0, 1]\n")
    spec = load_mission(path)
    assert spec.name == "square"
    assert spec.waypoints == (Waypoint((0.0, 0.0, 1.0)),)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "kind: waypoints\nwaypoints:\n  - {position_m: [0, 0, 1]}\n"
            "  - {position_m: [1, 0, 1], hold_s: -2}\n",
            r"field 'waypoints\.1\.hold_s': .*greater than or equal to 0",
        ),
        (
            "kind: waypoints\nwaypoints:\n  - {position_m: [0, 0, 1], speed: 2}\n",
            r"unknown field 'waypoints\.0\.speed' "
            r"\(known: hold_s, move_s, position_m, tolerance_m\)",
        ),
        ("kind: waypoints\nwaypoints:\n  - {position_m: [0, 1]}\n", "waypoints.0.position_m"),
        ("kind: waypoints\nwaypoints:\n  - {position_m: [0, 0, .nan]}\n", "position_m.2"),
        ("kind: waypoints\nwaypoints:\n  - {position_m: [0, 0, -1]}\n", "position_m.*floor"),
        ("kind: circle\nwaypoints:\n  - {position_m: [0, 0, 1]}\n", "field 'kind'"),
        ("kind: waypoints\nwaypoints: []\n", "field 'waypoints'"),
        ("waypoints:\n  - {position_m: [0, 0, 1]}\n", "field 'kind': Field required"),
        (
            "kind: hover\nwaypoints:\n  - {position_m: [0, 0, 1]}\n  - {position_m: [1, 0, 1]}\n",
            "field 'waypoints': a hover mission has exactly one",
        ),
        (
            "kind: hover\nhover_s: 10\nwaypoints:\n  - {position_m: [0, 0, 1], hold_s: 4}\n",
            r"field 'waypoints\.0\.hold_s': .*hover_s",
        ),
        (
            "kind: waypoints\nmax_duration_s: 2\nwaypoints:\n  - {position_m: [0, 0, 1]}\n",
            "max_duration_s",
        ),
        (
            "kind: waypoints\nland_at_end: maybe\nwaypoints: [{position_m: [0, 0, 1]}]\n",
            "field 'land_at_end'",
        ),
        ("- kind: hover\n", "must be a mapping"),
        ("", "empty"),
        ("kind: [hover\n", "not valid YAML"),
    ],
)
def test_bad_files_name_the_field(tmp_path: Path, text: str, message: str) -> None:
    """Every bad mission file gives one InputError naming the file and the field."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        load_mission(path)
    assert str(path) in str(info.value)


def test_missing_file_is_an_input_error() -> None:
    """A missing file is an InputError naming it."""
    with pytest.raises(InputError, match=r"cannot read mission file .*nope\.yaml"):
        load_mission("nope.yaml")


def test_unreadable_file_is_an_input_error(tmp_path: Path) -> None:
    """A directory or non-UTF-8 file is an InputError, not a traceback."""
    with pytest.raises(InputError, match="cannot read mission file"):
        load_mission(tmp_path)
    path = tmp_path / "latin1.yaml"
    path.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(InputError, match="cannot read mission file"):
        load_mission(path)


def test_unknown_key_suggests_the_field(tmp_path: Path) -> None:
    """A misspelt key names the waypoint and the field it probably meant."""
    path = tmp_path / "m.yaml"
    path.write_text("kind: waypoints\nwaypoints:\n  - {position_m: [0, 0, 1], hold: 2}\n")
    with pytest.raises(InputError) as info:
        load_mission(path)
    assert str(info.value) == f"{path}: unknown field 'waypoints.0.hold'; did you mean 'hold_s'?"


def test_yaml_error_names_line_and_column(tmp_path: Path) -> None:
    """A YAML syntax error names the file, line and column, never ``<unicode string>``."""
    path = tmp_path / "m.yaml"
    path.write_text("kind: waypoints\nwaypoints:\n  - {position_m: [0, 0, 1]\n")
    with pytest.raises(InputError, match=r"m\.yaml:4:1: not valid YAML") as info:
        load_mission(path)
    assert "unicode string" not in str(info.value)


def test_an_arena_file_is_not_a_mission(tmp_path: Path) -> None:
    """An arena file passed as the mission says what it looks like."""
    with pytest.raises(InputError, match="not a mission file: looks like an arena file"):
        load_mission(EXAMPLES.parent / "sim.yaml")


def _line_path(n: int = 61) -> FlightPath:
    """3 m along x at 1 m height, through hoops 1 and 2 at x = 1 and x = 2."""
    points = np.c_[np.linspace(0.0, 3.0, n), np.zeros(n), np.ones(n)]
    hoops = (Gate((1.0, 0.0, 1.0), (1, 0, 0), 0.1, 1), Gate((2.0, 0.0, 1.0), (1, 0, 0), 0.1, 2))
    return FlightPath(points, hoops, FollowSpec(speed_m_s=0.4))


def test_a_path_mission_flies_from_the_path_start_to_its_end() -> None:
    """along_path derives the two waypoints: the path's start and its end, held."""
    path = _line_path()
    spec = MissionSpec.along_path(path, hold_s=4.0)
    assert spec.kind == "path"
    start, end = spec.waypoints
    assert start == Waypoint((0.0, 0.0, 1.0), 0.05, 1.0)
    assert end == Waypoint((3.0, 0.0, 1.0), path.follow.end_tolerance_m, 4.0)
    flown = 8.0 + (4.0 + 1.0) + path.duration_s() + 4.0 + 5.0
    assert spec.expected_duration_s() == pytest.approx(flown)
    moved = spec.offset(0.5, 0.0, 0.2)
    assert moved.path is not None
    assert moved.path.start_m == moved.waypoints[0].position_m == (0.5, 0.0, 1.2)
    assert moved.path.gates[1].centre_m == (2.5, 0.0, 1.2)


def test_bad_path_missions_raise() -> None:
    """A path mission needs its path, matching waypoints and time for the path."""
    path = _line_path()
    a, b = Waypoint(path.start_m), Waypoint(path.end_m)
    with pytest.raises(ValueError, match="path: a 'path' mission needs its path"):
        MissionSpec("p", "path", (a, b))
    with pytest.raises(ValueError, match="only a 'path' mission follows a path"):
        MissionSpec("w", "waypoints", (a, b), path=path)
    with pytest.raises(ValueError, match="exactly two"):
        MissionSpec("p", "path", (a,), path=path)
    with pytest.raises(ValueError, match=r"waypoints\.1\.position_m: .* the path's last point"):
        MissionSpec("p", "path", (a, Waypoint((3.0, 0.1, 1.0))), path=path)
    with pytest.raises(ValueError, match="beyond the holds and the path"):
        MissionSpec("p", "path", (a, b), path=path, max_duration_s=8.0)


def test_path_mission_json_round_trip(tmp_path: Path) -> None:
    """A path mission survives to_json → JSON/YAML → load_mission."""
    spec = MissionSpec.along_path(_line_path(), name="hoops", land_at_end=False)
    data = json.loads(json.dumps(spec.to_json()))
    assert MissionSpec.from_json(data) == spec
    path = tmp_path / "hoops.yaml"
    path.write_text(yaml.safe_dump(spec.to_json()))
    assert load_mission(path) == spec


def test_path_mission_file_loads(tmp_path: Path) -> None:
    """kind: path with points, gates and follow; the waypoints are derived when left out."""
    points = [[0.05 * i, 0.0, 1.0] for i in range(61)]
    path = tmp_path / "hoops.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "kind": "path",
                "path": {
                    "points_m": points,
                    "gates": [
                        {"centre_m": [1.5, 0, 1], "normal": [2, 0, 0], "radius_m": 0.1, "id": 4}
                    ],
                    "follow": {"speed_m_s": 0.4, "gate_speed_m_s": 0.2},
                },
            }
        )
    )
    spec = load_mission(path)
    assert spec.name == "hoops"
    assert spec.path is not None
    assert spec.path.length_m == pytest.approx(3.0)
    assert spec.path.gates == (Gate((1.5, 0.0, 1.0), (1.0, 0.0, 0.0), 0.1, 4),)
    assert spec.path.follow == FollowSpec(speed_m_s=0.4, gate_speed_m_s=0.2)
    assert spec.waypoints == MissionSpec.along_path(spec.path).waypoints


_POINTS = "points_m: [[0, 0, 1], [1, 0, 1], [2, 0, 1]]"
_GATE = "{centre_m: [1.5, 0, 1], normal: [1, 0, 0], radius_m: 0.1, id: 1}"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("kind: path\n", "field 'path': a path mission needs its path"),
        (
            f"kind: waypoints\nwaypoints: [{{position_m: [0, 0, 1]}}]\npath: {{{_POINTS}}}\n",
            "field 'path': only a 'path' mission follows a path",
        ),
        ("kind: path\npath: {points_m: [[0, 0, 1]]}\n", r"field 'path\.points_m'"),
        ("kind: path\npath: {points_m: [[0, 0, 1], [1, 0]]}\n", r"field 'path\.points_m\.1'"),
        (
            "kind: path\npath: {points_m: [[0, 0, 1], [1, 0, 1], [1, 0, 1]]}\n",
            r"field 'path': points_m\.1 and points_m\.2 coincide",
        ),
        (
            f"kind: path\npath: {{{_POINTS}, gates: [{{centre_m: [1.5, 0, 1], normal: [0, 0, 0], "
            "radius_m: 0.1, id: 1}]}\n",
            r"field 'path\.gates\.0': normal must not be zero",
        ),
        (
            f"kind: path\npath: {{{_POINTS}, gates: [{{centre_m: [1.5, 0.3, 1], normal: [1, 0, 0], "
            "radius_m: 0.1, id: 1}]}\n",
            r"field 'path': gates\.0 \(id 1\): the path passes 30\.0 cm from the centre",
        ),
        (
            f"kind: path\npath: {{{_POINTS}, gates: [{{centre_m: [1.5, 0, 1], normal: [1, 0, 0], "
            "radius_m: -1, id: 1}]}\n",
            r"field 'path\.gates\.0\.radius_m'",
        ),
        (
            f"kind: path\npath: {{{_POINTS}, gates: [{_GATE}], follow: {{gate_speed_m_s: 0.9}}}}\n",
            r"field 'path\.follow': gate_speed_m_s \(0\.9\) must not exceed speed_m_s",
        ),
        (
            f"kind: path\npath: {{{_POINTS}, follow: {{speed: 0.3}}}}\n",
            r"unknown field 'path\.follow\.speed'",
        ),
        (
            f"kind: path\npath: {{{_POINTS}}}\nwaypoints: [{{position_m: [0, 0, 1]}}]\n",
            "exactly two",
        ),
        (
            f"kind: path\npath: {{{_POINTS}}}\n"
            "waypoints: [{position_m: [0, 0, 1]}, {position_m: [2, 0, 1.5]}]\n",
            r"waypoints\.1\.position_m: .*last point",
        ),
        (
            f"kind: path\nmax_duration_s: 5\npath: {{{_POINTS}}}\n",
            "beyond the holds and the path",
        ),
    ],
)
def test_bad_path_files_name_the_field(tmp_path: Path, text: str, message: str) -> None:
    """Every bad path mission file gives one InputError naming the file and the field."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        load_mission(path)
    assert str(path) in str(info.value)
