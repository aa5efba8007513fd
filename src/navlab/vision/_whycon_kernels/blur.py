"""The Gaussian-blurred disc: its exact radial profile, tabulated for the profile fit.

A disc of radius R blurred by an isotropic Gaussian of standard deviation s has, at
distance r from its centre, the value

    D(r; R, s) = P(|r·e + n| ≤ R),  n ~ N(0, s²·I₂)
               = ∫₀^R (ρ/s²) · exp(−(r − ρ)²/(2s²)) · I0e(rρ/s²) dρ,

one minus Marcum's Q₁(r/s, R/s), with I0e(x) = e^(−x)·I₀(x). It depends on r/s and
R/s only. Near a straight edge (R ≫ s) it is Φ((R − r)/s); a curved edge pulls the
half-value contour in by about s²/(2R), which for the 20 mm centre of a 55 mm marker
8 px across is a third of a pixel: a straight-edge model biases the size by several
per cent, this one does not.

:func:`blur_table` tabulates D and its partial derivatives over κ = s/R and
y = (r − R)/s; :func:`disc_profile` interpolates it bilinearly (error below 2·10⁻⁴).
The derivatives are exact where tabulated: with s = 1,
∂D/∂R = R·exp(−(r − R)²/2)·I0e(rR) and ∂D/∂r = −R·exp(−(r − R)²/2)·I1e(rR).

References
----------
.. [1] Marcum, "A statistical theory of target detection by pulsed radar", 1960
   (the Q function).
.. [2] Abramowitz & Stegun, Handbook of Mathematical Functions, 9.8.1–9.8.4
   (polynomial approximations of I₀ and I₁, relative error below 2·10⁻⁷).
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

KAPPA_MAX = 3.0  # s/R beyond this is clamped (a disc far smaller than the blur)
KAPPA_STEP = 0.025
Y_MIN = -8.0
Y_MAX = 8.0
Y_STEP = 1.0 / 16.0
N_KAPPA = round(KAPPA_MAX / KAPPA_STEP) + 1
N_Y = round((Y_MAX - Y_MIN) / Y_STEP) + 1
T_VALUE = 0  # table entries of a grid point: D, ∂D/∂R (s = 1), ∂D/∂r (s = 1)
T_DR = 1
T_DRR = 2
_GAUSS_POINTS = 48
_RSQ2PI = 1.0 / math.sqrt(2.0 * math.pi)


@njit(cache=True, error_model="numpy")
def i0e(x):
    """e^(−x)·I₀(x) for x ≥ 0 (Abramowitz & Stegun 9.8.1–9.8.2)."""
    if x <= 3.75:
        t = x / 3.75
        t2 = t * t
        i0 = 1.0 + t2 * (
            3.5156229
            + t2
            * (3.0899424 + t2 * (1.2067492 + t2 * (0.2659732 + t2 * (0.0360768 + t2 * 0.0045813))))
        )
        return i0 * math.exp(-x)
    t = 3.75 / x
    p = 0.39894228 + t * (
        0.01328592
        + t
        * (
            0.00225319
            + t
            * (
                -0.00157565
                + t
                * (
                    0.00916281
                    + t * (-0.02057706 + t * (0.02635537 + t * (-0.01647633 + t * 0.00392377)))
                )
            )
        )
    )
    return p / math.sqrt(x)


@njit(cache=True, error_model="numpy")
def i1e(x):
    """e^(−x)·I₁(x) for x ≥ 0 (Abramowitz & Stegun 9.8.3–9.8.4)."""
    if x <= 3.75:
        t = x / 3.75
        t2 = t * t
        i1 = x * (
            0.5
            + t2
            * (
                0.87890594
                + t2
                * (
                    0.51498869
                    + t2 * (0.15084934 + t2 * (0.02658733 + t2 * (0.00301532 + t2 * 0.00032411)))
                )
            )
        )
        return i1 * math.exp(-x)
    t = 3.75 / x
    p = 0.39894228 + t * (
        -0.03988024
        + t
        * (
            -0.00362018
            + t
            * (
                0.00163801
                + t
                * (
                    -0.01031555
                    + t * (0.02282967 + t * (-0.02895312 + t * (0.01787654 - t * 0.00420059)))
                )
            )
        )
    )
    return p / math.sqrt(x)


@njit(cache=True, error_model="numpy")
def blurred_disc_exact(r, radius, nodes, weights):
    """D(r; R, 1) by Gauss–Legendre quadrature over the disc's radius (see module doc)."""
    lo = max(0.0, r - 9.0)
    hi = min(radius, r + 9.0)
    if hi <= lo:
        return 0.0 if r > radius else 1.0
    half = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    total = 0.0
    for k in range(nodes.shape[0]):
        rho = mid + half * nodes[k]
        d = r - rho
        total += weights[k] * rho * math.exp(-0.5 * d * d) * i0e(r * rho)
    return min(max(total * half, 0.0), 1.0)


