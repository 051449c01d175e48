"""Load (or compile) a planner's numba kernels before anything is timed.

Compilation and cache loading are not an iteration's cost: benchmarks, sweep
workers and a flight's first replan call :func:`warm_up` first.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from planning.api import make_planner
from planning.grid import Grid
from planning.search import astar, cost_to_go
from planning.smoothing import prune


@functools.lru_cache(maxsize=64)
def warm_up(name: str, params: tuple[tuple[str, Any], ...] = ()) -> None:
    """Run planner ``name`` (parameters as sorted ``(key, value)`` pairs) once on a
    6 x 6 grid: a static iteration, then a changed grid and start; and the
    line-of-sight pruning, cost-to-go and A* a flight also uses. Once per
    process for each (name, params)."""
    grid = Grid(np.zeros((6, 6), dtype=bool))
    p = make_planner(name, seed=0, **dict(params))
    p.reset(grid, (0, 0), (5, 5))
    p.iterate()
    p.iterate(grid.with_occupied(np.eye(6, k=3, dtype=bool)), (1, 0))
    prune(grid, np.array([[0, 0], [1, 1], [2, 2]]))
    cost_to_go(grid, (0, 0))
    astar(grid, (0, 0), (5, 5))
