"""The course in an arena file: tag bindings, their defaults, and the checks of load_arena."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from navlab.config import ArenaConfig, load_arena
from navlab.course import HOOP_TAG_BEFORE_M, HoopConfig, ObstacleConfig, TagConfig
from navlab.errors import InputError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _arena(tmp_path: Path, **course: object) -> Path:
    data = yaml.safe_load((EXAMPLES / "hoops.yaml").read_text())
    data.pop("mission")
    data.update(course)
    path = tmp_path / "arena.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_hoops_tag_lies_on_the_floor_before_it_and_the_sim_draws_it_there() -> None:
    hoop = HoopConfig(centre_m=(1.0, 0.5, 1.0), yaw_deg=30.0, tag=TagConfig(id=4))
    arena = ArenaConfig(hoops=(hoop,))
    tag = arena.world_spec().hoops[0].tag
    assert tag is not None
    assert tag.id == 4
    assert tag.dictionary == "4X4_50"
    back = HOOP_TAG_BEFORE_M
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))
    assert tag.centre_m == pytest.approx((1.0 - back * c, 0.5 - back * s, 0.0))
    assert tag.yaw_rad == pytest.approx(math.radians(30.0))
    assert arena.tag_heights_m() == {4: pytest.approx(0.0)}


def test_an_offset_tag_locates_its_object_back() -> None:
    tag = TagConfig(id=2, offset_m=(0.3, -0.1, -0.5), yaw_deg=90.0)
    hoop = HoopConfig(centre_m=(0.2, -0.4, 1.1), yaw_deg=-45.0, tag=tag)
    mount = hoop.mount(0)
    assert mount is not None
    centre, yaw = mount.tag_pose(hoop.centre_m, hoop.yaw_rad)
    assert centre[2] == pytest.approx(1.6)
    back, back_yaw = mount.object_pose(centre, yaw)
    assert back == pytest.approx(hoop.centre_m)
    assert back_yaw == pytest.approx(hoop.yaw_rad)
    assert math.dist(centre[:2], hoop.centre_m[:2]) == pytest.approx(math.hypot(0.3, 0.1))


def test_obstacles_need_their_dimensions() -> None:
    box = ObstacleConfig(shape="box", centre_m=(0, 0), size_m=(0.3, 0.2), height_m=1.0)
    assert box.footprint_m == (0.3, 0.2)
    with pytest.raises(ValueError, match="a cylinder needs radius_m"):
        ObstacleConfig(centre_m=(0, 0), height_m=1.0)
    with pytest.raises(ValueError, match="a box needs size_m"):
        ObstacleConfig(shape="box", centre_m=(0, 0), height_m=1.0)


def test_the_example_course_loads(tmp_path: Path) -> None:
    arena = load_arena(_arena(tmp_path))
    assert len(arena.hoops) == 3
    assert [m.tag_id for m in arena.tag_mounts()] == [1, 2, 3, 10, 11]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"hoops": [{"centre_m": [0, 0, 1], "inner_radius_m": 0.1, "tag": {"id": 1}}]},
         r"hoops\[0\].inner_radius_m 0.1 m is not larger than the drone's radius plus margin"),
        ({"hoops": [{"centre_m": [1.6, 0, 1], "tag": {"id": 1}}]},
         r"hoops\[0\]: its exit point \(1.95, 0.00, 1.00\) m is outside the plan bounds"),
        ({"hoops": [{"centre_m": [0, 0, 1], "tag": {"id": 1}},
                    {"centre_m": [0.8, 0, 1], "tag": {"id": 1}}]},
         r"hoops\[1\].tag.id 1 is already bound to hoops\[0\]"),
        ({"obstacles": [{"centre_m": [0, 0], "radius_m": 0.1, "height_m": 1, "tag": {"id": 3}}]},
         r"obstacles\[0\].tag.id 3 is already bound to hoops\[2\]"),
        ({"hoops": [{"centre_m": [0, 0, 1], "tag": {"id": 60}}]}, r"not in 4X4_50 \(ids 0..49\)"),
        ({"aruco_dictionary": "4X4_5"}, "is not an OpenCV ArUco dictionary"),
        ({"plan": {"order": [0, 5]}}, r"plan.order \[0, 5\] names hoop 5"),
    ],
)  # fmt: skip
def test_a_course_that_cannot_be_flown_is_one_message(
    tmp_path: Path, change: dict[str, object], message: str
) -> None:
    with pytest.raises(InputError, match=message):
        load_arena(_arena(tmp_path, **change))
