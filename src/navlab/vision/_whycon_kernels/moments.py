"""The ellipse of given second moments (whycon.md §3.5), and the rows and chords of an ellipse.

A filled ellipse of semi-axes a, b has covariance eigenvalues a²/4 and b²/4. An ellipse
(a, b, angle) about its centre is the conic q² = e_a·dx² + 2·e_b·dx·dy + e_c·dy² = 1;
the passes over a marker's pixels visit, row by row, the chord where q² ≤ const.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

from numba import njit


@njit(cache=True, error_model="numpy")
def ellipse_from_moments(n, cxx, cxy, cyy):
    """Semi-axes, angle and circularity of the ellipse with the given second moments.

    ``cxx, cxy, cyy`` are central second moments of pixel centres: summing over pixel
    centres approximates the integral over the region, so a digital disc of radius R
    gives semi-axes ≈ R. A filled ellipse of semi-axes a, b has covariance eigenvalues
    a²/4 and b²/4, hence a = 2·√λ₀, b = 2·√λ₁ (whycon.md §3.5). Returns
    ``(a, b, angle, c)`` with a ≥ b (px), the major-axis angle from +u toward +v in
    (−π/2, π/2], and c = π·a·b/n (§3.4 test 5).
    """
    half_tr = 0.5 * (cxx + cyy)
    d = math.sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy)
    a = 2.0 * math.sqrt(max(half_tr + d, 0.0))
    b = 2.0 * math.sqrt(max(half_tr - d, 0.0))
    angle = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
    if angle <= -0.5 * math.pi:
        angle += math.pi
    c = math.pi * a * b / n if n > 0 else 0.0
    return a, b, angle, c


@njit(cache=True, error_model="numpy")
def ellipse_conic(a, b, angle):
    """(e_a, e_b, e_c) of the ellipse of semi-axes a, b (px) at ``angle`` (rad): q² = 1 on it."""
    c = math.cos(angle)
    s = math.sin(angle)
    ia2 = 1.0 / (a * a)
    ib2 = 1.0 / (b * b)
    return c * c * ia2 + s * s * ib2, c * s * (ia2 - ib2), s * s * ia2 + c * c * ib2


@njit(cache=True, error_model="numpy")
def ellipse_rows(cy, ea, eb, ec, q2, h):
    """Rows (y0, y1) of an (h)-row image where the conic about row cy reaches q² ≤ ``q2``.

    The half-height is √(q2·e_a / (e_a·e_c − e_b²)); the conic must be an ellipse.
    """
    half_h = math.sqrt(q2 * ea / (ea * ec - eb * eb))
    return max(int(math.ceil(cy - half_h)), 0), min(int(math.floor(cy + half_h)), h - 1)


@njit(cache=True, error_model="numpy")
def chord(ea, eb, ec, fy, q2):
    """X offsets (left, right) where row fy (from the centre) meets q² = ``q2``; (1, 0) if none."""
    disc = eb * eb * fy * fy - ea * (ec * fy * fy - q2)
    if disc < 0.0:
        return 1.0, 0.0
    root = math.sqrt(disc)
    return (-eb * fy - root) / ea, (-eb * fy + root) / ea
