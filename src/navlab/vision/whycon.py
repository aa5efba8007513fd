"""WhyCon marker detection: black rings with a white centre, found and tracked in grey frames.

The detector follows Krajník et al. (whycon.md §3), with its core in numba
(``_whycon_kernels``):

- **Lazy classification.** A pixel is compared with a threshold only when a scan or a
  flood fill reaches it; a stamped label buffer makes the per-frame reset O(1).
- **Segmentation.** A queue-based (run-length) flood fill takes a dark ring, then the
  light disc at the centre of the ring's bounding box.
- **Binary tests, in order** (§3.4): 0 size, 1 roundness of the bounding box, 2 a
  light centre whose region stays inside the ring's box, 3 area ratio against the
  expected diameter ratio, 4 concentric bounding boxes, 5 circularity against the area
  of the moment ellipse. A candidate found by a search is filled and tested again at
  its own threshold (the mean of its ring and disc greys) before it is measured.
- **Measurement and grey-level tests.** The marker's radial grey-level profile is
  fitted with the image of a printed ring blurred by a Gaussian (the exact blurred
  disc, not a straight-edge approximation), which gives the outer radius without the
  bias that blur and thresholds put on segment moments; its grey-level moments give
  the centre to a few hundredths of a pixel and the orientation. Test 6 checks the
  fit (contrast, inner/outer ratio, misfit), test 7 the ring signature in most
  directions (light centre, dark ring, light margin).
- **Thresholds.** The full search classifies against local thresholds, one per tile
  of the frame (the midpoint of the grey range around it), so a dim sheet, a bright
  one and a vignetted corner are found in the same pass and a uniform floor is never
  one huge dark segment. A tracked marker keeps its own threshold, the midpoint of its
  fitted ink and paper levels (§3.6); a marker not found where predicted is searched
  for in a window around the prediction, at its threshold and then at thresholds from
  the binary subdivision of the window's grey range, within the same frame.

Per frame, the known markers are tracked first, each from its predicted centre
(WhyCon's walk to the right from the last centre). A marker not found is still looked
for where its last motion puts it for ``coast_frames`` frames, so a marker hidden for
a moment is reported again in the frame it reappears. Then new markers are searched
for: the whole frame when nothing is tracked or when a marker was lost in this frame
(it may have jumped); otherwise one horizontal band of it every ``search_interval``
frames, the bands in turn, so the whole frame is searched every ``search_interval ×
search_bands`` frames and no steady frame pays for a whole-frame search. Each sweep of
the bands takes the next threshold fraction. Pixels of accepted markers are claimed, so no marker is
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

from functools import cache
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from navlab.vision import _whycon_kernels as _k
from navlab.vision._whycon_kernels.profile import N_BINS, N_MOM, N_SECTORS, N_ZONES
from navlab.vision._whycon_kernels.template import TEMPLATE_ROW
from navlab.vision.detection import MarkerDetection, detections_from_rows
from navlab.vision.errors import VisionInputError
from navlab.vision.whycode import NecklaceCode, necklace_code
from navlab.vision.whycon_config import (
    WhyconConfig,
    grey_to_linear,
    kernel_params,
)

__all__ = ["MarkerDetection", "WhyconConfig", "WhyconDetector", "detect_markers"]

FloatArray = NDArray[np.float64]


@cache
def _blur_table() -> FloatArray:
    """The blurred-disc table of the profile fit, built once per process (read-only)."""
    table = _k.blur_table()
    table.flags.writeable = False
    return table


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
    if (
        type(image) is np.ndarray
        and image.ndim == 2
        and image.dtype == np.uint8
        and image.flags.c_contiguous
        and image.flags.writeable
    ):
        return image  # the common case, checked cheaply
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
    marker costs O(its own pixels); a full search costs O(W·H) at most, and about the
    frame's textured area. The detector holds state between frames and is not
    thread-safe: one instance per camera.
    """

    def __init__(
        self, config: WhyconConfig | None = None, *, image_shape: tuple[int, int] | None = None
    ) -> None:
        cfg = WhyconConfig() if config is None else config
        if not isinstance(cfg, WhyconConfig):
            raise VisionInputError(f"config must be a WhyconConfig, got {type(cfg).__name__}")
        self._config = cfg
        self._prm = kernel_params(cfg)
        self._code: NecklaceCode | None = (
            necklace_code(cfg.identity_bits, min_hamming=cfg.identity_min_hamming)
            if cfg.identity_bits
            else None
        )
        self._ctx = (
            grey_to_linear(cfg.gamma),
            _blur_table(),
            np.zeros((N_BINS, 4)),
            np.zeros((N_SECTORS, N_ZONES, 3)),
            np.zeros(N_MOM),
        )
        self._acquisition = np.array(cfg.acquisition_fractions)
        self._periodic = tuple(np.array([f]) for f in cfg.acquisition_fractions)
        self._searches = 0
        self._ctr = np.zeros(_k.N_CTR, dtype=np.int64)
        self._ctr[_k.C_NEXT] = 1
        self._shape = (0, 0)
        self._lab = np.zeros(0, dtype=np.int32)
        self._runs = np.zeros((0, 3), dtype=np.int32)
        self._tiles = (np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0, np.int32))
        rows = cfg.max_markers + cfg.max_markers  # found markers, then coasting ones
        self._tracks = np.zeros((rows, _k.N_TRACK))
        self._spare = np.zeros((rows, _k.N_TRACK))
        self._slots = (
            np.zeros((rows, TEMPLATE_ROW)),
            np.zeros((rows, _k.N_RES)),
            np.zeros(rows, dtype=np.bool_),
        )
        self._n_tracks = 0
        self._n_seen = 0
        self._out = np.zeros((cfg.max_markers, _k.N_RES))
        self._since_search = 0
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
        """Number of markers found in the last frame (tracked in the next one)."""
        return self._n_seen

    @property
    def coasting(self) -> int:
        """Number of markers not found lately that are still looked for where they were."""
        return self._n_tracks - self._n_seen

    def reset(self) -> None:
        """Forget the tracked markers (the next frame searches from nothing)."""
        self._n_tracks = 0
        self._n_seen = 0
        self._since_search = 0
        self._searches = 0
        self._slots[2][:] = False
        self._prm[_k.PRM_BLUR_PRIOR] = 0.0  # the camera's blur, learnt from the markers

    def detect(
        self, image: NDArray[np.uint8], *, full_search: bool | None = None
    ) -> tuple[MarkerDetection, ...]:
        """Detect the markers in one frame.

        Parameters
        ----------
        image : ndarray of shape (H, W), (H, W, 3) or (H, W, 4), uint8
            Grey, BGR or BGRA frame.
        full_search : bool, optional
            Force a search of the whole frame for new markers (True) or skip this
            frame's periodic search (False); by default the whole frame is searched
            when nothing is tracked, and one band of it every ``search_interval``
            frames. A marker lost in this frame always triggers a whole-frame search.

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
        th = (h + cfg.tile_px - 1) // cfg.tile_px
        band0, band1, reach = 0, th, 0
        if self._n_tracks == 0:
            search = full_search is not False
            fractions = self._acquisition
        else:
            fractions = self._periodic[(self._searches // cfg.search_bands) % len(self._periodic)]
            if full_search is None:
                search = self._since_search + 1 >= cfg.search_interval
                band = self._searches % cfg.search_bands
                band0, band1 = band * th // cfg.search_bands, (band + 1) * th // cfg.search_bands
                reach = max((band1 - band0 + 1) // 2, 2)  # tile rows a new ring may reach out
            else:
                search = bool(full_search)
        n, n_next = _k.detect_frame(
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
            band0,
            band1,
            reach,
            fractions,
            self._out,
            self._spare,
            self._tiles,
            self._ctx,
            self._slots,
        )
        self._tracks, self._spare = self._spare, self._tracks
        self._n_tracks = n_next
        self._n_seen = n
        if self._ctr[_k.C_SEARCHED]:
            self._since_search = 0
            self._searches += 1
        else:
            self._since_search += 1
        return self._assemble(gray, self._out[:n])

    # -- internals ---------------------------------------------------------------------

    def _allocate(self, shape: tuple[int, int]) -> None:
        n = shape[0] * shape[1]
        self._shape = shape
        self._lab = np.zeros(n, dtype=np.int32)
        self._runs = np.zeros((_k.queue_capacity(*shape), 3), dtype=np.int32)
        size = self._config.tile_px
        tiles = ((shape[0] + size - 1) // size) * ((shape[1] + size - 1) // size)
        self._tiles = tuple(np.zeros(tiles, dtype=np.int32) for _ in range(3))  # type: ignore[assignment]
        self._ctr[_k.C_NEXT] = 1
        self.reset()

    def _acquire(self, gray: NDArray[np.uint8]) -> FloatArray:
        """Stateless detection: full searches at the acquisition fractions."""
        h, w = gray.shape
        self._prm[_k.PRM_BLUR_PRIOR] = 0.0
        n = _k.search_frame(
            gray.reshape(-1),
            self._lab,
            w,
            h,
            self._runs,
            self._ctr,
            self._prm,
            self._acquisition,
            self._out,
            self._tiles,
            self._ctx,
        )
        return self._out[:n]

    def _assemble(self, gray: NDArray[np.uint8], rows: FloatArray) -> tuple[MarkerDetection, ...]:
        return detections_from_rows(gray, rows, self._code, self._config.identity_samples)


def detect_markers(
    image: NDArray[np.uint8], config: WhyconConfig | None = None
) -> tuple[MarkerDetection, ...]:
    """Detect markers in a single frame, without tracking.

    One full search per fraction of ``config.acquisition_passes`` (local thresholds at
    0.5, 0.3, 0.7, … of each tile's grey range); pixels of markers found in one pass
    are not searched again in the next. A tracking detector's first frame is the same
    search, so both find the same markers.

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
