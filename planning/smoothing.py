"""Turning a cell path into few waypoints: line-of-sight pruning.

A waypoint is dropped when the straight segment between its neighbours
touches only free cells (a conservative supercover test, corners included),
so the pruned polyline never crosses an occupied cell.
"""

from __future__ import annotations

import numpy as np

from planning import _smoothing_kernels as K
from planning.grid import Grid


def line_of_sight(grid: Grid, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether the segment between the centres of cells ``a`` and ``b`` touches only free cells."""
    for cell, name in ((a, "a"), (b, "b")):
        if not grid.in_bounds(cell):
            raise ValueError(f"cell {name}={tuple(cell)} is outside the {grid.rows} x {grid.cols} grid")
    return bool(K.line_of_sight(grid.occupied, int(a[0]), int(a[1]), int(b[0]), int(b[1])))


def segment_clear(occupied: np.ndarray, r0: int, c0: int, r1: int, c1: int) -> bool:
    """:func:`line_of_sight` between cells (r0, c0) and (r1, c1) of a raw (rows, cols) bool
    occupancy, the cells not checked (the flight's per-replan checks of its plan)."""
    return bool(K.line_of_sight(occupied, r0, c0, r1, c1))


def prune(grid: Grid, path: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight pruning of a cell path.

    Parameters
    ----------
    grid : Grid
    path : ndarray of int, shape (k, 2)
        Cells (row, col), first and last kept.

    Returns
    -------
    ndarray of int, shape (m, 2), m <= k
        A subsequence of ``path`` whose consecutive cells see each other.
    """
    p = np.ascontiguousarray(path, dtype=np.int64).reshape(-1, 2)
    if len(p) <= 2:
        return p.copy()
    if not (grid.in_bounds(p.min(axis=0)) and grid.in_bounds(p.max(axis=0))):
        raise ValueError("path leaves the grid")
    return p[np.asarray(K.prune_kernel(grid.occupied, p))]
