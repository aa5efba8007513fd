"""Extrinsic calibration and the z-correction fit, end to end on rendered frames."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from navlab.apps.calibrate import calibrate_extrinsics, fit_z_correction
from navlab.config import CameraConfig
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import DiscMarker, MarkerKind, Scene
from navlab.vision.calibration import read_extrinsics, write_camera_info

REFS = [(-1.0, -0.7), (1.1, -0.8), (1.0, 0.75), (-1.1, 0.7), (0.2, 0.1)]


def test_extrinsics_recover_the_camera_pose(tmp_path: Path) -> None:
    """Five floor markers give world_T_camera within 2 cm and 0.5° of the truth."""
    camera = CameraConfig(
        width=640, height=480, height_m=2.8, position_m=(0.15, -0.1), yaw_deg=12.0
    ).model()
    renderer = Renderer(camera, RenderOptions())
    rng = np.random.default_rng(4)
    scene = Scene(
        markers=tuple(
            DiscMarker(
                k, np.array([x, y, 0.0005]), outer_m=0.122, inner_m=0.050, kind=MarkerKind.REFERENCE
            )
            for k, (x, y) in enumerate(REFS)
        )
    )
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(3):
        cv2.imwrite(str(folder / f"f{i}.png"), renderer.render(scene, rng).image)
    calib = write_camera_info(camera, tmp_path / "camera.yaml")
    refs = tmp_path / "refs.yaml"
    refs.write_text(
        yaml.safe_dump({"reference_markers": [{"position_m": [x, y]} for x, y in reversed(REFS)]})
    )
    out = tmp_path / "pose.yaml"
    result = calibrate_extrinsics(str(folder), calib, refs, out, outer_m=0.122, inner_m=0.050)
    pose = read_extrinsics(out)
    truth = camera.world_T_camera
    assert pose[:3, 3] == pytest.approx(truth[:3, 3], abs=0.02)
    angle = math.degrees(
        math.acos(np.clip((np.trace(pose[:3, :3].T @ truth[:3, :3]) - 1) / 2, -1, 1))
    )
    assert angle < 0.5
    assert result["residual_rms_m"] < 0.01
    # the file is the plain YAML dump of the result, as it was before ExtrinsicsFile
    doc = {k: result[k] for k in ("world_T_camera", "residual_rms_m", "residuals_m", "markers")}
    assert out.read_text() == yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def test_zfit_reports_before_and_after(tmp_path: Path) -> None:
    """A marker at constant height: the fitted surface does not make z worse."""
    camera = CameraConfig(width=640, height=480, height_m=3.0).model()
    renderer = Renderer(camera, RenderOptions())
    rng = np.random.default_rng(6)
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(16):
        x, y = rng.uniform(-1.2, 1.2), rng.uniform(-0.8, 0.8)
        marker = DiscMarker(0, np.array([x, y, 1.0]), outer_m=0.122, inner_m=0.050)
        cv2.imwrite(
            str(folder / f"f{i:02d}.png"), renderer.render(Scene(markers=(marker,)), rng).image
        )
    calib = write_camera_info(camera.with_pose(np.eye(4)), tmp_path / "camera.yaml")
    pose = tmp_path / "pose.yaml"
    pose.write_text(yaml.safe_dump({"world_T_camera": camera.world_T_camera.tolist()}))
    result = fit_z_correction(
        str(folder), calib, pose, 1.0, tmp_path / "z.yaml", outer_m=0.122, inner_m=0.050
    )
    assert result["readings"] >= 14
    assert result["z_mean_abs_before_m"] < 0.02
    assert result["z_mean_abs_after_m"] <= result["z_mean_abs_before_m"] + 1e-9
