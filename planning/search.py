"""The optimal reference the paper lacks: A*, Dijkstra and D* Lite.

- :func:`astar` (octile heuristic, admissible and consistent on the
  8-connected grid) and :func:`dijkstra` return an optimal path.
- :func:`cost_to_go` is Dijkstra from the goal over every cell.
- :class:`DStarLite` is Koenig and Likhachev's D* Lite (2002, the optimised
  version of their Fig. 4). It searches from the goal to the start and,
  after cells change or the start moves, repairs its solution instead of
  searching again.

Lengths and costs are in cells (a diagonal costs sqrt(2)).
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from planning import _search_kernels as K
from planning.api import Planner
from planning.grid import Cell, Grid, octile


def _flat(grid: Grid, cell: Cell) -> int:
    return int(cell[0]) * grid.cols + int(cell[1])


def astar(grid: Grid, start: Iterable[int], goal: Iterable[int]) -> tuple[np.ndarray | None, float]:
    """Optimal path by A*.

    Returns
    -------
    path : ndarray of int, shape (k, 2), or None if the goal is unreachable
    length : float
        Cells; inf if unreachable.
    """
    s, g = grid.check_cell(start, "start"), grid.check_cell(goal, "goal")
    path, length = K.astar_kernel(grid.allowed, _flat(grid, s), _flat(grid, g), True)
    return (path if len(path) else None), float(length)


def dijkstra(grid: Grid, start: Iterable[int], goal: Iterable[int]) -> tuple[np.ndarray | None, float]:
    """Optimal path by Dijkstra's algorithm (A* without a heuristic); as :func:`astar`."""
    s, g = grid.check_cell(start, "start"), grid.check_cell(goal, "goal")
    path, length = K.astar_kernel(grid.allowed, _flat(grid, s), _flat(grid, g), False)
    return (path if len(path) else None), float(length)


def cost_to_go(grid: Grid, goal: Iterable[int]) -> np.ndarray:
    """Optimal cost from every cell to ``goal``: (rows, cols) float, inf where cut off."""
    g = grid.check_cell(goal, "goal")
    return K.cost_to_go_kernel(grid.allowed, grid.occupied, _flat(grid, g))


