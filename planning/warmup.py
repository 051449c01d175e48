"""Load (or compile) a planner's numba kernels before anything is timed.

Compilation and cache loading are not an iteration's cost: benchmarks, sweep
workers and a flight's first replan call :func:`warm_up` first. What a
planner warms is its own fact (:meth:`planning.api.Planner.warm_up`); this
adds the kernels every flight also uses (pruning, cost-to-go, A*) and does
it once per process for each planner and parameters.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from planning.api import Planner, planner_class
from planning.grid import Grid
from planning.search import astar, cost_to_go
from planning.smoothing import prune


def warm_up(planner: str | type[Planner], params: Any = ()) -> None:
    """Warm planner ``planner`` (a name, ``module:Class`` or a class) with ``params``
    (a mapping or sorted ``(key, value)`` pairs), once per process for each."""
    pairs = tuple(sorted(dict(params).items()))
    try:
        hash(pairs)
    except TypeError:  # unhashable parameter values: warm without the cache
        _warm(planner, pairs)
        return
    _cached(planner, pairs)


@functools.lru_cache(maxsize=64)
def _cached(planner: str | type[Planner], pairs: tuple[tuple[str, Any], ...]) -> None:
    _warm(planner, pairs)


def _warm(planner: str | type[Planner], pairs: tuple[tuple[str, Any], ...]) -> None:
    planner_class(planner).warm_up(**dict(pairs))
    grid = Grid(np.zeros((6, 6), dtype=bool))
    prune(grid, np.array([[0, 0], [1, 1], [2, 2]]))
    cost_to_go(grid, (0, 0))
    astar(grid, (0, 0), (5, 5))
