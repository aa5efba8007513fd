"""Array layouts shared by the WhyCon kernels: parameter, result, track and fill rows.

The kernels pass flat float64 / int64 vectors instead of records; these are their
column indices, the fill flags, the counters and the test outcomes.
"""

from __future__ import annotations

# -- parameter vector (float64) ---------------------------------------------------------
PRM_RATIO = 0  # nominal inner/outer diameter ratio r
PRM_MIN_SIZE = 1  # ring pixels, lower bound
PRM_MAX_SIZE = 2  # ring pixels, upper bound (also the fill limit)
PRM_MIN_INNER = 3  # inner disc pixels, lower bound
PRM_ROUND_TOL = 4  # test 1
PRM_RATIO_TOL = 5  # test 3
PRM_CDIST_ABS = 6  # test 4, px
PRM_CDIST_RATIO = 7  # test 4, fraction of the ring's bounding-box size
PRM_CIRC_TOL = 8  # test 5
PRM_RATIO_LO = 9  # accepted diameter ratios [lo, hi] (lo = hi = r for one pattern)
PRM_RATIO_HI = 10
PRM_SUBPIXEL = 11  # 1: measure the marker by its grey-level profile (and test it)
PRM_WINDOW = 12  # tracking window half-size in outer semi-major axes
PRM_RETRIES = 13  # extra thresholds tried per lost marker and frame
PRM_MAX_MARKERS = 14
PRM_SEARCH_STRIDE = 15  # full search visits every k-th row and column
PRM_PROFILE_RATIO_BELOW = 16  # test 6: fitted R_i/R_o ≥ (1 − this)·lo …
PRM_MIN_CONTRAST = 17  # test 6: paper − ink, DN (linear), and local contrast of the search
PRM_MAX_RESIDUAL = 18  # test 6: rms misfit of the profile, fraction of the contrast
PRM_MIN_SECTORS = 19  # test 7: sectors that show disc, ring and margin
PRM_SECTOR_CONTRAST = 20  # test 7: fraction of the contrast each step must show
PRM_OUTER_ONLY = 21  # 1: size from the outer edge alone (WhyCode centres)
PRM_TILE_SHIFT = 22  # search tiles are 2^k px
PRM_COAST = 23  # frames a lost marker is still looked for where it should be
PRM_MIN_MARGIN_SECTORS = 24  # test 7: sectors with a lighter margin beyond the ring
PRM_DISC_FIRST = 25  # 1: stateless searches also try light blobs as a marker's centre
PRM_OFFSET_ABS = 26  # test 6: white centre's centroid within abs + ratio·a of the centre, px
PRM_OFFSET_RATIO = 27
PRM_MIN_SEMI_AXIS = 28  # test 6: the measured semi-minor axis at least this, px
PRM_PROFILE_RATIO_ABOVE = 29  # … and ≤ (1 + this)·hi
PRM_BLUR_PRIOR = 30  # the camera's blur from well-resolved markers, px (0: not known)
N_PRM = 31

# -- result row (float64) ---------------------------------------------------------------
# The first N_DETECTION columns are MarkerDetection's numeric fields, in its order.
R_CX = 0  # outer ellipse centre (refined), px
R_CY = 1
R_A = 2  # outer semi-axes (refined), px
R_B = 3
R_ANGLE = 4  # major axis from +u toward +v, rad
R_IA = 5  # inner semi-axes (binary), px
R_IB = 6
R_ICX = 7  # inner disc centroid, px
R_ICY = 8
R_NO = 9  # ring pixels
R_NI = 10  # inner pixels
R_THR = 11  # threshold used
R_ROUND = 12  # roundness ρ (test 1)
R_CIRC = 13  # circularity c (test 5)
R_TRACKED = 14  # 1 found by tracking, 0 by the full search
R_BLUR = 15  # fitted blur s (Gaussian σ of optics, motion and pixel), px
R_WHITE = 16  # fitted paper level, DN (linear)
R_BLACK = 17  # fitted ink level, DN (linear)
R_BX0 = 18  # ring bounding box, inclusive
R_BY0 = 19
R_BX1 = 20
R_BY1 = 21
R_NEXT_THR = 22  # threshold for the next frame, DN
R_BCX = 23  # binary-moment ellipse: centre, semi-axes, angle
R_BCY = 24
R_BA = 25
R_BB = 26
R_BANGLE = 27
R_RING_MEAN = 28  # mean grey of the ring, DN
R_DISC_MEAN = 29  # mean grey of the inner disc, DN
R_GREY_RATIO = 30  # fitted inner/outer radius ratio R_i/R_o
R_SRC = 31  # index of the track this marker continues, −1 for a new one
R_FLOOR = 32  # fitted level beyond the paper's edge, DN (linear)
R_PAPER = 33  # paper edge over outer radius (0: white as far as measured)
R_FIT_RO = 34  # fitted outer and inner radii, px
R_FIT_RI = 35
R_RESIDUAL = 36  # rms misfit of the profile over the contrast
R_SECTORS = 37  # sectors that show disc, ring and margin
R_PAPER_BLUR = 38  # fitted blur of the paper's edge, px
R_RATIO_SE = 39  # standard error of the fitted R_i/R_o
R_PAPER_SHAPE = 40  # 0 disc, 1 square
R_RATIO_CHI2 = 41  # likelihood-ratio statistic of the marker's own ratio against the best
R_TEMPLATE = 42  # 1 if found by its template (see template.py), 0 if measured
N_DETECTION = 18
N_RES = 43

# -- track row (float64) ----------------------------------------------------------------
T_CX = 0  # centre, px
T_CY = 1
T_VX = 2  # centre displacement per frame, px
T_VY = 3
T_THR = 4  # threshold, DN
T_A = 5  # outer semi-major axis, px
T_N = 6  # ring pixels
T_B = 7  # outer semi-minor axis, px
T_ANGLE = 8
T_BLUR = 9  # fit state carried to the next frame (see R_BLUR …)
T_WHITE = 10
T_BLACK = 11
T_FLOOR = 12
T_PAPER = 13
T_RO = 14
T_RI = 15
T_LOST = 16  # frames since the marker was last seen (0: seen in the last frame)
T_PAPER_BLUR = 17
T_PAPER_SHAPE = 18
T_SLOT = 19  # row of the track's template and last result in the slot arrays, −1 none
T_TPL_RO = 20  # outer radius the template was made at, px; 0: no template
T_AGE = 21  # frames since the template was made
N_TRACK = 22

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
C_SEARCHED = 2  # 1 if the last frame ran a full search
N_CTR = 3

# -- results of test_candidate: 0 or the number of the failed test -----------------------
PASSED = 0
FAIL_SIZE = 1  # test 0: ring size, border
FAIL_ROUNDNESS = 2  # test 1
FAIL_CENTRE = 3  # test 2: light centre, disc enclosed by the ring's box, disc size
FAIL_RATIO = 4  # test 3
FAIL_CONCENTRIC = 5  # test 4
FAIL_CIRCULARITY = 6  # test 5
FAIL_PROFILE = 7  # test 6: the grey-level profile is not a blurred ring of the ratio
FAIL_SECTORS = 8  # test 7: too few directions show disc, ring and margin

CODE_LIMIT = 2_000_000_000
MAX_WINDOW_CANDIDATES = 16  # candidates passing in a tracking window (the nearest wins)
SCALAR_SHIFT = 30  # tile shift of a one-entry threshold map (one threshold everywhere)


def queue_capacity(height: int, width: int) -> int:
    """Rows of the run queue for an image: every pixel a run, plus slack."""
    return height * width + 2 * height + 16
