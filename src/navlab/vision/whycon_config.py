"""Options of the WhyCon detector, and the kernel parameter vector built from them.

The binary tolerances are whycon.md §7 / §12.6 (the whycon-ros values plus lrse's
roundness test); the grey-level tests and the local thresholds are navlab's, with
defaults chosen on real photographs and look-alikes (``tests/vision``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from navlab.vision import _whycon_kernels as _k
from navlab.vision.errors import VisionInputError
from navlab.vision.whycode import CODE_OUTER, WHYCODE_AREA_RATIO

__all__ = ["SEARCH_FRACTIONS", "WhyconConfig", "grey_to_linear", "kernel_params"]

# Fractions of the local grey range used as thresholds, in the order passes use them.
SEARCH_FRACTIONS = (0.5, 0.25, 0.12, 0.75, 0.35)


@dataclass(frozen=True, slots=True, kw_only=True)
class WhyconConfig:
    """Options of the WhyCon detector (keyword-only, validated).

    Sizes are pixel counts of the thresholded segments; grey levels are DN (0..255).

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
    min_semi_axis_px : float
        Test 6: the measured outer semi-minor axis is at least this, px (3.0): a marker
        at least 6 px across, whose centre (2.5 px across) the camera still resolves.
    roundness_tolerance : float
        Test 1, |ρ − 1| ≤ τ with ρ = v_x·v_y·π(1 − r²)/(4·N_ring) from the ring's
        bounding box v_x × v_y (0.3).
    ratio_tolerance : float
        Test 3, |q − 1| ≤ τ + 2/√N_inner with q = (N_ring/N_inner)·r²/(1 − r²) (0.4);
        the second term is the digitisation noise of a small disc. Test 6 checks the
        ratio precisely.
    center_distance_tolerance_abs, center_distance_tolerance_ratio : float
        Test 4: the bounding-box centres of ring and disc differ by at most
        abs + ratio·(box size) per axis, px and fraction (5.0, 0.1).
    circularity_tolerance : float
        Test 5, |c − 1| ≤ τ with c = π·a·b/(N_ring + N_inner) for the moment ellipse
        of semi-axes a, b (0.02 = whycon-ros's 2 %).
    profile_ratio_below, profile_ratio_above : float
        Test 6 (with ``subpixel``): the fitted inner/outer radius ratio lies between
        (1 − below)·r and (1 + above)·r (0.18, 0.10). Asymmetric, from data: prints of a
        thicker ring than configured are common (lrse's sheets measure 0.36 against
        WhyCon's 0.41), while the look-alikes of a screen or a page, a bold letter o, a
        radio button, a donut icon, have thinner rings (0.45 and up).
    min_contrast_dn : float
        Test 6: paper minus ink, in linear DN, at least this (12); also the least grey
        range of a search tile that gets its own threshold.
    max_profile_residual : float
        Test 6: the rms misfit of the grey-level profile, as a fraction of the
        contrast, at most this (0.08; markers measure 0.01–0.06 in real photographs and
        under JPEG 60, a bold letter o 0.1).
    centre_offset_tolerance_abs, centre_offset_tolerance_ratio : float
        Test 6: the grey-level centroid of the white centre lies within abs + ratio·a
        of the marker's centre, px and fraction of the outer semi-major axis (0.1,
        0.04). A hidden part of the ring moves the centre by about the error that
        would be reported, so partly occluded markers are rejected rather than
        mis-measured; perspective moves it by < 0.02·a. With identity decoding the
        ratio is widened by 0.06: a WhyCode centre's white teeth move its centroid by
        up to ~0.05·a.
    min_sectors : int
        Test 7: of the 8 sectors around the centre, at least this many step down from
        the centre to the ring by half what the fitted profile predicts (7).
    min_margin_sectors : int
        Test 7: … and at least this many step up again beyond the ring (7).
    sector_contrast : float
        Test 7: that fraction (0.5).
    max_markers : int
        Most markers reported per frame (100).
    subpixel : bool
        Measure markers by their grey-level profile and apply tests 6 and 7 (True);
        False reports WhyCon's binary moments.
    gamma : float
        The camera's tone curve as a power law: linear level = 255·(grey/255)^gamma
        (1.0, a linear camera; about 2.2 for sRGB video). The profile is fitted in
        linear levels, so a known tone curve leaves the size unbiased.
    identity_bits : int
        0 for plain WhyCon; n > 0 decodes n-bit WhyCode identities (2..16). The size
        then comes from the outer edge alone (the code ring is not a white disc).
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
    coast_frames : int
        Frames a marker that was not found is still looked for around where its last
        motion puts it, every frame (45); 0 forgets it at once.
    search_interval : int
        Frames between the steps of the search for new markers (3); 1 searches every
        frame. A marker lost in a frame makes that frame search all of it.
    search_bands : int
        Each step searches one of this many horizontal bands of the frame, in turn
        (8), so that no frame pays for a whole-frame search; the whole frame is
        searched every ``search_interval × search_bands`` frames. A new marker is
        found from the band its centre lies in if its outer radius is at most half a
        band or two tiles, whichever is more (32 px at 640×480); larger ones when
        nothing is tracked. 1 searches the whole frame at every step.
    acquisition_passes : int
        Full searches of a stateless detection (and of a tracking detector with
        nothing tracked), at local thresholds of 0.5, 0.25, 0.12, 0.75, 0.35 of the
        tiles' grey range (3): the midpoint suits most markers, a lower one small
        blurred markers whose centre never gets very light. Periodic searches take
        these fractions in turn, one per search.
    tile_px : int
        Side of the tiles of the full search's local thresholds, px, a power of two
        (16).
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
    min_semi_axis_px: float = 3.0
    roundness_tolerance: float = 0.3
    ratio_tolerance: float = 0.4
    center_distance_tolerance_abs: float = 5.0
    center_distance_tolerance_ratio: float = 0.1
    circularity_tolerance: float = 0.02
    profile_ratio_below: float = 0.18
    profile_ratio_above: float = 0.10
    min_contrast_dn: float = 12.0
    max_profile_residual: float = 0.08
    centre_offset_tolerance_abs: float = 0.1
    centre_offset_tolerance_ratio: float = 0.04
    min_sectors: int = 7
    min_margin_sectors: int = 7
    sector_contrast: float = 0.5
    max_markers: int = 100
    subpixel: bool = True
    gamma: float = 1.0
    identity_bits: int = 0
    identity_min_hamming: int = 1
    identity_samples: int = 360
    track: bool = True
    track_window: float = 2.0
    threshold_retries: int = 3
    coast_frames: int = 45
    search_interval: int = 3
    search_bands: int = 8
    acquisition_passes: int = 3
    tile_px: int = 16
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
        self._check_int("min_sectors", 0, 8)
        self._check_int("min_margin_sectors", 0, 8)
        self._check_int("max_markers", 1, 10_000)
        self._check_int("identity_min_hamming", 1)
        self._check_int("identity_samples", 8, 100_000)
        self._check_int("threshold_retries", 0, 16)
        self._check_int("coast_frames", 0, 10_000)
        self._check_int("search_interval", 1)
        self._check_int("search_bands", 1, 64)
        self._check_int("acquisition_passes", 1, len(SEARCH_FRACTIONS))
        self._check_int("search_stride", 1, 4)
        self._check_int("tile_px", 4, 256)
        if self.tile_px & (self.tile_px - 1):
            raise VisionInputError(f"tile_px must be a power of two, got {self.tile_px}")
        if self.identity_bits != 0:
            self._check_int("identity_bits", 2, 16)
            if self.identity_samples < 4 * self.identity_bits:
                raise VisionInputError(
                    f"identity_samples must be >= 4 × identity_bits, got {self.identity_samples}"
                )
        if not self.track_window >= 0.5:
            raise VisionInputError(f"track_window must be >= 0.5, got {self.track_window}")
        if not 0.2 <= self.gamma <= 5.0:
            raise VisionInputError(f"gamma must be in [0.2, 5], got {self.gamma}")
        if not 0.0 < self.sector_contrast <= 1.0:
            raise VisionInputError(f"sector_contrast must be in (0, 1], got {self.sector_contrast}")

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

    @property
    def acquisition_fractions(self) -> tuple[float, ...]:
        """Local-threshold fractions of a search with nothing tracked (``acquisition_passes``)."""
        return SEARCH_FRACTIONS[: self.acquisition_passes]


def grey_to_linear(gamma: float) -> NDArray[np.float64]:
    """Linear level of each grey value, shape (256,): 255·(g/255)^gamma, DN."""
    return 255.0 * (np.arange(256) / 255.0) ** gamma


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
    prm[_k.PRM_MIN_SIZE] = cfg.min_size_px
    prm[_k.PRM_MAX_SIZE] = cfg.max_size_px
    prm[_k.PRM_MIN_INNER] = cfg.min_inner_px
    prm[_k.PRM_MIN_SEMI_AXIS] = cfg.min_semi_axis_px
    prm[_k.PRM_ROUND_TOL] = cfg.roundness_tolerance
    prm[_k.PRM_RATIO_TOL] = cfg.ratio_tolerance
    prm[_k.PRM_CDIST_ABS] = cfg.center_distance_tolerance_abs
    prm[_k.PRM_CDIST_RATIO] = cfg.center_distance_tolerance_ratio
    prm[_k.PRM_CIRC_TOL] = cfg.circularity_tolerance
    prm[_k.PRM_PROFILE_RATIO_BELOW] = cfg.profile_ratio_below
    prm[_k.PRM_PROFILE_RATIO_ABOVE] = cfg.profile_ratio_above
    if cfg.identity_bits:  # a WhyCode's solid black band starts at 0.6 of the radius
        prm[_k.PRM_PROFILE_RATIO_ABOVE] = max(cfg.profile_ratio_above, CODE_OUTER / hi - 0.95)
    prm[_k.PRM_MIN_CONTRAST] = cfg.min_contrast_dn
    prm[_k.PRM_MAX_RESIDUAL] = cfg.max_profile_residual
    prm[_k.PRM_OFFSET_ABS] = cfg.centre_offset_tolerance_abs
    # A WhyCode centre's white teeth move its centroid off the centre by up to ~0.05·a.
    prm[_k.PRM_OFFSET_RATIO] = cfg.centre_offset_tolerance_ratio + (
        0.06 if cfg.identity_bits else 0.0
    )
    prm[_k.PRM_MIN_SECTORS] = cfg.min_sectors
    prm[_k.PRM_MIN_MARGIN_SECTORS] = cfg.min_margin_sectors
    prm[_k.PRM_SECTOR_CONTRAST] = cfg.sector_contrast
    prm[_k.PRM_OUTER_ONLY] = 1.0 if cfg.identity_bits else 0.0
    prm[_k.PRM_SUBPIXEL] = 1.0 if cfg.subpixel else 0.0
    prm[_k.PRM_WINDOW] = cfg.track_window
    prm[_k.PRM_RETRIES] = cfg.threshold_retries
    prm[_k.PRM_MAX_MARKERS] = cfg.max_markers
    prm[_k.PRM_SEARCH_STRIDE] = cfg.search_stride
    prm[_k.PRM_TILE_SHIFT] = cfg.tile_px.bit_length() - 1
    prm[_k.PRM_COAST] = cfg.coast_frames
    prm[_k.PRM_DISC_FIRST] = 0.0
    return prm
