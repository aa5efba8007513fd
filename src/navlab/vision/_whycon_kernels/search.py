"""Full search, tracking and the per-frame driver of the WhyCon detector.

A frame tracks the known markers first, each from its predicted centre, then searches
a band of rows (the whole frame when nothing is tracked or a marker was just lost) for
new ones (whycon.md §3.2, §3.6), against local thresholds (:mod:`.tiles`). A marker
that is not found is *coasting*: for up to ``PRM_COAST`` frames it is looked for again,
every frame, in a window around where its last motion puts it, so a marker hidden for
a moment is reported again in the frame it reappears.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.accept import accept, test_candidate, test_ring, verify
from navlab.vision._whycon_kernels.fill import (
    begin_frame,
    classify,
    darkest,
    flood_fill,
    grey_sum,
    new_pass,
    scalar_map,
)
from navlab.vision._whycon_kernels.layout import (
    C_LOST,
    C_NEXT,
    C_SEARCHED,
    MAX_WINDOW_CANDIDATES,
    N_RES,
    N_STAT,
    N_TRACK,
    PASSED,
    PRM_BLUR_PRIOR,
    PRM_CIRC_TOL,
    PRM_COAST,
    PRM_DISC_FIRST,
    PRM_MAX_MARKERS,
    PRM_MAX_RESIDUAL,
    PRM_MAX_SIZE,
    PRM_MIN_CONTRAST,
    PRM_MIN_INNER,
    PRM_MIN_SIZE,
    PRM_RATIO,
    PRM_RETRIES,
    PRM_ROUND_TOL,
    PRM_SEARCH_STRIDE,
    PRM_SUBPIXEL,
    PRM_TILE_SHIFT,
    PRM_WINDOW,
    R_A,
    R_ANGLE,
    R_B,
    R_BA,
    R_BANGLE,
    R_BB,
    R_BCX,
    R_BCY,
    R_BLACK,
    R_BLUR,
    R_CIRC,
    R_CX,
    R_CY,
    R_DISC_MEAN,
    R_FIT_RI,
    R_FIT_RO,
    R_FLOOR,
    R_IA,
    R_IB,
    R_ICX,
    R_ICY,
    R_NEXT_THR,
    R_NI,
    R_NO,
    R_PAPER,
    R_PAPER_BLUR,
    R_PAPER_SHAPE,
    R_RESIDUAL,
    R_RING_MEAN,
    R_ROUND,
    R_SRC,
    R_TEMPLATE,
    R_THR,
    R_TRACKED,
    R_WHITE,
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
    T_A,
    T_AGE,
    T_ANGLE,
    T_B,
    T_BLACK,
    T_BLUR,
    T_CX,
    T_CY,
    T_FLOOR,
    T_LOST,
    T_N,
    T_PAPER,
    T_PAPER_BLUR,
    T_PAPER_SHAPE,
    T_RI,
    T_RO,
    T_SLOT,
    T_THR,
    T_TPL_RO,
    T_VX,
    T_VY,
    T_WHITE,
)
from navlab.vision._whycon_kernels.measure import RESOLVED, measure, to_grey
from navlab.vision._whycon_kernels.moments import ellipse_from_moments
from navlab.vision._whycon_kernels.profile import (
    N_PAR,
    P_F,
    P_K,
    P_M,
    P_RI,
    P_RO,
    P_S,
    P_SHAPE,
    P_SP,
    P_W,
    PAPER_FIXED,
    PAPER_NONE,
)
from navlab.vision._whycon_kernels.template import (
    G_A,
    G_ANGLE,
    G_B,
    G_CX,
    G_CY,
    G_GAIN,
    G_OFFSET,
    G_RMS,
    G_SCALE,
    H_BAND,
    H_BLACK,
    H_BLUR,
    H_FLOOR,
    H_INNER,
    H_RESIDUAL,
    H_WHITE,
    N_G,
    make_template,
    paint_claim,
    track_template,
)
from navlab.vision._whycon_kernels.tiles import local_thresholds

TEMPLATE_ITERATIONS = 1
WELL_RESOLVED = 2.0  # a white centre of this many blurs measures the camera's blur
DISC_LIMIT = 4000  # light blobs larger than this are not a marker's centre, px
DISC_BOX = 80  # … nor those wider than twice this, px
TEMPLATE_AGE = 150  # frames a template serves before the marker is measured afresh
TEMPLATE_SCALE = 0.05  # … or before its apparent size has changed by this fraction


@njit(cache=True, error_model="numpy")
def scan_box(
    img, lab, w, h, x0, y0, x1, y1, tmap, tsh, tw, base, claim, ctr, runs, prm, limit, seeds,
    out, stride, fy0, fy1,
):  # fmt: skip
    """Test every dark component met in the box (x0, y0)–(x1, y1) as a ring candidate.

    Scans every ``stride``-th row and column (a dark ring at least ``stride`` px wide
    is always met); each dark pixel not yet in a segment of the pass ``base`` starts
    a candidate: its ring is filled (within the rows fy0..fy1: a ring reaching beyond
    them is no candidate) and, if big enough, tested (:func:`test_ring`).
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
        trow = (y >> tsh) * tw
        for x in range(x0, x1 + 1, stride):
            p = row + x
            if img[p] >= tmap[trow + (x >> tsh)]:
                continue
            v = lab[p]
            if v == claim or (v >= base and v != dark):
                continue
            seg = ctr[C_NEXT]
            ctr[C_NEXT] = seg + 1
            flood_fill(
                img, lab, w, h, x, y, dark, seg, tmap, tsh, tw, base, claim, runs, zero, limit,
                zero, fy0, w - 1, fy1, st_o, w < 0,
            )  # fmt: skip
            if st_o[S_FLAGS] != 0 or st_o[S_N] < min_size:
                continue
            if test_ring(img, lab, w, h, tmap, tsh, tw, base, claim, ctr, runs, prm, st_o, st_i,
                         out[n]):  # fmt: skip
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
    img, lab, w, h, x0, y0, x1, y1, tmap, tsh, tw, base, claim, ctr, runs, prm, out, n_out,
    max_out, ctx, prior, fy0, fy1,
):  # fmt: skip
    """Full search of the box (x0, y0)–(x1, y1) for new markers (fills within rows fy0..fy1).

    Every dark component is a candidate (:func:`scan_box`); after the scan, the
    candidates that passed are verified at their own threshold (:func:`verify`, which
    measures and claims them) and appended to ``out[n_out:]``. Verifying after the
    scan leaves the scan's labels alone. Returns the new ``n_out``.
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
        img, lab, w, h, x0, y0, x1, y1, tmap, tsh, tw, base, claim, ctr, runs, prm, limit,
        seeds, cand, stride, fy0, fy1,
    )  # fmt: skip
    kept = 0
    for i in range(n_cand):
        res = cand[i]
        if verify(
            img, lab, w, h, seeds[i, 2], seeds[i, 3], claim, ctr, runs, prm, limit, st_o, st_i,
            res, ctx, prior,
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
def track_one(img, lab, w, h, trk, claim, ctr, runs, prm, res, st_o, st_i, seeds, cand, ctx):
    """Find one tracked marker again; returns True with ``res`` filled, or False.

    First, as WhyCon does, scan right from the predicted centre (last centre plus the
    last motion per frame, times the frames since it was seen) to the first dark
    pixel and test only that candidate. If it fails, search a window around the
    prediction at the marker's threshold, then at thresholds from the binary
    subdivision of the window's grey range (midpoint, 1/4, 3/4, …), ``PRM_RETRIES``
    of them; the passing candidate nearest the prediction wins, preferably verified at
    its own threshold (:func:`verify`). Ring fills stop at four times the marker's
    last ring size, so a ring merged with a dark background costs little. ``st_o``,
    ``st_i``, ``seeds`` (K, 4) and ``cand`` (K, N_RES) are scratch arrays.
    """
    own = np.int64(trk[T_THR])
    limit = min(np.int64(prm[PRM_MAX_SIZE]), np.int64(4.0 * trk[T_N]) + 64)
    steps = trk[T_LOST] + 1.0
    px = trk[T_CX] + steps * trk[T_VX]
    py = trk[T_CY] + steps * trk[T_VY]
    xs = min(max(math.floor(px + 0.5), 0), w - 1)
    ys = min(max(math.floor(py + 0.5), 0), h - 1)
    motion = steps * math.hypot(trk[T_VX], trk[T_VY])
    half = np.int64(math.ceil(prm[PRM_WINDOW] * trk[T_A] * min(steps, 4.0) + motion)) + 2
    wx0 = max(xs - half, 0)
    wy0 = max(ys - half, 0)
    wx1 = min(xs + half, w - 1)
    wy1 = min(ys + half, h - 1)
    lo = np.int64(0)
    hi = np.int64(255)
    one = np.int64(1)
    tsh = np.int64(SCALAR_SHIFT)
    for k in range(-1, int(prm[PRM_RETRIES]) + 1):
        thr = own
        if k == -1:  # WhyCon's walk to the right from the predicted centre
            tmap = scalar_map(thr)
            base = new_pass(ctr)
            bx = -1
            by = ys
            for x in range(xs, wx1 + 1):
                if classify(img, lab, x, ys, w, tmap, tsh, one, base, claim) == base + 1:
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
            tmap = scalar_map(thr)
            base = new_pass(ctr)
            n_cand = scan_box(
                img, lab, w, h, wx0, wy0, wx1, wy1, tmap, tsh, one, base, claim, ctr, runs, prm,
                limit, seeds, cand, one, np.int64(0), h - 1,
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
                st_o, st_i, res, ctx, trk,
            ):  # fmt: skip
                return True
            base = new_pass(ctr)
        passed = test_candidate(
            img, lab, w, h, bx, by, tmap, tsh, one, base, claim, ctr, runs, prm, limit, st_o,
            st_i, res,
        )  # fmt: skip
        if passed == PASSED and accept(
            img, lab, w, h, claim, runs, prm, st_i, res, ctx, trk, trk[T_LOST] == 0.0
        ):
            return True
    return False


@njit(cache=True, error_model="numpy")
def scan_discs(
    img, lab, w, h, tmap, tsh, tw, base, claim, ctr, runs, prm, out, n_out, max_out, ctx,
):  # fmt: skip
    """Light blobs as the centres of markers whose ring merges with a dark surround.

    A ring-first search fails when the ring touches something as dark as itself (a
    marker on grass, a paper folded at one side): the ring's fill spreads into it.
    The white centre is still a small, round, light blob inside dark. Seeds are the
    first light pixel after a dark one on every ``PRM_SEARCH_STRIDE``-th row; a seed's
    light fill stops at DISC_LIMIT pixels, DISC_BOX px from the seed, or where it meets
    an earlier fill (a large light region); a fill that stays small is tested as a
    disc (size, bounding-box roundness, circularity of its moments, dark pixels around
    it) and then as a marker whose outer ellipse is the disc's over the diameter
    ratio, by the grey-level measurement and tests 6 and 7 (:func:`measure`). Accepted
    markers are claimed. Returns the new ``n_out``.
    """
    lut, table, bins, sectors, mom = ctx
    st = np.empty(N_STAT, dtype=np.int64)
    dummy = np.zeros(N_TRACK)
    dark = base + 1
    ratio = prm[PRM_RATIO]
    min_inner = prm[PRM_MIN_INNER]
    stride = max(np.int64(prm[PRM_SEARCH_STRIDE]), np.int64(1))
    zero = np.int64(0)
    for y in range(1, h - 1, stride):
        row = y * w
        trow = (y >> tsh) * tw
        for x in range(1, w - 1):
            if n_out >= max_out:
                return n_out
            p = row + x
            if img[p] < tmap[trow + (x >> tsh)]:
                continue
            v = lab[p]
            if v == claim or v > dark:
                continue
            if classify(img, lab, x - 1, y, w, tmap, tsh, tw, base, claim) != dark:
                continue
            seg = ctr[C_NEXT]
            ctr[C_NEXT] = seg + 1
            flood_fill(
                img, lab, w, h, x, y, base, seg, tmap, tsh, tw, base, claim, runs, zero,
                np.int64(DISC_LIMIT), x - DISC_BOX, y - DISC_BOX, x + DISC_BOX, y + DISC_BOX, st,
                w > 0,
            )  # fmt: skip
            n = st[S_N]
            if st[S_FLAGS] != 0 or n < min_inner:
                continue
            bw = st[S_X1] - st[S_X0] + 1
            bh = st[S_Y1] - st[S_Y0] + 1
            if abs(bw * bh * (math.pi / 4.0) / n - 1.0) > prm[PRM_ROUND_TOL]:
                continue
            mx = st[S_SX] / n
            my = st[S_SY] / n
            cxx = st[S_SXX] / n - mx * mx
            cxy = st[S_SXY] / n - mx * my
            cyy = st[S_SYY] / n - my * my
            ia, ib, angle, c = ellipse_from_moments(float(n), cxx, cxy, cyy)
            if ib < 0.5 or abs(c - 1.0) > 2.0 * prm[PRM_CIRC_TOL] + 1.0 / math.sqrt(n):
                continue
            # Dark all around, just outside the disc, and a ring's width further out
            # not darker than the ring (a dark blob around a light one is not enough).
            ring_sum = 0.0
            ring_dark = 0
            ca = math.cos(angle)
            sa = math.sin(angle)
            for k in range(16):
                t = k * (math.pi / 8.0)
                q = 0.5 * (1.0 + 1.0 / ratio)  # the ring's middle
                px = mx + q * (ia * math.cos(t) * ca - ib * math.sin(t) * sa)
                py = my + q * (ia * math.cos(t) * sa + ib * math.sin(t) * ca)
                ix = min(max(np.int64(math.floor(px + 0.5)), 0), w - 1)
                iy = min(max(np.int64(math.floor(py + 0.5)), 0), h - 1)
                g = img[iy * w + ix]
                ring_sum += g
                if g < tmap[(iy >> tsh) * tw + (ix >> tsh)]:
                    ring_dark += 1
            if ring_dark < 13:
                continue
            disc_mean = grey_sum(img, w, runs, zero, st[S_END]) / n
            res = out[n_out]
            res[:] = 0.0
            res[R_BCX] = mx
            res[R_BCY] = my
            res[R_BA] = ia / ratio
            res[R_BB] = ib / ratio
            res[R_BANGLE] = angle
            res[R_CX] = mx
            res[R_CY] = my
            res[R_ICX] = mx
            res[R_ICY] = my
            res[R_IA] = ia
            res[R_IB] = ib
            res[R_NI] = n
            res[R_NO] = n * (1.0 - ratio * ratio) / (ratio * ratio)
            res[R_RING_MEAN] = ring_sum / 16.0
            res[R_DISC_MEAN] = disc_mean
            res[R_THR] = tmap[trow + (x >> tsh)]
            res[R_CIRC] = c
            res[R_ROUND] = bw * bh * (math.pi / 4.0) / n
            res[R_SRC] = -1.0
            if prm[PRM_SUBPIXEL] <= 0.0:
                continue
            if measure(img, w, h, lut, table, prm, res, dummy, w < 0, bins, sectors, mom):
                continue
            paint_claim(lab, w, h, res[R_CX], res[R_CY], res[R_A], res[R_B], res[R_ANGLE],
                        1.15, claim)  # fmt: skip
            n_out += 1
    return n_out


@njit(cache=True, error_model="numpy")
def full_search(
    img, lab, w, h, runs, ctr, prm, claim, fractions, out, n_out, tiles, ctx, disc_first,
    band0, band1, reach,
):  # fmt: skip
    """Full searches against local thresholds, one per fraction of the tiles' grey range.

    ``tiles`` is ``(tmap, lo, hi)``: int32 scratch arrays of one entry per tile. The
    rows of the tile rows band0 ≤ ty < band1 are searched (all of them: 0 and th or
    more); a ring met there may reach ``reach`` tile rows beyond it (thresholds are set
    that far), so a marker up to that radius is found from the band its centre lies in. With
    ``disc_first`` (and ``PRM_DISC_FIRST``) each pass of a whole-frame search also
    looks for markers from their centres (:func:`scan_discs`). Returns the new ``n_out``.
    """
    tmap, lo, hi = tiles
    max_out = min(np.int64(prm[PRM_MAX_MARKERS]), out.shape[0])
    zero = np.int64(0)
    tsh = np.int64(prm[PRM_TILE_SHIFT])
    th = (h + (1 << tsh) - 1) >> tsh
    band0 = max(band0, zero)
    band1 = min(band1, th)
    whole = band0 == 0 and band1 == th
    ty0 = max(band0 - reach, zero)
    ty1 = min(band1 + reach, th)
    y0 = band0 << tsh
    y1 = min(band1 << tsh, h) - 1
    fy0 = ty0 << tsh
    fy1 = min(ty1 << tsh, h) - 1
    dummy = np.zeros(N_TRACK)
    for f in fractions:
        if n_out >= max_out or y1 < y0:
            break
        tw = local_thresholds(img, w, h, tsh, prm[PRM_MIN_CONTRAST], f, tmap, lo, hi, ty0, ty1)
        base = new_pass(ctr)
        n_out = search_region(
            img, lab, w, h, zero, y0, w - 1, y1, tmap, tsh, tw, base, claim, ctr, runs,
            prm, out, n_out, max_out, ctx, dummy, fy0, fy1,
        )  # fmt: skip
        if whole and disc_first and prm[PRM_DISC_FIRST] > 0.0 and n_out < max_out:
            base = new_pass(ctr)
            n_out = scan_discs(
                img, lab, w, h, tmap, tsh, tw, base, claim, ctr, runs, prm, out, n_out, max_out,
                ctx,
            )  # fmt: skip
    return n_out


@njit(cache=True, error_model="numpy")
def frame_blur(out, n, fallback):
    """The camera's blur, px: the median fitted blur of the well-resolved markers.

    Those of ``out[:n]`` with a white centre of a radius of WELL_RESOLVED blurs or
    more; ``fallback`` if there are none.
    """
    values = np.empty(max(n, 1))
    k = 0
    for i in range(n):
        s = out[i, R_BLUR]
        if s > 0.0 and out[i, R_FIT_RI] >= WELL_RESOLVED * s:
            values[k] = s
            k += 1
    if k == 0:
        return fallback
    return np.median(values[:k])


@njit(cache=True, error_model="numpy")
def remeasure_unresolved(img, w, h, prm, out, start, n, ctx):
    """Measure again, holding the camera's blur, the new markers too small to tell theirs.

    Those of ``out[start:n]`` whose centre was too small to measure their own blur
    (see measure's RESOLVED).
    """
    prior = prm[PRM_BLUR_PRIOR]
    if prior <= 0.0 or prm[PRM_SUBPIXEL] <= 0.0:
        return
    lut, table, bins, sectors, mom = ctx
    row = np.empty(N_RES)
    dummy = np.zeros(N_TRACK)
    for i in range(start, n):
        if out[i, R_TEMPLATE] != 0.0 or out[i, R_FIT_RI] >= RESOLVED * prior:
            continue
        row[:] = out[i]
        if measure(img, w, h, lut, table, prm, row, dummy, w < 0, bins, sectors, mom) == PASSED:
            out[i] = row


@njit(cache=True, error_model="numpy")
def _fit_params(row, p):
    """The profile fit of a result row as a parameter vector; returns its paper mode."""
    p[P_RO] = row[R_FIT_RO]
    p[P_RI] = row[R_FIT_RI]
    p[P_S] = row[R_BLUR]
    p[P_F] = row[R_FLOOR]
    p[P_W] = row[R_WHITE]
    p[P_K] = row[R_BLACK]
    p[P_M] = row[R_PAPER]
    p[P_SP] = row[R_PAPER_BLUR]
    p[P_SHAPE] = row[R_PAPER_SHAPE]
    return PAPER_FIXED if row[R_PAPER] > 0.0 else PAPER_NONE


@njit(cache=True, error_model="numpy")
def _template_due(trk, prm, renew):
    """Whether the track is followed by its template this frame (not measured afresh).

    A template that has served TEMPLATE_AGE frames is renewed by a measurement when
    ``renew`` (the caller allows one renewal per frame, so that the markers found
    together are not all measured again in the same frame); returns (follow, renewed).
    """
    if prm[PRM_SUBPIXEL] <= 0.0 or trk[T_LOST] != 0.0 or trk[T_TPL_RO] <= 0.0:
        return False, False
    scale = trk[T_RO] / trk[T_TPL_RO]
    if abs(scale - 1.0) >= TEMPLATE_SCALE:
        return False, False
    if trk[T_AGE] >= TEMPLATE_AGE and renew:
        return False, True
    return True, False


@njit(cache=True, error_model="numpy")
def _follow(img, w, h, lut, tpl, trk, last, prm, res, g):
    """Follow a track by its template; ``res`` gets its row. Returns False to measure instead."""
    px = trk[T_CX] + trk[T_VX]
    py = trk[T_CY] + trk[T_VY]
    # From the last frame's ellipse: the fit follows a marker that tilts or comes nearer.
    if not track_template(
        img, w, h, lut, tpl, px, py, trk[T_A], trk[T_B], trk[T_ANGLE],
        TEMPLATE_ITERATIONS, g,
    ):  # fmt: skip
        return False
    moved = math.hypot(g[G_CX] - px, g[G_CY] - py)
    limit = min(prm[PRM_MAX_RESIDUAL], 2.0 * tpl[H_RESIDUAL] + 0.02)
    if (
        g[G_RMS] > limit
        or moved > max(2.0, 0.3 * trk[T_A])
        or abs(g[G_SCALE] - 1.0) > 0.1
        or not 0.5 < g[G_GAIN] < 2.0
    ):
        return False
    lam = math.sqrt(g[G_A] * g[G_B]) / trk[T_TPL_RO]  # size against the template's
    res[:] = last
    gain = g[G_GAIN]
    off = g[G_OFFSET]
    res[R_CX] = g[G_CX]
    res[R_CY] = g[G_CY]
    res[R_ICX] = g[G_CX] + (last[R_ICX] - last[R_CX]) * lam / (last[R_FIT_RO] / trk[T_TPL_RO])
    res[R_ICY] = g[G_CY] + (last[R_ICY] - last[R_CY]) * lam / (last[R_FIT_RO] / trk[T_TPL_RO])
    res[R_A] = g[G_A]
    res[R_B] = g[G_B]
    res[R_ANGLE] = g[G_ANGLE]
    ro = lam * trk[T_TPL_RO]
    res[R_FIT_RI] = ro * tpl[H_INNER]
    res[R_FIT_RO] = ro
    res[R_BLUR] = lam * tpl[H_BLUR]
    res[R_WHITE] = gain * tpl[H_WHITE] + off
    res[R_BLACK] = gain * tpl[H_BLACK] + off
    res[R_FLOOR] = gain * tpl[H_FLOOR] + off
    res[R_RESIDUAL] = g[G_RMS]
    res[R_NEXT_THR] = to_grey(lut, 0.5 * (res[R_WHITE] + res[R_BLACK]))
    res[R_THR] = res[R_NEXT_THR]  # not segmented: the midpoint of its levels in this frame
    res[R_TEMPLATE] = 1.0
    return True


@njit(cache=True, error_model="numpy")
def detect_frame(
    img, lab, w, h, runs, ctr, prm, tracks, n_tracks, search, band0, band1, band_reach, fractions,
    out, new_tracks, tiles, ctx, slots,
):  # fmt: skip
    """One frame: track the known markers, then search a band of it (or all) for new ones.

    The search runs if asked, or over all of the frame if a marker was lost in it.

    ``tracks[:n_tracks]`` are the markers of the previous frames (``T_*`` columns),
    coasting ones included. A track with a template is first followed by it
    (:mod:`.template`); the others, and those whose template fails, are found by
    WhyCon's walk and window search and measured afresh. Found markers go to ``out``
    (``R_*`` columns): tracked ones first, in track order, then new ones in scan order.
    ``new_tracks`` receives the tracks for the next frame: one per found marker (in
    ``out`` order), then the coasting ones. ``slots`` is ``(templates, last rows,
    used)``, indexed by the tracks' T_SLOT. With ``search``, the tile rows band0 ≤ ty <
    band1 are searched for new markers up to ``band_reach`` tile rows in radius
    (:func:`full_search`; 0 and th or more: the whole frame).
    ``ctr[C_LOST]`` receives the number of tracks lost in this frame, ``ctr[C_SEARCHED]``
    whether a search ran. Returns (markers, next tracks).
    """
    templates, last, _ = slots
    lut = ctx[0]
    claim = begin_frame(lab, ctr)
    max_out = min(np.int64(prm[PRM_MAX_MARKERS]), out.shape[0])
    pending = np.empty((n_tracks, N_RES))
    followed = np.zeros(n_tracks, dtype=np.bool_)
    found = np.zeros(n_tracks, dtype=np.bool_)
    g = np.empty(N_G)
    n_follow = 0
    renew = n_tracks >= 0  # True, as a run-time bool (see measure._fit_new)
    for i in range(min(n_tracks, max_out)):
        trk = tracks[i]
        follow, renewed = _template_due(trk, prm, renew)
        renew = renew and not renewed
        if follow:
            slot = np.int64(trk[T_SLOT])
            if _follow(img, w, h, lut, templates[slot], trk, last[slot], prm, pending[i], g):
                followed[i] = True
                found[i] = True
                n_follow += 1
    lost = 0
    if n_follow < min(n_tracks, max_out) or search:
        # Other passes run this frame: the followed markers' pixels are not theirs.
        for i in range(n_tracks):
            if followed[i]:
                row = pending[i]
                reach = 1.0 + templates[np.int64(tracks[i, T_SLOT]), H_BAND]
                paint_claim(lab, w, h, row[R_CX], row[R_CY], row[R_A], row[R_B], row[R_ANGLE],
                            reach, claim)  # fmt: skip
        st_o = np.empty(N_STAT, dtype=np.int64)
        st_i = np.empty(N_STAT, dtype=np.int64)
        seeds = np.empty((MAX_WINDOW_CANDIDATES, 4), dtype=np.int64)
        cand = np.empty((MAX_WINDOW_CANDIDATES, N_RES))
        for i in range(min(n_tracks, max_out)):
            if followed[i]:
                continue
            res = pending[i]
            if track_one(
                img, lab, w, h, tracks[i], claim, ctr, runs, prm, res, st_o, st_i, seeds, cand,
                ctx,
            ):  # fmt: skip
                res[R_TEMPLATE] = 0.0
                found[i] = True
            elif tracks[i, T_LOST] == 0.0:
                lost += 1
    n_out = np.int64(0)
    for i in range(min(n_tracks, max_out)):
        if found[i]:
            out[n_out] = pending[i]
            out[n_out, R_TRACKED] = 1.0
            out[n_out, R_SRC] = i
            n_out += 1
    ctr[C_LOST] = lost
    ctr[C_SEARCHED] = 0
    if lost > 0:  # a marker that jumped: the whole frame, now
        band0 = np.int64(0)
        band1 = np.int64(h)
        search = True
    if search and n_out < max_out:
        start = n_out
        n_out = full_search(img, lab, w, h, runs, ctr, prm, claim, fractions, out, n_out, tiles,
                            ctx, n_tracks == 0, band0, band1, band_reach)  # fmt: skip
        for k in range(start, n_out):
            out[k, R_TEMPLATE] = 0.0
        if prm[PRM_BLUR_PRIOR] <= 0.0:
            prm[PRM_BLUR_PRIOR] = frame_blur(out, n_out, 0.0)
            remeasure_unresolved(img, w, h, prm, out, start, n_out, ctx)
        ctr[C_SEARCHED] = 1
    # The camera's blur, for markers too small to tell theirs, follows the resolved ones.
    prm[PRM_BLUR_PRIOR] = frame_blur(out, n_out, prm[PRM_BLUR_PRIOR])
    n_new = update_tracks(out, n_out, tracks, n_tracks, found, prm, new_tracks, slots, ctx[1])
    return n_out, n_new


@njit(cache=True, error_model="numpy")
def search_frame(img, lab, w, h, runs, ctr, prm, fractions, out, tiles, ctx):
    """A stateless detection: full searches at each threshold fraction. Returns the count."""
    claim = begin_frame(lab, ctr)
    n = full_search(img, lab, w, h, runs, ctr, prm, claim, fractions, out, np.int64(0), tiles,
                    ctx, w > 0, np.int64(0), np.int64(h), np.int64(0))  # fmt: skip
    for k in range(n):
        out[k, R_TEMPLATE] = 0.0
    prm[PRM_BLUR_PRIOR] = frame_blur(out, n, 0.0)
    remeasure_unresolved(img, w, h, prm, out, np.int64(0), n, ctx)
    return n


@njit(cache=True, error_model="numpy")
def update_tracks(out, n, old, n_old, found, prm, new, slots, table):
    """Tracks for the next frame from this frame's ``out[:n]``; returns how many.

    One per found marker: its refined ellipse, its motion per frame since the track it
    continues (0 for a new marker), the next threshold clipped to 1..255, its ring
    size and its profile fit; its slot keeps its last row and, when it was measured
    (not followed by its template), a template made from the measurement. Then the
    tracks of ``old`` not found, with T_LOST + 1, while that stays ≤ ``PRM_COAST``;
    the slots of the others are freed.
    """
    templates, last, used = slots
    coast = prm[PRM_COAST]
    subpixel = prm[PRM_SUBPIXEL] > 0.0
    p = np.empty(N_PAR)
    keep = np.zeros(n_old, dtype=np.bool_)
    for i in range(n_old):
        keep[i] = not found[i] and old[i, T_LOST] + 1.0 <= coast
    for i in range(n_old):  # free the slots of tracks that end here
        if not found[i] and not keep[i] and old[i, T_SLOT] >= 0.0:
            used[np.int64(old[i, T_SLOT])] = False
    k = 0
    for i in range(n):
        row = out[i]
        trk = new[k]
        src = np.int64(row[R_SRC])
        if src >= 0:
            trk[:] = old[src]
            steps = old[src, T_LOST] + 1.0
            trk[T_VX] = (row[R_CX] - old[src, T_CX]) / steps
            trk[T_VY] = (row[R_CY] - old[src, T_CY]) / steps
        else:
            trk[:] = 0.0
            trk[T_SLOT] = -1.0
            for j in range(used.shape[0]):
                if not used[j]:
                    used[j] = True
                    trk[T_SLOT] = j
                    break
        trk[T_CX] = row[R_CX]
        trk[T_CY] = row[R_CY]
        trk[T_THR] = min(max(math.floor(row[R_NEXT_THR] + 0.5), 1.0), 255.0)
        trk[T_A] = row[R_A]
        trk[T_B] = max(row[R_B], 0.5)
        trk[T_ANGLE] = row[R_ANGLE]
        if row[R_TEMPLATE] == 0.0:
            trk[T_N] = row[R_NO]
        trk[T_BLUR] = row[R_BLUR]
        trk[T_WHITE] = row[R_WHITE]
        trk[T_BLACK] = row[R_BLACK]
        trk[T_FLOOR] = row[R_FLOOR]
        trk[T_PAPER] = row[R_PAPER]
        trk[T_PAPER_BLUR] = row[R_PAPER_BLUR]
        trk[T_PAPER_SHAPE] = row[R_PAPER_SHAPE]
        trk[T_RO] = row[R_FIT_RO]
        trk[T_RI] = row[R_FIT_RI]
        trk[T_LOST] = 0.0
        slot = np.int64(trk[T_SLOT])
        if slot >= 0:
            last[slot] = row
            if row[R_TEMPLATE] != 0.0:
                trk[T_AGE] += 1.0
            elif subpixel and row[R_FIT_RO] > 0.0:
                mode = _fit_params(row, p)
                q_max = 1.0 + 1.2 * (2.5 * p[P_S] + 0.75) / p[P_RO]
                make_template(table, p, mode, q_max, row[R_RESIDUAL], templates[slot])
                trk[T_TPL_RO] = row[R_FIT_RO]
                trk[T_AGE] = 0.0
        k += 1
    for i in range(n_old):
        if not keep[i] or k >= new.shape[0]:
            if not found[i] and keep[i] and old[i, T_SLOT] >= 0.0:
                used[np.int64(old[i, T_SLOT])] = False
            continue
        new[k] = old[i]
        new[k, T_LOST] = old[i, T_LOST] + 1.0
        k += 1
    return k
