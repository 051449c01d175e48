"""Planners that fly at danger on purpose: what the shield (sim/decide/safety.py) is measured under.

Arrival is not asked of them; contact is what benchmarks/shield_adversaries.py
counts. Each answers every replan (one-shot) and knows only the grid, as any
planner does:

- :class:`StraightThrough` answers the straight line of cells from the start to
  the goal, through whatever stands on it. The flight's plan check
  (sim/decide/plan_check.py) refuses such a plan when a cell on it is
  occupied; the vehicle then holds where it is (a plan it may fly it never gets).
- :class:`RandomWalk` wanders: a random walk of free cells (seeded by the
  planner's generator), then the shortest way from where it ended to the
  goal. A valid plan, turning at random, replaced every period.
- :class:`ChaseNearest` aims at the nearest mover: the cell nearest the
  start that was free at its last answer and is occupied now (a threat came
  there), reached by the free cell beside it, and from there the shortest way
  to the goal. A valid plan on the grid it was given, laid against a moving
  threat.

Fly one with ``python -m sim.run --planner benchmarks.adversary_planners:NAME``.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Any

import numpy as np
from scipy import ndimage

from planning.api import Planner
from planning.grid import Grid
from planning.search import astar

__all__ = ["StraightThrough", "RandomWalk", "ChaseNearest"]

_KING = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.int64)


def _line(a: tuple[int, int], b: tuple[int, int]) -> np.ndarray:
    """(k, 2) cells of the 8-connected straight line from ``a`` to ``b`` (both included)."""
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1]))
    if n == 0:
        return np.array([a], dtype=np.int64)
    s = np.linspace(0.0, 1.0, n + 1)
    cells = np.rint(np.outer(1 - s, a) + np.outer(s, b)).astype(np.int64)
    return cells


def _join(first: np.ndarray | None, second: np.ndarray | None) -> np.ndarray | None:
    if first is None or second is None:
        return None
    return np.concatenate([first, second[1:]])


class _Adversary(Planner):
    one_shot = True

    @classmethod
    def warm_up(cls, **params: Any) -> None:
        """A* on a free 6 x 6 grid (the kernels these build on)."""
        astar(Grid(np.zeros((6, 6), dtype=bool)), (0, 0), (5, 5))

    def _reset(self) -> None:
        self._answer: np.ndarray | None = None

    def _iterate(self) -> np.ndarray | None:
        self._answer = self._plan()
        return self._answer

    def _path(self) -> np.ndarray:
        if self._answer is None:
            return np.array([self.start], dtype=np.int64)
        return self._answer

    @abstractmethod
    def _plan(self) -> np.ndarray | None:
        """This adversary's answer to the replan: cells (k, 2), or None for none."""


class StraightThrough(_Adversary):
    """The straight line of cells from the start to the goal, through anything."""

    name = "straight-through"

    def _plan(self) -> np.ndarray | None:
        return _line(tuple(self.start), tuple(self.goal))


class RandomWalk(_Adversary):
    """A random walk of ``steps`` free cells, then the shortest way to the goal."""

    name = "random-walk"
    steps = 12

    def _plan(self) -> np.ndarray | None:
        occ = self.grid.occupied
        rows, cols = occ.shape
        here = np.array(self.start, dtype=np.int64)
        walk = [here.copy()]
        for _ in range(self.steps):
            nxt = here + _KING
            ok = (nxt[:, 0] >= 0) & (nxt[:, 0] < rows) & (nxt[:, 1] >= 0) & (nxt[:, 1] < cols)
            nxt = nxt[ok]
            nxt = nxt[~occ[nxt[:, 0], nxt[:, 1]]]
            # a diagonal only where both orthogonal neighbours are free (the grid's corner rule)
            side = ~occ[nxt[:, 0], here[1]] & ~occ[here[0], nxt[:, 1]]
            nxt = nxt[side | (nxt[:, 0] == here[0]) | (nxt[:, 1] == here[1])]
            if not len(nxt):
                break
            here = nxt[int(self.rng.integers(len(nxt)))]
            walk.append(here.copy())
        rest = astar(self.grid, tuple(int(x) for x in here), self.goal)[0]
        return _join(np.array(walk, dtype=np.int64), rest)


class ChaseNearest(_Adversary):
    """Through the free cell beside the nearest newly occupied cell (a mover), then to the goal."""

    name = "chase-nearest"

    def _reset(self) -> None:
        super()._reset()
        if not hasattr(self, "_before"):
            self._before: np.ndarray | None = None

    def _plan(self) -> np.ndarray | None:
        occ = self.grid.occupied
        before, self._before = self._before, occ.copy()
        if before is None or before.shape != occ.shape:
            return astar(self.grid, self.start, self.goal)[0]
        came = occ & ~before
        if not came.any():
            return astar(self.grid, self.start, self.goal)[0]
        r, c = np.nonzero(came)
        i = int(np.argmin((r - self.start[0]) ** 2 + (c - self.start[1]) ** 2))
        # the free cell nearest that one
        _, idx = ndimage.distance_transform_edt(occ, return_indices=True)
        aim = (int(idx[0][r[i], c[i]]), int(idx[1][r[i], c[i]]))
        return _join(astar(self.grid, self.start, aim)[0], astar(self.grid, aim, self.goal)[0])