@njit(cache=True, error_model="numpy")
def _fill_table(table, nodes, weights):
    for i in range(table.shape[0]):
        kappa = max(i * KAPPA_STEP, 1e-9)
        radius = 1.0 / kappa
        for j in range(table.shape[1]):
            y = Y_MIN + j * Y_STEP
            r = max(radius + y, 0.0)
            if kappa < 1e-6:  # straight edge
                table[i, j, T_VALUE] = 0.5 * math.erfc(y / math.sqrt(2.0))
                g = math.exp(-0.5 * y * y) * _RSQ2PI
                table[i, j, T_DR] = g
                table[i, j, T_DRR] = -g
                continue
            table[i, j, T_VALUE] = blurred_disc_exact(r, radius, nodes, weights)
            e = math.exp(-0.5 * (r - radius) * (r - radius))
            table[i, j, T_DR] = radius * e * i0e(r * radius)
            table[i, j, T_DRR] = -radius * e * i1e(r * radius)


def blur_table() -> np.ndarray:
    """The tabulated blurred disc, shape (N_KAPPA, N_Y, 3), float64.

    Entries ``T_VALUE``, ``T_DR``, ``T_DRR`` of each grid point: D, ∂D/∂R and ∂D/∂r for
    s = 1, on the grid κ = i·KAPPA_STEP (s/R), y = Y_MIN + j·Y_STEP ((r − R)/s), the
    three side by side for the interpolation's memory access. Built in a few tens of
    milliseconds; callers keep one.
    """
    nodes, weights = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
    table = np.zeros((N_KAPPA, N_Y, 3))
    _fill_table(table, nodes, weights)
    return table


@njit(cache=True, error_model="numpy")
def _cell(kappa, y):
    """Grid cell (i, j) and the weights within it of the point (κ, y)."""
    fk = min(kappa, KAPPA_MAX) / KAPPA_STEP
    i = min(int(fk), N_KAPPA - 2)
    tk = fk - i
    fy = (max(y, Y_MIN) - Y_MIN) / Y_STEP
    j = min(int(fy), N_Y - 2)
    return i, j, tk, fy - j


@njit(cache=True, error_model="numpy")
def disc_value(table, r, radius, s):
    """D(r; R, s), interpolated from :func:`blur_table` (r ≥ 0, R > 0, s > 0, px)."""
    y = (r - radius) / s
    if y >= Y_MAX:
        return 0.0
    i, j, tk, ty = _cell(s / radius, y)
    top = table[i, j, T_VALUE] + ty * (table[i, j + 1, T_VALUE] - table[i, j, T_VALUE])
    low = table[i + 1, j, T_VALUE] + ty * (table[i + 1, j + 1, T_VALUE] - table[i + 1, j, T_VALUE])
    return top + tk * (low - top)


@njit(cache=True, error_model="numpy")
def disc_profile(table, r, radius, s):
    """D(r; R, s) with ∂D/∂R and ∂D/∂s, interpolated from :func:`blur_table`.

    Returns ``(d, d_radius, d_s)``; r ≥ 0, R > 0, s > 0 (px).
    """
    inv_s = 1.0 / s
    y = (r - radius) * inv_s
    if y >= Y_MAX:
        return 0.0, 0.0, 0.0
    i, j, tk, ty = _cell(s / radius, y)
    w00 = (1.0 - tk) * (1.0 - ty)
    w01 = (1.0 - tk) * ty
    w10 = tk * (1.0 - ty)
    w11 = tk * ty
    d = 0.0
    dr = 0.0
    drr = 0.0
    for k in range(3):
        a00 = table[i, j, k]
        a01 = table[i, j + 1, k]
        a10 = table[i + 1, j, k]
        a11 = table[i + 1, j + 1, k]
        v = w00 * a00 + w01 * a01 + w10 * a10 + w11 * a11
        if k == T_VALUE:
            d = v
        elif k == T_DR:
            dr = v * inv_s
        else:
            drr = v * inv_s
    # D depends on r/s and R/s only: s·∂D/∂s = −r·∂D/∂r − R·∂D/∂R.
    ds = -(r * drr + radius * dr) * inv_s
    return d, dr, ds
