r"""Camera detections as world-frame measurements: a precise bearing plus a noisy range.

A WhyCon marker's image centre fixes its bearing to a small fraction of a pixel, while
its range comes from its apparent size and is about a hundred times worse (see
"What the camera really measures" in ``DESIGN.md``). :func:`camera_measurement` turns
one located marker into a :class:`CameraMeasurement` whose covariance is long along
the ray and thin across it,

.. math::

    \Sigma = \sigma_r^2\, b b^\top + (r \sigma_b)^2 (I - b b^\top),

so a filter that fuses it with the drone's altitude slides the point along its ray
instead of treating the three coordinates as equally good.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CameraMeasurement",
    "bearing_sigma_rad",
    "camera_measurement",
    "measurement_covariances",
]

FloatArray = NDArray[np.float64]


def _finite(name: str, value: float) -> float:
    """``value`` as a float, or ValueError naming ``name`` if it is not finite."""
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value}")
    return out


def _positive(name: str, value: float) -> float:
    """``value`` as a float, or ValueError naming ``name`` if it is not finite and > 0."""
    out = float(value)
    if not (math.isfinite(out) and out > 0.0):
        raise ValueError(f"{name} must be a finite positive number, got {value}")
    return out


def _vector3(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a finite float array of shape (3,), or ValueError naming ``name``."""
    out = np.array(value, dtype=np.float64)
    if out.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {out.shape}")
    x, y, z = out.tolist()
    if not math.isfinite(x + y + z):
        raise ValueError(f"{name} must be finite, got {out}")
    return out


@dataclass(frozen=True, slots=True)
class CameraMeasurement:
    """One marker position measured by a camera, in the world frame.

    Attributes
    ----------
    t_s : float
        Capture time (exposure midpoint) on the pipeline's clock, s.
    position_m : ndarray of shape (3,)
        Marker centre in the world frame (z up), m.
    covariance_m2 : ndarray of shape (3, 3)
        Covariance of ``position_m`` in the world frame, m². Symmetric positive
        definite (only symmetry and a positive diagonal are checked).
    marker_id : int or None
        Decoded WhyCode id, None for a plain WhyCon marker or an undecoded one.
    bearing_world : ndarray of shape (3,) or None
        Unit ray from the camera to the marker in the world frame, when the
        measurement came from :func:`camera_measurement` (lets a filter rescale the
        range part alone); None for a measurement given by its covariance only.
    range_sigma_m : float
        1σ range error, m, when ``bearing_world`` is given (0.0 otherwise).

    Raises
    ------
    ValueError
        A field has the wrong shape, is not finite, or the covariance is not symmetric
        with a positive diagonal; the message names the field.
    """

    t_s: float
    position_m: FloatArray
    covariance_m2: FloatArray
    marker_id: int | None = None
    bearing_world: FloatArray | None = None
    range_sigma_m: float = 0.0

    def __post_init__(self) -> None:
        # Cheap scalar checks: this runs once per detection per frame.
        object.__setattr__(self, "t_s", _finite("t_s", self.t_s))
        object.__setattr__(self, "position_m", _vector3("position_m", self.position_m))
        cov = np.array(self.covariance_m2, dtype=np.float64)
        if cov.shape != (3, 3):
            raise ValueError(f"covariance_m2 must have shape (3, 3), got {cov.shape}")
        (a, b, c), (d, e, f), (g, h, i) = cov.tolist()
        if not math.isfinite(a + b + c + d + e + f + g + h + i):
            raise ValueError("covariance_m2 must be finite")
        if not (a > 0.0 and e > 0.0 and i > 0.0):
            raise ValueError(f"covariance_m2 must have a positive diagonal, got {(a, e, i)}")
        tol = 1e-9 * max(a, e, i)
        if abs(b - d) > tol or abs(c - g) > tol or abs(f - h) > tol:
            raise ValueError("covariance_m2 must be symmetric")
        object.__setattr__(self, "covariance_m2", cov)
        if self.bearing_world is not None:
            u = _vector3("bearing_world", self.bearing_world)
            norm2 = float(u @ u)
            if abs(norm2 - 1.0) > 1e-6:
                raise ValueError(f"bearing_world must be a unit vector, got norm {norm2**0.5}")
            object.__setattr__(self, "bearing_world", u)
        sigma = float(self.range_sigma_m)
        if not (math.isfinite(sigma) and sigma >= 0.0):
            raise ValueError(f"range_sigma_m must be finite and >= 0, got {self.range_sigma_m}")
        object.__setattr__(self, "range_sigma_m", sigma)
        mid = self.marker_id
        if mid is not None and (isinstance(mid, bool) or not isinstance(mid, int) or mid < 0):
            raise ValueError(f"marker_id must be a non-negative int or None, got {mid!r}")


