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


@pytest.mark.parametrize("name", ["aco", "pdaco", "dstar-lite"])
@settings(max_examples=25, deadline=None)
@given(p=problems)
def test_paths_valid_no_shorter_than_astar_and_seeded(name, p):
    grid, start, goal = make(*p)
    optimum = astar(grid, start, goal)[1]
    a = solve(name, grid, start, goal, iterations=8, seed=p[3], n_ants=10) if name != "dstar-lite" else solve(
        name, grid, start, goal, iterations=2, seed=p[3]
    )
    if name == "dstar-lite":
        assert a.success and a.length == pytest.approx(optimum, abs=1e-9)
    if a.success:
        assert is_valid_path(grid, a.path, start, goal)
        assert a.length >= optimum - 1e-9
    b = solve(name, grid, start, goal, iterations=len(a.best_lengths), seed=p[3], **({} if name == "dstar-lite" else {"n_ants": 10}))
    assert np.array_equal(a.path, b.path)
