"""Numba kernels of the WhyCon detector (private; see ``whycon.py`` and ``whycode.py``).

Callers check shapes, dtypes and ranges; the kernels trust their inputs. The image
is a flat, C-ordered uint8 view of an (H, W) frame, indexed ``p = y·W + x``.

Lazy classification with stamped codes
--------------------------------------
One int32 *label* per pixel, never cleared per frame. Every classification pass
(one tracking attempt or one full search, each at its own threshold) takes two fresh
codes from an increasing counter, ``base`` (light) and ``base + 1`` (dark), and every
segment a fresh code above them. A label below ``base`` therefore means "not yet
classified in this pass": a pass classifies a pixel only when its scan or one of its
flood fills reaches it. Each frame also takes one *claim* code, written over the
pixels of every accepted marker; claimed pixels are a barrier to all later passes of
the frame (no marker is reported twice) and are stale, hence free, in the next frame.
Resetting the buffer is O(1) (the counter moves on); it is zeroed only when the
counter nears the int32 limit.

Flood fill
----------
Breadth-first and 4-connected, as WhyCon's (whycon.md §3.3), but over horizontal runs
of pixels instead of single pixels (the scanline fill of §3.3): a run is grown left
and right, labelled and queued, and the rows above and below each queued run are
scanned for new runs. The queue ``runs`` (int32 rows ``(y, x_first, x_last)``) keeps
the ring's runs in ``runs[0:n]`` and the inner disc's after them; moments are summed
per run in closed form.

Calls between kernels with array arguments cost reference counting (tens of ns), so
the per-pixel loops (the fill, the band of the refinement, the code sampling) make
no calls.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

# -- parameter vector (float64) ---------------------------------------------------------
PRM_RATIO = 0  # nominal inner/outer diameter ratio r (roundness, refinement)
PRM_MIN_SIZE = 1  # ring pixels, lower bound
PRM_MAX_SIZE = 2  # ring pixels, upper bound (also the fill limit)
PRM_MIN_INNER = 3  # inner disc pixels, lower bound
PRM_ROUND_TOL = 4  # test 1
PRM_RATIO_TOL = 5  # test 3
PRM_CDIST_ABS = 6  # test 4, px
PRM_CDIST_RATIO = 7  # test 4, fraction of the ring's bounding-box size
PRM_CIRC_TOL = 8  # test 5
PRM_CENTROID_RATIO = 9  # test 6, fraction of the outer semi-major axis
PRM_CENTROID_ABS = 10  # test 6, px
PRM_GREY_TOL = 11  # test 7, relative tolerance on the grey-level diameter ratio
PRM_RATIO_LO = 12  # accepted diameter ratios [lo, hi] (lo = hi = r for one pattern)
PRM_RATIO_HI = 13
PRM_SUBPIXEL = 14  # 1: grey-level refinement of the outer ellipse (and test 7)
PRM_WINDOW = 15  # tracking window half-size in outer semi-major axes
PRM_RETRIES = 16  # extra thresholds tried per lost marker and frame
PRM_MAX_MARKERS = 17
PRM_GREY_CENTROID_ABS = 18  # test 7, centroids of pattern and disc from grey levels, px
PRM_GREY_CENTROID_RATIO = 19  # … and as a fraction of the outer semi-major axis
PRM_RATIO_NOISE = 20  # test 3 widened by this / √N_inner (digitisation noise of the disc)
PRM_SEARCH_STRIDE = 21  # full search visits every k-th row and column
N_PRM = 22

# -- result row (float64) ---------------------------------------------------------------
R_CX = 0  # outer ellipse centre (refined), px
R_CY = 1
R_A = 2  # outer semi-axes (refined), px
R_B = 3
R_ANGLE = 4  # major axis from +u toward +v, rad
R_ICX = 5  # inner disc centroid, px
R_ICY = 6
R_IA = 7  # inner semi-axes, px
R_IB = 8
R_NO = 9  # ring pixels
R_NI = 10  # inner pixels
R_THR = 11  # threshold used
R_ROUND = 12  # roundness ρ (test 1)
R_CIRC = 13  # circularity c (test 5)
R_BX0 = 14  # ring bounding box, inclusive
R_BY0 = 15
R_BX1 = 16
R_BY1 = 17
R_TRACKED = 18  # 1 found by tracking, 0 by the full search
R_NEXT_THR = 19  # threshold for the next frame: (ring mean + disc mean)/2
R_BCX = 20  # binary-moment ellipse: centre, semi-axes, angle
R_BCY = 21
R_BA = 22
R_BB = 23
R_BANGLE = 24
R_RING_MEAN = 25  # mean grey of the ring, DN
R_DISC_MEAN = 26  # mean grey of the inner disc, DN
R_GREY_RATIO = 27  # inner/outer diameter ratio from grey levels (refinement)
R_SRC = 28  # index of the track this marker continues, −1 for a new one
N_RES = 29

# -- track row (float64) ----------------------------------------------------------------
T_CX = 0  # centre, px
T_CY = 1
T_VX = 2  # centre displacement over the last frame, px
T_VY = 3
T_THR = 4  # threshold, DN
T_A = 5  # outer semi-major axis, px
T_N = 6  # ring pixels
N_TRACK = 7

# -- fill statistics (int64) ------------------------------------------------------------
S_N = 0  # pixels
S_SX = 1  # Σx, Σy, Σx², Σxy, Σy² over the pixels
S_SY = 2
S_SXX = 3
S_SXY = 4
S_SYY = 5
S_X0 = 6  # bounding box, inclusive
S_Y0 = 7
S_X1 = 8
S_Y1 = 9
S_FLAGS = 10
S_END = 11  # end of the fill's runs in the queue
N_STAT = 12

F_BORDER = 1  # a pixel on the image border
F_ESCAPED = 2  # reached a pixel outside the allowed box
F_ABORTED = 4  # more pixels than the limit (or a full queue)
F_TOUCH = 8  # met another segment of the pass (a piece of an aborted fill)

# -- counters (int64) -------------------------------------------------------------------
C_NEXT = 0  # next free label code
C_LOST = 1  # tracks lost in the last frame
N_CTR = 2

# -- results of test_candidate: 0 or the number of the failed test -----------------------
PASSED = 0
FAIL_SIZE = 1  # test 0: ring size, border
FAIL_ROUNDNESS = 2  # test 1
FAIL_CENTRE = 3  # test 2: light centre, disc enclosed by the ring's box, disc size
FAIL_RATIO = 4  # test 3
FAIL_CONCENTRIC = 5  # test 4
FAIL_CIRCULARITY = 6  # test 5
FAIL_CENTROID = 7  # test 6

_CODE_LIMIT = 2_000_000_000
MAX_WINDOW_CANDIDATES = 16  # candidates passing in a tracking window (the nearest wins)
FAR_PX = 1.0  # band pixels farther outside the binary ellipse do not count
BOX_VAR = 1.0 / 12.0  # variance a pixel's box filter adds to grey-level moments


def queue_capacity(height: int, width: int) -> int:
    """Rows of the run queue for an image: every pixel a run, plus slack."""
    return height * width + 2 * height + 16


@njit(cache=True, error_model="numpy")
def new_pass(ctr):
    """Codes of a fresh classification pass: returns ``base`` (light; dark is base + 1)."""
    base = ctr[C_NEXT]
    ctr[C_NEXT] = base + 2
    return base


@njit(cache=True, error_model="numpy")
def begin_frame(lab, ctr):
    """Start a frame: zero the labels if the code counter nears the int32 limit; the claim code."""
    if ctr[C_NEXT] > _CODE_LIMIT or ctr[C_NEXT] < 1:
        lab[:] = 0
        ctr[C_NEXT] = 1
    claim = ctr[C_NEXT]
    ctr[C_NEXT] = claim + 1
    return claim


@njit(cache=True, error_model="numpy")
def classify(img, lab, p, thr, base, claim):
    """Code of pixel ``p`` in the pass ``base``: classify it now if needed; −1 if claimed."""
    v = lab[p]
    if v >= base:
        return v
    if v == claim:
        return -1
    c = base + 1 if img[p] < thr else base
    lab[p] = c
    return c


@njit(cache=True, error_model="numpy")
def flood_fill(
    img, lab, w, h, x, y, want, seg, thr, base, claim, runs, r0, limit, bx0, by0, bx1, by1, st
):
    """4-connected fill of the class ``want`` from (x, y), labelling it ``seg``.

    (x, y) must be of the class ``want`` (or not yet classified and of that class).
    The fill's runs go to ``runs[r0:st[S_END]]`` and its statistics to ``st``. It stops
    early when a run leaves the inclusive box (bx0, by0)–(bx1, by1) (``F_ESCAPED``) or
    the pixel count passes ``limit`` (``F_ABORTED``); the statistics then cover the runs
    found so far. ``F_TOUCH`` is set when a 4-neighbour belongs to another segment of
    the pass, ``F_BORDER`` when a pixel lies on the image border.
    """
    dark = base + 1
    cap = runs.shape[0]
    n = np.int64(0)
    sx = np.int64(0)
    sy = np.int64(0)
    sxx = np.int64(0)
    sxy = np.int64(0)
    syy = np.int64(0)
    x0 = x
    x1 = x
    y0 = y
    y1 = y
    flags = 0
    tail = r0
    head = r0
    # Scan state: row ``ny`` next to the queued run (ry, rl..rr), from ``xx`` to
    # ``x_end``; ``side`` 0 is the row above, 1 the row below. It starts exhausted, so
    # after the seed run the search for the next run pops the seed run.
    gx = x
    gy = y
    ny = y
    xx = np.int64(1)
    x_end = np.int64(0)
    side = 1
    ry = y
    rl = x
    rr = x
    while True:
        # Grow the run through (gx, gy), label it, queue it, add it to the statistics.
        row = gy * w
        lab[row + gx] = seg
        xl = gx
        while xl > 0:
            q = row + xl - 1
            v = lab[q]
            if v < base and v != claim:
                v = dark if img[q] < thr else base
                if v != want:
                    lab[q] = v
                    break
            elif v != want:
                if v > dark and v != seg:
                    flags |= F_TOUCH
                break
            lab[q] = seg
            xl -= 1
        xr = gx
        while xr < w - 1:
            q = row + xr + 1
            v = lab[q]
            if v < base and v != claim:
                v = dark if img[q] < thr else base
                if v != want:
                    lab[q] = v
                    break
            elif v != want:
                if v > dark and v != seg:
                    flags |= F_TOUCH
                break
            lab[q] = seg
            xr += 1
        if tail >= cap:
            flags |= F_ABORTED
            break
        runs[tail, 0] = gy
        runs[tail, 1] = xl
        runs[tail, 2] = xr
        tail += 1
        length = xr - xl + 1
        rx = (xl + xr) * length // 2  # exact: one of the factors is even
        n += length
        sx += rx
        sy += gy * length
        sxx += (xr * (xr + 1) * (2 * xr + 1) - (xl - 1) * xl * (2 * xl - 1)) // 6
        sxy += gy * rx
        syy += gy * gy * length
        x0 = min(x0, xl)
        x1 = max(x1, xr)
        y0 = min(y0, gy)
        y1 = max(y1, gy)
        if xl == 0 or xr == w - 1 or gy == 0 or gy == h - 1:
            flags |= F_BORDER
        if xl < bx0 or xr > bx1 or gy < by0 or gy > by1:
            flags |= F_ESCAPED
            break
        if n > limit:
            flags |= F_ABORTED
            break
        xx = xr + 2  # xr + 1 is not of the class (or lies past the image edge)
        # Find the next pixel of the class next to a queued run.
        found = False
        while True:
            if xx > x_end:
                if side == 0:
                    side = 1
                    ny = ry + 1
                    xx = rl
                    x_end = rr if ny < h else rl - 1
                    continue
                if head >= tail:
                    break
                ry = np.int64(runs[head, 0])
                rl = np.int64(runs[head, 1])
                rr = np.int64(runs[head, 2])
                head += 1
                side = 0
                ny = ry - 1
                xx = rl
                x_end = rr if ny >= 0 else rl - 1
                continue
            q = ny * w + xx
            v = lab[q]
            if v < base and v != claim:
                v = dark if img[q] < thr else base
                if v == want:
                    found = True
                    break
                lab[q] = v
            elif v == want:
                found = True
                break
            elif v > dark and v != seg:
                flags |= F_TOUCH
            xx += 1
        if not found:
            break
        gx = xx
        gy = ny
    st[S_N] = n
    st[S_SX] = sx
    st[S_SY] = sy
    st[S_SXX] = sxx
    st[S_SXY] = sxy
    st[S_SYY] = syy
    st[S_X0] = x0
    st[S_Y0] = y0
    st[S_X1] = x1
    st[S_Y1] = y1
    st[S_FLAGS] = flags
    st[S_END] = tail


@njit(cache=True, error_model="numpy")
def relabel(lab, w, runs, r0, r1, code):
    """Write ``code`` over every pixel of ``runs[r0:r1]``."""
    for i in range(r0, r1):
        row = np.int64(runs[i, 0]) * w
        for x in range(np.int64(runs[i, 1]), np.int64(runs[i, 2]) + 1):
            lab[row + x] = code


@njit(cache=True, error_model="numpy")
def grey_sum(img, w, runs, r0, r1):
    """Sum of the grey values of the pixels of ``runs[r0:r1]``."""
    total = np.int64(0)
    for i in range(r0, r1):
        row = np.int64(runs[i, 0]) * w
        for x in range(np.int64(runs[i, 1]), np.int64(runs[i, 2]) + 1):
            total += np.int64(img[row + x])
    return total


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
def test_candidate(img, lab, w, h, x, y, thr, base, claim, ctr, runs, prm, limit, st_o, st_i, res):
    """Fill the dark pixel (x, y) as an outer ring, then its centre as the inner disc, and test.

    The tests run in whycon.md §3.4 order: 0 size (and not touching the image border),
    1 roundness, 2 a light centre whose fill stays inside the ring's bounding box,
    3 area ratio, 4 concentric bounding boxes, 5 circularity of the moment ellipse,
    then 6 (added) concentric centroids. The ring fill stops past ``limit`` pixels. On
    success ``res`` holds the binary-moment measurement, and the ring
    (``runs[0:st_o[S_END]]``) and disc (up to ``st_i[S_END]``) stay labelled; when a
    test after the disc's fill fails, the disc goes back to the light class. Returns
    ``PASSED`` (0) or the ``FAIL_*`` number of the failed test.
    """
    seg = ctr[C_NEXT]
    ctr[C_NEXT] = seg + 1
    zero = np.int64(0)  # not a literal 0, which numba would compile a callee for
    flood_fill(
        img, lab, w, h, x, y, base + 1, seg, thr, base, claim, runs, zero, limit, zero, zero, w - 1,
        h - 1, st_o,
    )  # fmt: skip
    if st_o[S_FLAGS] != 0 or st_o[S_N] < prm[PRM_MIN_SIZE]:
        return FAIL_SIZE
    return test_ring(img, lab, w, h, thr, base, claim, ctr, runs, prm, st_o, st_i, res)


@njit(cache=True, error_model="numpy")
def test_ring(img, lab, w, h, thr, base, claim, ctr, runs, prm, st_o, st_i, res):
    """Tests 1 to 6 of a filled ring (``st_o``, big enough); see :func:`test_candidate`."""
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
    if classify(img, lab, cy * w + cx, thr, base, claim) != base:
        return FAIL_CENTRE
    iseg = ctr[C_NEXT]
    ctr[C_NEXT] = iseg + 1
    r0 = st_o[S_END]
    limit = np.int64(prm[PRM_MAX_SIZE])
    flood_fill(
        img, lab, w, h, cx, cy, base, iseg, thr, base, claim, runs, r0, limit, x0 + 1, y0 + 1,
        x1 - 1, y1 - 1, st_i,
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
    res[R_THR] = thr
    res[R_ROUND] = rho
    return PASSED


@njit(cache=True, error_model="numpy")
def _test_pair(st_o, st_i, prm, res):
    """Tests 2 (disc enclosed and big enough) to 6 on a ring and its disc; fills ``res``."""
    n_o = st_o[S_N]
    n_i = st_i[S_N]
    if st_i[S_FLAGS] & (F_ESCAPED | F_ABORTED) or n_i < prm[PRM_MIN_INNER]:
        return FAIL_CENTRE
    # Test 3: q = (N_o/N_i)·r²/(1 − r²) within tolerance of 1, for r anywhere in [lo, hi].
    lo = prm[PRM_RATIO_LO]
    hi = prm[PRM_RATIO_HI]
    k = n_o / n_i
    tol = prm[PRM_RATIO_TOL] + prm[PRM_RATIO_NOISE] / math.sqrt(n_i)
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
    if math.hypot(imx - mx, imy - my) > prm[PRM_CENTROID_ABS] + prm[PRM_CENTROID_RATIO] * a:
        return FAIL_CENTROID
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
def _half_mean(img, w, runs, r0, r1, side):
    """Mean grey of the lighter (``side`` > 0) or darker (< 0) half of ``runs[r0:r1]``'s pixels."""
    total = float(grey_sum(img, w, runs, r0, r1))
    cnt = 0
    for i in range(r0, r1):
        cnt += int(runs[i, 2]) - int(runs[i, 1]) + 1
    if cnt == 0:
        return 0.0
    mean = total / cnt
    acc = 0.0
    kept = 0
    for i in range(r0, r1):
        row = np.int64(runs[i, 0]) * w
        for x in range(np.int64(runs[i, 1]), np.int64(runs[i, 2]) + 1):
            val = float(img[row + x])
            if (val - mean) * side >= 0.0:
                acc += val
                kept += 1
    return acc / kept


