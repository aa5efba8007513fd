"""``navlab bench detect``: WhyCon tracking and full search against OpenCV ArUco and AprilTag.

Every case renders, in one run, frames of the same size with the same number of
markers at the same positions: WhyCon rings (122 mm) for navlab's detector, and
ArUco (DICT_4X4_50) and AprilTag (tag36h11) tags of the same size for the
baselines. Times are medians over repeats of one detector call on one frame, after
warm-up (numba compilation excluded). ``whycon_track_ms`` is a frame of a
:class:`~navlab.vision.whycon.WhyconDetector` that only tracks the markers from the
previous frame; ``whycon_full_ms`` a frame that tracks them and also searches the
whole image for new ones (what a frame does when a marker is lost; steady frames
search one band of it); ``whycon_steady_ms`` the mean per-frame time of the detector
as it really runs, tracking with its periodic search of one band every
``search_interval`` frames (the median over repeats of a block of ``search_interval``
frames, divided by it; successive blocks search successive bands, and the sweeps
cycle through the thresholds when they find nothing new);
``whycon_cold_ms`` a stateless acquisition from nothing (several threshold passes).
``aruco_ratio_full`` and ``aruco_ratio_steady`` are ``aruco_ms`` over the full-search
and the steady-state figures (the ≥ 10× target).
AprilTag needs ``pupil-apriltags`` (in the ``dev`` extra); without it the field is null.

For the 640×480 cases a *moving sequence* runs too: the markers drift on slow circles
(0.05–0.3 m/s; circles shrunk where two papers would touch in the image) through the
default sensor model (noise, uneven light, vignetting, motion blur), and every frame's
``detect`` call is timed as the detector runs, its periodic searches included, over 600
frames after 30 of warm-up: ``whycon_p50_ms``, ``whycon_p99_ms``, ``whycon_max_ms``.
``reacquire_frames`` hides one marker (the first one reported before) for 1, 5 or 30
frames and counts the frames after it reappears until it is reported again (0: in the
frame it reappears; null: not within 30). Other cases give null there. ``load_avg`` is
the machine's load when the run started: the figures are medians on a shared machine.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from navlab.bench.timing import median_time_s
from navlab.sim.render import Renderer, RenderOptions
from navlab.sim.scene import DiscMarker, Scene, TexturedPatch, aruco_patch
from navlab.vision.camera import CameraModel, project_points
from navlab.vision.detection import MarkerDetection
from navlab.vision.whycode import PRINT_MARGIN_M
from navlab.vision.whycon import WhyconConfig, WhyconDetector, detect_markers

__all__ = [
    "RESOLUTIONS",
    "bench_detect",
    "bench_detect_case",
    "circle_path",
    "marker_positions",
    "moving_sequence",
]

RESOLUTIONS = ((640, 480), (1280, 720), (1920, 1080))
MARKER_COUNTS = (1, 3, 10, 30)
MOVING_FRAMES = 600
WARMUP_FRAMES = 30
HIDDEN_FRAMES = (1, 5, 30)
FPS = 30.0
CAMERA_HEIGHT_M = 3.0
OUTER_M = 0.122
INNER_M = 0.050


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    return 1000.0 * median_time_s(fn, number=1, repeats=repeats)


def _ratio(baseline_ms: float, ms: float) -> float | None:
    return round(baseline_ms / ms, 1) if ms > 0 else None


def marker_positions(
    rng: np.random.Generator, n: int, width: int, height: int
) -> list[NDArray[np.float64]]:
    """Marker centres 1.5–2.5 m below the camera (CAMERA_HEIGHT_M), spread on a jittered grid."""
    cols = max(1, math.ceil(math.sqrt(n * width / height)))
    rows = max(1, math.ceil(n / cols))
    half_w = 1.6 * math.tan(0.5 * math.radians(80.0))
    half_h = half_w * height / width
    out = []
    for k in range(n):
        r, c = divmod(k, cols)
        x = -half_w + (c + 0.5 + rng.uniform(-0.2, 0.2)) * 2 * half_w / cols
        y = -half_h + (r + 0.5 + rng.uniform(-0.2, 0.2)) * 2 * half_h / rows
        out.append(np.array([x, y, rng.uniform(0.5, 1.5)]))
    return out


def _apriltag_patch(marker_id: int, size_m: float, centre: NDArray[np.float64]) -> TexturedPatch:
    return aruco_patch("DICT_APRILTAG_36h11", marker_id, size_m, centre)


def _leaky_detector(module: Any) -> Any:
    """A pupil-apriltags detector whose C object is never freed.

    pupil-apriltags 1.0.4 aborts the process ("corrupted size vs. prev_size") in
    ``Detector.__del__`` after detecting tags in 1920×1080 frames; the benchmark
    leaks the few MB instead.
    """

    class _Detector(module.Detector):  # type: ignore[misc]
        def __del__(self) -> None:
            pass

    return _Detector(families="tag36h11", nthreads=1)


def circle_path(
    start: NDArray[np.float64], path: tuple[float, float, float], times: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions and velocities (T, 3) at ``times`` (T,) s of a marker on its circle.

    ``path`` is (radius m, speed m/s, phase rad) about ``start`` (3,), m, level.
    """
    radius, speed, phase = path
    angle = phase + speed / radius * np.asarray(times, dtype=np.float64)
    ring = np.column_stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)])
    tangent = np.column_stack([-np.sin(angle), np.cos(angle), np.zeros_like(angle)])
    return start + radius * ring, speed * tangent


