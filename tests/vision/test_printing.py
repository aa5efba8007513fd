"""Printable markers come out at true size."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from navlab.errors import InputError
from navlab.vision.printing import save_marker


def test_png_marker_is_true_size(tmp_path: Path) -> None:
    """At 600 dpi a 122 mm ring spans 122/25.4·600 ≈ 2882 px, with a white centre."""
    path = save_marker(tmp_path / "m.png", outer_m=0.122, inner_m=0.050, dpi=600)
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert image is not None
    dark = image < 128
    rows = np.flatnonzero(dark.any(axis=1))
    cols = np.flatnonzero(dark[rows[0] : rows[0] + int(0.122 / 0.0254 * 600)].any(axis=0))
    width_px = cols[-1] - cols[0] + 1
    assert width_px == pytest.approx(0.122 / 0.0254 * 600, rel=0.01)
    cy = rows[0] + width_px // 2
    cx = (cols[0] + cols[-1]) // 2
    assert image[cy, cx] > 200  # the white inner disc


def test_pdf_marker(tmp_path: Path) -> None:
    """A PDF is written (vector) and bad arguments are refused."""
    path = save_marker(tmp_path / "m.pdf", outer_m=0.055, inner_m=0.020)
    assert path.read_bytes().startswith(b"%PDF")
    with pytest.raises(InputError, match=r"\.pdf or \.png"):
        save_marker(tmp_path / "m.svg")
    with pytest.raises(InputError, match="smaller than --outer"):
        save_marker(tmp_path / "m.png", outer_m=0.05, inner_m=0.06)
