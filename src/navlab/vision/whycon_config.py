"""Options of the WhyCon detector, and the kernel parameter vector built from them.

Defaults are whycon.md §7 / §12.6 (the whycon-ros tolerances plus lrse's roundness
test); :func:`subdivision_threshold` is WhyCon's sequence of search thresholds (§3.6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from navlab.vision import _whycon_kernels as _k
from navlab.vision.errors import VisionInputError
from navlab.vision.whycode import WHYCODE_AREA_RATIO

__all__ = ["SEQUENCE_LENGTH", "WhyconConfig", "kernel_params", "subdivision_threshold"]

SEQUENCE_LENGTH = 16  # whycon-ros restarts the subdivision after 16 thresholds
_RATIO_NOISE = 2.0  # with test 7a, test 3 is widened by this / √N_inner
_WHYCODE_CENTROID_SLACK = 0.06  # test 7b widening for WhyCode's off-centre white teeth


def subdivision_threshold(k: int) -> int:
    """The k-th threshold of WhyCon's binary subdivision of 0..256 (whycon.md §3.6).

    Parameters
    ----------
    k : int
        Index, ≥ 1.

    Returns
    -------
    int
        ``step·(k − div) + step/2`` with div = 2^⌊log₂ k⌋ and step = 256/div, DN:
        128, 64, 192, 32, 96, 160, 224, 16, 48, …

    Raises
    ------
    VisionInputError
        If ``k`` < 1.
    """
    if k < 1:
        raise VisionInputError(f"k must be >= 1, got {k}")
    div = 1 << (k.bit_length() - 1)
    return int(256 * (k - div) // div + 128 // div)


@dataclass(frozen=True, slots=True, kw_only=True)
class WhyconConfig:
    """Options of the WhyCon detector (keyword-only, validated).

    Defaults are whycon.md §7 / §12.6: the whycon-ros tolerances plus lrse's roundness
    test. Sizes are pixel counts of the thresholded segments.

    Parameters
    ----------
    outer_m, inner_m : float
        Outer diameter of the black ring and diameter of the white centre, m (0.122,
        0.050). Only their ratio r matters to the detector (see :attr:`ratio_range`
        for WhyCode markers, whose ratio is fixed by the pattern).
    min_size_px, max_size_px : int
        Bounds on the ring's pixel count (10, 100 000).
    min_inner_px : int
        Lower bound on the inner disc's pixel count (3).
    roundness_tolerance : float
        Test 1, |ρ − 1| ≤ τ with ρ = v_x·v_y·π(1 − r²)/(4·N_ring) from the ring's
        bounding box v_x × v_y (0.3).
    ratio_tolerance : float
        Test 3, |q − 1| ≤ τ with q = (N_ring/N_inner)·r²/(1 − r²) (0.4). With
        ``subpixel`` the test is widened by 2/√N_inner, the digitisation noise of a
        small disc (a 3 px disc has N_inner ≈ 7), since test 7a checks the ratio
        precisely.
    center_distance_tolerance_abs, center_distance_tolerance_ratio : float
        Test 4: the bounding-box centres of ring and disc differ by at most
        abs + ratio·(box size) per axis, px and fraction (5.0, 0.1).
    circularity_tolerance : float
        Test 5, |c − 1| ≤ τ with c = π·a·b/(N_ring + N_inner) for the moment ellipse
        of semi-axes a, b (0.02 = whycon-ros's 2 %).
    centroid_tolerance_abs, centroid_tolerance_ratio : float
        Test 6 (not in WhyCon): the disc's centroid lies within abs + ratio·a of the
        pattern's centroid, px and fraction of the outer semi-major axis a (0.75,
        0.08). Rejects markers with a bite taken out of them (occlusion).
    grey_ratio_tolerance : float
        Test 7a (not in WhyCon; only with ``subpixel``): the diameter ratio measured from
        grey levels, √(light inside the pattern / pattern area), is within this
        fraction of r (0.18). Unlike test 3 it does not depend on the threshold, so it
        rejects rings of ratio 0.3 or 0.55 even at 8 px across.
    grey_centroid_tolerance_abs, grey_centroid_tolerance_ratio : float
        Test 7b (not in WhyCon; only with ``subpixel``): the grey-level centroids of the
        pattern and of its white disc lie within abs + ratio·a, px and fraction of the
        outer semi-major axis (0.1, 0.04). A hidden part of the ring moves the pattern's
        centroid by about the error that would be reported, so partly occluded markers
        are rejected rather than mis-measured; perspective moves it by < 0.02·a. With
        identity decoding the ratio is widened by 0.06: the white teeth of a WhyCode
        marker put its disc's centroid up to ~0.05·a off the centre.
    max_markers : int
        Most markers reported per frame (100).
    subpixel : bool
        Refine the outer ellipse with the grey levels of its edge (True).
    identity_bits : int
        0 for plain WhyCon; n > 0 decodes n-bit WhyCode identities (2..16).
    identity_min_hamming : int
        Minimum Hamming distance of the WhyCode set (1).
    identity_samples : int
        Samples around the code ring (360).
    track : bool
        Reuse the previous frame's positions and thresholds (True). False makes every
        frame a stateless search, as :func:`detect_markers`.
    track_window : float
        Half-size of the window searched for a marker that is not where it was
        predicted, in outer semi-major axes (plus the last motion and 2 px) (2.0).
    threshold_retries : int
        Extra thresholds tried in that window per lost marker and frame (3).
    search_interval : int
        A full search runs at least every this many frames, to find new markers (5);
        1 searches every frame.
    initial_threshold : int
        Grey threshold of the first full search, DN (128).
    search_level : float
        While markers are tracked, full searches alternate between WhyCon's binary
        subdivision thresholds and the threshold ring + f·(disc − ring) of the tracked
        markers' mean greys (median over markers), f = ``search_level`` in (0, 1)
        (0.35). Below WhyCon's midpoint (0.5) a mid-grey floor stays light, which keeps
        the search cheap, while the ring stays dark.
    acquisition_passes : int
        Full searches of a stateless detection, at ``initial_threshold`` then at the
        subdivision thresholds 128, 64, 192, 32, … (5).
    search_stride : int
        The full search looks at every k-th row and column (2): a ring at least k px
        wide is always met, and the flood fill from that pixel measures it fully, so
        only markers with rings under k px wide (too small to locate well anyway) are
        missed. 1 scans every pixel, as WhyCon does.

    Raises
    ------
    VisionInputError
        If a value is out of range; the message names the field.
    """

    outer_m: float = 0.122
    inner_m: float = 0.050
    min_size_px: int = 10
    max_size_px: int = 100_000
    min_inner_px: int = 3
    roundness_tolerance: float = 0.3
    ratio_tolerance: float = 0.4
    center_distance_tolerance_abs: float = 5.0
    center_distance_tolerance_ratio: float = 0.1
    circularity_tolerance: float = 0.02
    centroid_tolerance_abs: float = 0.75
    centroid_tolerance_ratio: float = 0.08
    grey_ratio_tolerance: float = 0.18
    grey_centroid_tolerance_abs: float = 0.1
    grey_centroid_tolerance_ratio: float = 0.04
    max_markers: int = 100
    subpixel: bool = True
    identity_bits: int = 0
    identity_min_hamming: int = 1
    identity_samples: int = 360
    track: bool = True
    track_window: float = 2.0
    threshold_retries: int = 3
    search_interval: int = 5
    initial_threshold: int = 128
    search_level: float = 0.35
    acquisition_passes: int = 5
    search_stride: int = 2

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "bool":
                if not isinstance(value, bool | np.bool_):
                    raise VisionInputError(f"{f.name} must be a bool, got {value!r}")
                object.__setattr__(self, f.name, bool(value))
            elif f.type == "int":
                if isinstance(value, bool) or not isinstance(value, int | np.integer):
                    raise VisionInputError(f"{f.name} must be an integer, got {value!r}")
                object.__setattr__(self, f.name, int(value))
            else:
                try:
                    v = float(value)
                except (TypeError, ValueError):
                    raise VisionInputError(f"{f.name} must be a number, got {value!r}") from None
                if not math.isfinite(v) or v < 0.0:
                    raise VisionInputError(f"{f.name} must be finite and >= 0, got {value!r}")
                object.__setattr__(self, f.name, v)
        if not self.outer_m > 0.0:
            raise VisionInputError(f"outer_m must be > 0, got {self.outer_m}")
        if not 0.0 < self.inner_m < self.outer_m:
            raise VisionInputError(
                f"inner_m must be in (0, outer_m = {self.outer_m}), got {self.inner_m}"
            )
        self._check_int("min_size_px", 1)
        self._check_int("max_size_px", self.min_size_px)
        self._check_int("min_inner_px", 1)
        self._check_int("max_markers", 1, 10_000)
        self._check_int("identity_min_hamming", 1)
        self._check_int("identity_samples", 8, 100_000)
        self._check_int("threshold_retries", 0, 16)
        self._check_int("search_interval", 1)
        self._check_int("initial_threshold", 1, 255)
        self._check_int("acquisition_passes", 1, SEQUENCE_LENGTH + 1)
        self._check_int("search_stride", 1, 4)
        if self.identity_bits != 0:
            self._check_int("identity_bits", 2, 16)
            if self.identity_samples < 4 * self.identity_bits:
                raise VisionInputError(
                    f"identity_samples must be >= 4 × identity_bits, got {self.identity_samples}"
                )
        if not 0.0 < self.search_level < 1.0:
            raise VisionInputError(f"search_level must be in (0, 1), got {self.search_level}")
        if not self.track_window >= 0.5:
            raise VisionInputError(f"track_window must be >= 0.5, got {self.track_window}")

    def _check_int(self, name: str, lo: int, hi: int | None = None) -> None:
        value = getattr(self, name)
        if value < lo or (hi is not None and value > hi):
            bound = f">= {lo}" if hi is None else f"in {lo}..{hi}"
            raise VisionInputError(f"{name} must be {bound}, got {value}")

    @property
    def ratio(self) -> float:
        """Inner over outer diameter, r (unitless)."""
        return self.inner_m / self.outer_m

    @property
    def ratio_range(self) -> tuple[float, float]:
        """Diameter ratios the detector accepts, (low, high).

        (r, r) for plain WhyCon. With identity decoding both plain markers and WhyCode
        markers, whose white area (centre disc and half the code annulus) gives an
        effective ratio of :data:`~navlab.vision.whycode.WHYCODE_AREA_RATIO` ≈ 0.489,
        are accepted.
        """
        if self.identity_bits:
            return (min(self.ratio, WHYCODE_AREA_RATIO), max(self.ratio, WHYCODE_AREA_RATIO))
        return (self.ratio, self.ratio)


def kernel_params(cfg: WhyconConfig) -> NDArray[np.float64]:
    """The options as the kernels' parameter vector.

    Parameters
    ----------
    cfg : WhyconConfig
        Checked options.

    Returns
    -------
    ndarray of shape (N_PRM,)
        float64 vector indexed by the ``PRM_*`` columns of ``_whycon_kernels.layout``.
    """
    prm = np.zeros(_k.N_PRM)
    lo, hi = cfg.ratio_range
    prm[_k.PRM_RATIO] = math.sqrt(lo * hi)
    prm[_k.PRM_RATIO_LO] = lo
    prm[_k.PRM_RATIO_HI] = hi
    prm[_k.PRM_GREY_TOL] = cfg.grey_ratio_tolerance
    prm[_k.PRM_GREY_CENTROID_ABS] = cfg.grey_centroid_tolerance_abs
    # A WhyCode disc's white teeth move its centroid off the centre by up to ~0.05·a.
    code_slack = _WHYCODE_CENTROID_SLACK if cfg.identity_bits else 0.0
    prm[_k.PRM_GREY_CENTROID_RATIO] = cfg.grey_centroid_tolerance_ratio + code_slack
    prm[_k.PRM_MIN_SIZE] = cfg.min_size_px
    prm[_k.PRM_MAX_SIZE] = cfg.max_size_px
    prm[_k.PRM_MIN_INNER] = cfg.min_inner_px
    prm[_k.PRM_ROUND_TOL] = cfg.roundness_tolerance
    prm[_k.PRM_RATIO_TOL] = cfg.ratio_tolerance
    prm[_k.PRM_CDIST_ABS] = cfg.center_distance_tolerance_abs
    prm[_k.PRM_CDIST_RATIO] = cfg.center_distance_tolerance_ratio
    prm[_k.PRM_CIRC_TOL] = cfg.circularity_tolerance
    prm[_k.PRM_CENTROID_RATIO] = cfg.centroid_tolerance_ratio
    prm[_k.PRM_CENTROID_ABS] = cfg.centroid_tolerance_abs
    prm[_k.PRM_SUBPIXEL] = 1.0 if cfg.subpixel else 0.0
    prm[_k.PRM_RATIO_NOISE] = _RATIO_NOISE if cfg.subpixel else 0.0
    prm[_k.PRM_WINDOW] = cfg.track_window
    prm[_k.PRM_RETRIES] = cfg.threshold_retries
    prm[_k.PRM_MAX_MARKERS] = cfg.max_markers
    prm[_k.PRM_SEARCH_STRIDE] = cfg.search_stride
    return prm
