"""Time per iteration, measured the same way by every benchmark.

The JIT is warmed up on a throw-away planner first (compilation and cache
loading are not an iteration's cost); then a fresh planner on the same
problem is timed over its first ``iterations`` iterations, so the expensive
exploring iterations at the start count as much as the cheap converged ones.
Both the mean (what a run of that many iterations costs per iteration) and
the median are returned.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from planning.api import make_planner
from planning.grid import Grid


def ms_per_iteration(
    name: str,
    grid: Grid,
    start: tuple[int, int],
    goal: tuple[int, int],
    iterations: int = 80,
    seed: int = 0,
    **params: Any,
) -> tuple[float, float]:
    """(mean, median) milliseconds per iteration over a fresh run of ``iterations``."""
    if iterations < 1:
        raise ValueError(f"iterations must be at least 1, got {iterations}")
    warm = make_planner(name, seed=seed + 1, **params)
    warm.reset(grid, start, goal)
    for _ in range(2):
        warm.iterate()
    p = make_planner(name, seed=seed, **params)
    p.reset(grid, start, goal)
    t = np.empty(iterations)
    for i in range(iterations):
        t0 = time.perf_counter()
        p.iterate()
        t[i] = time.perf_counter() - t0
    return 1e3 * float(t.mean()), 1e3 * float(np.median(t))
