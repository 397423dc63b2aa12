"""Timing of road generation, for ``cbv bench`` (MODEL.md section 5 asks for O(M log M))."""

from __future__ import annotations

import statistics
import time

from cbv_cosim.roughness import ISO_CLASSES, iso8608_heights

# The paper's PT1 case: 25 m of road at 1 mm with N = L / (2 dx) harmonics.
BENCH_LENGTH = 25.0  # m
BENCH_DX = 1e-3  # m
BENCH_HARMONICS = 12500


def profile_generation_seconds(repeats: int = 7) -> float:
    """Median wall time in seconds of one PT1 profile over 25 m at 1 mm, N = 12500."""
    n_points = round(BENCH_LENGTH / BENCH_DX) + 1
    times = []
    for seed in range(max(1, repeats)):
        start = time.perf_counter()
        iso8608_heights(
            0.0, n_points, BENCH_DX, ISO_CLASSES["A"], n_harmonics=BENCH_HARMONICS, seed=seed
        )
        times.append(time.perf_counter() - start)
    return statistics.median(times)