@njit(cache=True, error_model="numpy")
def refine(img, lab, w, h, thr, base, claim, ctr, runs, prm, st_o, st_i, res):
    """Grey-level moments of the filled outer ellipse; updates the centre, axes and angle.

    The weighed pixels are the ring, the inner disc and the band of pixels 8-adjacent
    to the ring outside it. A pixel within ``FAR_PX`` of the binary ellipse's edge
    (radial distance |p|·(1 − 1/ρ), ρ its normalised radius), on the outer side of the
    ring (ρ ≥ (1 + r)/2), counts by its darkness d = (white − I)/(white − black)
    clipped to [0, 1], so the anti-aliased outer edge places the ellipse to a small
    fraction of a pixel; pixels farther out (paper edge, floor) do not count, pixels
    farther in count fully (the whole inner disc included: its light belongs to the
    pattern). Cutting the blurred edge profile at the same distance on both sides
    keeps the area unbiased: what is cut outside balances what is rounded up inside.
    Black is the mean of the darker half of the ring, white the mean of the lighter
    half of the band or the disc's mean, whichever is lighter. The variance of a
    pixel's box (1/12) is taken off the grey moments.
    Also measures the white disc from its lightness l = (I − black)/(white − black),
    clipped, summed over the disc and the ring's inner side: its centroid replaces the
    binary one, and √(L/m₀), L the total lightness and m₀ the pattern's weight, is the
    grey-level diameter ratio (test 7). Leaves the ring and disc labelled and returns
    the band's pixels to their class.
    """
    ring_end = st_o[S_END]
    inner_end = st_i[S_END]
    seg = lab[np.int64(runs[0, 0]) * w + np.int64(runs[0, 1])]
    iseg = lab[np.int64(runs[ring_end, 0]) * w + np.int64(runs[ring_end, 1])]
    bseg = ctr[C_NEXT]
    ctr[C_NEXT] = bseg + 1
    dark = base + 1
    tail = inner_end
    cap = runs.shape[0]
    # The band: rows above and below each ring run, one pixel wider, and its two ends.
    for i in range(ring_end):
        ry = int(runs[i, 0])
        rl = int(runs[i, 1])
        rr = int(runs[i, 2])
        for ny in range(max(ry - 1, 0), min(ry + 2, h)):
            row = ny * w
            nx = max(rl - 1, 0)
            x_end = min(rr + 1, w - 1)
            while nx <= x_end:
                if ny == ry and nx == rl:
                    nx = rr + 1  # the run itself
                    continue
                q = row + nx
                v = lab[q]
                nx += 1
                if v == seg or v == iseg or v == bseg or v == claim:  # noqa: PLR1714, SIM109
                    continue
                if v < base:
                    v = dark if img[q] < thr else base
                if v > dark or tail >= cap:
                    continue  # another segment: not ours to weigh
                lab[q] = bseg
                runs[tail, 0] = ny
                runs[tail, 1] = nx - 1
                runs[tail, 2] = nx - 1
                tail += 1
    if tail == inner_end:
        return
    black = _half_mean(img, w, runs, np.int64(0), ring_end, -1.0)
    white = max(_half_mean(img, w, runs, inner_end, tail, 1.0), res[R_DISC_MEAN])
    for i in range(inner_end, tail):
        p = np.int64(runs[i, 0]) * w + np.int64(runs[i, 1])
        lab[p] = dark if img[p] < thr else base
    span = white - black
    if span < 4.0:
        return
    ox = res[R_BCX]
    oy = res[R_BCY]
    ca = math.cos(res[R_BANGLE])
    sa = math.sin(res[R_BANGLE])
    ia2 = 1.0 / (res[R_BA] * res[R_BA])
    ib2 = 1.0 / max(res[R_BB] * res[R_BB], 1e-6)
    split = 0.5 * (1.0 + prm[PRM_RATIO])
    split2 = split * split
    # Pixels whose radial distance |p|·(1 − 1/ρ) from the binary ellipse exceeds FAR_PX
    # lie outside 1 + FAR_PX/b in ρ; cheap test first, exact one for the rest.
    far2 = (1.0 + FAR_PX / max(res[R_BB], 1.0)) ** 2
    light = 0.0
    lx = 0.0
    ly = 0.0
    for i in range(ring_end, inner_end):
        cy = np.int64(runs[i, 0])
        row = cy * w
        for cx in range(np.int64(runs[i, 1]), np.int64(runs[i, 2]) + 1):
            lt = min(max((float(img[row + cx]) - black) / span, 0.0), 1.0)
            light += lt
            lx += lt * (cx - ox)
            ly += lt * (cy - oy)
    # The disc counts fully: its moments about (ox, oy) from the fill's sums.
    ni = float(st_i[S_N])
    isx = float(st_i[S_SX])
    isy = float(st_i[S_SY])
    m0 = ni
    m1x = isx - ni * ox
    m1y = isy - ni * oy
    m2xx = float(st_i[S_SXX]) - 2.0 * ox * isx + ni * ox * ox
    m2xy = float(st_i[S_SXY]) - ox * isy - oy * isx + ni * ox * oy
    m2yy = float(st_i[S_SYY]) - 2.0 * oy * isy + ni * oy * oy
    for i in range(tail):
        if ring_end <= i < inner_end:
            continue
        cy = np.int64(runs[i, 0])
        fy = cy - oy
        row = cy * w
        for cx in range(np.int64(runs[i, 1]), np.int64(runs[i, 2]) + 1):
            fx = cx - ox
            u = fx * ca + fy * sa
            v = -fx * sa + fy * ca
            rho2 = u * u * ia2 + v * v * ib2
            if rho2 >= far2:
                continue
            wt = 1.0
            if rho2 >= split2:
                dist = math.sqrt(fx * fx + fy * fy) * (1.0 - 1.0 / math.sqrt(rho2))
                if dist > FAR_PX:
                    continue
                if dist >= -FAR_PX:
                    wt = min(max((white - float(img[row + cx])) / span, 0.0), 1.0)
            elif i < ring_end:
                lt = min(max((float(img[row + cx]) - black) / span, 0.0), 1.0)
                light += lt
                lx += lt * fx
                ly += lt * fy
            m0 += wt
            m1x += wt * fx
            m1y += wt * fy
            m2xx += wt * fx * fx
            m2xy += wt * fx * fy
            m2yy += wt * fy * fy
    mx = m1x / m0
    my = m1y / m0
    if abs(mx) > 1.0 or abs(my) > 1.0:
        return  # a refinement that far from the binary centre is not trusted
    cxx = m2xx / m0 - mx * mx - BOX_VAR
    cyy = m2yy / m0 - my * my - BOX_VAR
    a, b, angle, _ = ellipse_from_moments(m0, cxx, m2xy / m0 - mx * my, cyy)
    res[R_CX] = ox + mx
    res[R_CY] = oy + my
    res[R_A] = a
    res[R_B] = b
    res[R_ANGLE] = angle
    res[R_GREY_RATIO] = math.sqrt(max(light, 0.0) / m0)
    if light > 0.0:
        res[R_ICX] = ox + lx / light
        res[R_ICY] = oy + ly / light


