"""A slow, readable numpy reference of WhyCon's full search, to check the numba kernel against.

Kept in the tests (as rosbags keeps a reference CDR serialiser). It binarises the
whole frame up front and labels components with ``scipy.ndimage.label`` instead of
classifying lazily and flood-filling, and it recomputes every statistic from boolean
masks; the decisions and formulas are those of ``navlab.vision._whycon_kernels``
(whycon.md §3.4–3.5, plus the verification at the marker's own threshold and, with
sub-pixel refinement, test 7). Written for clarity, not speed.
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
    disc_mean: float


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


def _test(
    img: NDArray[np.uint8], ring: BoolArray, thr: int, claimed: BoolArray, cfg: WhyconConfig
) -> tuple[BoolArray, _Measure] | None:
    """WhyCon's tests 0–6 on a dark component ``ring`` at threshold ``thr``."""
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
    # With sub-pixel refinement (test 7a checks the ratio precisely) test 3 is widened
    # by the digitisation noise of a small disc, 2/√N_inner.
    tol = cfg.ratio_tolerance + (2.0 / math.sqrt(n_i) if cfg.subpixel else 0.0)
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
    # 6: concentric centroids
    imx, imy, *_ = _moments(inner)
    if math.hypot(imx - mx, imy - my) > (
        cfg.centroid_tolerance_abs + cfg.centroid_tolerance_ratio * a
    ):
        return None
    ring_mean = float(img[ring].mean())
    disc_mean = float(img[inner].mean())
    measure = _Measure(
        (mx, my), (a, b), angle, (imx, imy), 0.5 * (ring_mean + disc_mean), disc_mean
    )
    return inner, measure


def _half_mean(values: NDArray[np.float64], upper: bool) -> float:
    mean = values.mean()
    return float(values[values >= mean].mean() if upper else values[values <= mean].mean())


def reference_refine(  # noqa: PLR0917  (the kernel's arguments, for easy comparison)
    img: NDArray[np.uint8],
    ring: BoolArray,
    inner: BoolArray,
    claimed: BoolArray,
    binary: _Measure,
    cfg: WhyconConfig,
) -> tuple[_Measure, float] | None:
    """Grey-level moments of the filled outer ellipse and the grey-level diameter ratio."""
    r = math.sqrt(cfg.ratio_range[0] * cfg.ratio_range[1])
    band = ndimage.binary_dilation(ring, structure=EIGHT) & ~ring & ~inner & ~claimed
    if not band.any():
        return None
    value = img.astype(np.float64)
    black = _half_mean(value[ring], upper=False)
    white = max(_half_mean(value[band], upper=True), binary.disc_mean)
    span = white - black
    if span < 4.0:
        return None
    ys, xs = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    fx, fy = xs - binary.center[0], ys - binary.center[1]
    c, s = math.cos(binary.angle), math.sin(binary.angle)
    u, v = fx * c + fy * s, -fx * s + fy * c
    rho2 = u * u / binary.axes[0] ** 2 + v * v / max(binary.axes[1] ** 2, 1e-6)
    split2 = (0.5 * (1.0 + r)) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.hypot(fx, fy) * (1.0 - 1.0 / np.sqrt(rho2))  # px beyond the binary edge
    darkness = np.clip((white - value) / span, 0.0, 1.0)
    lightness = np.clip((value - black) / span, 0.0, 1.0)
    weight = np.zeros_like(value)
    weight[inner] = 1.0
    pattern = ring | band
    outer_side = pattern & (rho2 >= split2)
    weight[pattern & (rho2 < split2)] = 1.0
    weight[outer_side & (dist < -1.0)] = 1.0
    edge = outer_side & (dist >= -1.0) & (dist <= 1.0)
    weight[edge] = darkness[edge]
    lit = np.zeros_like(value)
    lit[inner] = lightness[inner]
    ring_inner_side = ring & (rho2 < split2)
    lit[ring_inner_side] = lightness[ring_inner_side]
    m0 = weight.sum()
    mx, my = (weight * fx).sum() / m0, (weight * fy).sum() / m0
    if abs(mx) > 1.0 or abs(my) > 1.0:
        return None
    cxx = (weight * fx * fx).sum() / m0 - mx * mx - 1.0 / 12.0
    cxy = (weight * fx * fy).sum() / m0 - mx * my
    cyy = (weight * fy * fy).sum() / m0 - my * my - 1.0 / 12.0
    a, b, angle = _ellipse(cxx, cxy, cyy)
    light = lit.sum()
    inner_center = (
        binary.center[0] + (lit * fx).sum() / light,
        binary.center[1] + (lit * fy).sum() / light,
    )
    refined = _Measure(
        (binary.center[0] + mx, binary.center[1] + my),
        (a, b),
        angle,
        inner_center,
        binary.next_threshold,
        binary.disc_mean,
    )
    return refined, math.sqrt(light / m0)


