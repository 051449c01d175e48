"""PSO, Q-learning and RRT: valid paths, never below the optimum, deterministic."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planning import _rrt_kernels as RK
from planning.api import make_planner, solve
from planning.changes import dynamic_sequence, random_grid
from planning.grid import Grid, is_valid_path
from planning.search import astar
from conftest import iterate_until_found

BASELINES = ["pso", "qlearning", "rrt"]
#: Iterations per property example; enough for Q-learning to find paths often.
ITERS = {"pso": 5, "qlearning": 25, "rrt": 3}
#: Iterations after which a planner without a path on a solvable grid fails the test.
CAP = {"pso": 100, "qlearning": 400, "rrt": 100}
#: Whether a planner can take a corner cut that the grid allows: RRT's straight segments
#: never touch an occupied cell (planning/_rrt_kernels.py), so on a corner-cutting grid whose
#: only ways cut a corner it finds nothing (68 of 295 such random grids; none solvable without the cut).
TAKES_CORNER_CUTS = {"pso": True, "qlearning": True, "rrt": False}


@st.composite
def problems(draw):
    n = draw(st.integers(5, 15))
    density = draw(st.floats(0.0, 0.35))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    start = (int(rng.integers(n)), int(rng.integers(n)))
    goal = (int(rng.integers(n)), int(rng.integers(n)))
    corner = draw(st.booleans())
    grid = random_grid(n, n, density, rng, protected=[start, goal], solvable=True, max_tries=500, corner_cutting=corner)
    return grid, start, goal, seed


@pytest.mark.parametrize("name", BASELINES)
@settings(max_examples=25, deadline=None)
@given(problem=problems())
def test_paths_valid_and_not_below_optimum(name, problem):
    grid, start, goal, seed = problem
    opt = astar(grid, start, goal)[1]
    planner = make_planner(name, seed=seed % 1000)
    planner.reset(grid, start, goal)

    def not_below_optimum(length):
        assert length == float("inf") or length >= opt - 1e-9

    iterate_until_found(planner, ITERS[name], CAP[name], not_below_optimum)
    solvable = TAKES_CORNER_CUTS[name] or math.isfinite(astar(Grid(grid.occupied), start, goal)[1])
    assert (planner.best is not None) == solvable, f"{name}: a path {planner.best_length} on a grid solvable: {solvable}"
    assert planner.best is None or (is_valid_path(grid, planner.best, start, goal)
                                    and planner.best_length >= opt - 1e-9)


@pytest.mark.parametrize("name", BASELINES)
@settings(max_examples=10, deadline=None)
@given(problem=problems())
def test_same_seed_same_result(name, problem):
    grid, start, goal, seed = problem
    a = solve(name, grid, start, goal, iterations=ITERS[name], seed=seed % 97)
    b = solve(name, grid, start, goal, iterations=ITERS[name], seed=seed % 97)
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.iteration_lengths, b.iteration_lengths)


@pytest.mark.parametrize("name", ["pso", "rrt"])
def test_finds_a_path_on_the_paper_map(name):
    grid = random_grid(20, 20, 0.25, np.random.default_rng(3), protected=[(0, 0), (19, 19)], solvable=True)
    res = solve(name, grid, (0, 0), (19, 19), iterations=5, seed=1)
    assert res.success
    assert res.length >= astar(grid, (0, 0), (19, 19))[1] - 1e-9


def test_qlearning_learns_a_path_in_80_episodes():
    grid = random_grid(20, 20, 0.25, np.random.default_rng(3), protected=[(0, 0), (19, 19)], solvable=True)
    res = solve("qlearning", grid, (0, 0), (19, 19), iterations=80, seed=0)
    assert res.success


@pytest.mark.parametrize("name", BASELINES)
def test_dynamic_keeps_valid_paths(name):
    """Across changes each period's best path is valid on that period's grid."""
    rng = np.random.default_rng(5)
    g0 = random_grid(15, 15, 0.25, rng, protected=[(0, 0), (14, 14)], solvable=True)
    planner = make_planner(name, seed=2)
    planner.reset(g0, (0, 0), (14, 14))
    for grid, _ in dynamic_sequence(g0, 4, rng, protected=[(0, 0), (14, 14)]):
        planner.iterate(grid)
        iterate_until_found(planner, ITERS[name], CAP[name])
        assert planner.best is not None, f"{name} found no path on a solvable period's grid"
        assert is_valid_path(grid, planner.best, (0, 0), (14, 14))


def test_qlearning_keeps_its_table_across_a_change():
    rng = np.random.default_rng(0)
    g0 = random_grid(10, 10, 0.2, rng, protected=[(0, 0), (9, 9)], solvable=True)
    planner = make_planner("qlearning", seed=0)
    planner.reset(g0, (0, 0), (9, 9))
    for _ in range(5):
        planner.iterate()
    q = planner.q.copy()
    g1 = list(dynamic_sequence(g0, 2, rng, protected=[(0, 0), (9, 9)]))[1][0]
    planner.iterate(g1)
    # One episode's updates only touch visited states; most of the table survives.
    assert np.count_nonzero(planner.q == q) > 0.5 * q.size


def test_start_equals_goal():
    grid = Grid(np.zeros((5, 5), bool))
    for name in BASELINES:
        res = solve(name, grid, (2, 2), (2, 2), iterations=2, seed=0)
        assert res.success and res.length == 0.0


def test_segment_check_is_conservative():
    occ = np.zeros((3, 3), bool)
    occ[0, 1] = True
    # The diagonal from the centre of (0, 0) to the centre of (1, 1) passes the
    # corner shared with (0, 1): touching it there counts as a collision.
    assert not RK.segment_free(occ, 0.5, 0.5, 1.5, 1.5)
    assert RK.segment_free(occ, 1.5, 0.5, 2.5, 1.5)
    assert not RK.segment_free(occ, 0.5, 0.5, 0.5, 2.5)
    assert RK.segment_free(occ, 2.5, 0.5, 2.5, 2.5)


@pytest.mark.parametrize(
    "bad",
    [dict(n_trees=0), dict(step=0.0), dict(goal_bias=1.0)],
)
def test_rrt_rejects_bad_parameters(bad):
    with pytest.raises(ValueError):
        make_planner("rrt", **bad)


@pytest.mark.parametrize("bad", [dict(n_particles=0), dict(reseed_fraction=2.0), dict(init_noise=-1.0)])
def test_pso_rejects_bad_parameters(bad):
    with pytest.raises(ValueError):
        make_planner("pso", **bad)


@pytest.mark.parametrize("bad", [dict(alpha=0.0), dict(gamma=1.5), dict(epsilon=0.01, epsilon_min=0.1)])
def test_qlearning_rejects_bad_parameters(bad):
    with pytest.raises(ValueError):
        make_planner("qlearning", **bad)