@njit(cache=True, error_model="numpy")
def accept(img, lab, w, h, thr, base, claim, ctr, runs, prm, st_o, st_i, res):
    """Refine a candidate that passed (if enabled), run test 7, and claim its pixels.

    Test 7 (added; with refinement only) checks the grey-level measurement: the
    diameter ratio lies within ``PRM_GREY_TOL`` (relative) of the expected ratios, and
    the centroids of the pattern and of its white disc lie within
    ``PRM_GREY_CENTROID_ABS`` + ``PRM_GREY_CENTROID_RATIO``·a of each other. Unlike
    the binary area ratio, the first does not depend on the threshold: it separates
    rings of ratio 0.3 or 0.55 from 0.41 even at 8 px across. The second rejects a
    marker with a part of its ring hidden (the pattern's centroid moves away from the
    disc's by about as much as the error that would be reported). Returns False
    (nothing claimed) if test 7 fails.
    """
    if prm[PRM_SUBPIXEL] > 0.0:
        refine(img, lab, w, h, thr, base, claim, ctr, runs, prm, st_o, st_i, res)
        g = res[R_GREY_RATIO]
        tol = prm[PRM_GREY_TOL]
        if g < prm[PRM_RATIO_LO] * (1.0 - tol) or g > prm[PRM_RATIO_HI] * (1.0 + tol):
            return False
        offset = math.hypot(res[R_CX] - res[R_ICX], res[R_CY] - res[R_ICY])
        if offset > prm[PRM_GREY_CENTROID_ABS] + prm[PRM_GREY_CENTROID_RATIO] * res[R_A]:
            return False
    relabel(lab, w, runs, np.int64(0), st_i[S_END], claim)
    return True


