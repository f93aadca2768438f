"""The timers every section uses, and the speed of this machine's Python (printed beside the targets)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def time_call(fn: Callable[[], object], number: int, repeat: int = 7) -> dict[str, float]:
    """Median and spread (µs per call) of ``fn`` over ``repeat`` batches of ``number`` calls."""
    fn()  # warm up (numba compilation, caches)
    per_call = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        per_call.append((time.perf_counter() - t0) / number * 1e6)
    return {"median_us": statistics.median(per_call), "min_us": min(per_call), "max_us": max(per_call)}


def machine_reference_ms(repeat: int = 5) -> float:
    """Median wall time [ms] of a fixed pure-Python loop (10⁶ integer additions): the speed of this
    machine's Python, printed beside the targets so figures from different machines can be compared."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        total = 0
        for i in range(1_000_000):
            total += i
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)
