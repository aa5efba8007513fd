"""A slow, readable numpy reference of WhyCon's full search, to check the numba kernel against.

Kept in the tests (as rosbags keeps a reference CDR serialiser). It computes the local
threshold map with numpy, binarises the whole frame up front and labels components
with ``scipy.ndimage.label`` instead of classifying lazily and flood-filling, and it
recomputes every statistic from boolean masks; the decisions and formulas are those of
``navlab.vision._whycon_kernels`` for the binary search (whycon.md §3.4–3.5: tests 0 to
5, then the verification at the marker's own threshold, or at the one it was found at).
Written for clarity, not speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from navlab.vision import WhyconConfig

BoolArray = NDArray[np.bool_]
FOUR = ndimage.generate_binary_structure(2, 1)
EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True, slots=True)
class RefMarker:
    """What the reference finds for one marker (binary moments unless refined)."""

    center: tuple[float, float]
    axes: tuple[float, float]
    angle: float
    inner_center: tuple[float, float]
    n_ring: int
    n_inner: int
    threshold: int
    ring: BoolArray
    inner: BoolArray


@dataclass(frozen=True, slots=True)
class _Measure:
    center: tuple[float, float]
    axes: tuple[float, float]
    angle: float
    inner_center: tuple[float, float]
    next_threshold: float
    found_at: int


def _moments(mask: BoolArray) -> tuple[float, float, float, float, float]:
    ys, xs = np.nonzero(mask)
    mx, my = xs.mean(), ys.mean()
    return (
        mx,
        my,
        (xs * xs).mean() - mx * mx,
        (xs * ys).mean() - mx * my,
        (ys * ys).mean() - my * my,
    )


def _ellipse(cxx: float, cxy: float, cyy: float) -> tuple[float, float, float]:
    """Semi-axes a ≥ b and major-axis angle of the ellipse with these central moments."""
    half_tr = 0.5 * (cxx + cyy)
    d = math.sqrt(0.25 * (cxx - cyy) ** 2 + cxy * cxy)
    angle = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
    if angle <= -0.5 * math.pi:
        angle += math.pi
    return 2.0 * math.sqrt(max(half_tr + d, 0.0)), 2.0 * math.sqrt(max(half_tr - d, 0.0)), angle


def _component(mask: BoolArray, y: int, x: int) -> BoolArray:
    labels, _ = ndimage.label(mask, structure=FOUR)
    return np.asarray(labels == labels[y, x])


def local_threshold_map(
    img: NDArray[np.uint8], tile: int, min_contrast: float, fraction: float
) -> NDArray[np.int64]:
    """The kernels' per-pixel local thresholds (see ``_whycon_kernels/tiles.py``), shape (H, W)."""
    h, w = img.shape
    th, tw = -(-h // tile), -(-w // tile)
    lo = np.full((th, tw), 255, dtype=np.int64)
    hi = np.zeros((th, tw), dtype=np.int64)
    sub = img[::2, ::2].astype(np.int64)
    ys, xs = np.mgrid[0:h:2, 0:w:2]
    np.minimum.at(lo, (ys // tile, xs // tile), sub)
    np.maximum.at(hi, (ys // tile, xs // tile), sub)
    lo_d = ndimage.grey_erosion(lo, size=3, mode="nearest")
    hi_d = ndimage.grey_dilation(hi, size=3, mode="nearest")
    ok = hi_d - lo_d >= min_contrast
    tmap = np.where(ok, lo_d + np.floor(fraction * (hi_d - lo_d) + 0.5).astype(np.int64), -1)
    if not ok.any():
        tmap[:] = 0
    while (tmap < 0).any():
        prev = tmap.copy()
        for ty, tx in zip(*np.nonzero(prev < 0), strict=True):
            block = prev[max(ty - 1, 0) : ty + 2, max(tx - 1, 0) : tx + 2]
            known = block[block >= 0]
            if len(known):
                tmap[ty, tx] = (int(known.sum()) + len(known) // 2) // len(known)
    return np.repeat(np.repeat(tmap, tile, axis=0), tile, axis=1)[:h, :w]


def _test(
    img: NDArray[np.uint8],
    ring: BoolArray,
    thr: NDArray[np.int64] | int,
    claimed: BoolArray,
    cfg: WhyconConfig,
) -> tuple[BoolArray, _Measure] | None:
    """WhyCon's tests 0–5 on a dark component ``ring`` at thresholds ``thr`` (map or one)."""
    h, w = img.shape
    n_o = int(ring.sum())
    ys, xs = np.nonzero(ring)
    x0, x1, y0, y1 = int(xs.min()), int(xs.max()), int(ys.min()), int(ys.max())
    r = math.sqrt(cfg.ratio_range[0] * cfg.ratio_range[1])
    lo, hi = cfg.ratio_range
    # 0: size, not on the image border
    if n_o < cfg.min_size_px or n_o > cfg.max_size_px:
        return None
    if x0 == 0 or y0 == 0 or x1 == w - 1 or y1 == h - 1:
        return None
    # 1: roundness of the bounding box
    rho = (x1 - x0 + 1) * (y1 - y0 + 1) * math.pi * (1.0 - r * r) / 4.0 / n_o
    if abs(rho - 1.0) > cfg.roundness_tolerance:
        return None
    # 2: light centre whose component stays strictly inside the ring's box
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    cx, cy = (x0 + x1) // 2, (y0 + y1) // 2
    light = (img >= thr) & ~claimed
    found_at = int(thr[cy, cx]) if isinstance(thr, np.ndarray) else int(thr)
    if not light[cy, cx]:
        return None
    inner = _component(light, cy, cx)
    iys, ixs = np.nonzero(inner)
    if ixs.min() <= x0 or ixs.max() >= x1 or iys.min() <= y0 or iys.max() >= y1:
        return None
    n_i = int(inner.sum())
    if n_i < cfg.min_inner_px:
        return None
    # 3: area ratio, for any expected ratio in [lo, hi]
    k = n_o / n_i
    # Test 3 is widened by the digitisation noise of a small disc, 2/√N_inner.
    tol = cfg.ratio_tolerance + 2.0 / math.sqrt(n_i)
    if k * hi * hi / (1.0 - hi * hi) < 1.0 - tol or k * lo * lo / (1.0 - lo * lo) > 1.0 + tol:
        return None
    # 4: concentric bounding boxes
    dx = 0.5 * (ixs.min() + ixs.max() - x0 - x1)
    dy = 0.5 * (iys.min() + iys.max() - y0 - y1)
    if abs(dx) > cfg.center_distance_tolerance_abs + cfg.center_distance_tolerance_ratio * (
        x1 - x0
    ) or abs(dy) > cfg.center_distance_tolerance_abs + cfg.center_distance_tolerance_ratio * (
        y1 - y0
    ):
        return None
    # 5: circularity of the moment ellipse of the whole pattern
    pattern = ring | inner
    mx, my, cxx, cxy, cyy = _moments(pattern)
    a, b, angle = _ellipse(cxx, cxy, cyy)
    if abs(math.pi * a * b / (n_o + n_i) - 1.0) > cfg.circularity_tolerance:
        return None
    imx, imy, *_ = _moments(inner)
    ring_mean = float(img[ring].mean())
    disc_mean = float(img[inner].mean())
    measure = _Measure((mx, my), (a, b), angle, (imx, imy), 0.5 * (ring_mean + disc_mean), found_at)
    return inner, measure


def reference_search(
    img: NDArray[np.uint8], fractions: list[float], cfg: WhyconConfig
) -> tuple[list[RefMarker], BoolArray]:
    """Binary full searches at the local thresholds of ``fractions``; markers and claims.

    Per pass: every dark component, in the raster order of its first pixel on the
    search's stride grid, is tested; the candidates that pass are then tested again
    at their own threshold (the mean of ring and disc greys) from their darkest ring
    pixel, else at the threshold they were found at, and claimed.
    """
    claimed = np.zeros(img.shape, dtype=bool)
    found: list[RefMarker] = []
    stride = cfg.search_stride
    for fraction in fractions:
        tmap = local_threshold_map(img, cfg.tile_px, cfg.min_contrast_dn, fraction)
        labels, n = ndimage.label((img < tmap) & ~claimed, structure=FOUR)
        grid = np.zeros(img.shape, dtype=bool)
        grid[::stride, ::stride] = True
        index = np.arange(labels.size).reshape(labels.shape)
        first = ndimage.minimum(np.where(grid, index, labels.size), labels, np.arange(1, n + 1))
        candidates = []
        for k in np.argsort(first) + 1:
            if first[k - 1] >= labels.size:
                continue  # never met by the stride grid
            ring = labels == k
            passed = _test(img, ring, tmap, claimed, cfg)
            if passed is None:
                continue
            ys, xs = np.nonzero(ring)
            darkest = int(np.argmin(img[ys, xs]))
            candidates.append((int(ys[darkest]), int(xs[darkest]), passed[1]))
        for y, x, measure in candidates:
            own = min(max(math.floor(measure.next_threshold + 0.5), 1), 255)
            tol = 1.0 + 0.1 * measure.axes[0]
            for thr in dict.fromkeys((own, measure.found_at)):
                if img[y, x] >= thr:
                    continue
                ring = _component((img < thr) & ~claimed, y, x)
                second = _test(img, ring, thr, claimed, cfg)
                if second is None:
                    continue
                inner, binary = second
                moved = math.hypot(
                    binary.center[0] - measure.center[0], binary.center[1] - measure.center[1]
                )
                if moved > tol:
                    continue
                claimed |= ring | inner
                found.append(
                    RefMarker(
                        binary.center,
                        binary.axes,
                        binary.angle,
                        binary.inner_center,
                        int(ring.sum()),
                        int(inner.sum()),
                        int(thr),
                        ring,
                        inner,
                    )
                )
                break
    return found, claimed
