"""A marker's grey levels around its centre: the radial profile, its model fit, the sectors.

One pass over the pixels inside a marker's (normalised) radius ``q_max``
(:func:`sample_marker`) collects, with the ellipse of the current estimate:

- the **radial profile**: pixels binned by r = q·√(ab), q the normalised radius
  (count, Σ grey, Σ r, Σ grey² per bin);
- the **sector zones**: for each of ``N_SECTORS`` sectors of the ellipse parameter, the
  mean level and radius of three zones (the white centre, the middle of the ring, the
  margin just beyond it), for the ring-signature test (light centre, dark ring, light
  margin in most directions);
- the **grey-level moments** of the filled outer ellipse: weight 1 inside the ring's
  middle, the pixel's darkness across the outer edge, 0 beyond; the centroid of a
  centrally symmetric pattern is its centre whatever the blur or the weights, and
  the difference of the covariance eigenvalues is a² − b² whatever the isotropic blur.

:func:`fit_profile` fits the profile with the image of a printed marker: a dark ring
between radii R_i and R_o on paper of level W, out to the paper's edge m·R_o, beyond
which the floor has level F, all blurred by a Gaussian of standard deviation s
(optics, motion and the pixel's own box together) — exactly, with the blurred disc of
:mod:`.blur`::

    I(r) = F + (W − F)·D(r; m·R_o, s) − (W − K)·(D(r; R_o, s) − D(r; R_i, s))

with K the ink level, D(r; m·R_o) replaced by the mean of discs of radius
m·R_o/cos θ, θ ∈ [0, π/4], for square paper (the radial profile of a square), and the
edge of disc-shaped paper blurred by its own s_p ≥ s (a ragged cut). Levenberg–Marquardt on
(R_o, R_i, s, F, W, K[, m, s_p]), the levels solved exactly at every step (variable
projection). Without a paper edge (F = W) the model has five parameters. The two radii
are fitted apart: a
tone curve, a threshold or a misfit of the edge shape moves both edges of the ring
by the same amount in opposite directions, so (R_o + R_i)/(1 + r) is the unbiased
outer radius for a marker of diameter ratio r, and R_i/R_o checks that ratio.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.blur import disc_profile, disc_value
from navlab.vision._whycon_kernels.linalg import inverse_diagonal_spd, solve_spd
from navlab.vision._whycon_kernels.moments import chord, ellipse_conic, ellipse_rows

N_BINS = 256  # radial bins (bin width adapts to the marker's size)
N_SECTORS = 8
Z_DISC = 0  # sector zones
Z_RING = 1
Z_MARGIN = 2
N_ZONES = 3
# zone columns: count, Σ level, Σ r
Z_N = 0
Z_SUM = 1
Z_R = 2
# bin columns
B_N = 0
B_SUM = 1
B_R = 2
B_SQ = 3
# moment sums
M_W = 0
M_X = 1
M_Y = 2
M_XX = 3
M_XY = 4
M_YY = 5
M_L = 6  # lightness (I − black)/(white − black), clipped, inside the ring's middle
M_LX = 7
M_LY = 8
N_MOM = 9
# fit parameter vector
P_RO = 0
P_RI = 1
P_S = 2
P_F = 3
P_W = 4
P_K = 5
P_M = 6
P_SP = 7  # blur of the paper's edge (≥ s: a ragged edge is spread in radius)
P_SHAPE = 8  # the paper's shape (held): 0 a disc of radius m·R_o, 1 a square of half-side m·R_o
N_PAR = 9
SHAPE_DISC = 0.0
SHAPE_SQUARE = 1.0
# A square of half-side H seen from its centre: the fraction of the circle of radius r
# on the paper falls as 1 − (4/π)·acos(H/r) from r = H to √2·H, i.e. the square is the
# mean of discs of radius H/cos θ for θ uniform in [0, π/4] (midpoint rule, enough nodes
# that neighbouring radii are closer than the blur).
SQ_MIN_NODES = 4
SQ_MAX_NODES = 32
SQ_REACH = 6.0  # a disc edge this many blurs from r is 0 or 1 there (to 1e-9)
# fit modes
PAPER_NONE = 0  # F = W: white around the ring as far as the profile reaches
PAPER_FIXED = 1  # paper edge at m·R_o with m held
PAPER_FREE = 2  # m fitted too
S_MIN = 0.25  # px
S_MAX = 6.0
LEVEL_MAX = 400.0  # linear DN: above any grey, with room for a tone curve


@njit(cache=True, error_model="numpy")
def sample_marker(
    img, w, h, lut, cx, cy, a, b, angle, q_max, bin_w, ratio, edge_r, edge_half, white,
    black, bins, sectors, mom,
):  # fmt: skip
    """One pass over the pixels with normalised radius ≤ ``q_max``; returns the pixel count.

    Grey values go through ``lut`` (256,) to linear levels first. The ellipse (cx, cy,
    a, b, angle) is the current estimate (px, rad), ``edge_r`` its outer radius and
    ``edge_half`` (≥ the blur) the half-width of its edge, px. ``bins`` (N_BINS, 4)
    receive the radial profile in bins of ``bin_w`` px of r = q·√(ab); ``sectors``
    (N_SECTORS, N_ZONES, 3) count, Σ level and Σ r per sector for the zones r <
    max(0.75·ratio·edge_r, 1.2) (centre), ratio·edge_r + edge_half ≤ r ≤ edge_r −
    edge_half (or the ring's middle ± 0.6 px if that is empty) and edge_r + edge_half
    ≤ r ≤ edge_r + 2·edge_half + 1.5 (margin); ``mom`` (N_MOM,) the weighted moments
    about (cx, cy): weight 1 for r < max(edge_r − edge_half, (1 + ratio)/2·√(ab)), the
    darkness (white − I)/(white − black) clipped to [0, 1] up to edge_r + edge_half, 0
    beyond; and the lightness-weighted centroid of the white centre (r below the ring's
    middle). All three are zeroed first.
    """
    bins[:] = 0.0
    sectors[:] = 0.0
    mom[:] = 0.0
    r0 = math.sqrt(a * b)
    c = math.cos(angle)
    s = math.sin(angle)
    ia2 = 1.0 / (a * a)
    ib2 = 1.0 / (b * b)
    ea, eb, ec = ellipse_conic(a, b, angle)
    q2max = q_max * q_max
    y0, y1 = ellipse_rows(cy, ea, eb, ec, q2max, h)
    inv_bw = 1.0 / bin_w
    nb = bins.shape[0]
    z_disc = max(0.75 * ratio * edge_r, 1.2)
    z_ring0 = ratio * edge_r + edge_half
    z_ring1 = edge_r - edge_half
    if z_ring1 - z_ring0 < 1.2:
        mid = 0.5 * (1.0 + ratio) * edge_r
        z_ring0 = mid - 0.6
        z_ring1 = mid + 0.6
    z_marg0 = edge_r + edge_half
    z_marg1 = edge_r + 2.0 * edge_half + 1.5
    r_mid = 0.5 * (1.0 + ratio) * r0
    r_full = max(edge_r - edge_half, r_mid)
    r_cut = edge_r + edge_half
    span = white - black
    inv_span = 1.0 / span if span > 1.0 else 0.0
    count = 0
    for y in range(y0, y1 + 1):
        fy = y - cy
        left, right = chord(ea, eb, ec, fy, q2max)
        x0 = max(int(math.ceil(left + cx)), 0)
        x1 = min(int(math.floor(right + cx)), w - 1)
        row = y * w
        for x in range(x0, x1 + 1):
            fx = x - cx
            u = fx * c + fy * s
            v = -fx * s + fy * c
            q = math.sqrt(u * u * ia2 + v * v * ib2)
            if q > q_max:
                continue
            val = lut[img[row + x]]
            r = q * r0
            k = int(r * inv_bw)
            if k < nb:
                bins[k, B_N] += 1.0
                bins[k, B_SUM] += val
                bins[k, B_R] += r
                bins[k, B_SQ] += val * val
            # sector of the ellipse parameter: octant of (u/a, v/b)
            un = u / a
            vn = v / b
            sec = 0
            if vn < 0.0:
                sec = 4
                un = -un
                vn = -vn
            if un < 0.0:
                sec += 2
                t = un
                un = vn
                vn = -t
            if vn > un:
                sec += 1
            zone = -1
            if r < z_disc:
                zone = Z_DISC
            elif z_ring0 <= r <= z_ring1:
                zone = Z_RING
            elif z_marg0 <= r <= z_marg1:
                zone = Z_MARGIN
            if zone >= 0:
                sectors[sec, zone, Z_N] += 1.0
                sectors[sec, zone, Z_SUM] += val
                sectors[sec, zone, Z_R] += r
            if r < r_mid:
                lt = min(max((val - black) * inv_span, 0.0), 1.0)
                mom[M_L] += lt
                mom[M_LX] += lt * fx
                mom[M_LY] += lt * fy
            if r < r_full:
                wt = 1.0
            elif r <= r_cut:
                wt = min(max((white - val) * inv_span, 0.0), 1.0)
            else:
                wt = 0.0
            if wt > 0.0:
                mom[M_W] += wt
                mom[M_X] += wt * fx
                mom[M_Y] += wt * fy
                mom[M_XX] += wt * fx * fx
                mom[M_XY] += wt * fx * fy
                mom[M_YY] += wt * fy * fy
            count += 1
    return count


@njit(cache=True, error_model="numpy")
def _square_nodes(half, s):
    """Nodes of the square's θ quadrature: radii H/cos θ spaced at most ~s/2 apart."""
    spread = (math.sqrt(2.0) - 1.0) * half
    return min(max(int(math.ceil(2.0 * spread / s)) + 1, SQ_MIN_NODES), SQ_MAX_NODES)


@njit(cache=True, error_model="numpy")
def _square_span(r, half, s, n, step):
    """The nodes j0 ≤ j < j1 of the square's quadrature that need computing at r.

    Their disc edges H/cos θ_j lie within SQ_REACH blurs of r; the nodes below j0 are 0
    at r, those from j1 on are 1.
    """
    lo = r - SQ_REACH * s
    hi = r + SQ_REACH * s
    t_lo = math.acos(half / lo) if lo > half else 0.0
    t_hi = math.acos(half / hi) if hi > half else 0.0
    j0 = min(max(int(math.floor(t_lo / step - 0.5)), 0), n)
    j1 = min(int(math.floor(t_hi / step - 0.5)) + 1, n)
    return j0, max(j1, j0)


@njit(cache=True, error_model="numpy")
def paper_profile(table, r, half, s, shape):
    """The blurred paper at r: (value, ∂/∂half, ∂/∂s) for a disc or square of size ``half``."""
    if shape == SHAPE_DISC:
        return disc_profile(table, r, half, s)
    n = _square_nodes(half, s)
    step = (0.25 * math.pi) / n
    j0, j1 = _square_span(r, half, s, n, step)
    v = float(n - j1)
    dv_h = 0.0
    dv_s = 0.0
    for j in range(j0, j1):
        inv_cos = 1.0 / math.cos((j + 0.5) * step)
        d, d_r, d_s = disc_profile(table, r, half * inv_cos, s)
        v += d
        dv_h += d_r * inv_cos
        dv_s += d_s
    return v / n, dv_h / n, dv_s / n


@njit(cache=True, error_model="numpy")
def paper_value(table, r, half, s, shape):
    """The blurred paper at r (value only, see :func:`paper_profile`)."""
    if shape == SHAPE_DISC:
        return disc_value(table, r, half, s)
    n = _square_nodes(half, s)
    step = (0.25 * math.pi) / n
    j0, j1 = _square_span(r, half, s, n, step)
    v = float(n - j1)
    for j in range(j0, j1):
        v += disc_value(table, r, half / math.cos((j + 0.5) * step), s)
    return v / n


@njit(cache=True, error_model="numpy")
def model_value(table, r, p, mode, jac):
    """Model value at r and its derivatives by the parameters (into ``jac``); R_i free."""
    ro = p[P_RO]
    ri = p[P_RI]
    s = p[P_S]
    f = p[P_F]
    wh = p[P_W]
    k = p[P_K]
    do, do_r, do_s = disc_profile(table, r, ro, s)
    di, di_r, di_s = disc_profile(table, r, ri, s)
    ring = do - di
    contrast = wh - k
    if mode == PAPER_NONE:
        val = wh - contrast * ring
        jac[P_RO] = -contrast * do_r
        jac[P_RI] = contrast * di_r
        jac[P_S] = -contrast * (do_s - di_s)
        jac[P_F] = 0.0
        jac[P_W] = 1.0 - ring
        jac[P_K] = ring
        jac[P_M] = 0.0
        jac[P_SP] = 0.0
        jac[P_SHAPE] = 0.0
        return val
    m = p[P_M]
    square = p[P_SHAPE] == SHAPE_SQUARE
    dp, dp_r, dp_s = paper_profile(table, r, m * ro, s if square else p[P_SP], p[P_SHAPE])
    paper = wh - f
    val = f + paper * dp - contrast * ring
    jac[P_RO] = paper * m * dp_r - contrast * do_r
    jac[P_RI] = contrast * di_r
    jac[P_S] = -contrast * (do_s - di_s)
    if square:  # a cut square: its edge is spread by geometry, blurred by the optics
        jac[P_S] += paper * dp_s
        jac[P_SP] = 0.0
    else:
        jac[P_SP] = paper * dp_s if mode == PAPER_FREE else 0.0
    jac[P_F] = 1.0 - dp
    jac[P_W] = dp - ring
    jac[P_K] = ring
    jac[P_M] = paper * ro * dp_r if mode == PAPER_FREE else 0.0
    jac[P_SHAPE] = 0.0
    return val


@njit(cache=True, error_model="numpy")
def profile_cost(table, bins, p, mode):
    """Σ over bins of count × (mean grey − model at mean r)², DN²."""
    jac = np.empty(N_PAR)
    cost = 0.0
    for i in range(bins.shape[0]):
        n = bins[i, B_N]
        if n <= 0.0:
            continue
        r = bins[i, B_R] / n
        d = bins[i, B_SUM] / n - model_value(table, r, p, mode, jac)
        cost += n * d * d
    return cost


@njit(cache=True, error_model="numpy")
def _clamp(p, mode, r_lo, r_hi, tie):
    """Keep the parameters physical: radii ordered, blur bounded, ink darker than paper."""
    p[P_RO] = min(max(p[P_RO], r_lo), r_hi)
    if tie > 0.0:
        p[P_RI] = tie * p[P_RO]
    else:
        p[P_RI] = min(max(p[P_RI], 0.05 * p[P_RO]), 0.95 * p[P_RO])
    p[P_S] = min(max(p[P_S], S_MIN), S_MAX)
    p[P_K] = min(max(p[P_K], 0.0), LEVEL_MAX)
    p[P_W] = min(max(p[P_W], p[P_K] + 1.0), LEVEL_MAX)
    if mode == PAPER_NONE:
        p[P_F] = p[P_W]
    else:
        p[P_F] = min(max(p[P_F], 0.0), LEVEL_MAX)
    if mode == PAPER_FREE:
        p[P_M] = min(max(p[P_M], 1.0 + 0.5 / p[P_RO]), 4.0)
        p[P_SP] = min(max(p[P_SP], p[P_S]), max(p[P_RO], p[P_S]))
    if p[P_SHAPE] == SHAPE_SQUARE:
        p[P_SP] = p[P_S]


@njit(cache=True, error_model="numpy")
def levels_and_cost(table, bins, p, mode, basis):
    """Set the levels (W, K, and F with a paper edge) to their least-squares values; the cost.

    The model is linear in the levels for given radii and blurs (variable projection),
    so a fit never wanders in them; they are then kept physical (see _clamp). ``basis``
    (N_BINS, 3) is scratch. Returns the cost (:func:`profile_cost`) at the new levels.
    """
    nl = 2 if mode == PAPER_NONE else 3
    ata = np.zeros((3, 3))
    atb = np.zeros(3)
    sol = np.zeros(3)
    square = p[P_SHAPE] == SHAPE_SQUARE
    sp = p[P_S] if square else p[P_SP]
    nb = bins.shape[0]
    for i in range(nb):
        n = bins[i, B_N]
        if n <= 0.0:
            continue
        r = bins[i, B_R] / n
        ring = disc_value(table, r, p[P_RO], p[P_S]) - disc_value(table, r, p[P_RI], p[P_S])
        if mode == PAPER_NONE:
            c0 = 1.0 - ring
            c1 = ring
            c2 = 0.0
        else:
            dp = paper_value(table, r, p[P_M] * p[P_RO], sp, p[P_SHAPE])
            c0 = dp - ring
            c1 = ring
            c2 = 1.0 - dp
        basis[i, 0] = c0
        basis[i, 1] = c1
        basis[i, 2] = c2
        y = bins[i, B_SUM]  # n × mean
        atb[0] += c0 * y
        atb[1] += c1 * y
        atb[2] += c2 * y
        ata[0, 0] += n * c0 * c0
        ata[0, 1] += n * c0 * c1
        ata[0, 2] += n * c0 * c2
        ata[1, 1] += n * c1 * c1
        ata[1, 2] += n * c1 * c2
        ata[2, 2] += n * c2 * c2
    ata[1, 0] = ata[0, 1]
    ata[2, 0] = ata[0, 2]
    ata[2, 1] = ata[1, 2]
    for u in range(nl):
        ata[u, u] += 1e-6 * (ata[u, u] + 1.0)
    if not solve_spd(ata, atb, nl, sol):
        return 1e300
    p[P_W] = sol[0]
    p[P_K] = sol[1]
    p[P_F] = sol[2] if nl == 3 else sol[0]
    p[P_K] = min(max(p[P_K], 0.0), LEVEL_MAX)
    p[P_W] = min(max(p[P_W], p[P_K] + 1.0), LEVEL_MAX)
    p[P_F] = min(max(p[P_F], 0.0), LEVEL_MAX) if nl == 3 else p[P_W]
    cost = 0.0
    for i in range(nb):
        n = bins[i, B_N]
        if n <= 0.0:
            continue
        d = bins[i, B_SUM] / n - (
            p[P_W] * basis[i, 0] + p[P_K] * basis[i, 1] + p[P_F] * basis[i, 2]
        )
        cost += n * d * d
    return cost


@njit(cache=True, error_model="numpy")
def fit_profile(table, bins, p, mode, iterations, r_lo, r_hi, se, tie, hold_s=False):
    """Levenberg–Marquardt fit of the marker model to the radial profile, in place.

    ``p`` (N_PAR,) holds the start and receives the fit; ``mode`` is PAPER_NONE,
    PAPER_FIXED or PAPER_FREE; R_o is kept in [r_lo, r_hi] px; ``tie`` > 0 holds
    R_i = tie·R_o (the marker's known ratio), 0 fits R_i freely; ``hold_s`` keeps the
    blur (the camera's, known from better resolved markers). The steps move the
    radii and blurs; the levels are solved exactly at every trial (variable
    projection, with Kaufman's Jacobian). ``se`` (N_PAR,) receives the standard
    errors of the free parameters, levels included (0 for held ones), from the final
    curvature and the residual variance. Returns the final cost (:func:`profile_cost`).
    """
    # The nonlinear parameters moved by the steps.
    idx = np.empty(N_PAR, dtype=np.int64)
    nf = 0
    idx[nf] = P_RO
    nf += 1
    if tie <= 0.0:
        idx[nf] = P_RI
        nf += 1
    if not hold_s:
        idx[nf] = P_S
        nf += 1
    if mode == PAPER_FREE:
        idx[nf] = P_M
        nf += 1
        if p[P_SHAPE] == SHAPE_DISC:
            idx[nf] = P_SP
            nf += 1
    # The levels join the normal equations (their part of each step is discarded, as
    # they are solved exactly): the nonlinear part of the joint step is the variable
    # projection's Gauss–Newton step (Schur complement).
    nj = nf
    idx[nj] = P_W
    nj += 1
    idx[nj] = P_K
    nj += 1
    if mode != PAPER_NONE:
        idx[nj] = P_F
        nj += 1
    basis = np.empty((bins.shape[0], 3))
    jac = np.empty(N_PAR)
    jtj = np.empty((N_PAR, N_PAR))
    jtr = np.empty(N_PAR)
    step = np.empty(N_PAR)
    sys = np.empty((N_PAR, N_PAR))
    trial = p.copy()
    _clamp(p, mode, r_lo, r_hi, tie)
    cost = levels_and_cost(table, bins, p, mode, basis)
    lam = 1e-3
    for _ in range(iterations):
        jtj[:] = 0.0
        jtr[:] = 0.0
        for i in range(bins.shape[0]):
            n = bins[i, B_N]
            if n <= 0.0:
                continue
            r = bins[i, B_R] / n
            res = bins[i, B_SUM] / n - model_value(table, r, p, mode, jac)
            if tie > 0.0:
                jac[P_RO] += tie * jac[P_RI]
            for u in range(nj):
                ju = jac[idx[u]] * n
                jtr[u] += ju * res
                for v in range(u + 1):
                    jtj[u, v] += ju * jac[idx[v]]
        for u in range(nj):
            for v in range(u):
                jtj[v, u] = jtj[u, v]
        improved = False
        converged = False
        for _attempt in range(6):
            for u in range(nj):
                for v in range(nj):
                    sys[u, v] = jtj[u, v]
                sys[u, u] += lam * jtj[u, u] + 1e-12
            if not solve_spd(sys, jtr, nj, step):
                lam *= 8.0
                continue
            trial[:] = p
            for u in range(nf):
                trial[idx[u]] += step[u]
            _clamp(trial, mode, r_lo, r_hi, tie)
            c = levels_and_cost(table, bins, trial, mode, basis)
            if c < cost:
                converged = cost - c < 1e-7 * (cost + 1e-12)
                p[:] = trial
                cost = c
                lam = max(lam * 0.3, 1e-7)
                improved = True
                break
            lam *= 8.0
        if not improved or converged:
            break
    levels_and_cost(table, bins, p, mode, basis)  # the levels of p (a failed trial moved them)
    if se.shape[0] >= N_PAR:
        _standard_errors(table, bins, p, mode, tie, cost, idx, nf, se)
    return cost


@njit(cache=True, error_model="numpy")
def _standard_errors(table, bins, p, mode, tie, cost, idx, nf, se):
    """Standard errors of the moved parameters and the levels at ``p`` into ``se``."""
    full = idx.copy()
    nt = nf
    full[nt] = P_W
    nt += 1
    full[nt] = P_K
    nt += 1
    if mode != PAPER_NONE:
        full[nt] = P_F
        nt += 1
    jac = np.empty(N_PAR)
    a = np.zeros((nt, nt))
    n_px = 0.0
    for i in range(bins.shape[0]):
        n = bins[i, B_N]
        if n <= 0.0:
            continue
        n_px += n
        model_value(table, bins[i, B_R] / n, p, mode, jac)
        if tie > 0.0:
            jac[P_RO] += tie * jac[P_RI]
        for u in range(nt):
            ju = jac[full[u]] * n
            for v in range(u + 1):
                a[u, v] += ju * jac[full[v]]
    for u in range(nt):
        for v in range(u):
            a[v, u] = a[u, v]
        a[u, u] += 1e-9 * (a[u, u] + 1.0)
    se[:] = 0.0
    diag = np.empty(nt)
    scratch = np.empty(nt)
    if not inverse_diagonal_spd(a, nt, scratch, diag):
        return
    var = cost / max(n_px - nt, 1.0)
    for u in range(nt):
        se[full[u]] = math.sqrt(max(diag[u], 0.0) * var)
