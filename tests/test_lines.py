"""Printed lines: shapes, arc length, projection onto the right branch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.lines import ClosedPath


def test_circle_length_and_pose() -> None:
    line = ClosedPath.circle(1.0, n=720).geometry()
    assert line.length_m == pytest.approx(2 * math.pi, rel=1e-4)
    x, y, yaw = line.pose(0.5 * math.pi)
    assert (x, y) == pytest.approx((0.0, 1.0), abs=1e-3)
    assert abs(math.cos(yaw) + 1.0) < 1e-3


def test_ellipse_and_figure8_bounds() -> None:
    e = ClosedPath.ellipse(0.9, 0.6, centre=(0.1, 0.0)).geometry()
    assert e.bounds_m() == pytest.approx((-0.8, -0.6, 1.0, 0.6), abs=1e-3)
    f = ClosedPath.figure8(0.9, 0.45).geometry()
    x0, y0, x1, y1 = f.bounds_m()
    assert (x0, x1) == pytest.approx((-0.9, 0.9), abs=1e-3)
    assert (y0, y1) == pytest.approx((-0.45, 0.45), abs=2e-3)
    assert f.min_turn_radius_m() > 0.1


def test_spline_passes_its_points() -> None:
    pts = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    path = ClosedPath.spline(pts, per_segment=10)
    got = np.asarray(path.points_m)
    for p in pts:
        assert np.min(np.hypot(*(got - p).T)) < 1e-9


def test_projection_stays_on_its_branch_at_the_figure8_crossing() -> None:
    line = ClosedPath.figure8(0.9, 0.45).geometry()
    # the crossing is at the origin, visited twice; near each visit the window decides
    crossings = [
        s for s in np.linspace(0, line.length_m, 2000) if np.hypot(*line.position(s)) < 0.003
    ]
    first = crossings[0]
    second = next(s for s in crossings if abs(s - first) > 0.5)
    for near in (first, second):
        s, offset = line.project(np.array([0.0, 0.002]), near_s_m=near, window_m=0.3)
        assert abs((s - near + line.length_m / 2) % line.length_m - line.length_m / 2) < 0.05
        assert abs(offset) < 0.005


def test_bad_path_is_refused() -> None:
    with pytest.raises(ValueError, match="at least 3"):
        ClosedPath(((0.0, 0.0), (1.0, 0.0)))