def camera_measurement(
    t_s: float,
    position_world_m: ArrayLike,
    bearing_world: ArrayLike,
    range_m: float,
    range_sigma_m: float,
    *,
    bearing_sigma_rad: float,
    marker_id: int | None = None,
) -> CameraMeasurement:
    r"""Build the anisotropic measurement of one located marker.

    The covariance is

    .. math::

        \Sigma = \sigma_r^2\, b b^\top + (r \sigma_b)^2 (I - b b^\top)

    with ``b`` the unit ray, ``r`` the range, ``σ_r`` the range error and ``σ_b`` the
    bearing error: one eigenvalue ``σ_r²`` along the ray, two ``(r σ_b)²`` across it.

    Parameters
    ----------
    t_s : float
        Capture time (exposure midpoint), s.
    position_world_m : array_like of shape (3,)
        Marker centre in the world frame (``MarkerObservation.position_world_m``), m.
    bearing_world : array_like of shape (3,)
        Ray from the camera to the marker in the world frame: the caller rotates
        ``MarkerObservation.bearing_cam`` by ``world_R_camera``. Normalised here.
    range_m : float
        Distance camera → marker (``MarkerObservation.range_m``), m; > 0.
    range_sigma_m : float
        1σ range error (``MarkerObservation.range_sigma_m``), m; > 0.
    bearing_sigma_rad : float
        1σ angular error of the ray, rad; > 0 (see :func:`bearing_sigma_rad`).
    marker_id : int or None
        Decoded WhyCode id, if any.

    Returns
    -------
    CameraMeasurement
        Position, 3×3 world-frame covariance (m²) and the ray.

    Raises
    ------
    ValueError
        A non-finite or non-positive scalar, or a vector of the wrong shape or zero
        length; the message names the parameter.

    Examples
    --------
    >>> m = camera_measurement(0.0, [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], 2.0, 0.02,
    ...                        bearing_sigma_rad=2e-4)
    >>> [round(float(v), 6) for v in np.sqrt(np.diag(m.covariance_m2))]
    [0.0004, 0.0004, 0.02]
    """
    r = _positive("range_m", range_m)
    sigma_r = _positive("range_sigma_m", range_sigma_m)
    sigma_b = _positive("bearing_sigma_rad", bearing_sigma_rad)
    b = _vector3("bearing_world", bearing_world)
    norm = math.sqrt(float(b @ b))
    if norm < 1e-12:
        raise ValueError("bearing_world must not be the zero vector")
    b /= norm
    across = (r * sigma_b) ** 2
    excess = sigma_r * sigma_r - across
    s = math.sqrt(abs(excess)) * b
    cov = np.outer(s, s) if excess >= 0.0 else -np.outer(s, s)  # exactly symmetric
    cov.flat[::4] += across
    # Every field is checked above: skip the dataclass's re-validation (per-frame cost).
    m = object.__new__(CameraMeasurement)
    for name, value in (
        ("t_s", _finite("t_s", t_s)),
        ("position_m", _vector3("position_world_m", position_world_m)),
        ("covariance_m2", cov),
        ("marker_id", marker_id),
        ("bearing_world", b),
        ("range_sigma_m", sigma_r),
    ):
        object.__setattr__(m, name, value)
    return m


def bearing_sigma_rad(focal_px: float, center_sigma_px: float = 0.05) -> float:
    """Angular 1σ of a marker's ray from the error of its image centre.

    ``σ_b = σ_c / f``: exact on the optical axis and conservative off it (an
    off-axis pixel subtends a smaller angle, by up to ``cos² θ``).

    Parameters
    ----------
    focal_px : float
        Focal length, px; > 0.
    center_sigma_px : float
        1σ error of the detected centre, px; > 0 (WhyCon: a few hundredths of a
        pixel on a sharp marker, more with motion blur).

    Returns
    -------
    float
        Bearing error, rad.

    Raises
    ------
    ValueError
        A non-positive or non-finite argument, named in the message.

    Examples
    --------
    >>> bearing_sigma_rad(500.0, 0.1)
    0.0002
    """
    return _positive("center_sigma_px", center_sigma_px) / _positive("focal_px", focal_px)


def measurement_covariances(
    bearings_world: ArrayLike,
    range_m: ArrayLike,
    range_sigma_m: ArrayLike,
    *,
    bearing_sigma_rad: float,
) -> FloatArray:
    r"""The covariances of :func:`camera_measurement` for M markers at once, shape (M, 3, 3).

    Parameters
    ----------
    bearings_world : array_like of shape (M, 3)
        Rays from the camera (normalised here).
    range_m, range_sigma_m : array_like of shape (M,)
        Ranges and their 1σ, m.
    bearing_sigma_rad : float
        1σ bearing error, rad.
    """
    b = np.asarray(bearings_world, dtype=np.float64).reshape(-1, 3)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    r = np.asarray(range_m, dtype=np.float64).reshape(-1)
    sr = np.asarray(range_sigma_m, dtype=np.float64).reshape(-1)
    across = (r * bearing_sigma_rad) ** 2
    outer = b[:, :, None] * b[:, None, :]
    out: FloatArray = (sr * sr - across)[:, None, None] * outer + across[:, None, None] * np.eye(3)
    return out
