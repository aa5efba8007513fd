"""The sub-pixel measurement of a candidate and the grey-level tests 6 and 7.

A candidate that passed WhyCon's binary tests is measured from its grey levels
(:mod:`.profile`): the radial profile is fitted with the blurred image of a printed
ring, which gives the outer radius without the bias of a threshold or of the blur;
the grey-level moments give the centre, the orientation and the difference of the
squared semi-axes. Then:

- **test 6**, the profile: the ink is darker than the paper by the minimum contrast,
  the fitted inner/outer radius ratio is the marker's, and the model explains the
  profile (rms misfit below a fraction of the contrast);
- **test 7**, the sectors: in most directions from the centre the grey levels step
  down from the centre to the ring and up again beyond it, by at least half what the
  fitted profile predicts there. Rings with a bite out of them, spirals, letters
  and half-covered markers fail it.

A candidate of a tracked marker starts its fit from the track's last fit (blur,
levels, paper) and iterates a few times; a new one is fitted from several starts,
with and without a paper edge (the simpler model unless the edge lowers the misfit
significantly, by a BIC-like margin), measured a second time about the refined
ellipse, and fitted again.
"""

# Numba kernels take untyped ndarray/scalar arguments; the callers are typed.
# mypy: disable-error-code="no-untyped-def"
from __future__ import annotations

import math

import numpy as np
from numba import njit

from navlab.vision._whycon_kernels.layout import (
    FAIL_PROFILE,
    FAIL_SECTORS,
    PASSED,
    PRM_BLUR_PRIOR,
    PRM_MAX_RESIDUAL,
    PRM_MIN_CONTRAST,
    PRM_MIN_MARGIN_SECTORS,
    PRM_MIN_SECTORS,
    PRM_MIN_SEMI_AXIS,
    PRM_OFFSET_ABS,
    PRM_OFFSET_RATIO,
    PRM_OUTER_ONLY,
    PRM_PROFILE_RATIO_ABOVE,
    PRM_PROFILE_RATIO_BELOW,
    PRM_RATIO,
    PRM_RATIO_HI,
    PRM_RATIO_LO,
    PRM_SECTOR_CONTRAST,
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
    R_CX,
    R_CY,
    R_DISC_MEAN,
    R_FIT_RI,
    R_FIT_RO,
    R_FLOOR,
    R_GREY_RATIO,
    R_ICX,
    R_ICY,
    R_NEXT_THR,
    R_PAPER,
    R_PAPER_BLUR,
    R_PAPER_SHAPE,
    R_RATIO_CHI2,
    R_RATIO_SE,
    R_RESIDUAL,
    R_RING_MEAN,
    R_SECTORS,
    R_WHITE,
    T_A,
    T_ANGLE,
    T_B,
    T_BLACK,
    T_BLUR,
    T_FLOOR,
    T_PAPER,
    T_PAPER_BLUR,
    T_PAPER_SHAPE,
    T_RI,
    T_RO,
    T_WHITE,
)
from navlab.vision._whycon_kernels.moments import ellipse_from_moments
from navlab.vision._whycon_kernels.profile import (
    B_N,
    B_SQ,
    B_SUM,
    M_L,
    M_LX,
    M_LY,
    M_W,
    M_X,
    M_XX,
    M_XY,
    M_Y,
    M_YY,
    N_PAR,
    N_ZONES,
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
    PAPER_FREE,
    PAPER_NONE,
    SHAPE_DISC,
    SHAPE_SQUARE,
    Z_DISC,
    Z_MARGIN,
    Z_N,
    Z_R,
    Z_RING,
    Z_SUM,
    fit_profile,
    model_value,
    sample_marker,
)

TRACK_ITERATIONS = 3
TIED_ITERATIONS = 6
START_ITERATIONS = 6
POLISH_ITERATIONS = 15
S_STARTS = (0.5, 1.0, 2.0)
WIDE = 2.2
RATIO_CHI2 = 9.0  # three standard deviations
PAPER_APART = 5.0  # a paper edge this many of its blurs beyond the profile does not reach it
RESOLVED = 2.0  # a white centre of a radius of this many blurs tells its own blur


