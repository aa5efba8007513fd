"""Full search, tracking and the per-frame driver of the WhyCon detector.

A frame tracks the known markers first, each from its predicted centre, then runs
at most one full search for new ones (whycon.md §3.2, §3.6).
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.accept import accept, test_candidate, test_ring, verify
from navlab.vision._whycon_kernels.fill import begin_frame, classify, darkest, flood_fill, new_pass
from navlab.vision._whycon_kernels.layout import (
    C_LOST,
    C_NEXT,
    MAX_WINDOW_CANDIDATES,
    N_RES,
    N_STAT,
    PASSED,
    PRM_MAX_MARKERS,
    PRM_MAX_SIZE,
    PRM_MIN_SIZE,
    PRM_RETRIES,
    PRM_SEARCH_STRIDE,
    PRM_WINDOW,
    R_A,
    R_BCX,
    R_BCY,
    R_CX,
    R_CY,
    R_DISC_MEAN,
    R_NEXT_THR,
    R_NO,
    R_RING_MEAN,
    R_SRC,
    R_TRACKED,
    S_END,
    S_FLAGS,
    S_N,
    T_A,
    T_CX,
    T_CY,
    T_N,
    T_THR,
    T_VX,
    T_VY,
)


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
