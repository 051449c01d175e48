"""Load (or compile) a planner's numba kernels before anything is timed.

Compilation and cache loading are not an iteration's cost: benchmarks, sweep
workers and a flight's first replan call :func:`warm_up` first. What a
planner warms is its own fact (:meth:`planning.api.Planner.warm_up`); this
adds line-of-sight pruning, which every flight runs on its first plan, and
does it once per process for each planner and parameters.

Only what is certain to run is warmed. A* and the cost-to-go
(:func:`planning.search.astar`, :func:`planning.search.cost_to_go`) run in a
flight only when it evades with no path to the goal (and in planners whose
own warm-up covers them), so they load on first use; :func:`warm_search`
warms them for a caller that times them. From numba's cache (``cache=True``,
``__pycache__`` beside each kernel module) a kernel loads in about 5 ms, but
on a fresh clone each compiles: about 1.5 s for each of these two, 1 s for
pruning, 2 s for PDACO's (on 2 cores). The first kernel a process loads
also pays numba's own start (about 0.2 s).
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
    (a mapping or sorted ``(key, value)`` pairs) and line-of-sight pruning, once per
    process for each.

    Raises
    ------
    ValueError
        If ``planner`` names no planner, or ``params`` are not its parameters.
    """
    pairs = tuple(sorted(dict(params).items()))
    try:
        hash(pairs)
    except TypeError:  # unhashable parameter values: warm without the cache
        _warm(planner, pairs)
        return
    _cached(planner, pairs)


@functools.lru_cache(maxsize=1)
def warm_search() -> None:
    """Load (or compile) A* and the cost-to-go kernels, once per process."""
    grid = _tiny_grid()
    cost_to_go(grid, (0, 0))
    astar(grid, (0, 0), (5, 5))


def _tiny_grid() -> Grid:
    """A free 6 x 6 grid: the kernels' argument types, at no cost."""
    return Grid(np.zeros((6, 6), dtype=bool))


@functools.lru_cache(maxsize=64)
def _cached(planner: str | type[Planner], pairs: tuple[tuple[str, Any], ...]) -> None:
    _warm(planner, pairs)


def _warm(planner: str | type[Planner], pairs: tuple[tuple[str, Any], ...]) -> None:
    planner_class(planner).warm_up(**dict(pairs))
    prune(_tiny_grid(), np.array([[0, 0], [1, 1], [2, 2]]))
