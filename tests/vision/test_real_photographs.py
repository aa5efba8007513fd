"""The detector on photographs taken with real cameras (``shared/data/real_whycon``).

Webcams, phones and a DSLR; one plain WhyCon marker each, real blur, JPEG, noise, glare,
uneven light and oblique views. The centres in the data's README are those of the white
disc (an ellipse fit by eye), good to ±3 px: the detection's white centre must lie
within 3 px, its outer ellipse's centre within 1 % of the image width (perspective moves
an oblique marker's outer centre off its inner one), and nothing else may be reported.
The photographs are read from the shared data folder, never copied into the project.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import cv2
import numpy as np
import pytest

from navlab.vision import WhyconDetector, detect_markers

DATA = Path(
    os.environ.get(
        "NAVLAB_REAL_WHYCON", Path(__file__).resolve().parents[3] / "shared/data/real_whycon"
    )
)
PHOTOS = {  # file: centre (u, v) from the data's README, px
    "lrse_fork_0000.png": (877.0, 452.0),
    "lrse_fork_0001.png": (639.0, 402.0),
    "pb5492_1.jpeg": (404.0, 330.0),
    "pb5492_2.jpeg": (376.0, 242.0),
    "pb5492_HGJ_0541.jpg": (607.0, 126.0),
    "uzgit_drone_in_flight.png": (437.0, 445.0),
}
HARD = {
    "uzgit_drone_in_flight.png": "a ring seen at about 70° whose dark ring touches dark grass "
    "(the paper is folded at one end): no segmentation separates it, and the concentric "
    "profile model does not hold at that obliquity",
}

pytestmark = pytest.mark.skipif(
    not DATA.is_dir(), reason=f"the shared real photographs are not at {DATA}"
)


def _grey(name: str) -> np.ndarray:
    image = cv2.imread(str(DATA / name), cv2.IMREAD_GRAYSCALE)
    assert image is not None, name
    return image


def _params() -> list[object]:
    return [
        pytest.param(name, marks=pytest.mark.xfail(strict=True, reason=HARD[name]))
        if name in HARD
        else name
        for name in PHOTOS
    ]


@pytest.mark.parametrize("name", _params())
def test_each_photograph_gives_its_marker_and_nothing_else(name: str) -> None:
    """Stateless and tracking detectors find exactly the one marker, where it is."""
    image = _grey(name)
    centre = PHOTOS[name]
    for found in (detect_markers(image), WhyconDetector().detect(image)):
        assert len(found) == 1
        (det,) = found
        assert math.dist(det.inner_center_px, centre) <= 3.0
        assert math.dist(det.center_px, centre) <= max(3.0, 0.01 * image.shape[1])


def test_photographs_are_tracked_over_frames() -> None:
    """The same photograph as a still video: tracked, the same centre to 0.05 px."""
    image = _grey("lrse_fork_0001.png")
    detector = WhyconDetector()
    first = detector.detect(image)
    for _ in range(5):
        again = detector.detect(image)
    assert len(first) == len(again) == 1
    assert again[0].tracked
    assert math.dist(again[0].center_px, first[0].center_px) < 0.05


def test_navlab_detect_json_on_a_photograph(tmp_path: Path) -> None:
    """``navlab detect FILE --json`` reports the marker (the command users run)."""
    from typer.testing import CliRunner

    from navlab.cli import app

    runner = CliRunner()
    result = runner.invoke(app, ["detect", str(DATA / "lrse_fork_0000.png"), "--json"])
    assert result.exit_code == 0, result.output
    frames = json.loads(result.stdout)["frames"]
    (marker,) = frames[0]["markers"]
    assert math.dist(marker["center_px"], PHOTOS["lrse_fork_0000.png"]) < 3.0