def reference_search(
    img: NDArray[np.uint8], thresholds: list[int], cfg: WhyconConfig
) -> tuple[list[RefMarker], BoolArray]:
    """Full searches at ``thresholds`` in turn; returns the markers and the claimed mask.

    Per threshold: every dark component (raster order of its first pixel) is tested;
    the candidates that pass are then tested again at their own threshold (the mean
    of ring and disc greys), from their darkest ring pixel, and with sub-pixel
    refinement also by test 7; those that pass are claimed.
    """
    claimed = np.zeros(img.shape, dtype=bool)
    found: list[RefMarker] = []
    for thr in thresholds:
        labels, n = ndimage.label((img < thr) & ~claimed, structure=FOUR)
        first = ndimage.minimum(
            np.arange(labels.size).reshape(labels.shape), labels, index=np.arange(1, n + 1)
        )
        candidates = []
        for k in np.argsort(first) + 1:
            ring = labels == k
            if _test(img, ring, thr, claimed, cfg) is None:
                continue
            ys, xs = np.nonzero(ring)
            darkest = int(np.argmin(img[ys, xs]))
            candidates.append(
                (int(ys[darkest]), int(xs[darkest]), _test(img, ring, thr, claimed, cfg))
            )
        for y, x, first_pass in candidates:
            assert first_pass is not None
            measure = first_pass[1]
            own = min(max(math.floor(measure.next_threshold + 0.5), 1), 255)
            if img[y, x] >= own:
                continue
            ring = _component((img < own) & ~claimed, y, x)
            second = _test(img, ring, own, claimed, cfg)
            if second is None:
                continue
            inner, binary = second
            tol = 1.0 + 0.1 * measure.axes[0]
            if (
                math.hypot(
                    binary.center[0] - measure.center[0], binary.center[1] - measure.center[1]
                )
                > tol
            ):
                continue
            final = binary
            if cfg.subpixel:
                refined = reference_refine(img, ring, inner, claimed, binary, cfg)
                if refined is not None:
                    final, grey_ratio = refined
                else:
                    grey_ratio = math.sqrt(inner.sum() / (inner.sum() + ring.sum()))
                lo, hi = cfg.ratio_range
                g_tol = cfg.grey_ratio_tolerance
                if not lo * (1.0 - g_tol) <= grey_ratio <= hi * (1.0 + g_tol):
                    continue
                offset = math.hypot(
                    final.center[0] - final.inner_center[0], final.center[1] - final.inner_center[1]
                )
                if (
                    offset
                    > cfg.grey_centroid_tolerance_abs
                    + cfg.grey_centroid_tolerance_ratio * final.axes[0]
                ):
                    continue
            claimed |= ring | inner
            found.append(
                RefMarker(
                    final.center,
                    final.axes,
                    final.angle,
                    final.inner_center,
                    int(ring.sum()),
                    int(inner.sum()),
                    int(own),
                    ring,
                    inner,
                )
            )
    return found, claimed