@njit(cache=True, error_model="numpy")
def to_grey(lut, level):
    """The smallest grey whose linear level (``lut``) reaches ``level``, 1..255."""
    lo = 1
    hi = 255
    while lo < hi:
        mid = (lo + hi) // 2
        if lut[mid] < level:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, error_model="numpy")
def _noise_var(bins):
    """Pooled within-bin variance of the profile, DN² (at least 1)."""
    ss = 0.0
    dof = 0.0
    for i in range(bins.shape[0]):
        n = bins[i, B_N]
        if n > 1.0:
            ss += bins[i, B_SQ] - bins[i, B_SUM] * bins[i, B_SUM] / n
            dof += n - 1.0
    return max(ss / dof, 1.0) if dof > 0.0 else 1.0


@njit(cache=True, error_model="numpy")
def _bin_levels(bins, bin_w, r_in):
    """(lightest, darkest bin mean within r_in, pixels) of the profile."""
    hi = -1.0
    lo = 1e30
    total = 0.0
    for i in range(bins.shape[0]):
        n = bins[i, B_N]
        if n <= 0.0:
            continue
        total += n
        m = bins[i, B_SUM] / n
        hi = max(hi, m)
        if (i + 0.5) * bin_w < r_in:
            lo = min(lo, m)
    return hi, lo, total


@njit(cache=True, error_model="numpy")
def _profile_edges(bins, bin_w, r0, ratio):
    """The ring's edges read off the profile: half-level crossings about its darkest bin.

    Returns (inner, outer) radii, px; the nominal ones (ratio·r0, r0) where a crossing
    is not found.
    """
    nb = bins.shape[0]
    level = np.full(nb, -1.0)
    for i in range(nb):
        if bins[i, B_N] > 0.0:
            level[i] = bins[i, B_SUM] / bins[i, B_N]
    k_min = -1
    for i in range(min(nb, int(1.2 * r0 / bin_w) + 1)):
        if level[i] >= 0.0 and (k_min < 0 or level[i] < level[k_min]):
            k_min = i
    if k_min < 0:
        return ratio * r0, r0
    outer = r0
    peak = level[k_min]
    for i in range(k_min + 1, nb):
        if level[i] >= 0.0:
            peak = max(peak, level[i])
        if (i - k_min) * bin_w > 0.8 * r0:
            break
    half = 0.5 * (peak + level[k_min])
    for i in range(k_min + 1, nb):
        if level[i] >= half:
            outer = (i + 0.5) * bin_w
            break
    centre = level[0] if level[0] >= 0.0 else peak
    half_in = 0.5 * (centre + level[k_min])
    inner = ratio * outer
    for i in range(k_min - 1, -1, -1):
        if level[i] >= half_in:
            inner = (i + 0.5) * bin_w
            break
    return inner, outer


@njit(cache=True, error_model="numpy")
def _paper_edge(bins, bin_w, r_out, blur, noise):
    """Radius where the profile beyond the ring drops from paper to floor, px.

    The half-way crossing, or 0 if it does not drop (white as far as measured).
    """
    nb = bins.shape[0]
    start = int((r_out + 2.5 * blur + 0.5) / bin_w)
    white = -1.0
    last = -1.0
    for i in range(start, min(start + max(int(2.0 / bin_w), 1), nb)):
        if bins[i, B_N] > 0.0:
            white = max(white, bins[i, B_SUM] / bins[i, B_N])
    k_last = -1
    for i in range(nb - 1, start, -1):
        if bins[i, B_N] > 0.0:
            last = bins[i, B_SUM] / bins[i, B_N]
            k_last = i
            break
    if white < 0.0 or k_last < 0 or white - last < 3.0 * math.sqrt(noise) + 2.0:
        return 0.0
    half = 0.5 * (white + last)
    for i in range(start, k_last + 1):
        if bins[i, B_N] > 0.0 and bins[i, B_SUM] / bins[i, B_N] < half:
            return (i + 0.5) * bin_w
    return 0.0


