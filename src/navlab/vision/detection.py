"""A detected marker, and the conversion of the kernels' result rows into detections."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from navlab.vision import _whycon_kernels as _k
from navlab.vision.errors import VisionInputError
from navlab.vision.whycode import NecklaceCode, decode_rows

__all__ = ["MarkerDetection", "detections_from_rows"]

FloatArray = NDArray[np.float64]


class MarkerDetection(NamedTuple):
    """One detected marker, in image pixels (u right, v down, pixel centres at integers).

    An immutable value; a :class:`~typing.NamedTuple` rather than a frozen dataclass
    because a detector builds one per marker per frame: 0.4 µs instead of 2.4 µs, a
    fifth of a ten-marker frame's budget.

    Attributes
    ----------
    center_px : tuple of float
        Centre (u, v) of the outer ellipse, px. Under perspective the projected centre
        of the circle differs from it slightly (whycon.md §4.3).
    axes_px : tuple of float
        Semi-major and semi-minor axis of the outer ellipse, px.
    angle_rad : float
        Direction of the major axis from +u toward +v, rad, in (−π/2, π/2].
    inner_axes_px : tuple of float
        Semi-axes of the white inner disc's moment ellipse, px.
    inner_center_px : tuple of float
        Centroid of the white inner disc, px (from grey levels with ``subpixel``).
    outer_pixels, inner_pixels : int
        Pixel counts of the thresholded ring and inner disc.
    threshold : int
        Grey threshold the marker was segmented with, DN (for a marker followed by its
        template, not segmented, the midpoint of its ink and paper levels in the frame).
    roundness : float
        Test 1 value ρ (1 for an upright ellipse).
    circularity : float
        Test 5 value c = π·a·b/N of the binary moment ellipse (1 for an ellipse).
    id : int or None
        WhyCode identity, 0-based index of the necklace (``necklace_code(bits).words``);
        None for plain markers, undecodable rings, or without identity decoding.
    yaw_rad : float or None
        WhyCode yaw, rad in (−π, π], from +u toward +v: the rotation part of the
        (affine) map from the marker's plane to the image, i.e. for a marker facing the
        camera the image direction of the marker's x axis (the texture's +column
        direction of :func:`~navlab.vision.whycode.whycode_texture`). Seen by a camera
        looking down with image v along world −y, image yaw = −(world yaw). None
        without an id.
    tracked : bool
        Found by tracking a marker of the previous frame (False: by a full search).
    blur_px : float
        Standard deviation of the Gaussian blur fitted to the marker's grey-level
        profile (optics, motion and the pixel together), px; 0 without ``subpixel``.
    contrast_dn : float
        Fitted paper level minus ink level, linear DN; 0 without ``subpixel``.
    """

    center_px: tuple[float, float]
    axes_px: tuple[float, float]
    angle_rad: float
    inner_axes_px: tuple[float, float]
    inner_center_px: tuple[float, float]
    outer_pixels: int
    inner_pixels: int
    threshold: int
    roundness: float
    circularity: float
    id: int | None = None
    yaw_rad: float | None = None
    tracked: bool = False
    blur_px: float = 0.0
    contrast_dn: float = 0.0

    def outer_ellipse_points(self, n: int = 16) -> FloatArray:
        """Points evenly spaced in the ellipse parameter on the outer ellipse.

        Parameters
        ----------
        n : int
            Number of points, ≥ 1.

        Returns
        -------
        ndarray of shape (n, 2)
            (u, v), px: c + a·cos t·e₀ + b·sin t·e₁ for t = 2πk/n, with e₀ the major-axis
            direction and e₁ = e₀ turned by +90°.

        Raises
        ------
        VisionInputError
            If ``n`` < 1.
        """
        if n < 1:
            raise VisionInputError(f"n must be >= 1, got {n}")
        t = np.arange(n) * (2.0 * np.pi / n)
        a, b = self.axes_px
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        x = a * np.cos(t)
        y = b * np.sin(t)
        return np.stack((self.center_px[0] + c * x - s * y, self.center_px[1] + s * x + c * y), 1)

    @property
    def conic_px(self) -> FloatArray:
        """Ndarray of shape (3, 3): the outer ellipse as a conic in pixel coordinates.

        ``[u, v, 1] · Q · [u, v, 1]ᵀ`` is 0 on the ellipse, negative inside and positive
        outside: Q = [[M, −M·c], [−cᵀ·M, cᵀ·M·c − 1]] with M = R·diag(1/a², 1/b²)·Rᵀ.
        """
        a, b = self.axes_px
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        rot = np.array([[c, -s], [s, c]])
        m = rot @ np.diag([1.0 / (a * a), 1.0 / max(b * b, 1e-12)]) @ rot.T
        centre = np.array(self.center_px)
        q = np.empty((3, 3))
        q[:2, :2] = m
        q[:2, 2] = q[2, :2] = -m @ centre
        q[2, 2] = float(centre @ m @ centre) - 1.0
        return q


def detections_from_rows(
    gray: NDArray[np.uint8],
    rows: FloatArray,
    code: NecklaceCode | None,
    identity_samples: int,
) -> tuple[MarkerDetection, ...]:
    """Detections from the kernels' result rows, with WhyCode identities if asked.

    Parameters
    ----------
    gray : ndarray of shape (H, W), uint8, C-contiguous
        The frame the rows were measured in (the code rings are sampled from it).
    rows : ndarray of shape (K, N_RES)
        Result rows (``R_*`` columns of ``_whycon_kernels.layout``), px, rad and DN.
    code : NecklaceCode or None
        The WhyCode set to decode; None for plain markers (no ids).
    identity_samples : int
        Samples around each code ring.

    Returns
    -------
    tuple of MarkerDetection
        One per row, in row order; empty for no rows.
    """
    if len(rows) == 0:
        return ()
    # The kernels' first N_DETECTION columns are this class's numeric fields, in order.
    values = rows[:, : _k.N_DETECTION].tolist()
    if code is None:
        ids: list[tuple[int | None, float | None]] = [(None, None)] * len(values)
    else:
        ells = rows[:, [_k.R_CX, _k.R_CY, _k.R_A, _k.R_B, _k.R_ANGLE]]
        dec = decode_rows(gray, ells, rows[:, _k.R_THR], code, identity_samples)
        ids = [
            (int(d[_k.D_ID]), float(d[_k.D_YAW])) if d[_k.D_ID] >= 0 else (None, None) for d in dec
        ]
    return tuple(
        MarkerDetection(
            (r[0], r[1]),
            (r[2], r[3]),
            r[4],
            (r[5], r[6]),
            (r[7], r[8]),
            int(r[9]),
            int(r[10]),
            int(r[11]),
            r[12],
            r[13],
            ident,
            yaw,
            r[14] > 0.0,
            r[15],
            r[16] - r[17],
        )
        for r, (ident, yaw) in zip(values, ids, strict=True)
    )
