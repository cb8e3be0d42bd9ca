"""Timing helper shared by the benchmarks: warm up once, then the median rate over repeated timed runs."""

from __future__ import annotations

import time

import numpy as np


def median_rate(run, count: int, repeats: int) -> float:
    """Median of ``count / seconds`` over ``repeats`` timed calls of ``run()``, after one untimed warm-up."""
    run()
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        rates.append(count / (time.perf_counter() - start))
    return float(np.median(rates))