@njit(cache=True, error_model="numpy")
def _fit_new(table, bins, bin_w, r0, ratio, white, black, p, se):
    """Fit a new candidate from several starts; ``p`` gets the fit. Returns (cost, mode).

    The plain model (white around the ring) from three blurs; then, if the profile
    drops beyond the ring, a paper edge of either shape, started where the drop is
    (a square of half-side H is half covered at r ≈ 1.08·H); the better by the
    Bayesian information criterion, cost/σ² + k·ln N.
    """
    # Run-time values, not literals: numba compiles a callee once per literal argument.
    none = np.int64(PAPER_NONE)
    free = np.int64(PAPER_FREE)
    start_it = np.int64(START_ITERATIONS)
    polish_it = np.int64(POLISH_ITERATIONS)
    off = r0 < 0.0  # False
    hi, lo, n_px = _bin_levels(bins, bin_w, r0)
    white = max(white, hi)
    black = max(min(black, lo), 0.0)
    e_in, e_out = _profile_edges(bins, bin_w, r0, ratio)
    if not 0.6 * r0 < e_out < 1.5 * r0 or not 0.05 * e_out < e_in < 0.95 * e_out:
        e_in, e_out = ratio * r0, r0
    r0 = e_out
    lo_r = 0.6 * r0
    hi_r = 1.5 * r0
    no_se = np.empty(0)
    trial = np.empty(N_PAR)
    best_cost = 1e300
    for s0 in S_STARTS:
        trial[P_RO] = e_out
        trial[P_RI] = e_in
        trial[P_S] = s0
        trial[P_F] = white
        trial[P_W] = white
        trial[P_K] = black
        trial[P_M] = 0.0
        trial[P_SP] = s0
        trial[P_SHAPE] = 0.0
        c = fit_profile(table, bins, trial, none, start_it, lo_r, hi_r, no_se, 0.0, off)
        if c < best_cost:
            best_cost = c
            p[:] = trial
    cost_none = fit_profile(table, bins, p, none, polish_it, lo_r, hi_r, se, 0.0, off)
    noise = _noise_var(bins)
    edge = _paper_edge(bins, bin_w, p[P_RO], p[P_S], noise)
    if edge <= 0.0:
        return cost_none, PAPER_NONE
    plain = p.copy()
    se_plain = se.copy()
    penalty = noise * math.log(max(n_px, 2.0))
    cost_paper = 1e300
    score_paper = 1e300
    best = np.empty(N_PAR)
    se_best = np.empty(N_PAR)
    for shape in (SHAPE_DISC, SHAPE_SQUARE):
        best_start = 1e300
        for k in range(2):  # from the plain fit and from the profile's edges
            trial[:] = plain
            if k == 1:
                trial[P_RO] = e_out
                trial[P_RI] = e_in
            trial[P_M] = edge / trial[P_RO] / (1.0 if shape == SHAPE_DISC else 1.08)
            trial[P_SP] = plain[P_S]
            trial[P_SHAPE] = shape
            c = fit_profile(table, bins, trial, free, start_it, lo_r, hi_r, no_se, 0.0, off)
            if c < best_start:
                best_start = c
                start = trial.copy()
        trial[:] = start
        c = fit_profile(table, bins, trial, free, polish_it, lo_r, hi_r, se, 0.0, off)
        # The disc's paper has one parameter more (the blur of its edge) than the square.
        score = c + (penalty if shape == SHAPE_DISC else 0.0)
        if score < score_paper:
            score_paper = score
            cost_paper = c
            best[:] = trial
            se_best[:] = se
    p[:] = best
    se[:] = se_best
    # A paper edge (two or three more parameters) only if it explains the profile
    # significantly better.
    extra = 3.0 if best[P_SHAPE] == SHAPE_DISC else 2.0
    if cost_none - cost_paper > extra * penalty:
        return cost_paper, PAPER_FIXED
    p[:] = plain
    se[:] = se_plain
    return cost_none, PAPER_NONE


@njit(cache=True, error_model="numpy")
def _sectors_good(table, sectors, p, mode, frac):
    """Sectors with the ring's steps: returns (inner count, margin count).

    Counted are the sectors whose centre → ring step, and whose ring → margin step,
    reach ``frac`` of the fitted model's.

    A sector without pixels in a zone (a tiny marker's centre) takes the zone's mean
    over all sectors.
    """
    jac = np.empty(N_PAR)
    total = np.zeros((N_ZONES, 3))
    for sec in range(sectors.shape[0]):
        for z in range(N_ZONES):
            for c in range(3):
                total[z, c] += sectors[sec, z, c]
    model = np.empty(N_ZONES)
    for z in range(N_ZONES):
        if total[z, Z_N] <= 0.0:
            return 0, 0
        model[z] = model_value(table, total[z, Z_R] / total[z, Z_N], p, mode, jac)
    step_in = frac * (model[Z_DISC] - model[Z_RING])
    step_out = frac * (model[Z_MARGIN] - model[Z_RING])
    inner = 0
    margin = 0
    level = np.empty(N_ZONES)
    for sec in range(sectors.shape[0]):
        for z in range(N_ZONES):
            n = sectors[sec, z, Z_N]
            src = sectors[sec, z] if n > 0.0 else total[z]
            level[z] = src[Z_SUM] / src[Z_N]
        if level[Z_DISC] - level[Z_RING] >= step_in:
            inner += 1
        if level[Z_MARGIN] - level[Z_RING] >= step_out:
            margin += 1
    return inner, margin