@njit(cache=True, error_model="numpy")
def darkest(img, w, runs, r0, r1):
    """(x, y) of the darkest pixel of ``runs[r0:r1]``."""
    best = 256
    bx = int(runs[r0, 1])
    by = int(runs[r0, 0])
    for i in range(r0, r1):
        y = int(runs[i, 0])
        row = y * w
        for x in range(int(runs[i, 1]), int(runs[i, 2]) + 1):
            v = int(img[row + x])
            if v < best:
                best = v
                bx = x
                by = y
    return bx, by


@njit(cache=True, error_model="numpy")
def verify(img, lab, w, h, x, y, claim, ctr, runs, prm, limit, st_o, st_i, res):
    """Test a candidate again at its own threshold; on success refine and claim it.

    A candidate found at some search threshold (``res`` holds that measurement) is
    filled again from its darkest ring pixel (x, y), in a fresh pass, at the midpoint
    of its ring and disc greys, the threshold it will be tracked with. Thresholds far
    from that midpoint shift the ring/disc boundary, and so the area ratio: a ring of
    the wrong ratio can pass at some threshold, hardly at its own. Returns True if the
    candidate passes there too, nearly at the same place (``res`` then holds the final
    measurement).
    """
    own = min(max(np.int64(math.floor(res[R_NEXT_THR] + 0.5)), np.int64(1)), np.int64(255))
    if img[y * w + x] >= own:
        return False
    cx = res[R_BCX]
    cy = res[R_BCY]
    tol = 1.0 + 0.1 * res[R_BA]
    base = new_pass(ctr)
    passed = test_candidate(
        img, lab, w, h, x, y, own, base, claim, ctr, runs, prm, limit, st_o, st_i, res
    )
    if passed != PASSED or math.hypot(res[R_BCX] - cx, res[R_BCY] - cy) > tol:
        return False
    return accept(img, lab, w, h, own, base, claim, ctr, runs, prm, st_o, st_i, res)


