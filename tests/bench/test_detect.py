"""`navlab bench detect`'s moving sequence: its paths, its fields and re-acquisition."""

from __future__ import annotations

import numpy as np

from navlab.bench.detect import (
    CAMERA_HEIGHT_M,
    HIDDEN_FRAMES,
    OUTER_M,
    _moving_paths,
    circle_path,
    marker_positions,
    moving_sequence,
)
from navlab.vision.camera import CameraModel, project_points


def test_moving_paths_keep_the_papers_apart() -> None:
    """No two markers' papers touch in the image in any frame.

    The sequence times the detector, not occlusion.
    """
    camera = CameraModel.overhead(CAMERA_HEIGHT_M, 640, 480)
    starts = marker_positions(np.random.default_rng(0), 10, 640, 480)
    paths = _moving_paths(camera, starts, 0, 300)
    times = np.arange(300) / 30.0
    centres = []
    for p, (radius, speed, phase) in zip(starts, paths, strict=True):
        centres.append(project_points(camera, circle_path(p, (radius, speed, phase), times)[0]))
        assert 0.0 < radius <= 0.15
        assert 0.0 < speed <= 0.3
    for i in range(len(starts)):
        for j in range(i):
            gap = np.linalg.norm(centres[i] - centres[j], axis=1).min()
            size = OUTER_M * float(camera.fx) / (CAMERA_HEIGHT_M - max(starts[i][2], starts[j][2]))
            assert gap > size


def test_moving_sequence_fields_and_reacquisition() -> None:
    """Per-frame percentiles in order; a hidden marker reported in the frame it reappears.

    Hidden for 1, 5 or 30 frames.
    """
    camera = CameraModel.overhead(CAMERA_HEIGHT_M, 640, 480)
    starts = marker_positions(np.random.default_rng(0), 10, 640, 480)
    result = moving_sequence(camera, starts, 0, frames=40)
    assert 0.0 < result["whycon_p50_ms"] <= result["whycon_p99_ms"] <= result["whycon_max_ms"]
    assert result["reacquire_frames"] == {str(n): 0 for n in HIDDEN_FRAMES}
