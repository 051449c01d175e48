"""A planner's path checked before it is flown: :func:`check_plan` says what is wrong with it, or None.

``planning.grid.check_path`` has already made the answer a (k, 2) integer
array of cells inside the grid (a malformed answer is the planner's fault,
outcome "error"). What it cannot say is whether the cells make a way the
vehicle may fly, on the grid the planner was given:

- it starts at the start the planner was given (the vehicle's cell, or the
  nearest free one);
- every step is one king move (8-adjacent, never standing still), and a
  diagonal keeps the grid's corner rule (no corner cut where the grid
  forbids it: both orthogonal neighbours free, planning/grid.py);
- every cell is free;
- it ends at the goal cell. The flight joins the path's end to the goal
  point (sim/decide/plan.py), so a path that stops short would be joined to
  the goal by a straight segment nobody checked; it is refused instead,
  saying whether that segment would even be clear (``segment_clear``).

An invalid plan is logged (decision ``invalid``, the text as its ``why``) and
not flown (sim/decide/policy.py). No PyBullet: plain grids.
"""

from __future__ import annotations

import numpy as np

from planning.grid import Cell, Grid
from planning.smoothing import segment_clear

__all__ = ["check_plan"]


def _cell(p: np.ndarray) -> Cell:
    return (int(p[0]), int(p[1]))


def check_plan(path: np.ndarray, grid: Grid, start: Cell, goal: Cell, corner_cut: bool | None = None) -> str | None:
    """Why ``path`` is not a plan to fly from ``start`` to ``goal`` on ``grid``, or None when it is one.

    Parameters
    ----------
    path : ndarray of int, shape (k, 2)
        The planner's cells (row, col), in order, as ``check_path`` returns them.
    grid : Grid
        The grid it was planned on.
    start, goal : (row, col)
        The start and the goal the planner was given.
    corner_cut : bool, optional
        Whether a diagonal may pass an occupied orthogonal neighbour; default the grid's rule.

    Returns
    -------
    str or None
        The first thing wrong, in words ("step 4 jumps from (3, 5) to (3, 7)"), walking the
        path from its start; None for a valid plan.
    """
    p = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    cut = grid.corner_cutting if corner_cut is None else bool(corner_cut)
    occ = grid.occupied
    if len(p) == 0:
        return "it holds no cell"
    if _cell(p[0]) != tuple(start):
        return f"it starts at {_cell(p[0])}, not at the vehicle's cell {tuple(start)}"
    why = _first_fault(p, occ, cut)
    if why is not None:
        return why
    end = _cell(p[-1])
    if end != tuple(goal):
        way = ("the segment on to the goal is clear, but the plan must reach it"
               if segment_clear(occ, end[0], end[1], int(goal[0]), int(goal[1]))
               else "the segment on to the goal crosses occupied cells")
        return f"it ends at {end}, not at the goal cell {tuple(goal)} ({way})"
    return None


def _first_fault(p: np.ndarray, occ: np.ndarray, corner_cut: bool) -> str | None:
    """The first occupied cell, jump, standstill or corner cut along ``p`` (k, 2), in words, or None."""
    taken = occ[p[:, 0], p[:, 1]]
    d = np.diff(p, axis=0)
    jump = np.abs(d).max(axis=1, initial=0) > 1
    still = ~d.any(axis=1)
    diagonal = (d[:, 0] != 0) & (d[:, 1] != 0) & ~jump
    corner = np.zeros(len(d), dtype=bool)
    if not corner_cut and diagonal.any():
        a = p[:-1]
        corner = diagonal & (occ[a[:, 0] + d[:, 0], a[:, 1]] | occ[a[:, 0], a[:, 1] + d[:, 1]])
    # Step i (1-based) goes from cell i - 1 to cell i: its fault comes before cell i's.
    bad_step = jump | still | corner
    steps = np.flatnonzero(bad_step)
    cells = np.flatnonzero(taken)
    first_step = int(steps[0]) + 1 if len(steps) else len(p)
    first_cell = int(cells[0]) if len(cells) else len(p)
    if first_cell < first_step:
        return f"cell {first_cell} {_cell(p[first_cell])} is occupied"
    if first_step == len(p):
        return None
    i = first_step
    a, b = _cell(p[i - 1]), _cell(p[i])
    if jump[i - 1]:
        return f"step {i} jumps from {a} to {b}"
    if still[i - 1]:
        return f"step {i} stays at {a}"
    return f"step {i} cuts the corner from {a} to {b}"