@njit(cache=True, error_model="numpy")
def scan_box(
    img, lab, w, h, x0, y0, x1, y1, thr, base, claim, ctr, runs, prm, limit, seeds, out, stride
):
    """Test every dark component met in the box (x0, y0)–(x1, y1) as a ring candidate.

    Scans every ``stride``-th row and column (a dark ring at least ``stride`` px wide
    is always met); each dark pixel not yet in a segment of the pass ``base`` starts
    a candidate: its ring is filled and, if big enough, tested (:func:`test_ring`).
    For each candidate that passes, up to ``len(seeds)``, ``seeds`` gets a row
    (seed x, seed y, darkest ring pixel x, y) and ``out`` its measurement; candidates
    stay labelled, unclaimed. Returns the number of candidates that passed.
    """
    st_o = np.empty(N_STAT, dtype=np.int64)
    st_i = np.empty(N_STAT, dtype=np.int64)
    dark = base + 1
    min_size = prm[PRM_MIN_SIZE]
    room = seeds.shape[0]
    zero = np.int64(0)  # not a literal 0, which numba would compile a callee for
    n = 0
    for y in range(y0, y1 + 1, stride):
        row = y * w
        for x in range(x0, x1 + 1, stride):
            p = row + x
            if img[p] >= thr:
                continue
            v = lab[p]
            if v == claim or (v >= base and v != dark):
                continue
            seg = ctr[C_NEXT]
            ctr[C_NEXT] = seg + 1
            flood_fill(
                img, lab, w, h, x, y, dark, seg, thr, base, claim, runs, zero, limit, zero, zero,
                w - 1, h - 1, st_o,
            )  # fmt: skip
            if st_o[S_FLAGS] != 0 or st_o[S_N] < min_size:
                continue
            if test_ring(img, lab, w, h, thr, base, claim, ctr, runs, prm, st_o, st_i, out[n]):
                continue
            seeds[n, 0] = x
            seeds[n, 1] = y
            seeds[n, 2], seeds[n, 3] = darkest(img, w, runs, zero, st_o[S_END])
            n += 1
            if n >= room:
                return n
    return n


