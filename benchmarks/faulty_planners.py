"""Planners that misbehave, one way each: the cases of benchmarks/fail_well_planners.py and tests/test_planner_faults.py.

Each is :class:`Steady` (A* once per replan, a valid answer) but for one
thing: it raises (an exception, ``SystemExit``, ``KeyboardInterrupt``,
``GeneratorExit``, ``MemoryError``, ...), answers with a path outside the
protocol (NaN, negative or off-grid cells, (k, 3), floats, booleans, empty,
too long), answers with a well-formed path that is no way to fly (through
buildings, jumping, not from the vehicle's cell, short of the goal: not
flown, sim/decide/plan_check.py), sleeps past the replan limit, or hangs. Fly one with
``python -m sim.run --planner benchmarks.faulty_planners:NAME``. Sleeps are
:data:`NAP` seconds unless a class says otherwise; nothing here is random.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import numpy as np

from planning.api import Planner
from planning.grid import Grid
from planning.search import astar

#: Seconds a sleeping planner sleeps (each fault case sets a replan limit well under it).
NAP = 3.0
#: What :class:`GatedWarmUp` waits for.
GATE = threading.Event()


class Steady(Planner):
    """A* once per replan: the well-behaved planner the others depart from."""

    name = "steady"
    one_shot = True

    @classmethod
    def warm_up(cls, **params: Any) -> None:
        """A* on a free 6 x 6 grid (the planner's own code is what the cases fault in, later)."""
        astar(Grid(np.zeros((6, 6), dtype=bool)), (0, 0), (5, 5))

    def _reset(self) -> None:
        self.calls = 0

    def _iterate(self) -> np.ndarray | None:
        self.calls += 1
        return astar(self.grid, self.start, self.goal)[0]

    def _path(self) -> np.ndarray:
        path = astar(self.grid, self.start, self.goal)[0]
        return path if path is not None else np.array([self.start], dtype=np.int64)


# -- it raises -------------------------------------------------------------------------
class RaiseInIterate(Steady):
    """ValueError in every iteration."""

    def _iterate(self) -> np.ndarray | None:
        raise ValueError("boom in iterate")


class RaiseInReset(Steady):
    """KeyError in reset."""

    def _reset(self) -> None:
        raise KeyError("pheromone")


class ExitInIterate(Steady):
    """SystemExit(0) in an iteration."""

    def _iterate(self) -> np.ndarray | None:
        raise SystemExit(0)


class ExitOneInWarmUp(Steady):
    """SystemExit(1) in the warm-up."""

    @classmethod
    def warm_up(cls, **params: Any) -> None:
        raise SystemExit(1)


class InterruptInIterate(Steady):
    """KeyboardInterrupt raised by the planner itself."""

    def _iterate(self) -> np.ndarray | None:
        raise KeyboardInterrupt


class GeneratorExitInIterate(Steady):
    """GeneratorExit in an iteration."""

    def _iterate(self) -> np.ndarray | None:
        raise GeneratorExit


class OwnBaseException(Steady):
    """A BaseException subclass of its own."""

    class Boom(BaseException):
        pass

    def _iterate(self) -> np.ndarray | None:
        raise self.Boom("not an Exception")


class ExitsInConstructor(Steady):
    """SystemExit(5) when built."""

    def __init__(self, *args: Any, **params: Any):
        raise SystemExit(5)


class InterruptsInConstructor(Steady):
    """KeyboardInterrupt when built."""

    def __init__(self, *args: Any, **params: Any):
        raise KeyboardInterrupt


class OutOfMemory(Steady):
    """MemoryError in an iteration."""

    def _iterate(self) -> np.ndarray | None:
        raise MemoryError("cannot allocate the pheromone")


class Recurses(Steady):
    """Recursion without end (RecursionError)."""

    def _iterate(self) -> np.ndarray | None:
        return self._iterate()


class DividesByZero(Steady):
    """ZeroDivisionError from arithmetic."""

    def _iterate(self) -> np.ndarray | None:
        return np.array([[1 // self.calls]])  # calls is 0: no iteration counts them


class StopsIteration(Steady):
    """StopIteration out of an iteration."""

    def _iterate(self) -> np.ndarray | None:
        return next(iter(()))


class AssertsFalse(Steady):
    """AssertionError in an iteration."""

    def _iterate(self) -> np.ndarray | None:
        assert self.calls < 0, "an invariant of its own failed"
        return None


class RaiseOnThirdReplan(Steady):
    """Well for two replans, then RuntimeError."""

    def _iterate(self) -> np.ndarray | None:
        self.calls += 1
        if self.calls == 3:
            raise RuntimeError("third replan")
        return self._path()


class RaiseInWarmUp(Steady):
    """RuntimeError in the warm-up."""

    @classmethod
    def warm_up(cls, **params: Any) -> None:
        raise RuntimeError("kernels failed to compile")


class MutatesGrid(Steady):
    """Writes into the grid it was given (read-only: ValueError)."""

    def _iterate(self) -> np.ndarray | None:
        self.grid.occupied[0, 0] = True
        return self._path()


class BadLength(Steady):
    """A valid path with best_length NaN (overrides iterate)."""

    def iterate(self, grid: Any = None, start: Any = None) -> float:
        super().iterate(grid, start)
        self.best_length = float("nan")
        return self.best_length


class NegativeLength(Steady):
    """A valid path with a negative best_length."""

    def iterate(self, grid: Any = None, start: Any = None) -> float:
        super().iterate(grid, start)
        self.best_length = -1.0
        return self.best_length


class BestIsText(Steady):
    """best set to a string (overrides iterate)."""

    def iterate(self, grid: Any = None, start: Any = None) -> float:
        super().iterate(grid, start)
        self.best = "north-east"
        return self.best_length


class ExitsProcess(Steady):
    """os._exit(7): ends the process at once; no thread can contain it."""

    def _iterate(self) -> np.ndarray | None:
        os._exit(7)


# -- it answers outside the protocol -----------------------------------------------------
class NanPath(Steady):
    """A float path holding NaN."""

    def _iterate(self) -> np.ndarray | None:
        p = self._path().astype(float)
        p[len(p) // 2] = np.nan
        return p


class NegativeCells(Steady):
    """A path through cell (-1, -1)."""

    def _iterate(self) -> np.ndarray | None:
        p = self._path().copy()
        p[len(p) // 2] = -1
        return p


class ThreeColumns(Steady):
    """A (k, 3) path (row, col, 0) of an even number of cells."""

    def _iterate(self) -> np.ndarray | None:
        p = self._path()
        p = p[: len(p) - len(p) % 2] if len(p) > 1 else np.vstack([p, p])
        return np.column_stack([p, np.zeros(len(p), dtype=np.int64)])


class FloatPath(Steady):
    """The right cells as floats, nudged by 0.4 (truncation would take them)."""

    def _iterate(self) -> np.ndarray | None:
        return self._path() + 0.4


class EmptyPath(Steady):
    """A (0, 2) array instead of None."""

    def _iterate(self) -> np.ndarray | None:
        return np.empty((0, 2), dtype=np.int64)


class BoolPath(Steady):
    """A path of booleans."""

    def _iterate(self) -> np.ndarray | None:
        return self._path() > 0


class FlatPath(Steady):
    """The path flattened to (2k,)."""

    def _iterate(self) -> np.ndarray | None:
        return self._path().ravel()


class ObjectPath(Steady):
    """An object array of cells."""

    def _iterate(self) -> np.ndarray | None:
        return np.array([tuple(c) for c in self._path()] + [None], dtype=object)


class WrongGridCells(Steady):
    """Cells of a grid four times as large."""

    def _iterate(self) -> np.ndarray | None:
        return self._path() * 4 + 3


class HugeCells(Steady):
    """A cell at (2**40, 2**40)."""

    def _iterate(self) -> np.ndarray | None:
        p = self._path().copy()
        p[-1] = 2 ** 40
        return p


class HugePath(Steady):
    """A path of more cells than the grid holds (the start repeated)."""

    def _iterate(self) -> np.ndarray | None:
        rows, cols = self.grid.shape
        return np.repeat(self._path()[:1], rows * cols + 1, axis=0)


class ListPath(Steady):
    """A list of (row, col) tuples: taken as the integer array it makes."""

    def _iterate(self) -> np.ndarray | None:
        return [tuple(int(v) for v in c) for c in self._path()]


class Uint8Path(Steady):
    """Unsigned 8-bit cells: integers, taken."""

    def _iterate(self) -> np.ndarray | None:
        return self._path().astype(np.uint8)


class NeverFinds(Steady):
    """best stays None: no path (a planner's honest answer), the vehicle holds."""

    def _iterate(self) -> np.ndarray | None:
        return None


# -- it takes too long -------------------------------------------------------------------
class SleepsInIterate(Steady):
    """Sleeps :data:`NAP` seconds in each iteration, then answers."""

    def _iterate(self) -> np.ndarray | None:
        time.sleep(NAP)
        return self._path()


class SleepsInReset(Steady):
    """Sleeps :data:`NAP` seconds in reset."""

    def _reset(self) -> None:
        time.sleep(NAP)
        self.calls = 0


class SleepsInWarmUp(Steady):
    """Sleeps :data:`NAP` seconds in the warm-up."""

    @classmethod
    def warm_up(cls, **params: Any) -> None:
        time.sleep(NAP)


class GatedWarmUp(Steady):
    """Waits in its warm-up until :data:`GATE` is set (at most 60 s): a test lets it go mid-flight."""

    @classmethod
    def warm_up(cls, **params: Any) -> None:
        GATE.wait(60.0)


class SleepsThenRaises(Steady):
    """Sleeps past the limit, then raises (a late exception)."""

    def _iterate(self) -> np.ndarray | None:
        time.sleep(NAP)
        raise RuntimeError("late failure")


class Hangs(Steady):
    """Never returns from its first iteration (sleeps in a loop)."""

    def _iterate(self) -> np.ndarray | None:
        while True:
            time.sleep(0.05)


class Spins(Steady):
    """Never returns: a pure-Python busy loop (it shares the GIL with the flight)."""

    def _iterate(self) -> np.ndarray | None:
        n = 0
        while True:
            n += 1


# -- it answers with a path that is no way to fly (well-formed: check_path passes) ----------
def straight_cells(a: tuple[int, int], b: tuple[int, int]) -> np.ndarray:
    """The cells (k, 2) of the straight line from ``a`` to ``b``, one king move a step, obstacles or not."""
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1]))
    if n == 0:
        return np.array([a], dtype=np.int64)
    f = np.arange(n + 1) / n
    return np.column_stack([np.rint(a[0] + f * (b[0] - a[0])), np.rint(a[1] + f * (b[1] - a[1]))]).astype(np.int64)


class StraightLine(Steady):
    """The straight line from the vehicle's cell to the goal: 8-adjacent, through the buildings."""

    def _iterate(self) -> np.ndarray | None:
        return straight_cells(self.start, self.goal)


class EveryFourthCell(Steady):
    """A* 's path with only every fourth cell (and the goal) kept: it jumps."""

    def _iterate(self) -> np.ndarray | None:
        p = self._path()
        return np.vstack([p[::4], p[-1:]]) if (len(p) - 1) % 4 else p[::4]


class OffStart(Steady):
    """A* 's path from two cells on: it does not start at the vehicle's cell."""

    def _iterate(self) -> np.ndarray | None:
        p = self._path()
        return p[min(2, len(p) - 1):]


class Halfway(Steady):
    """The first half of A* 's path: it ends short of the goal."""

    def _iterate(self) -> np.ndarray | None:
        p = self._path()
        return p[: max(1, len(p) // 2)]


class GoalOnly(Steady):
    """Only the goal cell."""

    def _iterate(self) -> np.ndarray | None:
        return np.array([self.goal], dtype=np.int64)


class StraightEveryOther(Steady):
    """A* 's path at odd calls, the straight line through the buildings at even ones."""

    def _iterate(self) -> np.ndarray | None:
        self.calls += 1
        return self._path() if self.calls % 2 else straight_cells(self.start, self.goal)
