"""Fuzz the planning boundary (issue 11): planner parameters, cells, solve().

The contract: every input either runs correctly (a valid path or none,
within a time bound) or raises a ValueError whose one-line message names
what is wrong. Never another exception, a crash or a hang. The explicit
lists below are the distinct bad inputs counted for the issue; hypothesis
then tries many more of the same kinds. Finally the numba kernels of every
planner run once under ``NUMBA_BOUNDSCHECK=1`` in a subprocess.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planning._params import check_int, check_real
from planning.api import make_planner, solve
from planning.grid import Grid, as_cell, is_valid_path
from planning.search import astar

ROOT = Path(__file__).resolve().parents[1]
NAN, INF = float("nan"), float("inf")
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: planner -> (parameter, bad value). Each pair is one distinct bad input.
BAD_PARAMS: dict[str, list[tuple[str, object]]] = {
    "pso": [
        ("w", NAN), ("w", INF), ("w", -0.1), ("w", 11.0), ("w", True), ("w", "0.7"), ("w", None), ("w", [0.7]),
        ("c1", INF), ("c1", NAN), ("c1", -1.0), ("c1", False), ("c2", -INF), ("c2", 1e9), ("c2", "x"),
        ("n_particles", 2.7), ("n_particles", 3.0), ("n_particles", 0), ("n_particles", -5), ("n_particles", True),
        ("n_particles", 10**6), ("n_particles", "20"), ("n_particles", NAN),
        ("n_via", 0), ("n_via", 1.5), ("n_via", 101), ("n_via", False),
        ("vmax", 0.0), ("vmax", -1.0), ("vmax", NAN), ("vmax", INF), ("vmax", "fast"),
        ("init_noise", NAN), ("init_noise", -1.0), ("init_noise", INF), ("init_noise", True),
        ("penalty", NAN), ("penalty", -0.5), ("penalty", 1e7),
        ("reseed_fraction", 1.5), ("reseed_fraction", -0.1), ("reseed_fraction", NAN), ("reseed_fraction", True),
        ("no_such", 1), ("alpha", 1.0),
    ],
    "qlearning": [
        ("alpha", 0.0), ("alpha", NAN), ("alpha", 1.5), ("alpha", True), ("alpha", "0.5"),
        ("gamma", 1.5), ("gamma", -0.1), ("gamma", NAN), ("gamma", INF),
        ("epsilon", 1.1), ("epsilon", NAN), ("epsilon", -INF),
        ("epsilon_min", -0.1), ("epsilon_min", NAN), ("epsilon_min", 0.5),  # 0.5 > epsilon 0.3
        ("epsilon_decay", 0.0), ("epsilon_decay", 1.01), ("epsilon_decay", NAN),
        ("block_reward", NAN), ("block_reward", -INF), ("block_reward", 1e7),
        ("goal_reward", INF), ("goal_reward", NAN), ("goal_reward", -1e9), ("goal_reward", "100"),
        ("shaping", NAN), ("shaping", -1.0), ("shaping", INF), ("shaping", False),
        ("max_steps", 0), ("max_steps", 2.5), ("max_steps", 10**8), ("max_steps", True), ("max_steps", INF),
        ("speed", 1),
    ],
    "rrt": [
        ("n_trees", 0), ("n_trees", 2.7), ("n_trees", True), ("n_trees", 101), ("n_trees", "5"),
        ("step", INF), ("step", NAN), ("step", 0.0), ("step", -2.0), ("step", 0.001), ("step", 1e7), ("step", True),
        ("goal_bias", 1.0), ("goal_bias", -0.1), ("goal_bias", NAN), ("goal_bias", INF),
        ("max_nodes", 1), ("max_nodes", 2.5), ("max_nodes", 10**7), ("max_nodes", False), ("max_nodes", NAN),
        ("depth", 3),
    ],
    "astar": [("x", 1), ("n_ants", 50)],
    "dijkstra": [("heuristic", "octile")],
    "dstar-lite": [("alpha", 1.0)],
}
#: Combinations that are bad together although each value is allowed alone.
BAD_COMBOS = [
    ("qlearning", {"epsilon": 0.1, "epsilon_min": 0.2}),
    ("rrt", {"n_trees": 100, "max_nodes": 1_000_000}),
    ("rrt", {"n_trees": 600}),
]
#: Bad seeds for every planner.
BAD_SEEDS = [-1, 2.5, "7", True, NAN, [1, 2]]

#: Bad start cells (the goal is (4, 4) on a free 5 x 5 grid); the same values are tried as goals.
BAD_CELLS = [
    "11", "0,0", b"00", (0.9, 0.9), (1.0, 1.0), (True, False), (np.True_, 0), (0, None), (None, None), None, 3,
    (1,), (1, 2, 3), (), [0.5, 1], {0: 0, 1: 1}, {0, 1}, (NAN, 0), (INF, 0), ("1", "1"), np.array([0.0, 1.0]),
    np.array([[0, 1]]), np.array([True, False]), (-1, 0), (0, 5), (5, 0), (10**30, 0), (-(10**30), 2),
    (np.int64(-1), 0), (2**63, 0), (1 + 0j, 0), (3, 3),  # (3, 3): occupied in OCC below
]
#: Bad solve() arguments beyond parameters and cells: (keyword overrides, words in the message).
BAD_SOLVE = [
    ({"iterations": 2.5}, "iterations"), ({"iterations": 0}, "iterations"), ({"iterations": -3}, "iterations"),
    ({"iterations": True}, "iterations"), ({"iterations": "10"}, "iterations"), ({"iterations": NAN}, "iterations"),
    ({"iterations": INF}, "iterations"), ({"iterations": 10**7}, "iterations"), ({"iterations": None}, "iterations"),
    ({"name": "ant-lion"}, "unknown planner"), ({"name": 5}, "unknown planner"), ({"name": None}, "unknown planner"),
    ({"name": ""}, "unknown planner"), ({"grid": np.zeros((5, 5), bool)}, "Grid"), ({"grid": None}, "Grid"),
    ({"grid": [[0, 0], [0, 0]]}, "Grid"),
]
PLANNER_NAMES = ["pso", "qlearning", "rrt", "astar", "dijkstra", "dstar-lite"]

OCC = np.zeros((5, 5), bool)
OCC[3, 3] = True
GRID = Grid(OCC)


def _one_line_naming(err: BaseException, *words: str) -> None:
    msg = str(err)
    assert "\n" not in msg and msg.strip(), msg
    for w in words:
        assert w in msg, (w, msg)


def count_bad_inputs() -> dict[str, int]:
    """Distinct bad inputs by boundary, for the issue's tally."""
    params = {(n, k, repr(v)) for n, pairs in BAD_PARAMS.items() for k, v in pairs}
    params |= {(n, repr(sorted(p.items()))) for n, p in BAD_COMBOS}
    params |= {(n, "seed", repr(s)) for n in PLANNER_NAMES for s in BAD_SEEDS}
    cells = {(which, repr(c)) for c in BAD_CELLS for which in ("start", "goal")}
    cells |= {repr(sorted(kw.items())) for kw, _ in BAD_SOLVE}
    return {"planner parameters": len(params), "cells and solve()": len(cells)}


