"""Fly every planner's numba kernels on small and awkward grids; run under
``NUMBA_BOUNDSCHECK=1`` (and a fresh ``NUMBA_CACHE_DIR``) by
``tests/test_fuzz_planners.py``, where an out-of-bounds index raises
IndexError instead of writing past an array.

Prints one line ``ok <runs>`` on success; any exception ends it with a
traceback and a non-zero exit.
"""

from __future__ import annotations

import os
import sys

import numpy as np
from numba import njit

from planning.api import PLANNERS as REGISTRY
from planning.api import make_planner
from planning.changes import random_grid
from planning.grid import Grid, is_valid_path
from planning.smoothing import prune

PLANNERS = {
    "aco": [{}, {"n_ants": 1, "dead_end": "discard"}, {"alpha": 0.0, "beta": 0.0}],
    "pdaco": [{}, {"n_ants": 2, "c": 5.0, "period": 1}],
    "astar": [{}],
    "dijkstra": [{}],
    "dstar-lite": [{}],
    "pso": [{}, {"n_particles": 1, "n_via": 1, "init_noise": 0.0}, {"n_via": 12, "w": 2.0, "vmax": 50.0}],
    "qlearning": [{}, {"max_steps": 1, "shaping": 0.0}, {"epsilon": 1.0, "epsilon_min": 1.0}],
    "rrt": [{}, {"n_trees": 1, "step": 0.01, "max_nodes": 2, "goal_bias": 0.0}, {"step": 100.0, "goal_bias": 0.9}],
}
# Planners registered since: their defaults.
PLANNERS.update({name: [{}] for name in REGISTRY if name not in PLANNERS})


@njit
def _read_past(a, i):
    return a[i]


def _problems() -> list[tuple[Grid, tuple[int, int], tuple[int, int]]]:
    rng = np.random.default_rng(11)
    walled = np.zeros((6, 6), bool)
    walled[4, 3:] = walled[3:, 4] = True
    walled[5, 5] = False  # the goal, cut off
    return [
        (Grid(np.zeros((1, 2), bool)), (0, 0), (0, 1)),
        (Grid(np.zeros((2, 1), bool)), (1, 0), (0, 0)),
        (Grid(np.zeros((5, 5), bool)), (2, 2), (2, 2)),
        (random_grid(6, 6, 0.3, rng, protected=[(0, 0), (5, 5)], solvable=True), (0, 0), (5, 5)),
        (Grid(walled), (0, 0), (5, 5)),
        (random_grid(7, 5, 0.35, rng, protected=[(6, 0), (0, 4)], solvable=True, corner_cutting=True),
         (6, 0), (0, 4)),
        (random_grid(9, 13, 0.25, rng, protected=[(0, 12), (8, 0)], solvable=True), (0, 12), (8, 0)),
    ]


def main() -> int:
    assert os.environ.get("NUMBA_BOUNDSCHECK") == "1", "run with NUMBA_BOUNDSCHECK=1"
    try:
        _read_past(np.zeros(3), 7)
    except IndexError:
        pass
    else:
        raise SystemExit("NUMBA_BOUNDSCHECK is not in effect: an out-of-bounds read went unnoticed")
    runs = 0
    for grid, start, goal in _problems():
        # A changed map and a moved start: the learnt state (pheromone, Q-table,
        # swarm, D* Lite's queues) meets a new grid.
        occ = grid.occupied.copy()
        free = np.argwhere(~occ)
        occ2 = occ.copy()
        flip = tuple(free[len(free) // 2])
        if flip not in (start, goal):
            occ2[flip] = True
        grid2 = grid.with_occupied(occ2)
        start2 = start
        for k in range(8):
            dr, dc = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)][k]
            cand = (start[0] + dr, start[1] + dc)
            if grid2.is_free(cand) and grid.allowed[start[0], start[1], k]:
                start2 = cand
                break
        for name, variants in PLANNERS.items():
            for params in variants:
                p = make_planner(name, seed=runs, **params)
                p.reset(grid, start, goal)
                for _ in range(3):
                    p.iterate()
                if p.best is not None:
                    assert is_valid_path(grid, p.best, start, goal), (name, params)
                    prune(grid, p.best)
                p.iterate(grid2, start2)
                p.iterate()
                if p.best is not None:
                    assert is_valid_path(grid2, p.best, start2, goal), (name, params, "after the change")
                    prune(grid2, p.best)
                runs += 1
    print(f"ok {runs}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
