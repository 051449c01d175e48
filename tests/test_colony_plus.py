"""The colony's options (pdaco-plus), parameter checks, threads and the paper planners kept exact."""

import math

import numpy as np
import pytest

from benchmarks.paper import paper_map
from planning import _colony_kernels as K
from planning.api import make_planner, solve
from planning.colony import PLUS_DEFAULTS, ColonyConfig
from planning.grid import Grid, is_valid_path
from planning.search import astar, cost_to_go

SEEDS = (48_611, 1_070_293, 977_531_201)


# -- the reproduction is untouched --------------------------------------------------
@pytest.mark.parametrize(
    "name, n, seed, first, final",
    [
        ("aco", 20, 12345, [39.5563491861, 42.1421356237, 36.7279220614, 42.7279220614, 42.9705627485,
                            37.5563491861, 35.5563491861, 35.313708499], 32.72792206135786),
        ("pdaco", 50, 777, [214.8528137424, 226.6101730553, 204.5096679919, 183.0538238692, 202.9533188058,
                            195.0538238692, 224.4091629285, 172.124891681], 109.84062043356596),
    ],
)
def test_paper_planners_give_the_same_numbers_as_before_the_options(name, n, seed, first, final):
    # Recorded from the colony before the options, the serial walk and the
    # choice-weight array were added: aco and pdaco must stay bit for bit the same.
    r = solve(name, paper_map(n, seed), (0, 0), (n - 1, n - 1), iterations=25, seed=seed)
    assert np.round(r.iteration_lengths[:8], 10).tolist() == first
    assert r.best_lengths[-1] == final


def test_paper_planners_have_every_option_off():
    for name in ("aco", "pdaco"):
        c = make_planner(name).config
        assert (c.heuristic, c.bounds, c.deposit, c.elitist, c.local_reset, c.seed_path, c.parallel) == (
            "euclid", "none", "all", 0.0, 0, False, False)
    c = make_planner("pdaco-plus").config
    assert c.diffusion and all(getattr(c, k) == v for k, v in PLUS_DEFAULTS.items())


# -- parameter checks (issue 11) -------------------------------------------------------
REAL = ["alpha", "beta", "rho", "q", "tau0", "c", "tau_min", "p_best", "elitist", "sigma"]
INT = ["n_ants", "max_steps", "period", "local_reset"]
BOOL = ["diffusion", "seed_path", "parallel"]
CHOICE = ["dead_end", "heuristic", "bounds", "deposit"]


@pytest.mark.parametrize("param", REAL + INT)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1.0, -1, True, False, "1", None, [1]])
def test_every_numeric_colony_parameter_refuses_bad_values(param, bad):
    if bad is None and param in ("max_steps", "sigma"):
        return  # None is their documented default
    with pytest.raises(ValueError, match=param) as err:
        make_planner("pdaco", **{param: bad})
    assert "must be" in str(err.value)


@pytest.mark.parametrize("param", INT)
@pytest.mark.parametrize("bad", [2.7, 3.0, np.float64(4.0)])
def test_integer_colony_parameters_refuse_floats(param, bad):
    with pytest.raises(ValueError, match=rf"{param} must be an integer"):
        make_planner("aco", **{param: bad})


@pytest.mark.parametrize("param", BOOL)
@pytest.mark.parametrize("bad", [1, 0, "yes", None, 1.0])
def test_boolean_colony_parameters_refuse_non_booleans(param, bad):
    with pytest.raises(ValueError, match=param):
        make_planner("pdaco-plus", **{param: bad})


@pytest.mark.parametrize("param", CHOICE)
@pytest.mark.parametrize("bad", ["nonsense", 1, None])
def test_choice_colony_parameters_refuse_unknown_values(param, bad):
    with pytest.raises(ValueError, match=param):
        make_planner("pdaco-plus", **{param: bad})


@pytest.mark.parametrize(
    "params, match",
    [
        ({"alpha": 21.0}, r"alpha must be a finite number in \[0, 20\], got 21.0"),
        ({"beta": 51.0}, "beta"),
        ({"rho": 0.0}, r"rho must be a finite number in \(0, 1\]"),
        ({"rho": 1.5}, "rho"),
        ({"q": 0.0}, "q must"),
        ({"n_ants": 0}, r"n_ants must be an integer in \[1, 100000\], got 0"),
        ({"tau_min": 2.0}, "tau_min"),
        ({"sigma": 1.0}, "sigma"),
        ({"p_best": 1.0}, "p_best"),
        ({"elitist": 1e4}, "elitist"),
        ({"period": 0}, "period"),
    ],
)
def test_range_messages_name_parameter_value_and_range(params, match):
    with pytest.raises(ValueError, match=match):
        make_planner("pdaco", **params)


