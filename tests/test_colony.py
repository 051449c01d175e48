import math

import numpy as np
import pytest

from conftest import iterate_until_found
from planning import _colony_kernels as K
from planning.api import make_planner, solve
from planning.colony import ColonyConfig, diffusion_factor, heuristic
from planning.grid import Grid, is_valid_path
from planning.search import astar


def test_diffusion_step_on_a_hand_made_array():
    # 3x3 free grid; path (1,0) -> (1,1) -> (0,2): E then NE.
    g = Grid(np.zeros((3, 3), bool))
    tau = np.ones((3, 3, 8))
    tau[1, 0, 2] = 4.0  # E edge of (1,0)
    tau[1, 1, 1] = 2.0  # NE edge of (1,1)
    path = np.array([1 * 3 + 0, 1 * 3 + 1, 0 * 3 + 2], dtype=np.int64)
    expected = tau.copy()
    expected[1, 0, 1] += 0.1 * 4.0  # NE of (1,0)
    expected[1, 0, 3] += 0.1 * 4.0  # SE of (1,0)
    expected[1, 1, 0] += 0.1 * 2.0  # N of (1,1)
    expected[1, 1, 2] += 0.1 * 2.0  # E of (1,1)
    K.diffuse(tau, g.allowed, path, 3, 0.1, 3)
    assert np.array_equal(tau, expected)


def test_diffusion_skips_moves_that_are_not_allowed():
    occ = np.zeros((3, 3), bool)
    occ[0, 1] = True  # north of (1,1): N blocked, NE corner-cut blocked too
    g = Grid(occ)
    tau = np.ones((3, 3, 8))
    path = np.array([1 * 3 + 1, 1 * 3 + 2], dtype=np.int64)  # (1,1) -> (1,2), E
    K.diffuse(tau, g.allowed, path, 2, 0.5, 3)
    assert tau[1, 1, 1] == 1.0  # NE not allowed (corner)
    assert tau[1, 1, 3] == 1.5  # SE gets 0.5 * 1
    assert tau.sum() == 9 * 8 + 0.5


def test_sigma_schedule():
    c, period = 0.5, 30
    assert diffusion_factor(c, period, 1) == pytest.approx(0.5 / 30**2)
    assert diffusion_factor(c, period, 10) == pytest.approx(0.5 / 21**2)
    assert diffusion_factor(c, period, 30) == pytest.approx(0.5)
    assert diffusion_factor(c, period, 45) == pytest.approx(0.5)  # held at T
    assert diffusion_factor(5.0, period, 30) < 1.0  # clipped to (0, 1)
    values = [diffusion_factor(c, period, t) for t in range(1, 31)]
    assert all(np.diff(values) > 0)


def test_global_update_is_eqs_2_and_3():
    tau = np.ones((2, 2, 8))
    paths = np.array([[0, 1, 3], [0, 3, 0]], dtype=np.int64)  # ant 0: E then S; ant 1: SE
    counts = np.array([3, 2])
    lengths = np.array([2.0, np.sqrt(2)])
    K.global_update(tau, 0.3, 1.0, 1e-200, paths, counts, lengths, 2)
    expected = np.full((2, 2, 8), 0.7)
    expected[0, 0, 2] += 0.5
    expected[0, 1, 4] += 0.5
    expected[0, 0, 3] += 1 / np.sqrt(2)
    assert np.allclose(tau, expected)


def test_failed_ants_deposit_nothing():
    tau = np.ones((2, 2, 8))
    K.global_update(tau, 0.5, 1.0, 1e-200, np.zeros((1, 4), np.int64), np.array([2]), np.array([np.inf]), 2)
    assert np.allclose(tau, 0.5)


def test_evaporation_never_underflows_to_zero(grid20):
    # 3000 iterations of (1 - 0.3) would be 1e-465: exactly 0.0 in floating point.
    tau = np.ones((2, 2, 8))
    for _ in range(3000):
        K.global_update(tau, 0.3, 1.0, 1e-200, np.zeros((1, 2), np.int64), np.array([1]), np.array([np.inf]), 2)
    assert (tau == 1e-200).all()
    # A colony that ran that long still finds a way when its trail is cut
    # (every edge off the trail is at the floor), at the trail's first cell
    # from the start whose loss leaves a way round.
    p = make_planner("aco", seed=0, n_ants=5)
    p.reset(grid20, (0, 0), (19, 19))
    for _ in range(3000):
        p.iterate()
    cuts = [Grid(np.where(np.arange(400).reshape(20, 20) == r * 20 + c, True, grid20.occupied))
            for r, c in p.best[1:-1]]
    cut = next(g for g in cuts if astar(g, (0, 0), (19, 19))[0] is not None)
    assert not is_valid_path(cut, p.best, (0, 0), (19, 19))  # the trail is cut
    p.iterate(cut)
    assert p.best is not None and is_valid_path(cut, p.best, (0, 0), (19, 19))


def test_heuristic_is_inverse_distance_finite_at_goal():
    eta = heuristic((5, 5), (4, 4))
    assert eta[4, 4] == 2.0
    assert eta[0, 0] == pytest.approx(1 / np.hypot(4, 4))


