"""Small dense linear algebra for the fits: a few unknowns, called thousands of times.

numpy.linalg.solve through LAPACK costs about a microsecond per call in numba, more
than the rest of a Gauss–Newton step on a marker; these do the same for n ≤ 10 in a
few tens of nanoseconds.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy")
def cholesky(a, n):
    """Cholesky factor L·Lᵀ of the SPD block ``a[:n, :n]``, written over its lower triangle.

    Returns False if a pivot is not positive (the block is singular or indefinite).
    """
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        if not d > 0.0:
            return False
        d = d**0.5
        a[j, j] = d
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= a[i, k] * a[j, k]
            a[i, j] = v / d
    return True


@njit(cache=True, error_model="numpy")
def solve_spd(a, b, n, x):
    """Solve a·x = b for a symmetric positive definite (n, n) block of ``a``; in place.

    Cholesky factorisation L·Lᵀ of ``a[:n, :n]`` (overwritten by L in its lower
    triangle), then two triangular solves into ``x[:n]``. Returns False if a pivot is
    not positive (the system is singular or indefinite); ``x`` is then undefined.
    """
    if not cholesky(a, n):
        return False
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= a[i, k] * x[k]
        x[i] = v / a[i, i]
    for i in range(n - 1, -1, -1):
        v = x[i]
        for k in range(i + 1, n):
            v -= a[k, i] * x[k]
        x[i] = v / a[i, i]
    return True


@njit(cache=True, error_model="numpy")
def inverse_diagonal_spd(a, n, y, out):
    """Diagonal of the inverse of the SPD block ``a[:n, :n]`` into ``out[:n]``.

    ``a`` is overwritten by its Cholesky factor L; ``y`` (≥ n) is scratch. Since
    A⁻¹ = L⁻ᵀ·L⁻¹, (A⁻¹)ᵢᵢ = |L⁻¹·eᵢ|². Returns False if ``a`` is not positive definite.
    """
    if not cholesky(a, n):
        return False
    for i in range(n):
        total = 0.0
        for k in range(i, n):
            v = 1.0 if k == i else 0.0
            for j in range(i, k):
                v -= a[k, j] * y[j]
            y[k] = v / a[k, k]
            total += y[k] * y[k]
        out[i] = total
    return True