def test_error_names_the_planner_and_numpy_numbers_are_accepted():
    with pytest.raises(ValueError, match=r"^pdaco-plus: alpha"):
        make_planner("pdaco-plus", alpha=math.nan)
    c = ColonyConfig(n_ants=np.int64(7), alpha=np.float32(1.5), local_reset=np.int32(2))
    assert type(c.n_ants) is int and c.n_ants == 7 and type(c.alpha) is float and c.local_reset == 2


def test_nan_weights_never_send_an_ant_off_the_grid():
    # A nan alpha used to make the walk index past its arrays; a nan weight is now never chosen.
    g = Grid(np.zeros((6, 6), bool))
    choice = np.where(g.allowed, np.nan, 0.0)
    choice[0, 0, 2] = 1.0  # one real move east from the start, then nan everywhere
    visit = np.zeros((3, 36), np.int32)
    paths = np.zeros((3, 36), np.int32)
    counts = np.zeros(3, np.int64)
    lengths = np.zeros(3)
    K.colony_pass(choice, 0, 35, 72, False, np.uint64(99_173), 1, visit, paths, counts, lengths)
    assert np.all(np.isinf(lengths))
    for m in range(3):
        assert np.all((paths[m, : counts[m]] >= 0) & (paths[m, : counts[m]] < 36))


# -- threads -----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["pdaco", "pdaco-plus"])
def test_serial_and_threaded_walks_agree(grid20, name):
    a = solve(name, grid20, (0, 0), (19, 19), iterations=12, seed=SEEDS[1])
    b = solve(name, grid20, (0, 0), (19, 19), iterations=12, seed=SEEDS[1], parallel=True)
    assert np.array_equal(a.iteration_lengths, b.iteration_lengths) and np.array_equal(a.path, b.path)


# -- the options --------------------------------------------------------------------------
def test_detour_heuristic_is_one_on_optimal_moves_and_zero_where_blocked(grid20):
    h = cost_to_go(grid20, (19, 19))
    eta = np.empty((20, 20, 8))
    K.detour_eta(h, grid20.allowed, 7.0, eta)
    assert np.all(eta[~grid20.allowed] == 0.0)
    assert np.all((eta >= 0.0) & (eta <= 1.0 + 1e-12))
    # The best move out of every free cell that reaches the goal is optimal: weight 1.
    reach = np.isfinite(h) & (h > 0)
    assert np.allclose(eta.max(axis=2)[reach], 1.0)
    # Every allowed move: exp(-beta * (cost + h(target) - h(source))).
    from planning.grid import MOVE_COSTS, MOVES

    for r, c, k in zip(*np.nonzero(grid20.allowed)):
        if np.isfinite(h[r, c]):
            x = MOVE_COSTS[k] + h[r + MOVES[k, 0], c + MOVES[k, 1]] - h[r, c]
            assert eta[r, c, k] == pytest.approx(math.exp(-7.0 * max(x, 0.0)), rel=1e-12, abs=1e-300)


