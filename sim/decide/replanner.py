"""The planner's turn at a replan: its iterations for the period, under an optional wall budget and a hard limit.

The first replan resets the planner on the grid (``reset(grid, start, goal)``);
later ones hand it the new grid and start (``iterate(grid, start)``, so PDACO
keeps its pheromone) and run the rest of the period's iterations. A budget
stops them early once spent (at least one always runs), and the turn is
marked ``cut``. Simulated time stops meanwhile; the wall time is measured.

The turn runs on the planner's own thread (sim/decide/planner_guard.py):
what the planner raises, or a best path or length the protocol does not
allow, is a :class:`~sim.decide.planner_guard.PlannerFault`; a turn still
running at the replan limit is abandoned (the turn says ``abandoned``), and
while it runs on, later turns call nothing (``busy``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from planning.api import Planner
from planning.grid import Grid, check_path
from sim.decide.planner_guard import PlannerFault, PlannerWorker

#: A turn's ``abandoned``: it ran past the limit, or the planner still ran an abandoned one.
ABANDONED, BUSY = "abandoned", "busy"


@dataclass(frozen=True)
class PlannerTurn:
    """One replan's planning: best path (n, 2) or None, its length (cells, inf if none),
    iterations run, wall seconds, whether the budget cut it short, "" or why the
    planner gave no answer (:data:`ABANDONED`, :data:`BUSY`), the work units
    its iterations did (``Planner.work_unit``; the latency model's count), and for a
    planner that plans in time the seconds (n,) waited in each cell of the path (else None)."""

    cells: np.ndarray | None
    length: float
    iterations: int
    seconds: float
    cut: bool
    abandoned: str = ""
    work: float = 0.0
    waits: np.ndarray | None = None


def checked_waits(waits: Any, cells: np.ndarray | None) -> np.ndarray | None:
    """A timed planner's ``best_waits`` for its path ``cells`` (n, 2): (n,) finite seconds, none negative."""
    if cells is None:
        return None
    if not isinstance(waits, np.ndarray) or waits.shape != (len(cells),) or not np.all(np.isfinite(waits)) \
            or np.any(waits < 0):
        raise ValueError(f"best_waits must be {len(cells)} finite non-negative seconds, one per cell of best, got "
                         f"{getattr(waits, 'shape', type(waits).__name__)}")
    return waits.astype(float)


def check_budget(budget: Any) -> float | None:
    """``budget`` as positive finite seconds, or None; ValueError otherwise."""
    if budget is None:
        return None
    if isinstance(budget, bool) or not isinstance(budget, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(budget) and budget > 0):
        raise ValueError(f"replan_budget must be a positive number of seconds or None, got {budget!r}")
    return float(budget)


def checked_length(length: Any, has_path: bool) -> float:
    """A planner's ``best_length`` as a float: a number, not NaN, not negative, finite with a path."""
    ok = not isinstance(length, bool) and isinstance(length, (int, float, np.integer, np.floating))
    if not (ok and not math.isnan(length) and length >= 0 and (math.isfinite(length) or not has_path)):
        raise ValueError(f"best_length must be a non-negative number of cells (finite with a path, inf without), "
                         f"got {length!r}")
    return float(length)


class Replanner:
    """Runs ``planner`` for ``iterations`` per replan, within ``budget`` wall seconds (None: no limit),
    abandoning a turn that runs past ``limit`` wall seconds (None: waits as long as it takes)."""

    def __init__(self, planner: Planner, iterations: int, budget: float | None = None, limit: float | None = None):
        if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
            raise ValueError(f"iterations per period must be an integer of at least 1, got {iterations!r}")
        self.planner = planner
        self.iterations = int(iterations)
        self.budget = check_budget(budget)
        self.worker = PlannerWorker(planner.name, limit)
        self._started = False
        self._stage = "reset"
        self._fault: PlannerFault | None = None

    @property
    def limit(self) -> float | None:
        """Wall seconds a turn may run before it is abandoned."""
        return self.worker.limit

    def warm(self, warm_up: Callable[[], None]) -> bool:
        """Run the planner's warm-up on its thread: True when done in time. A fault is kept and
        raised by the first :meth:`turn` (the flight ends there, with its log)."""
        try:
            return self.worker.call(warm_up, where="warm-up")[0]
        except PlannerFault as fault:
            self._fault = fault
            return False

    def turn(self, grid: Grid, start: tuple[int, int], goal: tuple[int, int], forecast: Any = None) -> PlannerTurn:
        """Plan on ``grid`` from ``start`` to ``goal`` (cells); nothing runs while the goal is occupied.
        A ``forecast`` (planning.forecast.Forecast) is handed to a planner that reads one first.

        Raises
        ------
        PlannerFault
            The planner raised, answered with a malformed path or length, or failed earlier.
        """
        if self._fault is not None:
            raise self._fault
        if self.worker.busy:
            return PlannerTurn(None, math.inf, 0, 0.0, False, BUSY)
        if forecast is not None and self.planner.reads_forecast:
            self.planner.forecast = forecast
        t0 = time.perf_counter()
        done, turn = self.worker.call(self._turn, grid, start, goal, where=lambda: self._stage)
        if not done:
            return PlannerTurn(None, math.inf, 0, time.perf_counter() - t0, False, ABANDONED)
        return turn

    def close(self) -> None:
        """Let the planner's thread end."""
        self.worker.close()

    def _turn(self, grid: Grid, start: tuple[int, int], goal: tuple[int, int]) -> PlannerTurn:
        """The turn itself, on the planner's thread."""
        planner = self.planner
        t0 = time.perf_counter()
        length, n, cut = math.inf, 0, False
        work0 = planner.work_done
        if not grid.occupied[goal]:
            if not self._started:
                self._stage = "reset"
                planner.reset(grid, start, goal)
                self._started = True
                self._stage = "iterate"
                planner.iterate()
            else:
                self._stage = "iterate"
                planner.iterate(grid, start)
            n = 1
            while n < self.iterations:
                if self.budget is not None and time.perf_counter() - t0 >= self.budget:
                    cut = True
                    break
                planner.iterate()
                n += 1
            self._stage = "best_length"
            length = checked_length(planner.best_length, planner.best is not None)
        self._stage = "best"
        best = planner.best
        cells = None if best is None else check_path(best, grid.shape, "best")
        waits = None
        if planner.plans_in_time:
            self._stage = "best_waits"
            waits = checked_waits(planner.best_waits, cells)
        seconds = time.perf_counter() - t0
        return PlannerTurn(cells, length, n, seconds, cut, work=float(planner.work_done - work0), waits=waits)
