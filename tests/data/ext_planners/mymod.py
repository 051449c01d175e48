"""A planner from outside the project: weighted A* in plain Python.

Fly it with ``PYTHONPATH=tests/data/ext_planners python -m sim.run --world
static --planner mymod:MyPlanner``; sweep it with ``--planners mymod:MyPlanner``.
"""

from __future__ import annotations

import heapq

import numpy as np

from planning._params import Param
from planning.api import Planner
from planning.grid import octile


class MyPlanner(Planner):
    """Weighted A*: f = g + weight * octile(cell, goal); weight 1 is plain A*."""

    name = "my-planner"
    label = "Weighted A*"
    colour = "tab:olive"
    one_shot = True  # deterministic: one search is its answer
    parameters = (Param("weight", "real", 1.5, 1.0, 10.0, doc="weight of the heuristic (1: optimal)"),)

    def _reset(self) -> None:
        pass  # nothing learnt between searches

    def _iterate(self) -> np.ndarray | None:
        grid, goal, weight = self.grid, self.goal, self.params["weight"]
        came = {self.start: self.start}
        cost = {self.start: 0.0}
        frontier = [(weight * octile(self.start, goal), self.start)]
        while frontier:
            _, cell = heapq.heappop(frontier)
            if cell == goal:
                path = [cell]
                while path[-1] != self.start:
                    path.append(came[path[-1]])
                return np.array(path[::-1], dtype=np.int64)
            for nxt, step in grid.neighbours(cell):
                g = cost[cell] + step
                if g < cost.get(nxt, float("inf")):
                    cost[nxt], came[nxt] = g, cell
                    heapq.heappush(frontier, (g + weight * octile(nxt, goal), nxt))
        return None  # the goal cannot be reached