def test_greedy_descent_of_the_cost_to_go_is_optimal(grid20):
    h = cost_to_go(grid20, (19, 19))
    flat = K.greedy_descent(h, grid20.allowed, 0, 19 * 20 + 19)
    cells = np.stack((flat // 20, flat % 20), axis=1)
    assert is_valid_path(grid20, cells, (0, 0), (19, 19))
    assert solve("astar", grid20, (0, 0), (19, 19), iterations=1).length == pytest.approx(h[0, 0])


def test_local_reset_touches_only_the_neighbourhood_of_changes():
    tau = np.arange(6 * 6 * 8, dtype=float).reshape(6, 6, 8)
    before = tau.copy()
    changed = np.zeros((6, 6), bool)
    changed[2, 2] = True
    assert K.local_reset(tau, changed, 1, 0.25) == 9
    assert np.all(tau[1:4, 1:4] == 0.25)
    mask = np.ones((6, 6), bool)
    mask[1:4, 1:4] = False
    assert np.array_equal(tau[mask], before[mask])
    tau = before.copy()
    K.local_reset(tau, changed, 0, -1.0)  # negative value: equalise to the local mean
    assert np.allclose(tau[2, 2], before[2, 2].mean())


def test_mmas_keeps_the_pheromone_within_its_bounds(grid20):
    p = make_planner("pdaco-plus", seed=SEEDS[0])
    p.reset(grid20, (0, 0), (19, 19))
    for _ in range(15):
        p.iterate()
    lo, hi = p.colony.bounds
    assert 0 < lo < hi < math.inf
    assert p.pheromone.min() >= lo and p.pheromone.max() <= hi
    # tau_max = q / (rho L) for the best-only deposit, L the incumbent.
    assert hi == pytest.approx(1.0 / (0.3 * p.best_length))


def test_cost_to_go_is_recomputed_when_the_grid_changes_and_not_for_a_new_start(grid20):
    p = make_planner("pdaco-plus", seed=SEEDS[2])
    p.reset(grid20, (0, 0), (19, 19))
    for _ in range(5):
        p.iterate()
    h0 = p.colony.h
    p.iterate(start=tuple(p.best[2]))
    assert p.colony.h is h0  # start moved, grid did not
    occ = grid20.occupied.copy()
    occ[tuple(p.best[len(p.best) // 2])] = True
    new = Grid(occ)
    if astar(new, p.start, (19, 19))[0] is None:
        pytest.skip("the block cut every path")
    p.iterate(new)
    assert np.array_equal(p.colony.h, cost_to_go(new, (19, 19)))
    assert p.best is not None and is_valid_path(new, p.best, p.start, (19, 19))


@pytest.mark.parametrize("params", [{}, {"local_reset": 2, "elitist": 1.0}, {"seed_path": True},
                                    {"heuristic": "cost-to-go"}, {"heuristic": "euclid", "seed_path": True}])
def test_mission_use_new_grid_and_start_every_period(params):
    # As sim/flight/builder.py: reset, then per sensing period iterate(grid, start) and 29 iterate().
    n = 40
    grid = paper_map(n, SEEDS[0])
    goal = (n - 1, n - 1)
    p = make_planner("pdaco-plus", seed=SEEDS[0], **params)
    p.reset(grid, (0, 0), goal)
    rng = np.random.default_rng(SEEDS[0])
    start = (0, 0)
    for _ in range(4):
        for _ in range(29):
            p.iterate()
        assert p.best is not None and is_valid_path(grid, p.best, start, goal)
        assert p.best_length >= astar(grid, start, goal)[1] - 1e-9
        start = tuple(int(v) for v in p.best[min(3, len(p.best) - 1)])
        occ = grid.occupied.copy()
        flip = rng.integers(0, n, size=(15, 2))
        occ[flip[:, 0], flip[:, 1]] = True
        occ[start], occ[goal] = False, False
        new = Grid(occ)
        if astar(new, start, goal)[0] is not None:
            grid = new
        p.iterate(grid, start)
    for _ in range(29):
        p.iterate()
    assert p.best is not None and is_valid_path(grid, p.best, start, goal)
    if p.config.heuristic == "detour":
        assert p.best_length <= astar(grid, start, goal)[1] * 1.05


def test_a_start_cut_off_from_the_goal_gives_no_path_and_no_error():
    occ = np.zeros((8, 8), bool)
    occ[:, 4] = True
    g = Grid(occ)
    for name in ("pdaco-plus", "pdaco"):
        r = solve(name, g, (0, 0), (7, 7), iterations=3, seed=SEEDS[0], **({"n_ants": 5} if name == "pdaco" else {}))
        assert not r.success and np.all(np.isinf(r.best_lengths))


@pytest.mark.parametrize("seed", SEEDS)
def test_pdaco_plus_reaches_the_optimum_on_50x50(seed):
    g = paper_map(50, seed)
    r = solve("pdaco-plus", g, (0, 0), (49, 49), iterations=30, seed=seed)
    opt = astar(g, (0, 0), (49, 49))[1]
    assert r.success and is_valid_path(g, r.path, (0, 0), (49, 49))
    assert opt - 1e-9 <= r.length <= 1.01 * opt


def test_pdaco_plus_is_deterministic_under_a_seed(grid20):
    a = solve("pdaco-plus", grid20, (0, 0), (19, 19), iterations=10, seed=SEEDS[2], local_reset=1)
    b = solve("pdaco-plus", grid20, (0, 0), (19, 19), iterations=10, seed=SEEDS[2], local_reset=1)
    assert np.array_equal(a.iteration_lengths, b.iteration_lengths) and np.array_equal(a.path, b.path)
