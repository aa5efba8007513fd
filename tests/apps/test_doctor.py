"""``navlab doctor`` and the kernel warm-up: the cache is read, the checks pass."""

from __future__ import annotations

import json
from collections.abc import Callable

from navlab.apps.warm import KERNELS, kernel_cache, warm_detector, warm_kernels
from tests.conftest import Ran


def test_the_session_warmed_every_kernel() -> None:
    """After the session's warm-up every kernel of a flight loads from numba's cache."""
    cache = kernel_cache()
    assert cache.warm, cache.missing
    assert len(cache.cached) == len(KERNELS)
    assert warm_kernels() < 1.0  # warm: reading the index only, no compile, no flight


def test_the_warm_up_frame_holds_four_markers() -> None:
    """The detector's warm-up frame (drawn with OpenCV) is a real detection: 4 markers."""
    assert warm_detector() == 4


def test_doctor_json(navlab_main: Callable[..., Ran]) -> None:
    """`navlab doctor --json`: every check passes here, each named with its time."""
    ran = navlab_main("doctor", "--json")
    assert ran.code == 0, ran.err
    report = json.loads(ran.out)
    names = [c["name"] for c in report["checks"]]
    assert names[:3] == ["python", "packages", "cameras"]
    assert report["ok"] is True
    assert all(c["ok"] and c["seconds"] >= 0.0 for c in report["checks"])
    flight = next(c for c in report["checks"] if c["name"].startswith("lockstep flight"))
    assert "were cached" in flight["detail"]
    assert "ok  python" in ran.err  # the checks are shown on stderr as they end