def test_the_suite_tries_enough_distinct_bad_inputs():
    counts = count_bad_inputs()
    assert counts["planner parameters"] >= 140 and counts["cells and solve()"] >= 75, counts


@pytest.mark.parametrize("name, key, value", [(n, k, v) for n, pairs in BAD_PARAMS.items() for k, v in pairs],
                         ids=lambda x: repr(x)[:30])
def test_a_bad_parameter_is_one_line_naming_it(name, key, value):
    with pytest.raises(ValueError) as err:
        make_planner(name, seed=0, **{key: value})
    _one_line_naming(err.value, key, name)
    # The same through solve(), which the world file and the sweep use too.
    with pytest.raises(ValueError):
        solve(name, GRID, (0, 0), (4, 4), iterations=1, **{key: value})


@pytest.mark.parametrize("name, params", BAD_COMBOS)
def test_bad_combinations_are_refused(name, params):
    with pytest.raises(ValueError) as err:
        make_planner(name, seed=0, **params)
    _one_line_naming(err.value, name)


@pytest.mark.parametrize("name", PLANNER_NAMES)
@pytest.mark.parametrize("seed", BAD_SEEDS, ids=repr)
def test_a_bad_seed_is_refused(name, seed):
    with pytest.raises(ValueError) as err:
        make_planner(name, seed=seed)
    _one_line_naming(err.value, "seed")


