"""Circle pose from the ellipse: recover known circles from their exact projections."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.vision.geometry import (
    circle_poses_from_conic,
    conic_from_ellipse,
    ellipse_points,
    fit_conic,
)


def _circle_image(centre: np.ndarray, normal: np.ndarray, radius: float, n: int = 64) -> np.ndarray:
    """Normalised image coordinates of points on a 3D circle (camera frame)."""
    normal = normal / np.linalg.norm(normal)
    ref = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, ref)
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    s = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = centre + radius * (np.cos(s)[:, None] * u + np.sin(s)[:, None] * w)
    return np.asarray(pts[:, :2] / pts[:, 2:3])


@pytest.mark.parametrize("tilt_deg", [0.0, 5.0, 15.0, 30.0, 45.0, 60.0])
def test_recovers_position_and_normal(tilt_deg: float) -> None:
    """One of the two solutions is the true pose, to numerical precision, across tilts."""
    rng = np.random.default_rng(int(tilt_deg))
    for _ in range(10):
        centre = np.array([rng.uniform(-0.8, 0.8), rng.uniform(-0.6, 0.6), rng.uniform(0.5, 3.0)])
        az = rng.uniform(0, 2 * np.pi)
        t = math.radians(tilt_deg)
        normal = np.array([math.sin(t) * math.cos(az), math.sin(t) * math.sin(az), -math.cos(t)])
        if normal @ centre >= 0.0:
            continue  # the camera would see the back of the marker
        q = fit_conic(_circle_image(centre, normal, 0.061))
        a, b = circle_poses_from_conic(q, 0.061)
        errors = [np.linalg.norm(c.position_m - centre) for c in (a, b)]
        best = (a, b)[int(np.argmin(errors))]
        assert min(errors) < 1e-9 * np.linalg.norm(centre) + 1e-12
        assert np.allclose(best.normal, normal / np.linalg.norm(normal), atol=1e-7)


def test_fronto_parallel_solutions_coincide() -> None:
    """A circle facing the camera gives two identical solutions along the optical axis."""
    q = fit_conic(_circle_image(np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, -1.0]), 0.05))
    a, b = circle_poses_from_conic(q, 0.05)
    assert np.allclose(a.position_m, [0, 0, 2.0])
    assert np.allclose(b.position_m, [0, 0, 2.0])
    assert np.allclose(a.normal, [0, 0, -1.0], atol=1e-6)


def test_conic_from_ellipse_matches_fit() -> None:
    """The analytic conic of an ellipse equals the conic fitted to its points (up to scale)."""
    q1 = conic_from_ellipse((320.2, 240.7), (30.0, 12.5), 0.6)
    q2 = fit_conic(ellipse_points((320.2, 240.7), (30.0, 12.5), 0.6, n=40))
    q1 = q1 / np.linalg.norm(q1)
    assert np.allclose(q1, q2, atol=1e-9) or np.allclose(q1, -q2, atol=1e-9)


def test_not_an_ellipse_raises() -> None:
    """A hyperbola cannot be a circle seen from the front."""
    with pytest.raises(ValueError, match="not a real ellipse"):
        circle_poses_from_conic(np.diag([1.0, -1.0, -1.0]), 0.05)
    with pytest.raises(ValueError, match="at least 5"):
        fit_conic(np.zeros((4, 2)))
