"""Benchmarks behind ``navlab bench``: medians over repeats, one run, side by side."""

from navlab.bench.msp import MspBench, bench_msp
from navlab.bench.timing import median_time_s

__all__ = ["MspBench", "bench_msp", "median_time_s"]
