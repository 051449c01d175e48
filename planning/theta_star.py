"""Theta*, the any-angle reference (Daniel, Nash, Koenig and Felner,
"Theta*: Any-Angle Path Planning on Grids", JAIR 39, 2010).

A* on the 8-connected grid whose relaxation of a neighbour v of the
expanded cell u goes straight from u's parent to v whenever that segment is
in line of sight (every cell it crosses free, the corner rule kept where it
passes exactly through a corner; see planning/_theta_kernels.py), so paths
bend only where an obstacle makes them. The heuristic is the Euclidean
distance. Theta* comes within 0.05-0.25 % of the true any-angle optimum on
random maps; it is not guaranteed optimal.

What it returns:

- ``waypoints`` (k, 2): the any-angle polyline between cell centres, start
  and goal included, string-pulled (each point joined to the farthest later
  one it sees);
- ``any_angle_length``: its Euclidean length in cells;
- ``best`` (the protocol's path): the cells the polyline crosses, in order
  (its supercover traversal), with two orthogonal steps merged into a
  diagonal where that move is allowed: a valid 8-connected path inside the
  supercover through every waypoint, whose ``best_length`` is the usual
  8-move length and so never below A*'s.

Guarantee (``astar_guard=True``, default): the any-angle length is never
longer than A*'s optimum, which plain Theta* does not promise. One A* search
(0.5 ms at 100 x 100) gives the 8-connected optimum; its string-pulled
polyline is no longer than it (triangle inequality), and the shorter of the
two polylines is returned (``used_astar`` says which; it is rare).

Theta* is one-shot: every iteration is one full search (as A*'s) and gives
the same answer on the same grid.
"""

from __future__ import annotations

import numpy as np

from planning import _theta_kernels as K
from planning._params import Param
from planning.api import Planner
from planning.grid import Grid


def _cells(flat: np.ndarray, cols: int) -> np.ndarray:
    return np.stack((flat // cols, flat % cols), axis=1).astype(np.int64)


def theta_star(grid: Grid, start, goal, astar_guard: bool = True) -> dict | None:
    """Any-angle path from ``start`` to ``goal`` on ``grid``.

    Returns
    -------
    dict or None
        None if the goal is unreachable, else with keys ``waypoints``
        (ndarray of int, shape (k, 2), cells), ``any_angle_length`` (float,
        cells), ``cells`` (ndarray of int, shape (m, 2): the crossed cells,
        a valid path) and ``used_astar`` (bool).
    """
    s, g = grid.check_cell(start, "start"), grid.check_cell(goal, "goal")
    cols = grid.cols
    fs, fg = s[0] * cols + s[1], g[0] * cols + g[1]
    way, _ = K.theta_star(grid.allowed, fs, fg)
    if len(way) == 0:
        return None
    way = K.pull_string(grid.allowed, way)
    length = float(K.polyline_length(way, cols))
    used_astar = False
    if astar_guard:
        from planning.search import astar

        path, opt = astar(grid, s, g)
        if length > opt + 1e-9:
            flat = (path[:, 0] * cols + path[:, 1]).astype(np.int64)
            alt = K.pull_string(grid.allowed, flat)
            alt_len = float(K.polyline_length(alt, cols))
            if alt_len < length:
                way, length, used_astar = alt, alt_len, True
    cells = K.trace_polyline(grid.allowed, way)
    return {"waypoints": _cells(way, cols), "any_angle_length": length, "cells": _cells(cells, cols),
            "used_astar": used_astar}


class ThetaStarPlanner(Planner):
    """Theta* under the planner protocol; see the module docstring.

    Parameters
    ----------
    seed : ignored (deterministic), accepted for the protocol.
    astar_guard : bool, default True
        Never return an any-angle length above A*'s optimum (see the module docstring).

    Attributes
    ----------
    waypoints : ndarray of int, shape (k, 2), or None
        The any-angle waypoints (cells) of the last answer.
    any_angle_length : float
        Their polyline length in cells (inf if no path).
    used_astar : bool
        Whether the guard replaced Theta*'s polyline.
    """

    name = "theta-star"
    aliases = ("theta*", "thetastar")
    label = "Theta*"
    colour = "tab:grey"
    one_shot = True
    #: As A*'s kernel, Theta*'s does not count expansions: the free cells bound them.
    work_unit = "free cell"
    work_seconds = 4.7e-8
    parameters = (Param("astar_guard", "bool", True, doc="never return an any-angle length above A*'s optimum"),)

    def __init__(self, seed: int | np.random.Generator | None = 0, **params):
        super().__init__(seed, **params)
        self.astar_guard = self.params["astar_guard"]
        self.waypoints: np.ndarray | None = None
        self.any_angle_length = float("inf")
        self.used_astar = False

    def _reset(self) -> None:
        pass

    def _iterate(self) -> np.ndarray | None:
        res = theta_star(self.grid, self.start, self.goal, self.astar_guard)
        if res is None:
            self.waypoints, self.any_angle_length, self.used_astar = None, float("inf"), False
            return None
        self.waypoints, self.any_angle_length, self.used_astar = res["waypoints"], res["any_angle_length"], res["used_astar"]
        return res["cells"]

    def _work(self) -> float:
        return float(self.grid.occupied.size - np.count_nonzero(self.grid.occupied))
