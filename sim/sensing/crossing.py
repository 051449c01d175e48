"""Cells a moving threat will hold when the vehicle would get there.

The motion inflation (sim/sensing/prediction.py) grows a moving threat by what it
covers until the next scan, in every direction. It says nothing of where
the threat will be a few seconds on, which is when the vehicle reaches a
junction ahead: battlefield 11053 turned into a street whose far end
``street_sweeper`` was about to cross, braked short of it, and was caught
there by the hunter behind it.

The crossing map asks, for every cell the vehicle can reach within
``lookahead + window`` seconds (the shortest way round the sensed
obstacles, at cruise speed), whether a tracked front, extrapolated along its
estimated velocity (sim/decide/safety.py's :class:`ThreatTracker`, never the world
file), passes within ``radius`` of the cell during the ``window`` seconds
either side of the vehicle's arrival. Those cells are blocked for the
planner. A front the vehicle reaches the cell well ahead of, or well after,
blocks nothing: a missile chasing from behind at a lower speed leaves the
street ahead open, one crossing it ahead closes the junction.
"""

from __future__ import annotations

import math

import numpy as np

from planning.grid import Grid
from planning.search import cost_to_go
from sim.sensing._crossing_kernels import crossing_cells
from worlds.tuning import CrossingTuning


class CrossingMap:
    """Blocks the cells a tracked front passes while the vehicle would be there.

    Parameters
    ----------
    origin : (x0, y0)
        World coordinates (m) of cell (0, 0)'s lower-left corner.
    cell : float
        Cell width, metres.
    speed : float
        The vehicle's cruise speed, m/s (arrival times are path length / speed).
    radius : float
        Metres a front must keep from a cell's centre (the vehicle's radius,
        its margin and half a cell's diagonal).
    tuning : worlds.tuning.CrossingTuning
        The window either side of the vehicle's arrival, the lookahead of a
        front's straight line and the slowest front counted; each field says
        its unit and why.
    """

    def __init__(self, origin: tuple[float, float], cell: float, speed: float, radius: float,
                 tuning: CrossingTuning = CrossingTuning()):
        values = dict(cell=cell, speed=speed, radius=radius)
        for name, value in values.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"CrossingMap: {name} must be a finite number >= 0, got {value!r}")
        if cell <= 0 or speed <= 0:
            raise ValueError(f"CrossingMap: cell and speed must be > 0, got {cell}, {speed}")
        self.origin = (float(origin[0]), float(origin[1]))
        self.cell, self.speed, self.radius = float(cell), float(speed), float(radius)
        self.window, self.lookahead, self.min_speed = float(tuning.window), float(tuning.lookahead), float(tuning.min_speed)

    def blocked(self, occupied: np.ndarray, start: tuple[int, int], points: np.ndarray, velocities: np.ndarray,
                ages: np.ndarray) -> np.ndarray:
        """The cells to block, (rows, cols) bool.

        Parameters
        ----------
        occupied : ndarray of bool, shape (rows, cols)
            The planner's occupancy without this map.
        start : (row, col)
            The vehicle's cell.
        points, velocities : ndarray, shape (m, 2)
            Tracked front positions (m) when seen, and their velocities (m/s).
        ages : ndarray, shape (m,)
            Seconds since each front was seen.
        """
        out = np.zeros(occupied.shape, dtype=bool)
        speeds = np.hypot(velocities[:, 0], velocities[:, 1]) if len(velocities) else np.zeros(0)
        moving = speeds >= self.min_speed
        if not moving.any():
            return out
        occ = occupied.copy()
        occ[start] = False
        arrive = cost_to_go(Grid(occ), start) * (self.cell / self.speed)
        crossing_cells(arrive, np.ascontiguousarray(points[moving], dtype=np.float64),
                       np.ascontiguousarray(velocities[moving], dtype=np.float64),
                       np.ascontiguousarray(ages[moving], dtype=np.float64),
                       self.origin[0], self.origin[1], self.cell, self.radius, self.window, self.lookahead, out)
        out[start] = False
        return out
