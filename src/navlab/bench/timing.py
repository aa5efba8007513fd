"""Timing helpers: the median of repeated measurements (shared machines are noisy)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

__all__ = ["median_time_s"]


def median_time_s(fn: Callable[[], object], *, number: int, repeats: int = 7) -> float:
    """Median over ``repeats`` of the mean time of ``number`` calls of ``fn``, seconds per call."""
    if number < 1 or repeats < 1:
        raise ValueError("number and repeats must be >= 1")
    fn()  # warm-up (imports, caches, JIT)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)