@njit(cache=True, error_model="numpy")
def search_region(
    img, lab, w, h, x0, y0, x1, y1, thr, base, claim, ctr, runs, prm, out, n_out, max_out
):
    """Full search of the box (x0, y0)–(x1, y1) for new markers.

    Every dark component is a candidate (:func:`scan_box`); after the scan, the
    candidates that passed are verified at their own threshold (:func:`verify`, which
    refines and claims them) and appended to ``out[n_out:]``. Verifying after the scan
    leaves the scan's labels alone. Returns the new ``n_out``.
    """
    room = max_out - n_out
    if room <= 0:
        return n_out
    st_o = np.empty(N_STAT, dtype=np.int64)
    st_i = np.empty(N_STAT, dtype=np.int64)
    limit = np.int64(prm[PRM_MAX_SIZE])
    seeds = np.empty((room, 4), dtype=np.int64)
    cand = out[n_out:max_out]
    stride = max(np.int64(prm[PRM_SEARCH_STRIDE]), np.int64(1))
    n_cand = scan_box(
        img, lab, w, h, x0, y0, x1, y1, thr, base, claim, ctr, runs, prm, limit, seeds, cand, stride
    )
    kept = 0
    for i in range(n_cand):
        res = cand[i]
        if verify(
            img, lab, w, h, seeds[i, 2], seeds[i, 3], claim, ctr, runs, prm, limit, st_o, st_i,
            res,
        ):  # fmt: skip
            if kept < i:
                cand[kept] = res
            kept += 1
    return n_out + kept


@njit(cache=True, error_model="numpy")
def _window_range(img, w, x0, y0, x1, y1):
    """Darkest and lightest grey in the box, DN."""
    lo = np.int64(255)
    hi = np.int64(0)
    for y in range(y0, y1 + 1):
        row = y * w
        for x in range(x0, x1 + 1):
            v = np.int64(img[row + x])
            lo = min(lo, v)
            hi = max(hi, v)
    return lo, hi


@njit(cache=True, error_model="numpy")
def van_der_corput(k):
    """k-th term (k ≥ 1) of the binary subdivision 1/2, 1/4, 3/4, 1/8, 3/8, … (whycon.md §3.6)."""
    div = 1
    while div * 2 <= k:
        div *= 2
    return ((k - div) + 0.5) / div


@njit(cache=True, error_model="numpy")
def track_one(img, lab, w, h, trk, claim, ctr, runs, prm, res, st_o, st_i, seeds, cand):
    """Find one tracked marker again; returns True with ``res`` filled, or False.

    First, as WhyCon does, scan right from the predicted centre (previous centre plus
    the previous displacement) to the first dark pixel and test only that candidate.
    If it fails, search a window around the prediction at the marker's threshold, then
    at thresholds from the binary subdivision of the window's grey range (midpoint,
    1/4, 3/4, …), ``PRM_RETRIES`` of them; the passing candidate nearest the
    prediction wins, preferably verified at its own threshold (:func:`verify`). Ring
    fills stop at four times the marker's last ring size, so a ring merged with a dark
    background costs little. ``st_o``, ``st_i``, ``seeds`` (K, 4) and ``cand`` (K,
    N_RES) are scratch arrays.
    """
    own = np.int64(trk[T_THR])
    limit = min(np.int64(prm[PRM_MAX_SIZE]), np.int64(4.0 * trk[T_N]) + 64)
    px = trk[T_CX] + trk[T_VX]
    py = trk[T_CY] + trk[T_VY]
    xs = min(max(np.int64(math.floor(px + 0.5)), 0), w - 1)
    ys = min(max(np.int64(math.floor(py + 0.5)), 0), h - 1)
    half = np.int64(math.ceil(prm[PRM_WINDOW] * trk[T_A] + math.hypot(trk[T_VX], trk[T_VY]))) + 2
    wx0 = max(xs - half, 0)
    wy0 = max(ys - half, 0)
    wx1 = min(xs + half, w - 1)
    wy1 = min(ys + half, h - 1)
    lo = np.int64(0)
    hi = np.int64(255)
    for k in range(-1, np.int64(prm[PRM_RETRIES]) + 1):
        thr = own
        if k == -1:  # WhyCon's walk to the right from the predicted centre
            base = new_pass(ctr)
            row = ys * w
            bx = -1
            by = ys
            for x in range(xs, wx1 + 1):
                if classify(img, lab, row + x, thr, base, claim) == base + 1:
                    bx = x
                    break
            if bx < 0:
                continue
        else:
            if k == 1:
                lo, hi = _window_range(img, w, wx0, wy0, wx1, wy1)
            if k >= 1:
                if hi - lo < 8:
                    return False
                thr = lo + np.int64(math.floor(van_der_corput(k) * (hi - lo) + 0.5))
            base = new_pass(ctr)
            n_cand = scan_box(
                img, lab, w, h, wx0, wy0, wx1, wy1, thr, base, claim, ctr, runs, prm, limit,
                seeds, cand, np.int64(1),
            )  # fmt: skip
            if n_cand == 0:
                continue
            best = 0
            best_d = math.inf
            for i in range(n_cand):
                d = math.hypot(cand[i, R_BCX] - px, cand[i, R_BCY] - py)
                if d < best_d:
                    best_d = d
                    best = i
            bx = int(seeds[best, 0])
            by = int(seeds[best, 1])
            res[:] = cand[best]
            if k >= 1 and verify(
                img, lab, w, h, seeds[best, 2], seeds[best, 3], claim, ctr, runs, prm, limit,
                st_o, st_i, res,
            ):  # fmt: skip
                return True
            base = new_pass(ctr)
        passed = test_candidate(
            img, lab, w, h, bx, by, thr, base, claim, ctr, runs, prm, limit, st_o, st_i, res
        )
        if passed == PASSED and accept(
            img, lab, w, h, thr, base, claim, ctr, runs, prm, st_o, st_i, res
        ):
            return True
    return False