@pytest.mark.parametrize("name", ["aco", "pdaco"])
@pytest.mark.parametrize("dead_end", ["backtrack", "discard"])
def test_colony_finds_valid_paths_and_is_deterministic(grid20, name, dead_end):
    a = solve(name, grid20, (0, 0), (19, 19), iterations=30, seed=3, dead_end=dead_end)
    b = solve(name, grid20, (0, 0), (19, 19), iterations=30, seed=3, dead_end=dead_end)
    assert a.success and is_valid_path(grid20, a.path, (0, 0), (19, 19))
    assert np.array_equal(a.path, b.path) and np.array_equal(a.best_lengths, b.best_lengths)
    assert a.length >= astar(grid20, (0, 0), (19, 19))[1] - 1e-9


def test_same_result_whatever_the_thread_count(grid20):
    import numba

    runs = []
    for threads in (1, numba.config.NUMBA_NUM_THREADS):
        numba.set_num_threads(threads)
        runs.append(solve("pdaco", grid20, (0, 0), (19, 19), iterations=10, seed=9).best_lengths)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    assert np.array_equal(runs[0], runs[1])


def test_backtracking_escapes_a_dead_end():
    # A pocket that the heuristic lures ants into: the straight way is a cul-de-sac.
    occ = np.zeros((7, 7), bool)
    occ[1:6, 5] = True
    occ[5, 1:6] = True
    occ[6, 6] = False
    g = Grid(occ)
    r = solve("aco", g, (3, 3), (6, 6), iterations=5, seed=0, n_ants=10)
    assert r.success and is_valid_path(g, r.path, (3, 3), (6, 6))


def test_pheromone_is_kept_when_the_grid_changes(grid20):
    p = make_planner("pdaco", seed=1)
    p.reset(grid20, (0, 0), (19, 19))
    for _ in range(10):
        p.iterate()
    tau = p.pheromone.copy()
    occ = grid20.occupied.copy()
    path = p.best
    occ[tuple(path[len(path) // 2])] = True
    new = Grid(occ)
    assert p.period_iteration == 10
    p.iterate(new)
    assert p.period_iteration == 1  # a new change period
    # One more pass: evaporation (and deposits) of the old field, not a fresh tau0 field.
    assert not np.allclose(p.pheromone, 1.0)
    assert np.corrcoef(tau.ravel(), p.pheromone.ravel())[0, 1] > 0.5
    iterate_until_found(p, 1, 50)
    assert p.best is not None and is_valid_path(new, p.best, (0, 0), (19, 19))


def test_pdaco_stays_close_to_the_optimum_on_20x20():
    gaps = []
    from planning.changes import random_grid

    for seed in range(8):
        rng = np.random.default_rng(seed)
        g = random_grid(20, 20, 0.25, rng, protected=[(0, 0), (19, 19)], solvable=True)
        r = solve("pdaco", g, (0, 0), (19, 19), iterations=100, seed=seed)
        gaps.append(r.length / astar(g, (0, 0), (19, 19))[1] - 1)
    assert np.median(gaps) <= 0.02


@pytest.mark.parametrize(
    "params, match",
    [
        ({"n_ants": 0}, "n_ants"),
        ({"rho": 0.0}, "rho"),
        ({"dead_end": "teleport"}, "dead_end"),
        ({"period": 0}, "period"),
        ({"bogus": 1}, "known parameters"),
    ],
)
def test_bad_colony_parameters(params, match):
    with pytest.raises(ValueError, match=match):
        make_planner("aco", **params)


def test_unknown_planner_lists_known_ones():
    with pytest.raises(ValueError, match="pdaco"):
        make_planner("ant-lion")


def test_config_defaults_are_the_papers_lineage():
    c = ColonyConfig()
    assert (c.n_ants, c.alpha, c.beta, c.rho, c.q, c.tau0, c.period) == (50, 1.0, 7.0, 0.3, 1.0, 1.0, 30)


@pytest.mark.parametrize("name", ["aco", "pdaco"])
@pytest.mark.parametrize("seed", [19, 50_021, 9_000_017])
def test_one_kernel_iteration_equals_the_kernel_by_kernel_one(name, seed):
    """The paper's colony runs as one kernel per iteration (K.paper_iteration); the kernel-by-kernel
    sequence (what the options use) must give the same pheromone and paths, through grid changes."""
    rng = np.random.default_rng(seed)
    rows, cols = int(rng.integers(20, 60)), int(rng.integers(20, 60))
    occ = rng.random((rows, cols)) < rng.uniform(0.05, 0.3)
    occ[0, 0] = occ[-1, -1] = False
    fused, steps = make_planner(name, seed=seed), make_planner(name, seed=seed)
    for p in (fused, steps):
        p.reset(Grid(occ), (0, 0), (rows - 1, cols - 1))
    steps.colony._fused = False
    assert fused.colony._fused
    for it in range(90):
        if it % 30 == 29:  # a change of grid: the heuristic is rebuilt, the choice weights go stale
            occ = occ | (rng.random(occ.shape) < 0.02)
            occ[0, 0] = occ[-1, -1] = False
            a, b = fused.iterate(Grid(occ), (0, 0)), steps.iterate(Grid(occ), (0, 0))
        else:
            a, b = fused.iterate(), steps.iterate()
        assert a == b or (math.isinf(a) and math.isinf(b))
        np.testing.assert_array_equal(fused.colony.tau, steps.colony.tau)
        assert fused.colony.sigma == steps.colony.sigma
    assert fused.best_length == steps.best_length
