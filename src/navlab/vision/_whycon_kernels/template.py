"""Template tracking of a measured marker: its own fitted profile, moved, scaled and lit.

Once a marker has been measured (:mod:`.measure`), its fitted radial profile M(r) is
a template of how it looks: tabulated in the normalised radius q = r/R_o,
T(q) = M(q·R_o), with the ellipse (a, b, θ) it was measured on. In the next frames
the marker is found by fitting the template to the pixels of its two edges
(Gauss–Newton), with seven parameters: the centre c (2), the ellipse E (3: the marker came nearer,
went away or tilted), and a gain α and offset β (the light changed)::

    I(x) ≈ α·T((x − c)ᵀ·E·(x − c)) + β,   E the ellipse's conic (q² = 1 on its edge)

It is the maximum-likelihood estimate of the centre and size under the marker's own
profile, so it keeps the profile fit's accuracy (unbiased by blur and threshold) at
the cost of a few hundred pixels per frame. The template assumes the blur scales
with the marker; the tracker measures the marker afresh when λ drifts or the
misfit grows.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.linalg import solve_spd
from navlab.vision._whycon_kernels.moments import chord, ellipse_conic, ellipse_rows
from navlab.vision._whycon_kernels.profile import (
    N_PAR,
    P_F,
    P_K,
    P_RI,
    P_RO,
    P_S,
    P_W,
    model_value,
)

N_TEMPLATE = 256  # samples of the template, uniform in q² over [0, q_max²]
# template header, stored before the samples in each track's template row
H_QMAX = 0
H_INNER = 1  # R_i/R_o of the fit
H_BAND = 2  # half-width of the edge bands in q
H_RESIDUAL = 3  # rms misfit when the template was made, fraction of the contrast
H_CONTRAST = 4  # paper − ink of the template, linear DN
H_WHITE = 5  # the template's paper, ink and floor levels and blur
H_BLACK = 6
H_FLOOR = 7
H_BLUR = 8
N_HEADER = 9
TEMPLATE_ROW = N_HEADER + 2 * N_TEMPLATE  # header, values, derivatives
# results of track_template
G_CX = 0
G_CY = 1
G_SCALE = 2  # √(ab) over the starting ellipse's
G_GAIN = 3
G_OFFSET = 4
G_RMS = 5  # rms misfit over the contrast
G_PIXELS = 6
G_A = 7  # the ellipse, px and rad
G_B = 8
G_ANGLE = 9
N_G = 10
N_TPAR = 7  # fitted: centre (2), conic (3), gain, offset
BUFFER = 1024  # pixels buffered between the normal equations' (vectorised) sums


@njit(cache=True, error_model="numpy")
def make_template(table, p, mode, q_max, residual, out):
    """Tabulate the fitted profile ``p`` (N_PAR,) as a template row ``out`` (TEMPLATE_ROW,).

    Values and derivatives by q² at N_TEMPLATE points uniform in q² over [0, q_max²].
    """
    ro = p[P_RO]
    jac = np.empty(N_PAR)
    out[H_QMAX] = q_max
    out[H_INNER] = p[P_RI] / ro
    out[H_BAND] = (2.5 * p[P_S] + 0.75) / ro
    out[H_RESIDUAL] = residual
    out[H_WHITE] = p[P_W]
    out[H_BLACK] = p[P_K]
    out[H_FLOOR] = p[P_F]
    out[H_BLUR] = p[P_S]
    step = q_max * q_max / (N_TEMPLATE - 1)
    lo = 1e30
    hi = -1e30
    for k in range(N_TEMPLATE):
        v = model_value(table, math.sqrt(k * step) * ro, p, mode, jac)
        out[N_HEADER + k] = v
        lo = min(lo, v)
        hi = max(hi, v)
    out[H_CONTRAST] = hi - lo
    base = N_HEADER + N_TEMPLATE
    for k in range(N_TEMPLATE):
        k0 = max(k - 1, 0)
        k1 = min(k + 1, N_TEMPLATE - 1)
        out[base + k] = (out[N_HEADER + k1] - out[N_HEADER + k0]) / ((k1 - k0) * step)


@njit(cache=True, error_model="numpy")
def paint_claim(lab, w, h, cx, cy, a, b, angle, q, claim):
    """Write ``claim`` over the pixels of the ellipse (cx, cy, q·a, q·b, angle)."""
    ea, eb, ec = ellipse_conic(a, b, angle)
    q2 = q * q
    y0, y1 = ellipse_rows(cy, ea, eb, ec, q2, h)
    for y in range(y0, y1 + 1):
        left, right = chord(ea, eb, ec, y - cy, q2)
        x0 = max(int(math.ceil(left + cx)), 0)
        x1 = min(int(math.floor(right + cx)), w - 1)
        row = y * w
        for x in range(x0, x1 + 1):
            lab[row + x] = claim


@njit(cache=True, error_model="numpy", fastmath=True)
def _accumulate(buf, m, jtj, jtr):
    """Add the normal equations of ``m`` buffered pixels; returns Σ residual².

    Rows 0–6 of ``buf`` are the Jacobian, 7 the residual; they go to ``jtj`` (7, 7,
    lower triangle) and ``jtr``.
    """
    for u in range(N_TPAR):
        acc = 0.0
        for i in range(m):
            acc += buf[u, i] * buf[N_TPAR, i]
        jtr[u] += acc
        for v in range(u + 1):
            acc = 0.0
            for i in range(m):
                acc += buf[u, i] * buf[v, i]
            jtj[u, v] += acc
    ss = 0.0
    for i in range(m):
        ss += buf[N_TPAR, i] * buf[N_TPAR, i]
    return ss


@njit(cache=True, error_model="numpy", fastmath=True)
def track_template(img, w, h, lut, tpl, cx, cy, a, b, angle, iterations, out):
    """Fit the template to the frame from the ellipse (cx, cy, a, b, angle) (px, rad).

    The ellipse is the marker's outer edge (√(ab) its outer radius R_o, where the
    template has q = 1), as last seen or predicted; the fit moves the centre, the
    ellipse (its conic q² = e_a·dx² + 2·e_b·dx·dy + e_c·dy², so a marker that tilts is
    followed) and the gain and offset of the light. The pixels used are those of the
    two edge bands (q within the template's band of 1 and of R_i/R_o), visited row by
    row along their chords. ``iterations`` Gauss–Newton steps (≥ 1); the misfit is that
    of the last step's pixels after the step (to first order). ``out`` (N_G,) receives
    the centre, the ellipse, its
    scale against the starting one (√(ab) over the starting √(ab)), gain, offset, the rms
    misfit over the template's contrast and the pixel count. Returns False if the fit
    breaks down (too few pixels, a singular system, a step that leaves the template).
    """
    q_max = tpl[H_QMAX]
    inner = tpl[H_INNER]
    band = tpl[H_BAND]
    inv_step = (N_TEMPLATE - 1) / (q_max * q_max)
    vals = N_HEADER
    ders = N_HEADER + N_TEMPLATE
    ea, eb, ec = ellipse_conic(a, b, angle)
    gain = 1.0
    offset = 0.0
    jtj = np.empty((N_TPAR, N_TPAR))
    jtr = np.empty(N_TPAR)
    d = np.empty(N_TPAR)
    seg = np.empty(8)
    buf = np.empty((N_TPAR + 1, BUFFER))  # buffered pixels: Jacobian rows, residual
    q_edges = np.empty(4)  # squared normalised radii bounding the two bands
    q_edges[0] = min(1.0 + band, q_max) ** 2
    q_edges[1] = (1.0 - band) ** 2
    q_edges[2] = (inner + band) ** 2
    q_edges[3] = max(inner - band, 0.0) ** 2
    n = 0
    ss = 0.0
    for _ in range(iterations):
        jtj[:] = 0.0
        jtr[:] = 0.0
        ss = 0.0
        n = 0
        m = 0
        det = ea * ec - eb * eb
        if det <= 0.0:
            return False
        y0, y1 = ellipse_rows(cy, ea, eb, ec, q_edges[0], h)
        for y in range(y0, y1 + 1):
            fy = y - cy
            base_row = y * w
            # Segments of the row inside a band: [outer chord] minus [inner chord], twice.
            nseg = 0
            for band_k in range(2):
                ol, orr = chord(ea, eb, ec, fy, q_edges[2 * band_k])
                if ol > orr:
                    continue
                il, ir = chord(ea, eb, ec, fy, q_edges[2 * band_k + 1])
                if il > ir or q_edges[2 * band_k + 1] <= 0.0:
                    seg[nseg] = ol
                    seg[nseg + 1] = orr
                    nseg += 2
                else:
                    seg[nseg] = ol
                    seg[nseg + 1] = il
                    seg[nseg + 2] = ir
                    seg[nseg + 3] = orr
                    nseg += 4
            # q² = ea·fx² + 2·eb·fx·fy + ec·fy², with the row's constants taken out.
            row_b = eb * fy
            row_c = ec * fy * fy
            row_e = ec * fy
            fy2 = fy * fy
            for k_seg in range(0, nseg, 2):
                xa = max(int(math.ceil(cx + seg[k_seg])), 0)
                xb = min(int(math.floor(cx + seg[k_seg + 1])), w - 1)
                for x in range(xa, xb + 1):
                    fx = x - cx
                    gx = ea * fx + row_b  # ½·∂q²/∂x
                    q2 = fx * (gx + row_b) + row_c
                    t = q2 * inv_step
                    k = int(t)
                    if k >= N_TEMPLATE - 1:
                        continue
                    frac = t - k
                    t0 = tpl[vals + k]
                    tv = t0 + frac * (tpl[vals + k + 1] - t0)
                    d0 = tpl[ders + k]
                    td = d0 + frac * (tpl[ders + k + 1] - d0)
                    k2 = gain * td
                    buf[0, m] = -2.0 * k2 * gx  # ∂/∂cx
                    buf[1, m] = -2.0 * k2 * (eb * fx + row_e)  # ∂/∂cy
                    buf[2, m] = k2 * fx * fx  # ∂/∂e_a
                    buf[3, m] = 2.0 * k2 * fx * fy  # ∂/∂e_b
                    buf[4, m] = k2 * fy2  # ∂/∂e_c
                    buf[5, m] = tv  # ∂/∂gain
                    buf[6, m] = 1.0  # ∂/∂offset
                    buf[7, m] = lut[img[base_row + x]] - (gain * tv + offset)
                    m += 1
                    if m == BUFFER:
                        ss += _accumulate(buf, m, jtj, jtr)
                        n += m
                        m = 0
        ss += _accumulate(buf, m, jtj, jtr)
        n += m
        if n < 16:
            return False
        for u in range(N_TPAR):
            for v in range(u):
                jtj[v, u] = jtj[u, v]
            jtj[u, u] += 1e-9 * (jtj[u, u] + 1.0)
        if not solve_spd(jtj, jtr, np.int64(N_TPAR), d):
            return False
        # The misfit after the step, to first order (‖r − J·d‖² = ‖r‖² − dᵀ·Jᵀr for the
        # Gauss–Newton step): no second pass over the pixels.
        for u in range(N_TPAR):
            ss -= d[u] * jtr[u]
        ss = max(ss, 0.0)
        if abs(d[0]) > 3.0 or abs(d[1]) > 3.0:
            return False
        cx += d[0]
        cy += d[1]
        ea += d[2]
        eb += d[3]
        ec += d[4]
        gain += d[5]
        offset += d[6]
        if gain <= 0.05:
            return False
    det = ea * ec - eb * eb
    if det <= 0.0 or ea <= 0.0:
        return False
    # The ellipse of the conic: eigenvalues λ₁ ≤ λ₂ of [[e_a, e_b], [e_b, e_c]] are 1/a², 1/b².
    half_tr = 0.5 * (ea + ec)
    dd = math.sqrt(max(0.25 * (ea - ec) * (ea - ec) + eb * eb, 0.0))
    lam1 = half_tr - dd
    lam2 = half_tr + dd
    if lam1 <= 0.0:
        return False
    fa = 1.0 / math.sqrt(lam1)
    fb = 1.0 / math.sqrt(lam2)
    out[G_CX] = cx
    out[G_CY] = cy
    out[G_A] = fa
    out[G_B] = fb
    out[G_ANGLE] = 0.5 * math.atan2(-2.0 * eb, ec - ea)
    out[G_SCALE] = math.sqrt(fa * fb / (a * b))
    out[G_GAIN] = gain
    out[G_OFFSET] = offset
    out[G_RMS] = math.sqrt(ss / n) / max(gain * tpl[H_CONTRAST], 1e-9)
    out[G_PIXELS] = n
    return True
