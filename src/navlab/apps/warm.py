"""Compile every numba kernel once, on both cores, before the first flight needs them.

A cold cache costs about a minute of compilation on two cores, once per install: the
detector alone is about 70 % of it and compiles on one core. :func:`warm_kernels` runs
it in a second process (``python -m navlab.apps.warm``) on a synthetic frame, while this
process compiles the simulator (physics, renderer, camera model); then it flies one short
lockstep hover, which loads the detector from the cache and compiles what is left (circle
pose, undistortion). Both processes write numba's ordinary on-disk cache, so everything
after loads in a fraction of a second. A failure of the helper process only costs time:
the flight then compiles the detector itself.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable

import cv2
import numpy as np

from navlab.apps.doctor import kernel_cache
from navlab.apps.flight_demo import paper_arena
from navlab.apps.render import render_arena
from navlab.missions import MissionSpec
from navlab.runtime.flight import fly_lockstep
from navlab.sim.world import World, WorldSpec
from navlab.vision.whycon import WhyconConfig, WhyconDetector

__all__ = ["warm_detector", "warm_kernels"]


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
    if kernel_cache().warm:
        return time.perf_counter() - t0
    helper = None
    if "navlab.vision._whycon_kernels.search.detect_frame" in kernel_cache().missing:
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
