"""The ellipse of given second moments (whycon.md §3.5).

A filled ellipse of semi-axes a, b has covariance eigenvalues a²/4 and b²/4.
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
