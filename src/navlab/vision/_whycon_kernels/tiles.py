"""Local thresholds for the full search: one per tile, from the grey range around it.

A single grey threshold cannot serve a whole frame: a dim sheet in one corner, a
bright one under a lamp, vignetting. And a threshold above the floor's grey makes the
whole floor one dark segment, which costs a fill of the whole frame. The full search
therefore classifies each pixel against the threshold of its tile of 2^k × 2^k px:
by default the midpoint of the darkest and lightest grey of the tile and its eight
neighbours (sampled on every other row and column), where that range is at least
the minimum contrast. Tiles without contrast (a uniform floor, the inside of a wide ring) take
the mean threshold of their neighbours that have one, spreading outwards; a frame
with no contrast anywhere gets threshold 0 (nothing is dark). A uniform floor is
therefore never dark unless it borders something darker, so the search's cost is
that of the frame's texture, not of its area.

This is the tile scheme of AprilTag 3's threshold step (Olson, "AprilTag: a robust and
flexible visual fiducial system", ICRA 2011; Wang & Olson, IROS 2016), applied to
WhyCon's lazily classified flood fill.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def local_thresholds(img, w, h, tsh, min_contrast, fraction, tmap, lo, hi, ty0, ty1):
    """Fill ``tmap`` (th·tw,) int32 with the thresholds of the tile rows ty0 ≤ ty < ty1; returns tw.

    ``img`` is the flat (H·W,) uint8 frame; tiles are 2^tsh px; a tile's threshold is
    lo + ``fraction``·(hi − lo) of its 3 × 3 neighbourhood's grey range [lo, hi] (its
    neighbours within those rows); ``lo`` and ``hi`` are int32 scratch arrays of at
    least th·tw entries. The other rows of ``tmap`` are left as they were.
    """
    size = 1 << tsh
    tw = (w + size - 1) >> tsh
    th = (h + size - 1) >> tsh
    ty0 = max(ty0, 0)
    ty1 = min(ty1, th)
    i0 = ty0 * tw
    i1 = ty1 * tw
    n = i1 - i0
    if n <= 0:
        return tw
    for i in range(i0, i1):
        lo[i] = 255
        hi[i] = 0
    for y in range(ty0 << tsh, min(ty1 << tsh, h), 2):
        row = y * w
        trow = (y >> tsh) * tw
        for tx in range(tw):
            x0 = tx << tsh
            x1 = min(x0 + size, w)
            mn = lo[trow + tx]
            mx = hi[trow + tx]
            for x in range(x0, x1, 2):
                v = np.int32(img[row + x])
                mn = min(mn, v)
                mx = max(mx, v)
            lo[trow + tx] = mn
            hi[trow + tx] = mx
    # 3 × 3 dilation of the ranges, then the thresholds where there is contrast.
    for ty in range(ty0, ty1):
        for tx in range(tw):
            mn = 255
            mx = 0
            for dy in range(-1, 2):
                yy = ty + dy
                if yy < ty0 or yy >= ty1:
                    continue
                for dx in range(-1, 2):
                    xx = tx + dx
                    if xx < 0 or xx >= tw:
                        continue
                    mn = min(mn, lo[yy * tw + xx])
                    mx = max(mx, hi[yy * tw + xx])
            if mx - mn >= min_contrast:
                tmap[ty * tw + tx] = mn + np.int32(fraction * (mx - mn) + 0.5)
            else:
                tmap[ty * tw + tx] = -1
    # Spread thresholds into the tiles without contrast (mean of defined neighbours).
    missing = 0
    for i in range(i0, i1):
        if tmap[i] < 0:
            missing += 1
    if missing == n:
        for i in range(i0, i1):
            tmap[i] = 0
        return tw
    while missing > 0:
        for i in range(i0, i1):
            lo[i] = tmap[i]
        for ty in range(ty0, ty1):
            for tx in range(tw):
                i = ty * tw + tx
                if lo[i] >= 0:
                    continue
                total = 0
                count = 0
                for dy in range(-1, 2):
                    yy = ty + dy
                    if yy < ty0 or yy >= ty1:
                        continue
                    for dx in range(-1, 2):
                        xx = tx + dx
                        if xx < 0 or xx >= tw:
                            continue
                        v = lo[yy * tw + xx]
                        if v >= 0:
                            total += v
                            count += 1
                if count > 0:
                    tmap[i] = (total + count // 2) // count
                    missing -= 1
    return tw