def test_the_issue_examples():
    # n_particles = 2.7 was truncated; w = nan, c1 = inf, init_noise = nan, RRT step = inf,
    # Q-learning shaping = nan and goal_reward = inf were accepted without a word.
    for name, kw, words in [
        ("pso", {"n_particles": 2.7}, "n_particles must be an integer in [1, 1000], got 2.7"),
        ("pso", {"w": NAN}, "w must be a finite number in [0, 10], got nan"),
        ("pso", {"c1": INF}, "c1 must be a finite number in [0, 10], got inf"),
        ("pso", {"init_noise": NAN}, "init_noise must be a finite number in [0, 1000000], got nan"),
        ("rrt", {"step": INF}, "step must be a finite number in [0.01, 1000000], got inf"),
        ("qlearning", {"shaping": NAN}, "shaping must be a finite number in [0, 1000000], got nan"),
        ("qlearning", {"goal_reward": INF}, "goal_reward must be a finite number in [-1000000, 1000000], got inf"),
    ]:
        with pytest.raises(ValueError) as err:
            solve(name, GRID, (0, 0), (4, 4), iterations=2, **kw)
        assert str(err.value) == f"{name}: {words}"
    with pytest.raises(ValueError, match=r"iterations must be an integer in \[1, 1000000\], got 2.5"):
        solve("astar", GRID, (0, 0), (4, 4), iterations=2.5)
    for start, words in [("11", "'11' (str)"), ((0.9, 0.9), "0.9 is float"), ((True, False), "True is a boolean")]:
        with pytest.raises(ValueError) as err:
            solve("astar", GRID, start, (4, 4), iterations=1)
        _one_line_naming(err.value, "start must be a (row, col) pair of integers", words)


@pytest.mark.parametrize("cell", BAD_CELLS, ids=lambda c: repr(c)[:25])
@pytest.mark.parametrize("which", ["start", "goal"])
def test_a_bad_cell_is_refused(cell, which):
    start, goal = (cell, (4, 4)) if which == "start" else ((0, 0), cell)
    for name in ("astar", "pso"):
        with pytest.raises(ValueError) as err:
            solve(name, GRID, start, goal, iterations=1)
        _one_line_naming(err.value, which)
    p = make_planner("dstar-lite")
    p.reset(GRID, (0, 0), (4, 4))
    if which == "start" and cell is not None:  # iterate(start=None) keeps the start
        with pytest.raises(ValueError) as err:
            p.iterate(start=cell)
        _one_line_naming(err.value, "start")


@pytest.mark.parametrize("kw, words", BAD_SOLVE, ids=lambda x: repr(x)[:30])
def test_bad_solve_arguments_are_refused(kw, words):
    args = {"name": "astar", "grid": GRID, "start": (0, 0), "goal": (4, 4), "iterations": 3}
    args.update(kw)
    with pytest.raises(ValueError) as err:
        solve(args.pop("name"), args.pop("grid"), args.pop("start"), args.pop("goal"), **args)
    _one_line_naming(err.value, words)


def test_integer_cells_of_any_integer_type_are_accepted():
    for cell in [(1, 2), [1, 2], (np.int32(1), np.int64(2)), np.array([1, 2]), np.array([1, 2], np.uint8)]:
        assert GRID.check_cell(cell) == (1, 2) and type(GRID.check_cell(cell)[0]) is int


def test_the_checks_return_plain_numbers():
    assert check_real("x", np.float32(0.5), 0, 1) == 0.5 and type(check_real("x", 1, 0, 2)) is float
    assert check_int("n", np.int64(3), 1, 5) == 3 and type(check_int("n", np.int16(3))) is int
    for bad in (NAN, INF, -INF, True, "1", None, [1], 1 + 0j):
        with pytest.raises(ValueError, match="x must be a finite number"):
            check_real("x", bad)
    with pytest.raises(ValueError, match=r"x must be a finite number in \(0, 1\), got 1.0"):
        check_real("x", 1.0, 0, 1, lo_open=True, hi_open=True)


# -- hypothesis --------------------------------------------------------------------
ANY_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-20, 20),
    st.integers(-10, 200),
    st.integers(-(10**20), 10**20),
    st.booleans(),
    st.none(),
    st.text(max_size=4),
    st.lists(st.integers(0, 3), max_size=3),
    st.sampled_from([0, 1, 2, 0.0, 0.01, 0.5, 0.999, 1.0, 1e-300, 5e-324, 1e6, 1e300, -0.0]),
)
PARAM_NAMES = {
    "pso": ["n_particles", "n_via", "w", "c1", "c2", "vmax", "init_noise", "penalty", "reseed_fraction"],
    "qlearning": ["alpha", "gamma", "epsilon", "epsilon_min", "epsilon_decay", "block_reward", "goal_reward",
                  "shaping", "max_steps"],
    "rrt": ["n_trees", "step", "goal_bias", "max_nodes"],
}


@st.composite
def planner_and_params(draw):
    name = draw(st.sampled_from(sorted(PARAM_NAMES)))
    keys = draw(st.lists(st.sampled_from(PARAM_NAMES[name] + ["bogus"]), min_size=1, max_size=3, unique=True))
    return name, {k: draw(ANY_VALUE) for k in keys}