@njit(cache=True, error_model="numpy")
def _unresolved(p, tie, blur_prior):
    """Whether a marker's white centre is too small against the camera's blur to measure it.

    True for a centre radius under RESOLVED blurs: its fit then holds the camera's blur.
    """
    return blur_prior > 0.0 and tie > 0.0 and tie * p[P_RO] < RESOLVED * blur_prior


@njit(cache=True, error_model="numpy")
def _shape_agrees(a, b, a_bin, b_bin):
    """Whether the measured ellipse is the segmented one's, up to the segmentation's error.

    A threshold moves a marker's edge by a fraction of a pixel: the axes agree to 20 %
    plus a pixel. Look-alikes whose grey levels are not centrally symmetric can give
    moments of any shape.
    """
    tol_a = 0.2 + 1.0 / max(a_bin, 1.0)
    tol_b = 0.2 + 1.0 / max(b_bin, 1.0)
    return abs(a / a_bin - 1.0) <= tol_a and abs(b / max(b_bin, 0.5) - 1.0) <= tol_b


@njit(cache=True, error_model="numpy")
def _ellipse_from_fit(mom, radius):
    """(dx, dy, a, b, angle) from the pass's moments and the fitted outer radius."""
    m0 = mom[M_W]
    mx = mom[M_X] / m0
    my = mom[M_Y] / m0
    cxx = mom[M_XX] / m0 - mx * mx
    cxy = mom[M_XY] / m0 - mx * my
    cyy = mom[M_YY] / m0 - my * my
    _, _, angle, _ = ellipse_from_moments(m0, cxx, cxy, cyy)
    # Isotropic blur adds the same to both eigenvalues: a² − b² = 4·(λ₀ − λ₁).
    delta = 8.0 * math.sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy)
    r2 = radius * radius
    a = math.sqrt(0.5 * (delta + math.sqrt(delta * delta + 4.0 * r2 * r2)))
    return mx, my, a, r2 / a, angle


