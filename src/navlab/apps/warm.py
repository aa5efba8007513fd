"""Compile every numba kernel once, on both cores, before the first flight needs them.

A cold cache costs about a minute of compilation on two cores, once per install: the
detector alone is about 70 % of it and compiles on one core. :func:`warm_kernels` runs
it in a second process (``python -m navlab.apps.warm``) on a synthetic frame, while this
process compiles the simulator (physics, renderer, camera model); then it flies one short
lockstep hover, which loads the detector from the cache and compiles what is left (circle
pose, undistortion). Both processes write numba's ordinary on-disk cache, so everything
after loads in a fraction of a second. A failure of the helper process only costs time:
the flight then compiles the detector itself. :func:`kernel_cache` says whether the cache
is warm (``__pycache__`` beside the installed sources, or ``NUMBA_CACHE_DIR``) without
compiling anything.
"""

from __future__ import annotations

import importlib
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from navlab.apps.flight_demo import paper_arena
from navlab.apps.render import render_arena
from navlab.missions import MissionSpec
from navlab.runtime.flight import fly_lockstep
from navlab.sim.world import World, WorldSpec
from navlab.vision.whycon import WhyconConfig, WhyconDetector

__all__ = ["KERNELS", "KernelCache", "kernel_cache", "warm_detector", "warm_kernels"]


#: (module, function) of the kernels a flight compiles: physics, renderer, camera model,
#: detector (search, tracking, template) and circle pose.
KERNELS = (
    ("navlab.sim._dynamics_kernels", "advance"),
    ("navlab.sim._render_kernels", "render_discs"),
    ("navlab.vision._camera_kernels", "project_world"),
    ("navlab.vision._geometry_kernels", "circle_poses"),
    ("navlab.vision._whycon_kernels.search", "detect_frame"),
    ("navlab.vision._whycon_kernels.search", "update_tracks"),
    ("navlab.vision._whycon_kernels.template", "track_template"),
)


@dataclass(frozen=True, slots=True)
class KernelCache:
    """Whether the compiled kernels are on disk.

    Attributes
    ----------
    cached, missing : tuple of str
        ``module.function`` of the kernels with, and without, a cached compilation
        for this source version.
    path : str
        Directory of the detector's cache files.
    """

    cached: tuple[str, ...]
    missing: tuple[str, ...]
    path: str

    @property
    def warm(self) -> bool:
        """True when every kernel of a flight loads from the cache."""
        return not self.missing


def kernel_cache() -> KernelCache:
    """Inspect numba's on-disk cache of the flight's kernels (compiles nothing)."""
    cached: list[str] = []
    missing: list[str] = []
    path = ""
    for module_name, name in KERNELS:
        dispatcher = getattr(importlib.import_module(module_name), name)
        label = f"{module_name}.{name}"
        try:
            cache_file = dispatcher._cache._cache_file
            path = str(dispatcher._cache._cache_path)
            entries = cache_file._load_index()  # empty when absent or stale
        except (AttributeError, OSError):  # numba's internals moved: assume cold
            entries = {}
        (cached if entries else missing).append(label)
    return KernelCache(tuple(cached), tuple(missing), path)


def warm_detector() -> int:
    """Compile the detector's kernels (search, measurement, tracking) on a drawn frame.

    Returns
    -------
    int
        Markers found in the synthetic 640×480 frame (4 when the detector works).
    """
    config = WhyconConfig(max_markers=6)
    ratio = config.inner_m / config.outer_m  # the printed marker's white centre
    image = np.full((480, 640), 128, np.uint8)
    for k, (u, v) in enumerate(((120, 100), (500, 120), (160, 380), (470, 360))):
        r = 14 + 3 * k
        cv2.rectangle(image, (u - r - 6, v - r - 6), (u + r + 6, v + r + 6), 235, -1)
        cv2.circle(image, (u, v), r, 20, -1, cv2.LINE_AA)
        cv2.circle(image, (u, v), round(ratio * r), 235, -1, cv2.LINE_AA)
    image = np.asarray(cv2.GaussianBlur(image, (0, 0), 0.8), dtype=np.uint8)
    detector = WhyconDetector(config)
    found = detector.detect(image)
    detector.detect(image)  # a tracked frame
    return len(found)


def warm_kernels(*, say: Callable[[str], None] | None = None) -> float:
    """Compile (or load) every kernel a flight uses; returns the wall time spent, s.

    Does nothing (beyond reading the cache's index) when the cache is already warm.
    ``say`` receives one line per stage for humans.
    """
    t0 = time.perf_counter()
    cache = kernel_cache()
    if cache.warm:
        return time.perf_counter() - t0
    helper = None
    if "navlab.vision._whycon_kernels.search.detect_frame" in cache.missing:
        helper = subprocess.Popen(
            [sys.executable, "-m", "navlab.apps.warm"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
    try:
        world = World(WorldSpec(drone_starts_m=((0.0, 0.0, 0.0),)), seed=0)
        world.run_until(0.1)
        render_arena(None, out=None, seed=0)
        if say is not None:
            say(f"simulator compiled ({time.perf_counter() - t0:.0f} s)")
        if helper is not None:
            _, err = helper.communicate(timeout=900)
            if helper.returncode != 0 and say is not None:
                tail = err.decode(errors="replace").strip().splitlines()[-1:] or ["?"]
                say(f"the detector's compile process failed ({tail[0]}); compiling here")
            elif say is not None:
                say(f"detector compiled ({time.perf_counter() - t0:.0f} s)")
    finally:
        if helper is not None and helper.poll() is None:
            helper.kill()
            helper.wait()
    fly_lockstep(paper_arena(), [MissionSpec.hover(seconds=0.5)], seed=0, max_seconds=4.0)
    return time.perf_counter() - t0


if __name__ == "__main__":
    found = warm_detector()
    sys.exit(0 if found > 0 else 1)
