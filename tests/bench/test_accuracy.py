"""Localization accuracy on simulator frames: the issue's targets, also through a fisheye lens."""

from __future__ import annotations

import numpy as np
import pytest

from navlab.bench.accuracy import fisheye_camera, measure_case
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
