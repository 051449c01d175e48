"""Property tests on random grids: valid paths, never shorter than A*, seeded determinism."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planning.api import solve
from planning.changes import random_grid
from planning.grid import is_valid_path
from planning.search import astar, dijkstra

problems = st.builds(
    lambda rows, cols, density, seed, cut: (rows, cols, density, seed, cut),
    st.integers(4, 16),
    st.integers(4, 16),
    st.floats(0.0, 0.35),
    st.integers(0, 2**31),
    st.booleans(),
)


def make(rows, cols, density, seed, cut):
    rng = np.random.default_rng(seed)
    start, goal = (0, 0), (rows - 1, cols - 1)
    grid = random_grid(rows, cols, density, rng, protected=[start, goal], solvable=True, max_tries=500, corner_cutting=cut)
    return grid, start, goal


@settings(max_examples=40, deadline=None)
@given(problems)
def test_astar_equals_dijkstra(p):
    grid, start, goal = make(*p)
    pa, la = astar(grid, start, goal)
    pd, ld = dijkstra(grid, start, goal)
    assert la == pytest.approx(ld, abs=1e-9)
    assert is_valid_path(grid, pa, start, goal) and is_valid_path(grid, pd, start, goal)


#: planner -> (iterations, parameters) for the property test.
RUNS = {
    "aco": (8, {"n_ants": 10}),
    "pdaco": (8, {"n_ants": 10}),
    "pdaco-plus": (8, {"n_ants": 10}),
    "dstar-lite": (2, {}),
    "theta-star": (1, {}),
}


@pytest.mark.parametrize("name", list(RUNS))
@settings(max_examples=25, deadline=None)
@given(p=problems)
def test_paths_valid_no_shorter_than_astar_and_seeded(name, p):
    grid, start, goal = make(*p)
    optimum = astar(grid, start, goal)[1]
    iterations, params = RUNS[name]
    a = solve(name, grid, start, goal, iterations=iterations, seed=p[3], **params)
    # Every map is solvable, and a colony's ants backtrack out of dead ends
    # (a depth-first walk of the free cells), so every planner finds a path.
    assert a.success
    if name == "dstar-lite":
        assert a.length == pytest.approx(optimum, abs=1e-9)
    assert is_valid_path(grid, a.path, start, goal)
    assert a.length >= optimum - 1e-9
    b = solve(name, grid, start, goal, iterations=iterations, seed=p[3], **params)
    assert np.array_equal(a.path, b.path)


@settings(max_examples=25, deadline=None)
@given(p=problems)
def test_theta_star_any_angle_length_between_straight_line_and_astar(p):
    from planning.api import make_planner

    grid, start, goal = make(*p)
    t = make_planner("theta-star")
    t.reset(grid, start, goal)
    t.iterate()
    assert np.hypot(goal[0] - start[0], goal[1] - start[1]) - 1e-9 <= t.any_angle_length
    assert t.any_angle_length <= astar(grid, start, goal)[1] + 1e-9