@st.composite
def small_problem(draw):
    rows, cols = draw(st.integers(1, 8)), draw(st.integers(1, 8))
    if rows * cols < 2:
        cols = 2
    occ = np.array(draw(st.lists(st.booleans(), min_size=rows * cols, max_size=rows * cols))).reshape(rows, cols)
    cells = [(r, c) for r in range(rows) for c in range(cols)]
    start, goal = draw(st.sampled_from(cells)), draw(st.sampled_from(cells))
    occ[start] = occ[goal] = False
    return Grid(occ, corner_cutting=draw(st.booleans())), start, goal


@pytest.mark.timeout(900)  # a hang guard, not a speed check
@FUZZ
@given(planner_and_params(), small_problem(), st.integers(0, 2**63 - 1))
def test_fuzzed_parameters_run_correctly_or_are_refused(np_, problem, seed):
    name, params = np_
    grid, start, goal = problem
    try:
        planner = make_planner(name, seed=seed, **params)
    except ValueError as err:
        msg = str(err)
        assert "\n" not in msg and msg.startswith(f"{name}: ")
        assert any(k in msg for k in params), msg
        return
    planner.reset(grid, start, goal)
    for _ in range(2):
        length = planner.iterate()
        assert length == INF or (math.isfinite(length) and length >= 0)
    # A path is reported exactly when its length is finite; it is valid; none on an unsolvable grid.
    assert (planner.best is None) == (planner.best_length == INF)
    assert planner.best is None or is_valid_path(grid, planner.best, start, goal)
    assert planner.best is None or math.isfinite(astar(grid, start, goal)[1])


CELL_VALUES = st.one_of(
    st.tuples(st.integers(-3, 9), st.integers(-3, 9)),
    st.lists(st.integers(-(2**70), 2**70), min_size=0, max_size=3),
    st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)),
    st.tuples(st.booleans(), st.booleans()),
    st.text(max_size=3),
    st.none(),
    st.integers(),
    st.tuples(st.integers(0, 4), st.one_of(st.floats(0, 4), st.text(max_size=1), st.none())),
)


@FUZZ
@given(CELL_VALUES)
def test_fuzzed_cells_are_integers_in_the_grid_or_refused(cell):
    try:
        r, c = GRID.check_cell(cell, "start")
    except ValueError as err:
        assert "\n" not in str(err) and str(err).startswith("start ")
        return
    assert type(r) is int and type(c) is int and 0 <= r < 5 and 0 <= c < 5 and not OCC[r, c]
    assert (r, c) == tuple(int(v) for v in cell) and as_cell(cell) == (r, c)
    assert not any(isinstance(v, (bool, float, str)) for v in cell)


@FUZZ
@given(st.sampled_from(PLANNER_NAMES), CELL_VALUES, st.one_of(st.integers(-2, 4), st.floats(0, 3), st.booleans()))
def test_fuzzed_solve_calls_run_or_are_refused(name, start, iterations):
    try:
        res = solve(name, GRID, start, (4, 4), iterations=iterations, seed=1)
    except ValueError as err:
        assert "\n" not in str(err)
        return
    assert isinstance(iterations, int) and not isinstance(iterations, bool) and iterations >= 1
    assert len(res.best_lengths) == iterations
    if res.success:
        assert is_valid_path(GRID, res.path, tuple(int(v) for v in start), (4, 4))


# -- numba bounds checking -----------------------------------------------------------
def test_every_planner_kernel_runs_clean_under_numba_boundscheck(tmp_path):
    """Out-of-bounds reads and writes in the kernels raise under NUMBA_BOUNDSCHECK=1;
    a fresh cache dir makes numba compile them with the checks (about a minute on 2 cores)."""
    env = dict(os.environ, NUMBA_BOUNDSCHECK="1", NUMBA_CACHE_DIR=str(tmp_path / "numba"), NUMBA_NUM_THREADS="2",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "boundscheck_kernels.py")], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    assert done.stdout.startswith("ok ") and int(done.stdout.split()[1]) >= 100


def test_negative_zero_is_zero_for_a_real_parameter():
    # Found by the fuzzer: init_noise = -0.0 passed the range check and numpy
    # refused it as a normal distribution's scale.
    from planning.api import make_planner, solve
    from planning.grid import Grid

    p = make_planner("pso", seed=7, init_noise=-0.0)
    assert math.copysign(1.0, p.params["init_noise"]) == 1.0
    res = solve("pso", Grid(np.zeros((1, 2), dtype=bool)), (0, 0), (0, 1), iterations=2, seed=7, init_noise=-0.0)
    assert res.success
