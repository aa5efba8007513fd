"""Landmarks located from tags: the mount's inverse, the survey's average, frozen."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.estimate.landmarks import LandmarkSurvey, TagMount, wrap_angle
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import Scene, aruco_patch, rotation_from_normal
from navlab.vision.aruco import ArucoConfig, TagDetector
from navlab.vision.camera import CameraModel


def test_wrap_angle() -> None:
    assert wrap_angle(3.0 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-0.5) == pytest.approx(-0.5)


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5, math.pi])
def test_mount_round_trip(yaw: float) -> None:
    mount = TagMount(3, 0.15, (0.2, 0.1, -0.4), 0.7)
    tag, tag_yaw = mount.tag_pose((1.0, -1.0, 1.0), yaw)
    obj, obj_yaw = mount.object_pose(tag, tag_yaw)
    assert obj == pytest.approx((1.0, -1.0, 1.0))
    assert math.cos(obj_yaw - yaw) == pytest.approx(1.0)
    assert mount.plane_height_m(1.0) == pytest.approx(1.4)


def test_bad_mounts() -> None:
    with pytest.raises(ValueError, match="size_m"):
        TagMount(1, 0.0)
    with pytest.raises(ValueError, match="kind"):
        TagMount(1, 0.1, kind="door")


def test_survey_averages_rendered_tags_and_freezes() -> None:
    camera = CameraModel.overhead(3.0, hfov_rad=math.radians(95.0))
    yaw = math.radians(37.0)
    scene = Scene(
        patches=(
            aruco_patch("DICT_4X4_50", 5, 0.15, (0.6, -0.4, 1.3),
                        rotation_from_normal((0, 0, 1), yaw_rad=yaw)),
            aruco_patch("DICT_4X4_50", 9, 0.15, (-0.5, 0.5, 0.0)),
        )
    )  # fmt: skip
    renderer = Renderer(camera, RenderOptions(noise_sigma_dn=2.0))
    rng = np.random.default_rng(1)
    mount = TagMount(5, 0.15, (0.0, 0.0, -0.3), 0.0, "hoop", 0)
    survey = LandmarkSurvey([mount], camera, {5: 1.3})
    detector = TagDetector(ArucoConfig("4X4_50"))
    for _ in range(10):
        assert survey.add(detector.detect(renderer.render(scene, rng).image)) == 1
    assert survey.unbound == {9}
    found = survey.freeze()[5]
    assert found.frames == 10
    assert math.dist(found.tag_position_m, (0.6, -0.4, 1.3)) < 0.005
    assert found.position_m[2] == pytest.approx(1.0)
    assert abs(math.degrees(wrap_angle(found.yaw_rad - yaw))) < 1.0
    assert survey.frozen
    assert survey.add(()) == 0


def test_a_tag_bound_twice_is_refused() -> None:
    camera = CameraModel.overhead(3.0)
    with pytest.raises(ValueError, match="bound twice"):
        LandmarkSurvey([TagMount(1, 0.1), TagMount(1, 0.1)], camera, {1: 0.0})