@njit(cache=True, error_model="numpy")
def detect_frame(img, lab, w, h, runs, ctr, prm, tracks, n_tracks, search, search_thr, out):
    """One frame: track the known markers, then (if asked or if one was lost) one full search.

    ``tracks[:n_tracks]`` are the markers of the previous frame (``T_*`` columns).
    Found markers go to ``out`` (``R_*`` columns): tracked ones first, in track order,
    then new ones in scan order. ``ctr[C_LOST]`` receives the number of lost tracks.
    Returns the number of rows written.
    """
    claim = begin_frame(lab, ctr)
    max_out = min(np.int64(prm[PRM_MAX_MARKERS]), out.shape[0])
    zero = np.int64(0)  # not a literal 0, which numba would compile a callee for
    n_out = zero
    lost = 0
    st_o = np.empty(N_STAT, dtype=np.int64)
    st_i = np.empty(N_STAT, dtype=np.int64)
    seeds = np.empty((MAX_WINDOW_CANDIDATES, 4), dtype=np.int64)
    cand = np.empty((MAX_WINDOW_CANDIDATES, N_RES))
    for i in range(n_tracks):
        if n_out >= max_out:
            break
        res = out[n_out]
        if track_one(
            img, lab, w, h, tracks[i], claim, ctr, runs, prm, res, st_o, st_i, seeds, cand
        ):
            res[R_TRACKED] = 1.0
            res[R_SRC] = i
            n_out += 1
        else:
            lost += 1
    ctr[C_LOST] = lost
    if (search or lost > 0) and n_out < max_out:
        base = new_pass(ctr)
        n_out = search_region(
            img, lab, w, h, zero, zero, w - 1, h - 1, search_thr, base, claim, ctr, runs, prm, out,
            n_out, max_out,
        )  # fmt: skip
    return n_out


@njit(cache=True, error_model="numpy")
def search_frame(img, lab, w, h, runs, ctr, prm, thresholds, out):
    """Full searches at each of ``thresholds`` in turn (one frame, claims shared).

    Returns the number of rows written to ``out``.
    """
    claim = begin_frame(lab, ctr)
    max_out = min(np.int64(prm[PRM_MAX_MARKERS]), out.shape[0])
    zero = np.int64(0)  # not a literal 0, which numba would compile a callee for
    n_out = zero
    for i in range(thresholds.shape[0]):
        if n_out >= max_out:
            break
        base = new_pass(ctr)
        n_out = search_region(
            img, lab, w, h, zero, zero, w - 1, h - 1, np.int64(thresholds[i]), base, claim, ctr,
            runs, prm, out, n_out, max_out,
        )  # fmt: skip
    return n_out