def _moving_paths(
    camera: CameraModel, starts: list[NDArray[np.float64]], seed: int, frames: int
) -> list[tuple[float, float, float]]:
    """(radius m, speed m/s, phase rad) of each marker's circle about its start.

    Drawn at random (radius 0.05–0.15 m, speed 0.05–0.3 m/s), then every pair of markers
    whose papers would touch in the image in some frame (one hiding the other) has its
    radii halved until none do: the sequence times the detector, not occlusion.
    """
    rng = np.random.default_rng(seed)
    paths = [
        (rng.uniform(0.05, 0.15), rng.uniform(0.05, 0.3), rng.uniform(0.0, 2.0 * math.pi))
        for _ in starts
    ]
    half = 0.5 * math.sqrt(2.0) * (OUTER_M + 2.0 * PRINT_MARGIN_M)  # the paper's half diagonal
    fx = float(camera.fx)
    times = np.arange(frames) / FPS
    for _ in range(8):
        centres = []
        reach = []
        for p, path in zip(starts, paths, strict=True):
            centres.append(project_points(camera, circle_path(p, path, times)[0]))
            reach.append(half * fx / (CAMERA_HEIGHT_M - p[2]))
        touching: set[int] = set()
        for i in range(len(starts)):
            for j in range(i):
                gap = np.linalg.norm(centres[i] - centres[j], axis=1).min()
                if gap < 1.2 * (reach[i] + reach[j]):
                    touching.update((i, j))
        if not touching:
            break
        paths = [
            (r / 2.0, v / 2.0, ph) if k in touching else (r, v, ph)
            for k, (r, v, ph) in enumerate(paths)
        ]
    return paths


def _moving_scene(
    starts: list[NDArray[np.float64]],
    paths: list[tuple[float, float, float]],
    t: float,
    hidden: int | None = None,
) -> Scene:
    """The markers at time ``t`` s on their circles (one of them left out if ``hidden``)."""
    markers = []
    for i, (p, path) in enumerate(zip(starts, paths, strict=True)):
        if i != hidden:
            centre, velocity = circle_path(p, path, np.array([t]))
            markers.append(
                DiscMarker(i, centre[0], outer_m=OUTER_M, inner_m=INNER_M, velocity_m_s=velocity[0])
            )
    return Scene(markers=tuple(markers))


def _reported(found: tuple[MarkerDetection, ...], centre_px: NDArray[np.float64]) -> bool:
    """Whether a detection lies within 2 px of the true centre."""
    return any(math.dist(d.center_px, centre_px) < 2.0 for d in found)


def moving_sequence(
    camera: CameraModel, starts: list[NDArray[np.float64]], seed: int, frames: int = MOVING_FRAMES
) -> dict[str, Any]:
    """The moving fields of a case (module doc): per-frame times and re-acquisition.

    Times every frame of a moving sequence of ``frames`` frames (after WARMUP_FRAMES),
    then hides one marker for each of HIDDEN_FRAMES and counts the frames until it is
    reported again.
    """
    renderer = Renderer(camera, RenderOptions())
    rng = np.random.default_rng(seed)
    paths = _moving_paths(camera, starts, seed, WARMUP_FRAMES + frames)
    rendered = [
        renderer.render(_moving_scene(starts, paths, k / FPS), rng)
        for k in range(WARMUP_FRAMES + frames)
    ]
    detector = WhyconDetector(WhyconConfig(outer_m=OUTER_M, inner_m=INNER_M))
    times = []
    start = 20
    target = 0
    for k, frame in enumerate(rendered):
        t0 = time.perf_counter()
        found = detector.detect(frame.image)
        if k >= WARMUP_FRAMES:
            times.append(1000.0 * (time.perf_counter() - t0))
        if k == start - 1:  # the marker to hide: the first one reported (not hidden by another)
            seen = [t.id for t in frame.truth if _reported(found, t.center_px)]
            target = min(seen, default=0)
    # The same sequence with that marker left out of frames start … start + hidden − 1
    # (only those are rendered again), until it is reported again or 30 frames have passed.
    reacquire: dict[str, int | None] = {}
    for hidden in HIDDEN_FRAMES:
        detector = WhyconDetector(WhyconConfig(outer_m=OUTER_M, inner_m=INNER_M))
        late = None
        for k in range(start + hidden + 30):
            gone = start <= k < start + hidden
            if gone or k >= len(rendered):
                scene = _moving_scene(starts, paths, k / FPS, hidden=target if gone else None)
                frame = renderer.render(scene, rng)
            else:
                frame = rendered[k]
            found = detector.detect(frame.image)
            if k >= start + hidden:
                truth = next(tr for tr in frame.truth if tr.id == target)
                if _reported(found, truth.center_px):
                    late = k - (start + hidden)
                    break
        reacquire[str(hidden)] = late
    arr = np.asarray(times)
    return {
        "whycon_p50_ms": round(float(np.percentile(arr, 50)), 4),
        "whycon_p99_ms": round(float(np.percentile(arr, 99)), 4),
        "whycon_max_ms": round(float(arr.max()), 4),
        "reacquire_frames": reacquire,
    }


