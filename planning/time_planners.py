"""Planners that plan in time: SIPP and, as its reference, space-time A*, over the flight's forecast.

Each replan the flight hands such a planner a :class:`~planning.forecast.Forecast`
(the tracked movers, their velocities and spread, the vehicle's cruise speed in
cells/s) and a grid of the static obstacles only: the movers are in the
forecast, not in the grid. The planner

1. sets its tick to half a cell's crossing at the cruise speed (a straight move
   takes 2 ticks, a diagonal 3: planning/time_search.py);
2. rasterises each mover's disc per tick over ``horizon`` seconds, carried at
   its velocity and grown by ``z`` standard deviations of its spread
   (:meth:`Forecast.discs`);
3. widens each cell's unsafe ticks by ``slack`` seconds either side: the vehicle
   keeps a schedule made at cruise speed only so well (it accelerates, the
   follower lags a corner, the state estimate is noisy);
4. keeps the movers where the horizon leaves them (waiting for them to be
   forgotten is no way to cross), and frees the start cell's unsafe run from
   now (escaping a predicted volume beats standing in it; a vehicle inside a
   disc waits there for a way out, or finds none and brakes to a hover, the
   shield keeping it clear: shrinking the disc to let the search out instead
   planned ways along the truck and cost 2 contacts in 20 fast-convoy flights);
5. searches the earliest arrival (:func:`~planning.time_search.sipp` or
   :func:`~planning.time_search.space_time_astar`). With no timed way at all it
   searches once more on the bare forecast (no spread, no slack) before it
   says none.

Its answer is ``best`` (the cells, as every planner's) and ``best_waits``
((k,) s, how long the plan waits in each of them); ``plans_in_time`` tells the
flight to fly it as a timed plan (sim/decide/timed_policy.py: to the first
wait, held there, no crossing rules).

Limitation (issue 30): accelerations are not modelled. A plan may start, stop
or wait where a vehicle at speed cannot (kinodynamic SIPP, Ali and Yakovlev,
AAAI 2023, restores that and is not built); ``slack`` absorbs part of the error,
the shield below the rest, and docs/results/sipp.md measures what is left.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from planning._params import Param
from planning.api import Planner
from planning.forecast import Forecast
from planning.time_search import TICKS_STRAIGHT, TimePlan, sipp, space_time_astar, unsafe_from_discs

__all__ = ["SIPPPlanner", "SpaceTimeAStarPlanner", "timed_cells"]


def timed_cells(path: np.ndarray, tick: float) -> tuple[np.ndarray, np.ndarray]:
    """A search's (m, 3) path of (tick, row, col) as its cells (k, 2), each once, and the seconds
    (k,) waited in each (``tick`` s per tick)."""
    same = np.all(path[1:, 1:] == path[:-1, 1:], axis=1)
    keep = np.concatenate([[True], ~same])
    group = np.cumsum(keep) - 1
    waits = np.zeros(int(keep.sum()))
    np.add.at(waits, group[:-1][same], np.diff(path[:, 0])[same] * tick)
    return path[keep, 1:].copy(), waits


class TimePlanner(Planner):
    """A search over time on the forecast (one search per iteration); subclasses choose the search."""

    name = "time-planner"
    one_shot = True
    reads_forecast = True
    plans_in_time = True
    parameters = (
        Param("horizon", "real", 15.0, 0.5, 120.0, doc="seconds of forecast searched; the movers stay put after it"),
        Param("z", "real", 1.0, 0.0, 6.0, doc="standard deviations of a mover's spread added to its radius"),
        Param("max_spread", "real", 2.0, 0.0, 50.0, doc="most cells the spread adds to a radius"),
        Param("margin", "real", 0.0, 0.0, 20.0, doc="cells added to every mover's radius"),
        Param("slack", "real", 0.25, 0.0, 10.0, doc="seconds either side a cell's unsafe time is widened by"),
    )
    work_unit = "state expansion"

    #: The search: (grid, unsafe, start, goal) -> TimePlan.
    _search = staticmethod(sipp)

    def _reset(self) -> None:
        self.best_waits: np.ndarray | None = None
        self._expanded = 0

    def _iterate(self) -> np.ndarray | None:
        # A plan in time holds for the forecast it was made on: each iteration's replaces the last.
        self.best, self.best_length, self.best_waits = None, math.inf, None
        fc = self.forecast if isinstance(self.forecast, Forecast) else Forecast.empty()
        tick = 1.0 / (TICKS_STRAIGHT * fc.cruise)
        steps = max(1, math.ceil(self.params["horizon"] / tick))
        plan = self._plan(fc, tick, steps, self.params["z"], self.params["slack"])
        self._expanded = plan.expanded
        if plan.arrival is None and len(fc) and (self.params["z"] > 0 or self.params["slack"] > 0):
            plan = self._plan(fc, tick, steps, 0.0, 0.0)
            self._expanded += plan.expanded
        if plan.arrival is None:
            return None
        cells, self.best_waits = timed_cells(plan.path, tick)
        return cells

    def _plan(self, fc: Forecast, tick: float, steps: int, z: float, slack: float) -> TimePlan:
        """One search on the forecast's discs over ``steps`` ticks of ``tick`` s, grown by ``z`` and ``slack``."""
        grid, (sr, sc) = self.grid, self.start
        if len(fc):
            centres, radii = fc.discs(tick, steps, z)
            radii = np.minimum(radii, fc.radii[None] + self.params["max_spread"]) + self.params["margin"]
            unsafe = unsafe_from_discs(grid, centres, radii)  # the static obstacles included, at every tick
            width = 2 * int(round(slack / tick)) + 1
            if width > 1:
                unsafe = ndimage.maximum_filter1d(unsafe.view(np.uint8), width, axis=0, mode="nearest").view(bool)
        else:
            unsafe = np.repeat(grid.occupied[None], steps + 1, axis=0)
        run = np.flatnonzero(~unsafe[:, sr, sc])
        unsafe[: run[0] if len(run) else len(unsafe), sr, sc] = False
        return self._search(grid, unsafe, self.start, self.goal)

    def _work(self) -> float:
        return float(self._expanded)


class SIPPPlanner(TimePlanner):
    """Safe-interval path planning (Phillips and Likhachev, ICRA 2011) over the tracks' forecast."""

    name = "sipp"
    label = "SIPP"
    colour = "darkgoldenrod"
    #: Per state expanded, the forecast's raster included: about 100 states and 1.2 ms a replan in the
    #: shipped worlds (docs/results/latency_calibration.md).
    work_seconds = 1.2e-5
    _search = staticmethod(sipp)


class SpaceTimeAStarPlanner(TimePlanner):
    """A* over (cell, tick) with waits: SIPP's reference, the same model at many more states."""

    name = "space-time-astar"
    aliases = ("st-astar",)
    label = "space-time A*"
    colour = "tab:brown"
    #: (cell, tick) states over the whole search's time: 13 million on a 100 x 100 grid (about 120 MB a
    #: search): the correctness reference, not flown by the benchmarks' defaults.
    reference_only = True
    work_seconds = 1.2e-5  # not calibrated: SIPP's, per state (its states are cheaper; its raster the same)
    _search = staticmethod(space_time_astar)
