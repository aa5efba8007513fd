"""WhyCon marker detection: black rings with a white centre, found and tracked in grey frames.

The detector follows Krajník et al. (whycon.md §3), with its core in numba
(``_whycon_kernels.py``):

- **Lazy classification.** A pixel is compared with a marker's grey threshold only
  when a scan or a flood fill reaches it; a stamped label buffer makes the per-frame
  reset O(1).
- **Segmentation.** A queue-based (run-length) flood fill takes a dark ring, then the
  light disc at the centre of the ring's bounding box.
- **Tests, in order** (§3.4): 0 size, 1 roundness of the bounding box, 2 a light
  centre whose region stays inside the ring's box, 3 area ratio against the expected
  diameter ratio, 4 concentric bounding boxes, 5 circularity against the area of the
  moment ellipse. Added here: 6 concentric centroids, and with grey-level refinement
  7a the diameter ratio and 7b the concentricity measured from grey levels, which
  reject rings of the wrong ratio and partly hidden markers that the binary tests let
  through. A candidate found by a search at some threshold is filled and tested again
  at its own threshold (the mean of its ring and disc greys) before it is accepted.
- **Ellipse.** From second moments (§3.5), refined to a few hundredths of a pixel with
  the grey levels of the anti-aliased outer edge.
- **Thresholds.** Each marker keeps its own, the mean of its ring and disc greys
  (§3.6). A marker not found where predicted is searched for in a window around the
  prediction, at its threshold and then at thresholds from the binary subdivision of
  the window's grey range, within the same frame.

Per frame, the known markers are tracked first, each from its predicted centre
(WhyCon's walk to the right from the last centre). Then at most one full-image search
finds new ones: when a marker was lost, when nothing is tracked, or every
``search_interval`` frames. The number of markers may change from frame to frame;
lost markers are dropped. Pixels of accepted markers are claimed, so no marker is
reported twice.

Image coordinates: u to the right, v down, pixel centres at integers (the centre of a
W × H image is ((W − 1)/2, (H − 1)/2)).

References
----------
.. [1] Krajník, Nitsche, Faigl et al., "A practical multirobot localization system",
   J. Intell. Robot. Syst. 76:539–562, 2014.
.. [2] ``shared/reference/whycon.md`` §3 (detection), §6 (WhyCode), §7 (defaults).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from navlab.vision import _whycon_kernels as _k
from navlab.vision.errors import VisionInputError
from navlab.vision.whycode import WHYCODE_AREA_RATIO, NecklaceCode, decode_rows, necklace_code

__all__ = [
    "MarkerDetection",
    "WhyconConfig",
    "WhyconDetector",
    "detect_markers",
    "subdivision_threshold",
]

FloatArray = NDArray[np.float64]

_SEQUENCE_LENGTH = 16  # whycon-ros restarts the subdivision after 16 thresholds
_RATIO_NOISE = 2.0  # with test 7a, test 3 is widened by this / √N_inner
_WHYCODE_CENTROID_SLACK = 0.06  # test 7b widening for WhyCode's off-centre white teeth
_DETECTION_COLUMNS = [  # kernel result columns in MarkerDetection's field order
    _k.R_CX,
    _k.R_CY,
    _k.R_A,
    _k.R_B,
    _k.R_ANGLE,
    _k.R_IA,
    _k.R_IB,
    _k.R_ICX,
    _k.R_ICY,
    _k.R_NO,
    _k.R_NI,
    _k.R_THR,
    _k.R_ROUND,
    _k.R_CIRC,
    _k.R_TRACKED,
]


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
        self._check_int("acquisition_passes", 1, _SEQUENCE_LENGTH + 1)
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


@dataclass(frozen=True, slots=True)
class MarkerDetection:
    """One detected marker, in image pixels (u right, v down, pixel centres at integers).

    Attributes
    ----------
    center_px : tuple of float
        Centre (u, v) of the outer ellipse, px. Under perspective the projected centre
        of the circle differs from it slightly (whycon.md §4.3).
    axes_px : tuple of float
        Semi-major and semi-minor axis of the outer ellipse, px.
    angle_rad : float
        Direction of the major axis from +u toward +v, rad, in (−π/2, π/2].
    inner_axes_px : tuple of float
        Semi-axes of the white inner disc's moment ellipse, px.
    inner_center_px : tuple of float
        Centroid of the white inner disc, px (from grey levels with ``subpixel``).
    outer_pixels, inner_pixels : int
        Pixel counts of the thresholded ring and inner disc.
    threshold : int
        Grey threshold the marker was segmented with, DN.
    roundness : float
        Test 1 value ρ (1 for an upright ellipse).
    circularity : float
        Test 5 value c = π·a·b/N of the binary moment ellipse (1 for an ellipse).
    id : int or None
        WhyCode identity, 0-based index of the necklace (``necklace_code(bits).words``);
        None for plain markers, undecodable rings, or without identity decoding.
    yaw_rad : float or None
        WhyCode yaw, rad in (−π, π], from +u toward +v: the rotation part of the
        (affine) map from the marker's plane to the image, i.e. for a marker facing the
        camera the image direction of the marker's x axis (the texture's +column
        direction of :func:`~navlab.vision.whycode.whycode_texture`). Seen by a camera
        looking down with image v along world −y, image yaw = −(world yaw). None
        without an id.
    tracked : bool
        Found by tracking a marker of the previous frame (False: by a full search).
    """

    center_px: tuple[float, float]
    axes_px: tuple[float, float]
    angle_rad: float
    inner_axes_px: tuple[float, float]
    inner_center_px: tuple[float, float]
    outer_pixels: int
    inner_pixels: int
    threshold: int
    roundness: float
    circularity: float
    id: int | None = None
    yaw_rad: float | None = None
    tracked: bool = False

    def outer_ellipse_points(self, n: int = 16) -> FloatArray:
        """Points evenly spaced in the ellipse parameter on the outer ellipse.

        Parameters
        ----------
        n : int
            Number of points, ≥ 1.

        Returns
        -------
        ndarray of shape (n, 2)
            (u, v), px: c + a·cos t·e₀ + b·sin t·e₁ for t = 2πk/n, with e₀ the major-axis
            direction and e₁ = e₀ turned by +90°.

        Raises
        ------
        VisionInputError
            If ``n`` < 1.
        """
        if n < 1:
            raise VisionInputError(f"n must be >= 1, got {n}")
        t = np.arange(n) * (2.0 * np.pi / n)
        a, b = self.axes_px
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        x = a * np.cos(t)
        y = b * np.sin(t)
        return np.stack((self.center_px[0] + c * x - s * y, self.center_px[1] + s * x + c * y), 1)

    @property
    def conic_px(self) -> FloatArray:
        """Ndarray of shape (3, 3): the outer ellipse as a conic in pixel coordinates.

        ``[u, v, 1] · Q · [u, v, 1]ᵀ`` is 0 on the ellipse, negative inside and positive
        outside: Q = [[M, −M·c], [−cᵀ·M, cᵀ·M·c − 1]] with M = R·diag(1/a², 1/b²)·Rᵀ.
        """
        a, b = self.axes_px
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        rot = np.array([[c, -s], [s, c]])
        m = rot @ np.diag([1.0 / (a * a), 1.0 / max(b * b, 1e-12)]) @ rot.T
        centre = np.array(self.center_px)
        q = np.empty((3, 3))
        q[:2, :2] = m
        q[:2, 2] = q[2, :2] = -m @ centre
        q[2, 2] = float(centre @ m @ centre) - 1.0
        return q


def _params(cfg: WhyconConfig) -> FloatArray:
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


def _as_gray(image: Any) -> NDArray[np.uint8]:
    """Check a frame and return it as a C-contiguous grey (H, W) uint8 array.

    Parameters
    ----------
    image : ndarray of shape (H, W), (H, W, 3) or (H, W, 4), uint8
        Grey, BGR or BGRA frame (OpenCV channel order).

    Returns
    -------
    ndarray of shape (H, W), uint8
        The grey frame (the input itself when it is already grey, contiguous and
        writeable; the kernels never write to it).

    Raises
    ------
    VisionInputError
        If ``image`` is not a uint8 array of one of those shapes.
    """
    if not isinstance(image, np.ndarray):
        raise VisionInputError(f"image must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise VisionInputError(f"image must have dtype uint8, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] in (3, 4) and image.shape[0] and image.shape[1]:
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        return np.ascontiguousarray(cv2.cvtColor(np.ascontiguousarray(image), code))
    if image.ndim == 3 and image.shape[2] in (3, 4):
        return np.zeros(image.shape[:2], dtype=np.uint8)
    if image.ndim != 2:
        raise VisionInputError(
            f"image must have shape (H, W), (H, W, 3) or (H, W, 4), got {image.shape}"
        )
    if not image.flags.writeable:  # read-only arrays are another numba type: copy
        return image.copy(order="C")
    return np.ascontiguousarray(image)


class WhyconDetector:
    """Finds and tracks WhyCon (and WhyCode) markers in a stream of frames.

    Parameters
    ----------
    config : WhyconConfig, optional
        Options (default :class:`WhyconConfig`).
    image_shape : tuple of int, optional
        (H, W) of the frames, px, to allocate the buffers up front; otherwise they are
        allocated (and tracking restarts) whenever the frame size changes.

    Raises
    ------
    VisionInputError
        If ``config`` is not a WhyconConfig or ``image_shape`` is not two positive ints.

    Notes
    -----
    Memory: 16 bytes per pixel (an int32 label and a fill queue of int32 runs). A tracked
    marker costs O(its own pixels); a full search costs O(W·H). The detector holds
    state between frames and is not thread-safe: one instance per camera.
    """

    def __init__(
        self, config: WhyconConfig | None = None, *, image_shape: tuple[int, int] | None = None
    ) -> None:
        cfg = WhyconConfig() if config is None else config
        if not isinstance(cfg, WhyconConfig):
            raise VisionInputError(f"config must be a WhyconConfig, got {type(cfg).__name__}")
        self._config = cfg
        self._prm = _params(cfg)
        self._code: NecklaceCode | None = (
            necklace_code(cfg.identity_bits, min_hamming=cfg.identity_min_hamming)
            if cfg.identity_bits
            else None
        )
        self._ctr = np.zeros(_k.N_CTR, dtype=np.int64)
        self._ctr[_k.C_NEXT] = 1
        self._shape = (0, 0)
        self._lab = np.zeros(0, dtype=np.int32)
        self._runs = np.zeros((0, 3), dtype=np.int32)
        self._tracks = np.zeros((cfg.max_markers, _k.N_TRACK))
        self._spare = np.zeros((cfg.max_markers, _k.N_TRACK))
        self._n_tracks = 0
        self._out = np.zeros((cfg.max_markers, _k.N_RES))
        self._since_search = 0
        self._search_fail = 0
        self._last_good = cfg.initial_threshold
        self._level: int | None = None
        if image_shape is not None:
            shape = tuple(image_shape)
            if len(shape) != 2 or not all(
                isinstance(s, int | np.integer) and not isinstance(s, bool) and s > 0 for s in shape
            ):
                raise VisionInputError(
                    f"image_shape must be (H, W) with positive ints, got {image_shape!r}"
                )
            self._allocate((int(shape[0]), int(shape[1])))

    @property
    def config(self) -> WhyconConfig:
        """The detector's options."""
        return self._config

    @property
    def tracked(self) -> int:
        """Number of markers carried over from the last frame (tracked in the next one)."""
        return self._n_tracks

    def reset(self) -> None:
        """Forget the tracked markers and the search threshold (the next frame searches)."""
        self._n_tracks = 0
        self._since_search = 0
        self._search_fail = 0
        self._last_good = self._config.initial_threshold
        self._level = None

    def detect(
        self, image: NDArray[np.uint8], *, full_search: bool | None = None
    ) -> tuple[MarkerDetection, ...]:
        """Detect the markers in one frame.

        Parameters
        ----------
        image : ndarray of shape (H, W), (H, W, 3) or (H, W, 4), uint8
            Grey, BGR or BGRA frame.
        full_search : bool, optional
            Force (True) or skip (False) this frame's periodic full search for new
            markers; by default it runs when nothing is tracked or every
            ``search_interval`` frames. A marker lost in this frame always triggers one.

        Returns
        -------
        tuple of MarkerDetection
            Tracked markers first (in the previous frame's order), then new ones in scan
            order; empty if none (or for an empty image).

        Raises
        ------
        VisionInputError
            If ``image`` has the wrong dtype or shape.
        """
        gray = _as_gray(image)
        h, w = gray.shape
        if h == 0 or w == 0:
            self.reset()
            return ()
        if (h, w) != self._shape:
            self._allocate((h, w))
        cfg = self._config
        if not cfg.track:
            return self._assemble(gray, self._acquire(gray))
        if full_search is None:
            search = self._n_tracks == 0 or self._since_search + 1 >= cfg.search_interval
        else:
            search = bool(full_search)
        thr = self._search_threshold()
        n = _k.detect_frame(
            gray.reshape(-1),
            self._lab,
            w,
            h,
            self._runs,
            self._ctr,
            self._prm,
            self._tracks,
            self._n_tracks,
            search,
            thr,
            self._out,
        )
        rows = self._out[:n]
        if search or self._ctr[_k.C_LOST] > 0:
            self._since_search = 0
            if np.any(rows[:, _k.R_TRACKED] == 0.0):
                self._last_good = thr
                self._search_fail = 0
            else:
                self._search_fail += 1
        else:
            self._since_search += 1
        self._update_tracks(rows)
        return self._assemble(gray, rows)

    # -- internals ---------------------------------------------------------------------

    def _allocate(self, shape: tuple[int, int]) -> None:
        n = shape[0] * shape[1]
        self._shape = shape
        self._lab = np.zeros(n, dtype=np.int32)
        self._runs = np.zeros((_k.queue_capacity(*shape), 3), dtype=np.int32)
        self._ctr[_k.C_NEXT] = 1
        self.reset()

    def _search_threshold(self) -> int:
        if self._search_fail % 2 == 0:
            return self._last_good if self._level is None else self._level
        k = ((self._search_fail + 1) // 2 - 1) % _SEQUENCE_LENGTH + 1
        thr = subdivision_threshold(k)
        if thr == self._last_good:
            thr = subdivision_threshold(k % _SEQUENCE_LENGTH + 1)
        return thr

    def _acquisition_thresholds(self) -> NDArray[np.int64]:
        cfg = self._config
        out = [cfg.initial_threshold]
        k = 1
        while len(out) < cfg.acquisition_passes:
            t = subdivision_threshold(k)
            if t not in out:
                out.append(t)
            k += 1
        return np.array(out, dtype=np.int64)

    def _acquire(self, gray: NDArray[np.uint8]) -> FloatArray:
        """Stateless detection: full searches at the acquisition thresholds."""
        h, w = gray.shape
        n = _k.search_frame(
            gray.reshape(-1),
            self._lab,
            w,
            h,
            self._runs,
            self._ctr,
            self._prm,
            self._acquisition_thresholds(),
            self._out,
        )
        return self._out[:n]

    def _update_tracks(self, rows: FloatArray) -> None:
        n = len(rows)
        level = _k.update_tracks(rows, n, self._tracks, self._spare, self._config.search_level)
        self._tracks, self._spare = self._spare, self._tracks
        self._n_tracks = n
        self._level = int(level) if level >= 0.0 else None

    def _assemble(self, gray: NDArray[np.uint8], rows: FloatArray) -> tuple[MarkerDetection, ...]:
        if len(rows) == 0:
            return ()
        ids: list[tuple[int | None, float | None]] = [(None, None)] * len(rows)
        if self._code is not None:
            ells = rows[:, [_k.R_CX, _k.R_CY, _k.R_A, _k.R_B, _k.R_ANGLE]]
            dec = decode_rows(
                gray, ells, rows[:, _k.R_THR], self._code, self._config.identity_samples
            )
            ids = [
                (int(d[_k.D_ID]), float(d[_k.D_YAW])) if d[_k.D_ID] >= 0 else (None, None)
                for d in dec
            ]
        return tuple(
            MarkerDetection(
                (r[0], r[1]),
                (r[2], r[3]),
                r[4],
                (r[5], r[6]),
                (r[7], r[8]),
                int(r[9]),
                int(r[10]),
                int(r[11]),
                r[12],
                r[13],
                ident,
                yaw,
                r[14] > 0.0,
            )
            for r, (ident, yaw) in zip(rows[:, _DETECTION_COLUMNS].tolist(), ids, strict=True)
        )


def detect_markers(
    image: NDArray[np.uint8], config: WhyconConfig | None = None
) -> tuple[MarkerDetection, ...]:
    """Detect markers in a single frame, without tracking.

    One full search per threshold of ``config.acquisition_passes`` (the initial
    threshold, then WhyCon's binary subdivision 128, 64, 192, 32, …); pixels of markers
    found at one threshold are not searched again at the next.

    Parameters
    ----------
    image : ndarray of shape (H, W), (H, W, 3) or (H, W, 4), uint8
        Grey, BGR or BGRA frame.
    config : WhyconConfig, optional
        Options (``track`` is ignored).

    Returns
    -------
    tuple of MarkerDetection
        The markers in scan order; empty if none.

    Raises
    ------
    VisionInputError
        If ``image`` has the wrong dtype or shape, or ``config`` the wrong type.
    """
    gray = _as_gray(image)
    if gray.shape[0] == 0 or gray.shape[1] == 0:
        return ()
    detector = WhyconDetector(config, image_shape=gray.shape)
    return detector._assemble(gray, detector._acquire(gray))