def bench_detect_case(
    width: int, height: int, n_markers: int, *, repeats: int = 20, seed: int = 0
) -> dict[str, Any]:
    """Time every detector on frames of ``width``×``height`` with ``n_markers`` markers."""
    rng = np.random.default_rng(seed)
    camera = CameraModel.overhead(CAMERA_HEIGHT_M, width, height)
    renderer = Renderer(camera, RenderOptions(exposure_s=0.0))
    positions = marker_positions(rng, n_markers, width, height)
    whycon = Scene(
        markers=tuple(
            DiscMarker(i, p, outer_m=OUTER_M, inner_m=INNER_M) for i, p in enumerate(positions)
        )
    )
    whycon_img = renderer.render(whycon, rng).image
    aruco = Scene(
        patches=tuple(
            aruco_patch("DICT_4X4_50", i % 50, OUTER_M, p) for i, p in enumerate(positions)
        )
    )
    aruco_img = renderer.render(aruco, rng).image

    config = WhyconConfig(outer_m=OUTER_M, inner_m=INNER_M)
    tracker = WhyconDetector(config)
    for _ in range(5):  # acquire, then steady tracking
        tracker.detect(whycon_img)
    found_track = len(tracker.detect(whycon_img, full_search=False))
    found_full = len(tracker.detect(whycon_img, full_search=True))
    found_cold = len(detect_markers(whycon_img, config))
    track_ms = _median_ms(lambda: tracker.detect(whycon_img, full_search=False), repeats)
    full_ms = _median_ms(lambda: tracker.detect(whycon_img, full_search=True), repeats)
    interval = config.search_interval

    def steady_block() -> None:
        for _ in range(interval):
            tracker.detect(whycon_img)

    steady_ms = _median_ms(steady_block, repeats) / interval
    cold_ms = _median_ms(lambda: detect_markers(whycon_img, config), max(3, repeats // 4))

    detector = cv2.aruco.ArucoDetector(
        cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), cv2.aruco.DetectorParameters()
    )
    _, ids, _ = detector.detectMarkers(aruco_img)
    found_aruco = 0 if ids is None else len(np.asarray(ids).ravel())
    aruco_ms = _median_ms(lambda: detector.detectMarkers(aruco_img), repeats)

    apriltag_ms: float | None = None
    found_april: int | None = None
    try:
        import pupil_apriltags  # noqa: PLC0415 - optional baseline (dev extra)
    except ImportError:
        pupil_apriltags = None
    if pupil_apriltags is not None:
        tags = Scene(patches=tuple(_apriltag_patch(i, OUTER_M, p) for i, p in enumerate(positions)))
        tag_img = np.ascontiguousarray(renderer.render(tags, rng).image)
        april = _leaky_detector(pupil_apriltags)
        found_april = len(april.detect(tag_img))
        apriltag_ms = _median_ms(lambda: april.detect(tag_img), repeats)
    moving: dict[str, Any] = {
        "whycon_p50_ms": None,
        "whycon_p99_ms": None,
        "whycon_max_ms": None,
        "reacquire_frames": None,
    }
    if (width, height) == RESOLUTIONS[0]:
        moving = moving_sequence(camera, positions, seed)
    return {
        "width": width,
        "height": height,
        "markers": n_markers,
        **moving,
        "whycon_track_ms": round(track_ms, 4),
        "whycon_full_ms": round(full_ms, 4),
        "whycon_steady_ms": round(steady_ms, 4),
        "whycon_cold_ms": round(cold_ms, 4),
        "aruco_ms": round(aruco_ms, 4),
        "apriltag_ms": None if apriltag_ms is None else round(apriltag_ms, 4),
        "found": {
            "whycon_track": found_track,
            "whycon_full": found_full,
            "whycon_cold": found_cold,
            "aruco": found_aruco,
            "apriltag": found_april,
        },
        "aruco_ratio_full": _ratio(aruco_ms, full_ms),
        "aruco_ratio_steady": _ratio(aruco_ms, steady_ms),
    }


def bench_detect(*, repeats: int = 20, seed: int = 0) -> dict[str, Any]:
    """Every resolution × marker count, side by side in one run."""
    load = tuple(round(v, 2) for v in os.getloadavg())
    cases = [
        bench_detect_case(w, h, n, repeats=repeats, seed=seed)
        for (w, h) in RESOLUTIONS
        for n in MARKER_COUNTS
    ]
    return {"cases": cases, "repeats": repeats, "load_avg": list(load)}
