"""RRT baseline (LaValle 1998; the paper's reference [13]) in the continuous plane.

Cell ``(r, c)`` occupies the unit square ``[r, r + 1) x [c, c + 1)``; trees
grow from the start cell's centre to the goal cell's centre. A segment is
free only if every cell it touches (corner touches included) is free, so a
found path never grazes an obstacle. One iteration grows a batch of
independent trees and keeps the shortest; that path is rasterised into an
8-connected cell walk valid under the grid's corner rule, and its length is
``path_length`` of that cell walk, so it compares fairly with the others.

RRT keeps nothing between iterations (each batch is fresh random sampling),
so after a change it simply plans on the new grid: its "learnt state" is
empty by design, as in the paper's Fig. 9 where RRT's curve is random.
"""

from __future__ import annotations

import numpy as np

from planning import _rrt_kernels as K
from planning._params import Param
from planning.api import Planner

#: Bounds of the parameters: trees per iteration, extension (cells), nodes per tree.
MAX_TREES = 100
MIN_STEP, MAX_STEP = 0.01, 1e6
MAX_NODES = 1_000_000
#: Most nodes of all the trees of one iteration (n_trees x max_nodes): a tree
#: that cannot reach the goal burns 1.5 x max_nodes samples, so this bounds
#: an iteration to seconds.
MAX_BATCH_NODES = 10_000_000
#: max_nodes when not given is at most this.
DEFAULT_MAX_NODES = 20_000


class RRTPlanner(Planner):
    """Goal-biased RRT; one iteration is a batch of trees, the best path kept.

    Parameters
    ----------
    seed : int or numpy.random.Generator
    n_trees : int, default 5
        Trees grown per iteration, in [1, 100].
    step : float, default 2.0
        Largest extension in cells, in [0.01, 1e6]. Short steps suit cluttered 25 % maps,
        where long conservative segments are almost always blocked.
    goal_bias : float, default 0.1
        Probability of sampling the goal, in [0, 1).
    max_nodes : int or None
        Node cap per tree, in [2, 10**6], with ``n_trees * max_nodes <= 10**7``;
        default ``min(20000, 3 * free cells)``. A tree
        also gives up after ``1.5 * max_nodes`` samples, which bounds the time
        a tree stuck in clutter can burn.
    """

    name = "rrt"
    label = "RRT"
    colour = "black"
    work_unit = "tree"
    work_seconds = 8.6e-5
    parameters = (
        Param("n_trees", "int", 5, 1, MAX_TREES, doc="trees grown per iteration"),
        Param("step", "real", 2.0, MIN_STEP, MAX_STEP, doc="largest extension (cells)"),
        Param("goal_bias", "real", 0.1, 0.0, 1.0, hi_open=True, doc="probability of sampling the goal"),
        Param("max_nodes", "int", None, 2, MAX_NODES, optional=True,
              doc="node cap per tree; none: min(20000, 3 x free cells)"),
    )

    def __init__(self, seed: int | np.random.Generator | None = 0, **params):
        super().__init__(seed, **params)
        own, p = self.name, self.params
        self.n_trees, self.step, self.goal_bias, self.max_nodes = p["n_trees"], p["step"], p["goal_bias"], p["max_nodes"]
        nodes = self.n_trees * (self.max_nodes or DEFAULT_MAX_NODES)
        if nodes > MAX_BATCH_NODES:
            raise ValueError(f"{own}: n_trees x max_nodes = {self.n_trees} x {self.max_nodes or DEFAULT_MAX_NODES} "
                             f"= {nodes} nodes per iteration; at most {MAX_BATCH_NODES} (an iteration must take "
                             "seconds, not hours)")
        #: Trees of the last iteration that reached the goal.
        self.reached = 0

    def _reset(self) -> None:
        self.reached = 0

    def _iterate(self) -> np.ndarray | None:
        g = self.grid
        if self.start == self.goal:
            return np.array([self.start], dtype=np.int64)
        cap = self.max_nodes or int(min(DEFAULT_MAX_NODES, max(16, 3 * int((~g.occupied).sum()))))
        seed = int(self.rng.integers(0, 2**31 - 1))
        path, length, self.reached = K.rrt_batch(
            g.occupied, g.allowed,
            self.start[0] + 0.5, self.start[1] + 0.5, self.goal[0] + 0.5, self.goal[1] + 0.5,
            self.n_trees, cap, (3 * cap) // 2, self.step, self.goal_bias, seed,
        )
        if len(path) == 0:
            return None
        return path

    def _work(self) -> float:
        return float(self.n_trees)
