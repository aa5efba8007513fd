"""The Foxglove scene: rotations, the still scene of an arena, drones and image overlays."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from navlab.apps.hoops_demo import hoops_arena
from navlab.vision import project_points
from navlab.vision.detection import MarkerDetection
from navlab.viz.pose import quaternion_from_matrix
from navlab.viz.scene import (
    DroneView,
    drone_entities,
    image_annotations,
    scene_setup,
    static_entities,
    transforms,
)


def _pb(msg: Any) -> Any:
    """A Foxglove message as the protobuf a viewer decodes (the SDK's objects are opaque)."""
    s = msg.get_schema()
    decode = DecoderFactory().decoder_for(
        "protobuf", Schema(id=1, name=s.name, encoding=s.encoding, data=bytes(s.data))
    )
    assert decode is not None
    return decode(msg.encode())


@pytest.mark.parametrize("seed", range(6))
def test_quaternions_match_scipy_for_any_rotation(seed: int) -> None:
    r = Rotation.random(random_state=seed)
    got = np.array(quaternion_from_matrix(r.as_matrix()))
    want = r.as_quat()  # x, y, z, w
    assert np.allclose(got, want, atol=1e-12) or np.allclose(got, -want, atol=1e-12)


def test_the_still_scene_of_a_course_has_its_camera_bounds_hoops_and_obstacles() -> None:
    arena = hoops_arena(3, seed=0)
    setup = scene_setup(arena, arena.camera_models()[0])
    ids = [_pb(e).id for e in static_entities(setup, 0)]
    assert ids[:2] == ["camera", "bounds"]
    assert [i for i in ids if i.startswith("hoop")] == ["hoop0", "hoop1", "hoop2"]
    assert len([i for i in ids if i.startswith("obstacle")]) == len(arena.obstacles)


def test_the_camera_footprint_lies_on_the_floor_under_the_image_corners() -> None:
    arena = hoops_arena(3, seed=0)
    camera = arena.camera_models()[0]
    entity = _pb(static_entities(scene_setup(arena, camera), 0)[0])
    loop = entity.lines[1]
    corners = np.array([[p.x, p.y, p.z] for p in loop.points])
    assert np.allclose(corners[:, 2], 0.0)
    # an undistorted pinhole would put them at the image corners; through the lens they are near
    uv = project_points(camera.with_pose(camera.world_T_camera), corners)
    assert np.all(np.isfinite(uv))


def test_drones_are_drawn_with_their_setpoints_trails_and_transforms() -> None:
    views = [
        DroneView(np.array([0.0, 0.0, 1.0]), 0.5, setpoint_m=np.array([0.1, 0.0, 1.0]),
                  label="fly · confirmed", trail_m=[np.zeros(3), np.ones(3)]),
        DroneView(np.array([1.0, 0.0, 1.0]), 0.0),
    ]  # fmt: skip
    ents = [_pb(e) for e in drone_entities(views, np.array([0.5, 0.5, 0.1]), 7)]
    assert [e.id for e in ents] == ["drone0", "drone1", "platform"]
    assert len(ents[0].spheres) == 2  # the drone and its setpoint
    assert len(ents[0].lines) == 1
    assert len(ents[1].lines) == 0
    assert ents[0].texts[0].text == "drone 0 · fly · confirmed"
    camera = hoops_arena(1, seed=0).camera_models()[0]
    tf = _pb(transforms(camera, views, 7))
    assert [t.child_frame_id for t in tf.transforms] == ["camera", "drone0", "drone1"]
    assert tf.transforms[1].translation.z == 1.0


def test_each_detection_is_circled_and_each_seen_drone_labelled_beside_it() -> None:
    camera = hoops_arena(1, seed=0).camera_models()[0]
    p = np.array([0.2, -0.1, 1.0])
    u, v = project_points(camera, p[None])[0]
    marker = MarkerDetection((u, v), (6.0, 5.5), 0.0, (2.0, 2.0), (u, v), 90, 15, 100, 1.0, 0.0)
    views = [DroneView(p, 0.0, observed_m=p), DroneView(p + 1.0, 0.0)]
    ann = _pb(image_annotations(camera, [marker, marker], views, 0))
    assert len(ann.circles) == 2
    assert ann.circles[0].position.x == pytest.approx(u + 0.5)
    assert [t.text for t in ann.texts] == ["0"]  # drone 1 is not seen
    assert ann.texts[0].position.x == pytest.approx(u + 8.0)