@njit(cache=True, error_model="numpy")
def measure(img, w, h, lut, table, prm, res, prior, has_prior, bins, sectors, mom):
    """Measure a candidate (``res`` holds its binary measurement) and run tests 6 and 7.

    Writes the refined ellipse, the inner centre, the fit (blur, levels, paper, radii,
    misfit) and the next threshold into ``res``; returns PASSED, FAIL_PROFILE or
    FAIL_SECTORS. ``prior`` (N_TRACK,) is the track's row when ``has_prior``.
    """
    ratio = prm[PRM_RATIO]
    # The size comes from a fit with R_i tied to ratio·R_o (efficient for a camera whose
    # tone curve is known); a new candidate is fitted with R_i free first, for test 6.
    # A WhyCode centre is not a white disc: its size comes from the outer edge alone.
    tie = 0.0 if prm[PRM_OUTER_ONLY] > 0.0 else ratio
    cx = res[R_BCX]
    cy = res[R_BCY]
    a = res[R_BA]
    b = max(res[R_BB], 0.5)
    angle = res[R_BANGLE]
    p = np.empty(N_PAR)
    se = np.zeros(N_PAR)
    no_se = np.empty(0)
    if has_prior:
        # The track's refined shape about this frame's binary centre, scaled to its size.
        scale = math.sqrt(a * b / (prior[T_A] * prior[T_B]))
        a = prior[T_A] * scale
        b = prior[T_B] * scale
        angle = prior[T_ANGLE]
        p[P_RO] = prior[T_RO] * scale
        p[P_RI] = prior[T_RI] * scale
        p[P_S] = prior[T_BLUR]
        p[P_F] = prior[T_FLOOR]
        p[P_W] = prior[T_WHITE]
        p[P_K] = prior[T_BLACK]
        p[P_M] = prior[T_PAPER]
        p[P_SP] = prior[T_PAPER_BLUR]
        p[P_SHAPE] = prior[T_PAPER_SHAPE]
        white = p[P_W]
        black = p[P_K]
        blur = p[P_S]
        edge_r = p[P_RO]
    else:
        white = max(lut[min(max(int(res[R_DISC_MEAN] + 0.5), 0), 255)], 1.0)
        black = lut[min(max(int(res[R_RING_MEAN] + 0.5), 0), 255)]
        blur = 1.0
        edge_r = math.sqrt(a * b)
    r0 = math.sqrt(a * b)
    mode = PAPER_FIXED if has_prior and p[P_M] > 0.0 else PAPER_NONE
    fit_mode = mode  # a paper edge too far out to pull the ring's edge is left out of the fit
    passes = 1 if has_prior else 2
    cost = 0.0
    n_px = 0
    g = 0.0
    g_se = 0.0
    ratio_chi2 = 0.0
    radius = edge_r
    for k in range(passes):
        edge_half = max(1.0, 1.5 * blur)
        r_max = max(edge_r, r0) + 2.0 * edge_half + 1.5
        if not has_prior and k == 0:  # far enough to see a paper edge and the floor beyond
            r_max = max(r_max, (1.0 + (WIDE - 1.0) * b / a) * r0 + 3.0)
        elif mode != PAPER_NONE:
            paper_blur = p[P_S] if p[P_SHAPE] == SHAPE_SQUARE else p[P_SP]
            if p[P_M] * p[P_RO] - r_max < PAPER_APART * paper_blur:
                r_max = max(r_max, p[P_M] * p[P_RO] + 2.0 * p[P_SP] + 1.5)
            else:
                fit_mode = PAPER_NONE
        bin_w = min(max(r0 / 40.0, 0.25), 2.0)
        n_px = sample_marker(
            img, w, h, lut, cx, cy, a, b, angle, r_max / r0, bin_w, ratio, edge_r, edge_half,
            white, black, bins, sectors, mom,
        )  # fmt: skip
        if n_px < 8 or mom[M_W] <= 0.0:
            return FAIL_PROFILE
        lo_r = 0.6 * r0
        hi_r = 1.5 * r0
        if has_prior:
            hold = _unresolved(p, tie, prm[PRM_BLUR_PRIOR])
            if hold:
                p[P_S] = prm[PRM_BLUR_PRIOR]
            cost = fit_profile(
                table, bins, p, fit_mode, np.int64(TRACK_ITERATIONS), lo_r, hi_r, no_se, tie, hold
            )
            if fit_mode != mode:  # the paper and the floor beyond it as last measured
                p[P_M] = prior[T_PAPER]
                p[P_F] = prior[T_FLOOR]
            radius = p[P_RO]
            break
        if k == 0:
            cost, mode = _fit_new(table, bins, bin_w, r0, ratio, white, black, p, se)
        else:
            cost = fit_profile(
                table, bins, p, mode, np.int64(POLISH_ITERATIONS), lo_r, hi_r, se, 0.0, r0 < 0.0
            )
        g = p[P_RI] / p[P_RO]
        g_se = math.sqrt(se[P_RI] * se[P_RI] + g * g * se[P_RO] * se[P_RO]) / p[P_RO]
        radius = p[P_RO] if tie == 0.0 else (p[P_RO] + p[P_RI]) / (1.0 + ratio)
        if k + 1 < passes:  # measure again about the refined ellipse, with the fitted levels
            dx, dy, a, b, angle = _ellipse_from_fit(mom, radius)
            if abs(dx) > 2.0 or abs(dy) > 2.0:
                return FAIL_PROFILE
            cx += dx
            cy += dy
            r0 = math.sqrt(a * b)
            white = p[P_W]
            black = p[P_K]
            blur = p[P_S]
            edge_r = radius
        elif tie > 0.0:
            free_cost = cost
            p[P_RI] = tie * p[P_RO]
            hold = _unresolved(p, tie, prm[PRM_BLUR_PRIOR])
            if hold:  # its centre too small to tell its blur: the camera's
                p[P_S] = prm[PRM_BLUR_PRIOR]
            # The paper's edge is fitted again with the ring's ratio and blur settled.
            tied_mode = PAPER_FREE if mode != PAPER_NONE else PAPER_NONE
            cost = fit_profile(
                table, bins, p, tied_mode, np.int64(TIED_ITERATIONS), lo_r, hi_r, no_se, tie, hold
            )
            radius = p[P_RO]
            # How much worse the marker's own ratio explains the profile than the best
            # ratio does (a likelihood-ratio statistic, χ² with one degree of freedom).
            ratio_chi2 = max(cost - free_cost, 0.0) / _noise_var(bins)
            cost = min(cost, free_cost)  # the misfit of the better (free) model, for test 6
    contrast = p[P_W] - p[P_K]
    dx, dy, fa, fb, fangle = _ellipse_from_fit(mom, radius)
    res[R_CX] = cx + dx
    res[R_CY] = cy + dy
    res[R_A] = fa
    res[R_B] = fb
    res[R_ANGLE] = fangle
    offset = 1e30
    if mom[M_L] > 0.0:
        res[R_ICX] = cx + mom[M_LX] / mom[M_L]
        res[R_ICY] = cy + mom[M_LY] / mom[M_L]
        offset = math.hypot(res[R_ICX] - res[R_CX], res[R_ICY] - res[R_CY])
    res[R_BLUR] = p[P_S]
    res[R_WHITE] = p[P_W]
    res[R_BLACK] = p[P_K]
    res[R_FLOOR] = p[P_F]
    res[R_PAPER] = p[P_M] if mode != PAPER_NONE else 0.0
    res[R_PAPER_BLUR] = p[P_SP]
    res[R_PAPER_SHAPE] = p[P_SHAPE]
    res[R_FIT_RO] = p[P_RO]
    res[R_FIT_RI] = p[P_RI]
    res[R_GREY_RATIO] = g
    res[R_RATIO_SE] = g_se
    res[R_RATIO_CHI2] = ratio_chi2
    rms = math.sqrt(cost / max(n_px, 1)) / max(contrast, 1e-9)
    res[R_RESIDUAL] = rms
    res[R_NEXT_THR] = to_grey(lut, 0.5 * (p[P_W] + p[P_K]))
    # Test 6: contrast; ratio (a tracked marker passed it when it was found): the fitted
    # ratio within the tolerance, or the marker's own ratio explaining the profile about
    # as well as the best one (a small or very blurred centre measures its ratio poorly);
    # misfit; the white centre where the outer edge puts the centre (a part of the ring
    # hidden moves the latter).
    ratio_ok = (
        has_prior
        or prm[PRM_RATIO_LO] * (1.0 - prm[PRM_PROFILE_RATIO_BELOW])
        <= g
        <= prm[PRM_RATIO_HI] * (1.0 + prm[PRM_PROFILE_RATIO_ABOVE])
        or (tie > 0.0 and ratio_chi2 <= RATIO_CHI2)
    )
    # A WhyCode centre's teeth are not radial: the profile explains them on average only.
    max_rms = prm[PRM_MAX_RESIDUAL] * (2.0 if tie == 0.0 else 1.0)
    if (
        contrast < prm[PRM_MIN_CONTRAST]
        or not ratio_ok
        or rms > max_rms
        or offset > prm[PRM_OFFSET_ABS] + prm[PRM_OFFSET_RATIO] * fa
        or not _shape_agrees(fa, fb, res[R_BA], res[R_BB])
        or fb < prm[PRM_MIN_SEMI_AXIS]
        or abs(dx) > 2.0
        or abs(dy) > 2.0
    ):
        return FAIL_PROFILE
    # Test 7: the ring signature in most directions: a light centre inside a dark ring in
    # (nearly) all, a lighter margin outside it in most (a marker may lie on the ground
    # with its paper torn or folded on one side).
    inner, margin = _sectors_good(table, sectors, p, mode, prm[PRM_SECTOR_CONTRAST])
    res[R_SECTORS] = min(inner, margin)
    if inner < prm[PRM_MIN_SECTORS] or margin < prm[PRM_MIN_MARGIN_SECTORS]:
        return FAIL_SECTORS
    return PASSED
