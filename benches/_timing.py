"""Timing helper shared by the Python benchmark scripts in this folder."""

import time


def best_time(fn, *args, repeats: int = 3) -> float:
    """Best wall time in seconds of `repeats` calls of ``fn(*args)``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - start)
    return min(times)
