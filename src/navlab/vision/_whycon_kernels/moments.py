"""Ellipses from moments: the binary second moments, and their grey-level refinement.

whycon.md §3.5: a filled ellipse of semi-axes a, b has covariance eigenvalues a²/4
and b²/4. :func:`refine` weighs the anti-aliased outer edge by its grey levels to
place the ellipse to a few hundredths of a pixel.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.fill import grey_sum
from navlab.vision._whycon_kernels.layout import (
    BOX_VAR,
    C_NEXT,
    FAR_PX,
    PRM_RATIO,
    R_A,
    R_ANGLE,
    R_B,
    R_BA,
    R_BANGLE,
    R_BB,
    R_BCX,
    R_BCY,
    R_CX,
    R_CY,
    R_DISC_MEAN,
    R_GREY_RATIO,
    R_ICX,
    R_ICY,
    S_END,
    S_N,
    S_SX,
    S_SXX,
    S_SXY,
    S_SY,
    S_SYY,
)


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
