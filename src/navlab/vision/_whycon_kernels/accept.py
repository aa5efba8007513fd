"""The acceptance tests of a ring candidate (whycon.md §3.4) and its verification.

Binary tests, in order: 0 size, 1 roundness, 2 light centre enclosed by the ring's
box, 3 area ratio, 4 concentric bounding boxes, 5 circularity. Then, with
sub-pixel measurement, the grey-level tests 6 (profile) and 7 (sectors) of
:mod:`.measure`.

``ctx`` is the tuple ``(lut, table, bins, sectors, mom)`` the measurement needs: the
grey → linear level table, the blurred-disc table and scratch arrays.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.fill import (
    classify,
    flood_fill,
    grey_sum,
    new_pass,
    relabel,
    scalar_map,
)
from navlab.vision._whycon_kernels.layout import (
    C_NEXT,
    F_ABORTED,
    F_ESCAPED,
    FAIL_CENTRE,
    FAIL_CIRCULARITY,
    FAIL_CONCENTRIC,
    FAIL_RATIO,
    FAIL_ROUNDNESS,
    FAIL_SIZE,
    PASSED,
    PRM_CDIST_ABS,
    PRM_CDIST_RATIO,
    PRM_CIRC_TOL,
    PRM_MAX_SIZE,
    PRM_MIN_INNER,
    PRM_MIN_SIZE,
    PRM_RATIO,
    PRM_RATIO_HI,
    PRM_RATIO_LO,
    PRM_RATIO_TOL,
    PRM_ROUND_TOL,
    PRM_SUBPIXEL,
    R_A,
    R_ANGLE,
    R_B,
    R_BA,
    R_BANGLE,
    R_BB,
    R_BCX,
    R_BCY,
    R_BX0,
    R_BX1,
    R_BY0,
    R_BY1,
    R_CIRC,
    R_CX,
    R_CY,
    R_DISC_MEAN,
    R_GREY_RATIO,
    R_IA,
    R_IB,
    R_ICX,
    R_ICY,
    R_NEXT_THR,
    R_NI,
    R_NO,
    R_RING_MEAN,
    R_ROUND,
    R_SRC,
    R_THR,
    R_TRACKED,
    S_END,
    S_FLAGS,
    S_N,
    S_SX,
    S_SXX,
    S_SXY,
    S_SY,
    S_SYY,
    S_X0,
    S_X1,
    S_Y0,
    S_Y1,
    SCALAR_SHIFT,
)
from navlab.vision._whycon_kernels.measure import measure
from navlab.vision._whycon_kernels.moments import ellipse_from_moments


@njit(cache=True, error_model="numpy")
def test_candidate(
    img, lab, w, h, x, y, tmap, tsh, tw, base, claim, ctr, runs, prm, limit, st_o, st_i, res
):
    """Fill the dark pixel (x, y) as an outer ring, then its centre as the inner disc, and test.

    The binary tests run in whycon.md §3.4 order: 0 size (and not touching the image
    border), 1 roundness, 2 a light centre whose fill stays inside the ring's
    bounding box, 3 area ratio, 4 concentric bounding boxes, 5 circularity of the
    moment ellipse. The ring fill stops past ``limit`` pixels. On success ``res``
    holds the binary measurement, and the ring (``runs[0:st_o[S_END]]``) and disc (up
    to ``st_i[S_END]``) stay labelled; when a test after the disc's fill fails, the
    disc goes back to the light class. Returns ``PASSED`` (0) or the ``FAIL_*`` number
    of the failed test.
    """
    seg = ctr[C_NEXT]
    ctr[C_NEXT] = seg + 1
    zero = np.int64(0)  # not a literal 0, which numba would compile a callee for
    flood_fill(
        img, lab, w, h, x, y, base + 1, seg, tmap, tsh, tw, base, claim, runs, zero, limit,
        zero, zero, w - 1, h - 1, st_o, w < 0,
    )  # fmt: skip
    if st_o[S_FLAGS] != 0 or st_o[S_N] < prm[PRM_MIN_SIZE]:
        return FAIL_SIZE
    return test_ring(img, lab, w, h, tmap, tsh, tw, base, claim, ctr, runs, prm, st_o, st_i, res)


@njit(cache=True, error_model="numpy")
def test_ring(img, lab, w, h, tmap, tsh, tw, base, claim, ctr, runs, prm, st_o, st_i, res):
    """Tests 1 to 5 of a filled ring (``st_o``, big enough); see :func:`test_candidate`."""
    r = prm[PRM_RATIO]
    n_o = st_o[S_N]
    x0 = st_o[S_X0]
    y0 = st_o[S_Y0]
    x1 = st_o[S_X1]
    y1 = st_o[S_Y1]
    rho = (x1 - x0 + 1) * (y1 - y0 + 1) * (math.pi * (1.0 - r * r) / 4.0) / n_o
    if abs(rho - 1.0) > prm[PRM_ROUND_TOL]:
        return FAIL_ROUNDNESS
    if x1 - x0 < 2 or y1 - y0 < 2:
        return FAIL_CENTRE
    cx = (x0 + x1) // 2
    cy = (y0 + y1) // 2
    if classify(img, lab, cx, cy, w, tmap, tsh, tw, base, claim) != base:
        return FAIL_CENTRE
    iseg = ctr[C_NEXT]
    ctr[C_NEXT] = iseg + 1
    r0 = st_o[S_END]
    limit = np.int64(prm[PRM_MAX_SIZE])
    flood_fill(
        img, lab, w, h, cx, cy, base, iseg, tmap, tsh, tw, base, claim, runs, r0, limit,
        x0 + 1, y0 + 1, x1 - 1, y1 - 1, st_i, w < 0,
    )  # fmt: skip
    fail = _test_pair(st_o, st_i, prm, res)
    if fail != PASSED:
        relabel(lab, w, runs, r0, st_i[S_END], base)
        return fail
    ring_mean = grey_sum(img, w, runs, np.int64(0), r0) / n_o
    disc_mean = grey_sum(img, w, runs, r0, st_i[S_END]) / st_i[S_N]
    res[R_RING_MEAN] = ring_mean
    res[R_DISC_MEAN] = disc_mean
    res[R_NEXT_THR] = 0.5 * (ring_mean + disc_mean)
    res[R_THR] = tmap[(cy >> tsh) * tw + (cx >> tsh)]
    res[R_ROUND] = rho
    return PASSED


@njit(cache=True, error_model="numpy")
def _test_pair(st_o, st_i, prm, res):
    """Tests 2 (disc enclosed and big enough) to 5 on a ring and its disc; fills ``res``."""
    n_o = st_o[S_N]
    n_i = st_i[S_N]
    if st_i[S_FLAGS] & (F_ESCAPED | F_ABORTED) or n_i < prm[PRM_MIN_INNER]:
        return FAIL_CENTRE
    # Test 3: q = (N_o/N_i)·r²/(1 − r²) within tolerance of 1, for r anywhere in [lo, hi].
    lo = prm[PRM_RATIO_LO]
    hi = prm[PRM_RATIO_HI]
    k = n_o / n_i
    tol = prm[PRM_RATIO_TOL] + 2.0 / math.sqrt(n_i)  # and the digitisation noise of the disc
    if k * hi * hi / (1.0 - hi * hi) < 1.0 - tol or k * lo * lo / (1.0 - lo * lo) > 1.0 + tol:
        return FAIL_RATIO
    x0 = st_o[S_X0]
    y0 = st_o[S_Y0]
    x1 = st_o[S_X1]
    y1 = st_o[S_Y1]
    dx = 0.5 * (st_i[S_X0] + st_i[S_X1] - x0 - x1)
    dy = 0.5 * (st_i[S_Y0] + st_i[S_Y1] - y0 - y1)
    tol_x = prm[PRM_CDIST_ABS] + prm[PRM_CDIST_RATIO] * (x1 - x0)
    tol_y = prm[PRM_CDIST_ABS] + prm[PRM_CDIST_RATIO] * (y1 - y0)
    if abs(dx) > tol_x or abs(dy) > tol_y:
        return FAIL_CONCENTRIC
    n = n_o + n_i
    mx = (st_o[S_SX] + st_i[S_SX]) / n
    my = (st_o[S_SY] + st_i[S_SY]) / n
    cxx = (st_o[S_SXX] + st_i[S_SXX]) / n - mx * mx
    cxy = (st_o[S_SXY] + st_i[S_SXY]) / n - mx * my
    cyy = (st_o[S_SYY] + st_i[S_SYY]) / n - my * my
    a, b, angle, c = ellipse_from_moments(float(n), cxx, cxy, cyy)
    if abs(c - 1.0) > prm[PRM_CIRC_TOL]:
        return FAIL_CIRCULARITY
    imx = st_i[S_SX] / n_i
    imy = st_i[S_SY] / n_i
    icxx = st_i[S_SXX] / n_i - imx * imx
    icxy = st_i[S_SXY] / n_i - imx * imy
    icyy = st_i[S_SYY] / n_i - imy * imy
    ia, ib, _, _ = ellipse_from_moments(float(n_i), icxx, icxy, icyy)
    res[R_CX] = mx
    res[R_CY] = my
    res[R_A] = a
    res[R_B] = b
    res[R_ANGLE] = angle
    res[R_ICX] = imx
    res[R_ICY] = imy
    res[R_IA] = ia
    res[R_IB] = ib
    res[R_NO] = n_o
    res[R_NI] = n_i
    res[R_CIRC] = c
    res[R_BX0] = x0
    res[R_BY0] = y0
    res[R_BX1] = x1
    res[R_BY1] = y1
    res[R_TRACKED] = 0.0
    res[R_BCX] = mx
    res[R_BCY] = my
    res[R_BA] = a
    res[R_BB] = b
    res[R_BANGLE] = angle
    res[R_GREY_RATIO] = math.sqrt(n_i / n)
    res[R_SRC] = -1.0
    return PASSED


@njit(cache=True, error_model="numpy")
def accept(img, lab, w, h, claim, runs, prm, st_i, res, ctx, prior, has_prior):
    """Measure a candidate that passed the binary tests (if enabled), and claim its pixels.

    Returns False (nothing claimed) if test 6 or 7 fails; see :mod:`.measure`.
    """
    if prm[PRM_SUBPIXEL] > 0.0:
        lut, table, bins, sectors, mom = ctx
        if measure(img, w, h, lut, table, prm, res, prior, has_prior, bins, sectors, mom):
            return False
    relabel(lab, w, runs, np.int64(0), st_i[S_END], claim)
    return True


@njit(cache=True, error_model="numpy")
def verify(img, lab, w, h, x, y, claim, ctr, runs, prm, limit, st_o, st_i, res, ctx, prior):
    """Test a candidate again at its own threshold; on success measure and claim it.

    A candidate found at some search threshold (``res`` holds that measurement) is
    filled again from its darkest ring pixel (x, y), in a fresh pass, at the midpoint
    of its ring and disc greys. Thresholds far from that midpoint shift the ring/disc
    boundary, and so the area ratio: a ring of the wrong ratio can pass at some
    threshold, hardly at its own. A small, blurred marker whose centre does not stay
    light enough there is filled again at the (local) threshold it was found at. Returns
    True if the candidate passes the binary tests, nearly at the same place, and the
    measurement (``res`` then holds the final one).
    """
    own = min(max(np.int64(math.floor(res[R_NEXT_THR] + 0.5)), np.int64(1)), np.int64(255))
    found_at = np.int64(res[R_THR])
    cx = res[R_BCX]
    cy = res[R_BCY]
    tol = 1.0 + 0.1 * res[R_BA]
    # At its own threshold, else (a small, blurred centre can vanish there) at the one
    # it was found at.
    for k in range(2):
        thr = own if k == 0 else found_at
        if (k == 1 and found_at == own) or img[y * w + x] >= thr:
            continue
        base = new_pass(ctr)
        tmap = scalar_map(thr)
        passed = test_candidate(
            img, lab, w, h, x, y, tmap, np.int64(SCALAR_SHIFT), np.int64(1), base, claim, ctr,
            runs, prm, limit, st_o, st_i, res,
        )  # fmt: skip
        if passed == PASSED and math.hypot(res[R_BCX] - cx, res[R_BCY] - cy) <= tol:
            return accept(img, lab, w, h, claim, runs, prm, st_i, res, ctx, prior, w < 0)
    return False
