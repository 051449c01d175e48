"""The planner protocol every method answers, and ``solve()`` around it.

Protocol (docs/architecture.md):

- ``reset(grid, start, goal)`` starts a new problem and forgets everything.
- ``iterate(grid=None, start=None)`` runs one iteration. Handing a new grid
  (the environment changed) or a new start (the vehicle moved) keeps the
  planner's learnt state (pheromone, Q-table, swarm, search tree) and starts
  a new change period. It returns the length of the best path this
  iteration produced (``inf`` if none).
- ``best`` is the best valid path since the last change, shape (k, 2), or
  None; ``best_length`` its length in cells (``inf`` if none).

One iteration is what Table 1 times: one colony pass for ACO/PDACO, one
swarm update for PSO, one episode for Q-learning, one tree batch for RRT,
one search or repair for A*/D* Lite.
"""

from __future__ import annotations

import importlib
import inspect
from abc import ABC, abstractmethod
import time
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from planning._params import check_int, check_seed
from planning.grid import Cell, Grid, is_valid_path, path_length

#: Most iterations ``solve()`` runs (its per-iteration records are preallocated).
MAX_ITERATIONS = 1_000_000

#: name -> "module:Class". Imported lazily so a planner's numba kernels
#: compile only when it is used.
PLANNERS: dict[str, str] = {
    "aco": "planning.colony:ACOPlanner",
    "pdaco": "planning.colony:PDACOPlanner",
    "astar": "planning.search:AStarPlanner",
    "dijkstra": "planning.search:DijkstraPlanner",
    "dstar-lite": "planning.search:DStarLitePlanner",
    "pso": "planning.pso:PSOPlanner",
    "qlearning": "planning.qlearning:QLearningPlanner",
    "rrt": "planning.rrt:RRTPlanner",
    "pdaco-plus": "planning.colony:PDACOPlusPlanner",
    "theta-star": "planning.theta_star:ThetaStarPlanner",
}


class Planner(ABC):
    """Base class that keeps the protocol's bookkeeping.

    Subclasses implement ``_reset()``, ``_iterate() -> path or None`` and
    optionally ``_changed(old_grid)`` (called after ``grid``/``start``
    changed, before the next ``_iterate``).

    Attributes
    ----------
    grid : Grid
    start, goal : tuple of int
        Cells ``(row, col)``.
    period_iteration : int
        Iterations run since the last change (0 right after it).
    """

    name = "planner"

    def __init__(self, seed: int | np.random.Generator | None = 0):
        self.rng = np.random.default_rng(check_seed(seed, owner=self.name))
        self.grid: Grid | None = None
        self.start: Cell = (0, 0)
        self.goal: Cell = (0, 0)
        self.best: np.ndarray | None = None
        self.best_length = float("inf")
        self.period_iteration = 0

    # -- protocol -----------------------------------------------------------
    def reset(self, grid: Grid, start: Iterable[int], goal: Iterable[int]) -> None:
        """Start a new problem on ``grid`` from ``start`` to ``goal`` (cells)."""
        if not isinstance(grid, Grid):
            raise ValueError(f"grid must be a planning.grid.Grid, got {type(grid).__name__}")
        self.grid = grid
        self.start = grid.check_cell(start, "start")
        self.goal = grid.check_cell(goal, "goal")
        self.best, self.best_length = None, float("inf")
        self.period_iteration = 0
        self._reset()

    def iterate(self, grid: Grid | None = None, start: Iterable[int] | None = None) -> float:
        """Run one iteration; see the module docstring. Returns a length in cells."""
        if self.grid is None:
            raise RuntimeError("call reset(grid, start, goal) before iterate()")
        changed = False
        old = self.grid
        if grid is not None and not isinstance(grid, Grid):
            raise ValueError(f"grid must be a planning.grid.Grid or None, got {type(grid).__name__}")
        if grid is not None and grid is not self.grid:
            if grid.shape != self.grid.shape:
                raise ValueError(
                    f"new grid has shape {grid.shape} but the problem has {self.grid.shape}; "
                    "call reset() for a different map"
                )
            if grid != self.grid:
                changed = True
            self.grid = grid
        if start is not None:
            s = self.grid.check_cell(start, "start")
            changed |= s != self.start
            self.start = s
        else:
            self.grid.check_cell(self.start, "start")
        self.grid.check_cell(self.goal, "goal")
        if changed:
            self.period_iteration = 0
            self.best, self.best_length = None, float("inf")
            self._changed(old)
        path = self._iterate()
        self.period_iteration += 1
        if path is None:
            return float("inf")
        path = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        length = path_length(path)
        if length < self.best_length:
            self.best, self.best_length = path, length
        return length

    # -- to override -------------------------------------------------------
    @abstractmethod
    def _reset(self) -> None:
        """Hook: prepare learnt state for a new problem."""

    @abstractmethod
    def _iterate(self) -> np.ndarray | None:
        """Hook: one iteration; return its best path, shape (k, 2), or None."""

    def _changed(self, old_grid: Grid) -> None:
        """Hook: the grid or start changed; learnt state is kept by default."""


