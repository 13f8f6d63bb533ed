"""Shared timing helper of the benchmark scripts."""

from __future__ import annotations

import time
from collections.abc import Callable


def best(f: Callable[[], object], reps: int = 20) -> float:
    """Best wall time of ``reps`` calls of ``f`` [s] (the least disturbed run)."""
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return min(out)
