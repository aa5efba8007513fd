"""Localization accuracy on simulator frames and on frames of the second, ray-cast renderer.

The simulator's cases also run through a fisheye lens.
"""

from __future__ import annotations

import numpy as np
import pytest

from navlab.bench.accuracy import fisheye_camera, measure_case, measure_raycast
from navlab.vision.camera import CameraModel, DistortionModel


@pytest.mark.parametrize(
    "camera",
    [
        pytest.param(fisheye_camera(), id="equidistant"),
        pytest.param(
            CameraModel.overhead(3.0, 640, 480, distortion=DistortionModel.EQUIDISTANT),
            id="ideal-equidistant",
        ),
    ],
)
def test_fisheye_accuracy_of_55mm_markers_at_2m(camera: CameraModel) -> None:
    """55/20 mm markers 2 m below a fisheye camera: mean horizontal <= 5 mm, mean z <= 3 cm."""
    case = measure_case("fisheye", 0.055, 0.020, frames=10, seed=5, camera=camera, height_m=1.0)
    assert case.samples >= 80
    assert case.detected >= 0.95 * case.samples
    horizontal = np.hypot(case.errors_m[:, 0], case.errors_m[:, 1])
    assert float(horizontal.mean()) <= 0.005
    assert float(np.abs(case.errors_m[:, 2]).mean()) <= 0.03
    assert np.allclose(case.depth_m, 2.0)


@pytest.mark.parametrize("blur_px", [0.5, 1.0, 1.5])
def test_range_is_unbiased_on_second_renderer_frames(blur_px: float) -> None:
    """Ray-cast frames (not our renderer) of 55 mm markers at 1–2.5 m, fx 380 px.

    The range bias stays within ±0.3 % at every blur; the mean depth error within
    10 mm up to σ 1 px.
    """
    case = measure_raycast(blur_px, frames=4, seed=11)
    assert case["samples"] == 48
    assert case["detected_pct"] >= (85.0 if blur_px > 1.0 else 99.0)
    assert abs(case["range_bias_pct"]) <= 0.3
    if blur_px <= 1.0:
        assert case["depth_mean_m"] <= 0.010
    assert case["horizontal_mean_m"] <= 0.001
