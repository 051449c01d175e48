"""Theta*: any-angle length between the straight line and A*, a valid supercover cell path."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planning import _theta_kernels as K
from planning.api import make_planner, solve
from planning.changes import random_grid
from planning.grid import Grid, is_valid_path, path_length
from planning.search import astar
from planning.smoothing import line_of_sight
from planning.theta_star import theta_star

problems = st.tuples(st.integers(3, 30), st.integers(3, 30), st.floats(0.0, 0.35), st.integers(1_000, 2**31),
                     st.booleans())


def make(rows, cols, density, seed, cut):
    rng = np.random.default_rng(seed)
    start, goal = (0, 0), (rows - 1, cols - 1)
    return random_grid(rows, cols, density, rng, protected=[start, goal], solvable=True, max_tries=500,
                       corner_cutting=cut), start, goal


@settings(max_examples=60, deadline=None)
@given(problems)
def test_any_angle_length_between_straight_line_and_astar(p):
    grid, start, goal = make(*p)
    for guard in (True, False):
        r = theta_star(grid, start, goal, astar_guard=guard)
        opt = astar(grid, start, goal)[1]
        straight = math.dist(start, goal)
        assert straight - 1e-9 <= r["any_angle_length"]
        if guard:
            assert r["any_angle_length"] <= opt + 1e-9
        # The cells the polyline crosses are a valid path through every waypoint, in order.
        cells = r["cells"]
        assert is_valid_path(grid, cells, start, goal)
        assert path_length(cells) >= opt - 1e-9
        where = {tuple(c): i for i, c in enumerate(cells)}
        idx = [where[tuple(w)] for w in r["waypoints"]]
        assert idx == sorted(idx) and idx[0] == 0 and idx[-1] == len(cells) - 1
        # Each segment is in line of sight and the reported length is the polyline's.
        w = r["waypoints"]
        assert r["any_angle_length"] == pytest.approx(float(np.sum(np.hypot(*np.diff(w, axis=0).T))))
        for a, b in zip(w[:-1], w[1:]):
            assert K.line_of_sight(grid.allowed, a[0], a[1], b[0], b[1])


@settings(max_examples=60, deadline=None)
@given(problems, st.integers(0, 2**31))
def test_line_of_sight_matches_the_pruning_supercover_without_corner_cutting(p, pick):
    grid, _, _ = make(p[0], p[1], p[2], p[3], False)
    rng = np.random.default_rng(pick)
    free = np.argwhere(~grid.occupied)
    for _ in range(20):
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        assert K.line_of_sight(grid.allowed, a[0], a[1], b[0], b[1]) == line_of_sight(grid, tuple(a), tuple(b))


def test_trace_of_a_hand_made_segment():
    g = Grid(np.zeros((3, 5), bool))
    out = np.empty(16, np.int64)
    n = K.trace(g.allowed, 0, 0, 2, 4, out, 0)
    cells = [(int(v) // 5, int(v) % 5) for v in out[:n]]
    # (0,0) -> (2,4): row boundaries at t = 1/4, 3/4, column boundaries at
    # t = 1/8, 3/8, 5/8, 7/8, so the steps are E, S, E, E, S, E.
    assert cells == [(0, 1), (1, 1), (1, 2), (1, 3), (2, 3), (2, 4)]
    n = K.trace(g.allowed, 0, 0, 2, 2, out, 0)  # exact diagonal: corner crossings, diagonal steps
    assert [(int(v) // 5, int(v) % 5) for v in out[:n]] == [(1, 1), (2, 2)]


def test_open_grid_is_one_straight_segment():
    g = Grid(np.zeros((12, 30), bool))
    r = theta_star(g, (0, 0), (11, 29))
    assert r["waypoints"].tolist() == [[0, 0], [11, 29]]
    assert r["any_angle_length"] == pytest.approx(math.hypot(11, 29))
    assert r["any_angle_length"] < astar(g, (0, 0), (11, 29))[1]


def test_it_bends_at_the_obstacle_corner():
    occ = np.zeros((9, 9), bool)
    occ[0:7, 4] = True  # a wall from the top, open at rows 7-8
    g = Grid(occ)
    r = theta_star(g, (0, 0), (0, 8))
    assert len(r["waypoints"]) >= 3 and r["waypoints"][1][0] >= 7
    assert is_valid_path(g, r["cells"], (0, 0), (0, 8))


def test_planner_protocol_and_unreachable_goal():
    occ = np.zeros((6, 6), bool)
    occ[:, 3] = True
    g = Grid(occ)
    p = make_planner("theta-star", seed=52_117)
    p.reset(g, (0, 0), (5, 5))
    assert p.iterate() == math.inf and p.best is None and p.waypoints is None
    assert p.any_angle_length == math.inf
    grid = random_grid(25, 25, 0.25, np.random.default_rng(88_231), protected=[(0, 0), (24, 24)], solvable=True)
    r = solve("theta-star", grid, (0, 0), (24, 24), iterations=3, seed=1)
    assert r.success and np.all(r.best_lengths == r.best_lengths[0])
    p = make_planner("theta-star")
    p.reset(grid, (0, 0), (24, 24))
    p.iterate()
    assert p.any_angle_length <= astar(grid, (0, 0), (24, 24))[1] + 1e-9
    assert p.best_length >= astar(grid, (0, 0), (24, 24))[1] - 1e-9


@pytest.mark.parametrize("bad", [1, "yes", None, 0.0])
def test_bad_parameters(bad):
    with pytest.raises(ValueError, match="astar_guard"):
        make_planner("theta-star", astar_guard=bad)
    with pytest.raises(ValueError, match="known parameters|takes no|astar_guard"):
        make_planner("theta-star", n_ants=5)