@njit(cache=True, error_model="numpy")
def update_tracks(out, n, old, new, level_fraction):
    """Tracks for the next frame from this frame's ``out[:n]`` (``old``: this frame's tracks).

    Writes ``new[:n]``: the refined centre, its displacement since the track it
    continues (0 for a new marker), the next threshold (ring mean + disc mean)/2
    clipped to 1..255, the semi-major axis and the ring's pixel count. Returns the
    full-search level, the median over markers of ring + f·(disc − ring) with
    f = ``level_fraction``, or −1 without markers.
    """
    level = np.empty(n)
    for i in range(n):
        row = out[i]
        src = np.int64(row[R_SRC])
        new[i, T_CX] = row[R_CX]
        new[i, T_CY] = row[R_CY]
        if src >= 0:
            new[i, T_VX] = row[R_CX] - old[src, T_CX]
            new[i, T_VY] = row[R_CY] - old[src, T_CY]
        else:
            new[i, T_VX] = 0.0
            new[i, T_VY] = 0.0
        new[i, T_THR] = min(max(math.floor(row[R_NEXT_THR] + 0.5), 1.0), 255.0)
        new[i, T_A] = row[R_A]
        new[i, T_N] = row[R_NO]
        level[i] = row[R_RING_MEAN] + level_fraction * (row[R_DISC_MEAN] - row[R_RING_MEAN])
    if n == 0:
        return -1.0
    for i in range(1, n):  # insertion sort: a handful of markers
        v = level[i]
        j = i - 1
        while j >= 0 and level[j] > v:
            level[j + 1] = level[j]
            j -= 1
        level[j + 1] = v
    mid = 0.5 * (level[(n - 1) // 2] + level[n // 2])
    return min(max(math.floor(mid + 0.5), 1.0), 255.0)


# -- WhyCode identities -----------------------------------------------------------------
D_ID = 0  # decoded identity, −1 if none
D_YAW = 1  # rad
D_QUALITY = 2  # fraction of code samples that agree with the decoded half-bits
N_DECODE = 3
MIN_QUALITY = 0.7  # decodes whose samples agree less are dropped


@njit(cache=True, error_model="numpy")
def decode_codes(img, w, h, ells, thresholds, bits, n_samples, radius, lut_id, lut_rot, out):
    """Decode the Manchester-coded WhyCode ring of each ellipse (whycon.md §6.2–6.4).

    ``ells`` rows are (cx, cy, a, b, angle) of outer ellipses in px / rad. The code is
    sampled, bilinearly, at ``n_samples`` (a multiple of 2·bits) equal steps of the
    ellipse parameter θ on the ellipse scaled by ``radius``. Between a fifth and four
    fifths of the samples must be darker than the marker's threshold
    (``thresholds``), which rejects plain rings. The samples are binarised against
    their mean; the half-bit grid is placed by the circular mean of the edge phases;
    each half-bit is read as the mean of its central half; the Manchester pairing is
    the one alignment in which every pair differs; the word (most significant bit
    first, a bit is 0 when its first half is dark) is looked up in ``lut_id`` /
    ``lut_rot``. Yaw = θ of the canonical bit 0 + the ellipse angle. ``out`` rows get
    (id, yaw, quality); id −1 when the ring is not a valid code or fewer than
    ``MIN_QUALITY`` of the samples agree with the decoded half-bits.
    """
    n2 = 2 * bits
    segw = n_samples // n2
    g = np.empty(n_samples)
    cells = np.zeros(n2, dtype=np.bool_)
    two_pi = 2.0 * math.pi
    for k in range(ells.shape[0]):
        out[k, D_ID] = -1.0
        out[k, D_YAW] = math.nan
        out[k, D_QUALITY] = 0.0
        cx = ells[k, 0]
        cy = ells[k, 1]
        a = radius * ells[k, 2]
        b = radius * ells[k, 3]
        ca = math.cos(ells[k, 4])
        sa = math.sin(ells[k, 4])
        inside = True
        total = 0.0
        for j in range(n_samples):
            t = two_pi * j / n_samples
            ct = math.cos(t)
            s_t = math.sin(t)
            u = cx + a * ct * ca - b * s_t * sa
            v = cy + a * ct * sa + b * s_t * ca
            if not (0.0 <= u <= w - 1 and 0.0 <= v <= h - 1):
                inside = False
                break
            xi = np.int64(math.floor(u))
            yi = np.int64(math.floor(v))
            fx = u - xi
            fy = v - yi
            xj = xi + 1 if fx > 0.0 else xi
            yj = yi + 1 if fy > 0.0 else yi
            p00 = float(img[yi * w + xi])
            p01 = float(img[yi * w + xj])
            p10 = float(img[yj * w + xi])
            p11 = float(img[yj * w + xj])
            top = p00 + fx * (p01 - p00)
            g[j] = top + fy * (p10 + fx * (p11 - p10) - top)
            total += g[j]
        if not inside:
            continue
        mean = total / n_samples
        n_dark = 0
        n_below = 0
        for j in range(n_samples):
            if g[j] < mean:
                n_dark += 1
            if g[j] < thresholds[k]:
                n_below += 1
        if n_dark < n_samples // 4 or n_dark > n_samples - n_samples // 4:
            continue
        if n_below < n_samples // 5 or n_below > n_samples - n_samples // 5:
            continue  # not a two-tone ring at the marker's own threshold (a plain ring)
        sum_c = 0.0
        sum_s = 0.0
        n_edges = 0
        for j in range(n_samples):
            jm = j - 1 if j > 0 else n_samples - 1
            if (g[j] < mean) != (g[jm] < mean):
                phase = two_pi * (j - 0.5) / segw
                sum_c += math.cos(phase)
                sum_s += math.sin(phase)
                n_edges += 1
        if n_edges < bits:
            continue
        off = math.atan2(sum_s, sum_c) * segw / two_pi
        for m in range(n2):
            j0 = np.int64(math.ceil(off + (m + 0.25) * segw))
            j1 = np.int64(math.floor(off + (m + 0.75) * segw))
            acc = 0.0
            cnt = 0
            for j in range(j0, j1 + 1):
                acc += g[j % n_samples]
                cnt += 1
            cells[m] = acc / max(cnt, 1) < mean
        align = -1
        for a0 in range(2):
            ok = True
            for i in range(bits):
                if cells[(2 * i + a0) % n2] == cells[(2 * i + 1 + a0) % n2]:
                    ok = False
                    break
            if ok:
                if align >= 0:
                    align = -2  # both alignments fit: a periodic word
                    break
                align = a0
        if align < 0:
            continue
        word = 0
        for i in range(bits):
            word = word * 2 + (0 if cells[(2 * i + align) % n2] else 1)
        ident = lut_id[word]
        if ident < 0:
            continue
        agree = 0
        for j in range(n_samples):
            cell = np.int64(math.floor((j - off) / segw)) % n2
            if (g[j] < mean) == cells[cell]:
                agree += 1
        quality = agree / n_samples
        out[k, D_QUALITY] = quality
        if quality < MIN_QUALITY:
            continue
        theta0 = two_pi * (off + align * segw) / n_samples
        yaw = theta0 - lut_rot[word] * two_pi / bits + ells[k, 4]
        out[k, D_ID] = ident
        out[k, D_YAW] = math.atan2(math.sin(yaw), math.cos(yaw))