class DStarLite:
    """Incremental shortest paths from a moving start to a fixed goal.

    Parameters
    ----------
    grid : Grid
    start, goal : (row, col)

    Attributes
    ----------
    expanded : int
        Vertices expanded by the last :meth:`plan` call (a repair is cheap
        when this is small).
    """

    def __init__(self, grid: Grid, start: Iterable[int], goal: Iterable[int]):
        self.grid = grid
        self.start = grid.check_cell(start, "start")
        self.goal = grid.check_cell(goal, "goal")
        n = grid.rows * grid.cols
        self._g = np.full(n, np.inf)
        self._rhs = np.full(n, np.inf)
        self._inq = np.zeros(n, dtype=bool)
        self._qk1 = np.zeros(n)
        self._qk2 = np.zeros(n)
        self._k1 = np.empty(4 * n + 16)
        self._k2 = np.empty(4 * n + 16)
        self._val = np.empty(4 * n + 16, dtype=np.int64)
        self._size = np.zeros(1, dtype=np.int64)
        self._km = 0.0
        self._last = self.start
        gi = _flat(grid, self.goal)
        self._rhs[gi] = 0.0
        self._inq[gi] = True
        self._qk1[gi] = octile(self.start, self.goal)
        self._qk2[gi] = 0.0
        self._qk1[gi] = np.floor(self._qk1[gi] * 1e9 + 0.5)  # keys are in units of 1e-9 cells
        self._k1[0], self._k2[0], self._val[0] = self._qk1[gi], 0.0, gi
        self._size[0] = 1
        self.expanded = 0
        self._dirty = True

    def _reserve(self, extra: int) -> None:
        """Grow the heap arrays so that ``extra`` more entries fit."""
        need = int(self._size[0]) + extra
        if need <= len(self._k1):
            return
        cap = max(need, 2 * len(self._k1))
        for name in ("_k1", "_k2", "_val"):
            old = getattr(self, name)
            new = np.empty(cap, dtype=old.dtype)
            new[: len(old)] = old
            setattr(self, name, new)

    def update(self, grid: Grid | None = None, start: Iterable[int] | None = None) -> None:
        """Take a changed grid and/or a new start; the next :meth:`plan` repairs."""
        if start is not None:
            s = (grid or self.grid).check_cell(start, "start")
            if s != self.start:
                self._km += octile(self._last, s)
                self._last = s
                self.start = s
                self._dirty = True
        if grid is not None and grid is not self.grid:
            if grid.shape != self.grid.shape:
                raise ValueError(f"grid shape changed from {self.grid.shape} to {grid.shape}; make a new DStarLite")
            if grid.corner_cutting != self.grid.corner_cutting:
                raise ValueError("the corner rule changed; make a new DStarLite")
            grid.check_cell(self.goal, "goal")
            changed = np.flatnonzero(grid.occupied != self.grid.occupied).astype(np.int64)
            self.grid = grid
            if len(changed):
                s = _flat(grid, self.start)
                self._reserve(9 * len(changed) + 16)
                K.dsl_repair(
                    grid.allowed, grid.occupied, self._g, self._rhs, self._inq, self._qk1, self._qk2,
                    self._k1, self._k2, self._val, self._size, s, self._km, _flat(grid, self.goal), changed,
                )
                self._dirty = True

    def plan(self) -> tuple[np.ndarray | None, float]:
        """Repair (or compute) and return the optimal path and its length (cells)."""
        s = _flat(self.grid, self.start)
        if self._dirty:
            self.expanded = 0
            while True:
                n, done = K.dsl_compute(
                    self.grid.allowed, self.grid.occupied, self._g, self._rhs, self._inq, self._qk1, self._qk2,
                    self._k1, self._k2, self._val, self._size, s, self._km,
                )
                self.expanded += n
                if done:
                    break
                self._reserve(len(self._k1))  # double, then resume
            self._dirty = False
        else:
            self.expanded = 0
        path = K.dsl_extract(self.grid.allowed, self.grid.occupied, self._g, self._rhs, s, _flat(self.grid, self.goal), self.grid.cols)
        if len(path) == 0:
            return None, float("inf")
        return path, float(self._rhs[s])


# -- planners under the protocol ---------------------------------------------
class AStarPlanner(Planner):
    """A* as a planner: every iteration is one full search (deterministic)."""

    name = "astar"
    aliases = ("a*",)
    label = "A*"
    colour = "tab:cyan"
    one_shot = True
    #: The kernel does not count its expansions: the free cells bound them (a full search's count).
    work_unit = "free cell"
    work_seconds = 2.8e-8

    def _reset(self) -> None:
        pass

    def _iterate(self) -> np.ndarray | None:
        return astar(self.grid, self.start, self.goal)[0]

    def _work(self) -> float:
        return float(self.grid.occupied.size - np.count_nonzero(self.grid.occupied))


class DijkstraPlanner(AStarPlanner):
    """Dijkstra as a planner: every iteration is one full search."""

    name = "dijkstra"
    label = "Dijkstra"
    colour = "tab:olive"
    work_seconds = 7.7e-8  # with no heuristic it expands more of the free cells than A*

    def _iterate(self) -> np.ndarray | None:
        return dijkstra(self.grid, self.start, self.goal)[0]


class DStarLitePlanner(Planner):
    """D* Lite as a planner: the first iteration searches, later ones repair."""

    name = "dstar-lite"
    aliases = ("d*-lite", "d*lite", "dstarlite")
    label = "D* Lite"
    colour = "tab:pink"
    one_shot = True
    work_unit = "node expansion"
    work_seconds = 2.4e-6

    def __init__(self, seed: int | np.random.Generator | None = 0, **params):
        super().__init__(seed, **params)
        self.dstar: DStarLite | None = None

    def _reset(self) -> None:
        self.dstar = DStarLite(self.grid, self.start, self.goal)

    def _changed(self, old_grid: Grid) -> None:
        self.dstar.update(self.grid, self.start)

    def _iterate(self) -> np.ndarray | None:
        return self.dstar.plan()[0]

    def _work(self) -> float:
        return float(max(self.dstar.expanded, 1))  # a plan that repairs nothing still answers