def make_planner(name: str, seed: int | np.random.Generator | None = 0, **params: Any) -> Planner:
    """Build a planner by name (see :data:`PLANNERS`) with its parameters.

    Raises
    ------
    ValueError
        For an unknown name, listing the known ones.
    """
    key = name.lower().replace("_", "-") if isinstance(name, str) else None
    if key not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; choose one of {', '.join(sorted(PLANNERS))}")
    module, cls = PLANNERS[key].split(":")
    planner_class = getattr(importlib.import_module(module), cls)
    check_params(planner_class, params, key)
    return planner_class(seed=seed, **params)


def check_params(planner_class: type, params: dict, name: str = "") -> None:
    """Refuse a keyword the planner's constructor does not take, listing those it does.

    (Planners with ``**params`` check their own names.) The values are the
    constructor's to check.
    """
    sig = inspect.signature(planner_class.__init__)
    if any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
        return
    known = [p for p in sig.parameters if p not in ("self", "seed")]
    bad = sorted(str(k) for k in params if k not in known)
    if bad:
        takes = f"known parameters: {', '.join(known)}" if known else "it takes no parameters"
        raise ValueError(f"{name or planner_class.__name__}: unknown parameter {bad[0]!r}; {takes}")


@dataclass
class PlanResult:
    """What ``solve()`` returns.

    Attributes
    ----------
    path : ndarray of int, shape (k, 2)
        Best path, cells (row, col); shape (0, 2) if none was found.
    length : float
        Its length in cells (inf if none).
    success : bool
    best_lengths : ndarray, shape (iterations,)
        Best length so far after each iteration (cells, inf before a path).
    iteration_lengths : ndarray, shape (iterations,)
        Length of the best path of each iteration alone (cells, inf if none).
    iteration_seconds : ndarray, shape (iterations,)
        Wall time of each iteration (seconds).
    """

    path: np.ndarray
    length: float
    success: bool
    best_lengths: np.ndarray
    iteration_lengths: np.ndarray
    iteration_seconds: np.ndarray
    planner: str = ""


def solve(
    name: str,
    grid: Grid,
    start: Iterable[int],
    goal: Iterable[int],
    iterations: int = 100,
    seed: int | np.random.Generator | None = 0,
    **params: Any,
) -> PlanResult:
    """Plan on a static grid for ``iterations`` iterations (an integer in [1, 10**6]).

    Raises
    ------
    ValueError
        For an unknown planner or parameter, a bad value, cell or iteration count.
    """
    iterations = check_int("iterations", iterations, 1, MAX_ITERATIONS)
    planner = make_planner(name, seed=seed, **params)
    planner.reset(grid, start, goal)
    best = np.empty(iterations)
    per = np.empty(iterations)
    secs = np.empty(iterations)
    for i in range(iterations):
        t0 = time.perf_counter()
        per[i] = planner.iterate()
        secs[i] = time.perf_counter() - t0
        best[i] = planner.best_length
    path = planner.best if planner.best is not None else np.empty((0, 2), dtype=np.int64)
    ok = planner.best is not None and is_valid_path(grid, path, planner.start, planner.goal)
    return PlanResult(path, planner.best_length, bool(ok), best, per, secs, planner=name)
