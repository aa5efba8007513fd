"""Lazy pixel classification and the run-based flood fill of the WhyCon detector.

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

Thresholds
----------
A pass classifies against a *threshold map*: ``tmap[(y >> tsh)·tw + (x >> tsh)]`` is
the threshold of pixel (x, y), dark meaning darker than it. The full search uses one
threshold per tile of 2^tsh px (local thresholds, see :mod:`.tiles`); every other pass
a one-entry map with ``tsh = SCALAR_SHIFT`` (one threshold everywhere).

Flood fill
----------
Breadth-first and 4-connected, as WhyCon's (whycon.md §3.3), but over horizontal runs
of pixels instead of single pixels (the scanline fill of §3.3): a run is grown left
and right, labelled and queued, and the rows above and below each queued run are
scanned for new runs. The queue ``runs`` (int32 rows ``(y, x_first, x_last)``) keeps
the ring's runs in ``runs[0:n]`` and the inner disc's after them; moments are summed
per run in closed form.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.layout import (
    C_NEXT,
    CODE_LIMIT,
    F_ABORTED,
    F_BORDER,
    F_ESCAPED,
    F_TOUCH,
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
)


@njit(cache=True, error_model="numpy")
def new_pass(ctr):
    """Codes of a fresh classification pass: returns ``base`` (light; dark is base + 1)."""
    base = ctr[C_NEXT]
    ctr[C_NEXT] = base + 2
    return base


@njit(cache=True, error_model="numpy")
def begin_frame(lab, ctr):
    """Start a frame: zero the labels if the code counter nears the int32 limit; the claim code."""
    if ctr[C_NEXT] > CODE_LIMIT or ctr[C_NEXT] < 1:
        lab[:] = 0
        ctr[C_NEXT] = 1
    claim = ctr[C_NEXT]
    ctr[C_NEXT] = claim + 1
    return claim


@njit(cache=True, error_model="numpy")
def scalar_map(thr):
    """A one-entry threshold map (use with ``tsh = SCALAR_SHIFT``, ``tw = 1``)."""
    out = np.empty(1, dtype=np.int32)
    out[0] = thr
    return out


@njit(cache=True, error_model="numpy")
def classify(img, lab, x, y, w, tmap, tsh, tw, base, claim):
    """Code of pixel (x, y) in the pass ``base``: classify it now if needed; −1 if claimed."""
    p = y * w + x
    v = lab[p]
    if v >= base:
        return v
    if v == claim:
        return -1
    c = base + 1 if img[p] < tmap[(y >> tsh) * tw + (x >> tsh)] else base
    lab[p] = c
    return c


@njit(cache=True, error_model="numpy")
def flood_fill(
    img, lab, w, h, x, y, want, seg, tmap, tsh, tw, base, claim, runs, r0, limit, bx0, by0,
    bx1, by1, st, stop_touch,
):  # fmt: skip
    """4-connected fill of the class ``want`` from (x, y), labelling it ``seg``.

    (x, y) must be of the class ``want`` (or not yet classified and of that class).
    The fill's runs go to ``runs[r0:st[S_END]]`` and its statistics to ``st``. It stops
    early when a run leaves the inclusive box (bx0, by0)–(bx1, by1) (``F_ESCAPED``) or
    the pixel count passes ``limit`` (``F_ABORTED``); the statistics then cover the runs
    found so far. ``F_TOUCH`` is set when a 4-neighbour belongs to another segment of
    the pass (and the fill stops there if ``stop_touch``), ``F_BORDER`` when a pixel
    lies on the image border.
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
    nt = 0
    while True:
        # Grow the run through (gx, gy), label it, queue it, add it to the statistics.
        row = gy * w
        trow = (gy >> tsh) * tw
        lab[row + gx] = seg
        xl = gx
        while xl > 0:
            q = row + xl - 1
            v = lab[q]
            if v < base and v != claim:
                v = dark if img[q] < tmap[trow + ((xl - 1) >> tsh)] else base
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
                v = dark if img[q] < tmap[trow + ((xr + 1) >> tsh)] else base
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
        if stop_touch and flags & F_TOUCH:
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
                    nt = (ny >> tsh) * tw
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
                nt = (max(ny, 0) >> tsh) * tw
                xx = rl
                x_end = rr if ny >= 0 else rl - 1
                continue
            q = ny * w + xx
            v = lab[q]
            if v < base and v != claim:
                v = dark if img[q] < tmap[nt + (xx >> tsh)] else base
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
