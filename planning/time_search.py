"""Searches over time on a grid: space-time A* (the reference) and safe-interval path planning (SIPP).

The problem is a static :class:`~planning.grid.Grid` plus a forecast: which
cells are unsafe at each tick (``unsafe``, (T + 1, rows, cols) bool; after
tick T the world stays as at T), for instance discs moving along the tracks'
predicted paths (:func:`unsafe_from_discs`). A king move takes 2 ticks
straight and 3 diagonally, a wait 1 tick, and needs both its cells safe over
its whole span (planning/_time_kernels.py). :func:`space_time_astar` searches
(cell, tick) states; :func:`sipp` (Phillips and Likhachev, ICRA 2011) searches
(cell, safe interval) states with the same model, so both find the earliest
arrival and SIPP expands far fewer states. Waiting is allowed anywhere (a
hovering vehicle); the vehicle's acceleration is not modelled (issue 30 names
the kinodynamic variant). The flight planners over them, reading the tracks'
forecast: planning/time_planners.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from planning import _time_kernels as K
from planning.grid import Grid

__all__ = ["TimePlan", "space_time_astar", "sipp", "unsafe_from_discs", "TICKS_STRAIGHT", "TICKS_DIAGONAL"]

TICKS_STRAIGHT, TICKS_DIAGONAL = 2, 3


@dataclass(frozen=True)
class TimePlan:
    """A search's answer: ``arrival`` (ticks, None when the goal cannot be reached by ``t_max``),
    states ``expanded``, and ``path`` (m, 3) of (tick, row, col), the start at tick 0."""

    arrival: int | None
    expanded: int
    path: np.ndarray


def unsafe_from_discs(grid: Grid, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """The (T + 1, rows, cols) unsafe mask of discs: cell (r, c) is unsafe at tick t when its centre
    lies within ``radii[t, j]`` of ``centers[t, j]`` for some disc j, or the grid occupies it.

    Parameters
    ----------
    centers : (T + 1, n, 2) float
        Disc centres (row, col) in cells, per tick.
    radii : (T + 1, n) float
        Their radii in cells (a forecast's spread grows them).
    """
    centers = np.ascontiguousarray(centers, dtype=float)
    radii = np.ascontiguousarray(radii, dtype=float)
    if centers.ndim != 3 or centers.shape[2] != 2 or radii.shape != centers.shape[:2]:
        raise ValueError(f"centers must be (T + 1, n, 2) and radii (T + 1, n), got {centers.shape} and {radii.shape}")
    if not (np.all(np.isfinite(centers)) and np.all(np.isfinite(radii))):
        raise ValueError("disc centres and radii must be finite")
    unsafe = np.zeros((centers.shape[0], grid.rows, grid.cols), bool)
    K.raster_discs(centers, radii, unsafe)
    return unsafe | grid.occupied[None]


def _args(grid: Grid, unsafe: np.ndarray, start: Iterable[int], goal: Iterable[int], t_max: int | None):
    s, g = grid.check_cell(start, "start"), grid.check_cell(goal, "goal")
    unsafe = np.ascontiguousarray(unsafe, dtype=bool)
    if unsafe.ndim != 3 or unsafe.shape[1:] != grid.shape or unsafe.shape[0] < 1:
        raise ValueError(f"unsafe must be (T + 1, {grid.rows}, {grid.cols}) bool, got shape {unsafe.shape}")
    horizon = unsafe.shape[0] - 1
    t_max = horizon + 2 * TICKS_DIAGONAL * (grid.rows + grid.cols) if t_max is None else int(t_max)
    if t_max < 0:
        raise ValueError(f"t_max must be a non-negative number of ticks, got {t_max}")
    unsafe = unsafe | grid.occupied[None]
    return grid.allowed, unsafe, s[0] * grid.cols + s[1], g[0] * grid.cols + g[1], t_max


def space_time_astar(grid: Grid, unsafe: np.ndarray, start: Iterable[int], goal: Iterable[int],
                     t_max: int | None = None) -> TimePlan:
    """The earliest arrival by A* over (cell, tick) (default ``t_max``: the horizon plus a slow
    crossing of the grid)."""
    arrival, expanded, path = K.space_time_astar(*_args(grid, unsafe, start, goal, t_max))
    return TimePlan(None if arrival < 0 else int(arrival), int(expanded), path)


def sipp(grid: Grid, unsafe: np.ndarray, start: Iterable[int], goal: Iterable[int],
         t_max: int | None = None) -> TimePlan:
    """The earliest arrival by SIPP over (cell, safe interval) states; the same model as
    :func:`space_time_astar`."""
    arrival, expanded, path = K.sipp(*_args(grid, unsafe, start, goal, t_max))
    return TimePlan(None if arrival < 0 else int(arrival), int(expanded), path)
