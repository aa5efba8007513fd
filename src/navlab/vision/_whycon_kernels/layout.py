"""Array layouts shared by the WhyCon kernels: parameter, result, track and fill rows.

The kernels pass flat float64 / int64 vectors instead of records; these are their
column indices, the fill flags, the counters and the test outcomes.
"""

from __future__ import annotations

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

CODE_LIMIT = 2_000_000_000
MAX_WINDOW_CANDIDATES = 16  # candidates passing in a tracking window (the nearest wins)
FAR_PX = 1.0  # band pixels farther outside the binary ellipse do not count
BOX_VAR = 1.0 / 12.0  # variance a pixel's box filter adds to grey-level moments


def queue_capacity(height: int, width: int) -> int:
    """Rows of the run queue for an image: every pixel a run, plus slack."""
    return height * width + 2 * height + 16
