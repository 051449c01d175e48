"""The planner's turn at a replan: its iterations for the period, under an optional wall budget.

The first replan resets the planner on the grid (``reset(grid, start, goal)``);
later ones hand it the new grid and start (``iterate(grid, start)``, so PDACO
keeps its pheromone) and run the rest of the period's iterations. A budget
stops them early once spent (at least one always runs), and the turn is
marked ``cut``. Simulated time stops meanwhile; the wall time is measured.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from planning.api import Planner
from planning.grid import Grid


@dataclass(frozen=True)
class PlannerTurn:
    """One replan's planning: best path (n, 2) or None, its length (cells, inf if none),
    iterations run, wall seconds, and whether the budget cut it short."""

    cells: np.ndarray | None
    length: float
    iterations: int
    seconds: float
    cut: bool


def check_budget(budget: Any) -> float | None:
    """``budget`` as positive finite seconds, or None; ValueError otherwise."""
    if budget is None:
        return None
    if isinstance(budget, bool) or not isinstance(budget, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(budget) and budget > 0):
        raise ValueError(f"replan_budget must be a positive number of seconds or None, got {budget!r}")
    return float(budget)


class Replanner:
    """Runs ``planner`` for ``iterations`` per replan, within ``budget`` wall seconds (None: no limit)."""

    def __init__(self, planner: Planner, iterations: int, budget: float | None = None):
        if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
            raise ValueError(f"iterations per period must be an integer of at least 1, got {iterations!r}")
        self.planner = planner
        self.iterations = int(iterations)
        self.budget = check_budget(budget)
        self._started = False

    def turn(self, grid: Grid, start: tuple[int, int], goal: tuple[int, int]) -> PlannerTurn:
        """Plan on ``grid`` from ``start`` to ``goal`` (cells); nothing runs while the goal is occupied."""
        planner = self.planner
        t0 = time.perf_counter()
        length, n, cut = math.inf, 0, False
        if not grid.occupied[goal]:
            if not self._started:
                planner.reset(grid, start, goal)
                self._started = True
                planner.iterate()
            else:
                planner.iterate(grid, start)
            n = 1
            while n < self.iterations:
                if self.budget is not None and time.perf_counter() - t0 >= self.budget:
                    cut = True
                    break
                planner.iterate()
                n += 1
            length = planner.best_length
        seconds = time.perf_counter() - t0
        return PlannerTurn(planner.best, length, n, seconds, cut)
