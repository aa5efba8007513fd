"""Camera detections as anisotropic world-frame measurements."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navlab.estimate.measurement import CameraMeasurement, bearing_sigma_rad, camera_measurement


def _reference_covariance(b: np.ndarray, r: float, sigma_r: float, sigma_b: float) -> np.ndarray:
    """The textbook form σ_r² b bᵀ + (r σ_b)² (I − b bᵀ), written for clarity."""
    b = b / np.linalg.norm(b)
    along = np.outer(b, b)
    out: np.ndarray = sigma_r**2 * along + (r * sigma_b) ** 2 * (np.eye(3) - along)
    return out


def _bearings() -> list[np.ndarray]:
    """Straight down, along the axes, and a sweep of slanted rays."""
    rays = [np.array(v, dtype=float) for v in ((0, 0, -1), (1, 0, 0), (0, 1, 0), (0, 0, 1))]
    for tilt in np.radians([5.0, 20.0, 35.0, 50.0]):
        for az in np.radians([0.0, 60.0, 135.0, 250.0]):
            rays.append(
                np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), -1.0])
            )
    return rays


@pytest.mark.parametrize("b", _bearings(), ids=lambda b: np.array2string(b, precision=2))
def test_covariance_is_long_along_the_ray_and_thin_across(b: np.ndarray) -> None:
    """Eigenvalues are (rσ_b)², (rσ_b)², σ_r²; the largest eigenvector is the ray."""
    r, sigma_r, sigma_b = 2.4, 0.02, 2e-4
    m = camera_measurement(1.0, [0.3, -0.2, 1.1], 3.0 * b, r, sigma_r, bearing_sigma_rad=sigma_b)
    cov = m.covariance_m2
    np.testing.assert_array_equal(cov, cov.T)
    values, vectors = np.linalg.eigh(cov)
    across = (r * sigma_b) ** 2
    np.testing.assert_allclose(values, [across, across, sigma_r**2], rtol=1e-9, atol=1e-18)
    unit = b / np.linalg.norm(b)
    assert abs(float(vectors[:, 2] @ unit)) == pytest.approx(1.0, abs=1e-12)
    assert values.min() > 0.0
    np.testing.assert_allclose(
        cov, _reference_covariance(b, r, sigma_r, sigma_b), rtol=1e-9, atol=1e-18
    )
    assert m.bearing_world is not None
    np.testing.assert_allclose(m.bearing_world, unit, atol=1e-15)


def test_fields_are_carried_over() -> None:
    """Time, position, id and range σ come through unchanged."""
    m = camera_measurement(
        3.25, (1.0, 2.0, 0.5), (0, 0, -2), 2.0, 0.015, bearing_sigma_rad=1e-4, marker_id=7
    )
    assert m.t_s == 3.25
    np.testing.assert_array_equal(m.position_m, [1.0, 2.0, 0.5])
    assert m.marker_id == 7
    assert m.range_sigma_m == 0.015
    assert m.position_m.shape == (3,)
    assert m.covariance_m2.shape == (3, 3)


def test_bearing_sigma_from_focal_length() -> None:
    """σ_b = σ_c / f, with the default centre error of 0.05 px."""
    assert bearing_sigma_rad(500.0) == pytest.approx(1e-4)
    assert bearing_sigma_rad(400.0, 0.08) == pytest.approx(2e-4)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"range_m": 0.0}, "range_m"),
        ({"range_m": math.nan}, "range_m"),
        ({"range_sigma_m": -0.01}, "range_sigma_m"),
        ({"bearing_sigma_rad": 0.0}, "bearing_sigma_rad"),
        ({"bearing_world": (0.0, 0.0, 0.0)}, "bearing_world"),
        ({"bearing_world": (0.0, 1.0)}, "bearing_world"),
        ({"position_world_m": (0.0, math.inf, 1.0)}, "position_world_m"),
        ({"t_s": math.nan}, "t_s"),
    ],
)
def test_camera_measurement_rejects_bad_input(kwargs: dict[str, object], match: str) -> None:
    """Each bad argument raises ValueError naming it."""
    args: dict[str, object] = {
        "t_s": 0.0,
        "position_world_m": (0.0, 0.0, 1.0),
        "bearing_world": (0.0, 0.0, -1.0),
        "range_m": 2.0,
        "range_sigma_m": 0.02,
        "bearing_sigma_rad": 2e-4,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        camera_measurement(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("cov", "match"),
    [
        (np.eye(2), "shape"),
        (np.diag([1e-4, 0.0, 1e-4]), "positive diagonal"),
        (np.array([[1e-4, 1e-5, 0], [0, 1e-4, 0], [0, 0, 1e-4]]), "symmetric"),
        (np.full((3, 3), math.nan), "finite"),
    ],
)
def test_measurement_checks_its_covariance(cov: np.ndarray, match: str) -> None:
    """A covariance of the wrong shape, non-positive diagonal or asymmetric is refused."""
    with pytest.raises(ValueError, match=f"covariance_m2 must .*{match}"):
        CameraMeasurement(0.0, np.zeros(3), cov)


def test_measurement_from_a_plain_covariance() -> None:
    """A measurement can be given by position and covariance alone (no ray)."""
    m = CameraMeasurement(0.5, [0.0, 0.0, 1.0], np.eye(3) * 1e-4, marker_id=None)  # type: ignore[arg-type]
    assert m.bearing_world is None
    assert m.range_sigma_m == 0.0
    assert isinstance(m.position_m, np.ndarray)
    with pytest.raises(ValueError, match="marker_id"):
        CameraMeasurement(0.5, np.zeros(3), np.eye(3), marker_id=-1)
    with pytest.raises(ValueError, match="bearing_world must be a unit vector"):
        CameraMeasurement(0.5, np.zeros(3), np.eye(3), bearing_world=np.array([0.0, 0.0, 2.0]))
