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

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from navlab.vision import _whycon_kernels as _k
from navlab.vision.detection import MarkerDetection, detections_from_rows
from navlab.vision.errors import VisionInputError
from navlab.vision.whycode import NecklaceCode, necklace_code
from navlab.vision.whycon_config import (
    SEQUENCE_LENGTH,
    WhyconConfig,
    kernel_params,
    subdivision_threshold,
)

__all__ = [
    "MarkerDetection",
    "WhyconConfig",
    "WhyconDetector",
    "detect_markers",
    "subdivision_threshold",
]

FloatArray = NDArray[np.float64]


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
        self._prm = kernel_params(cfg)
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
        k = ((self._search_fail + 1) // 2 - 1) % SEQUENCE_LENGTH + 1
        thr = subdivision_threshold(k)
        if thr == self._last_good:
            thr = subdivision_threshold(k % SEQUENCE_LENGTH + 1)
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
        return detections_from_rows(gray, rows, self._code, self._config.identity_samples)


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
