"""sim/decide/plan_check.py on plain grids: each kind of invalid path says what is wrong with it, and
every registered planner's paths on random solvable grids pass."""

from __future__ import annotations

import numpy as np
import pytest

from planning.api import registered, solve
from planning.changes import random_grid
from planning.grid import Grid, is_valid_path
from sim.decide.plan_check import check_plan

#: A 6 x 8 grid: a wall down column 4 over rows 0-3 (rows 4 and 5 open under it).
OCC = np.zeros((6, 8), dtype=bool)
OCC[0:4, 4] = True
GRID = Grid(OCC)
START, GOAL = (0, 0), (0, 7)
#: The way under the wall: down to row 4, east under it, up to the goal (no corner cut at its foot).
WAY = np.array([[0, 0], [1, 1], [2, 2], [3, 3], [4, 3], [4, 4], [4, 5], [3, 6], [2, 7], [1, 7], [0, 7]])


def test_a_valid_path_passes():
    assert is_valid_path(GRID, WAY, START, GOAL)
    assert check_plan(WAY, GRID, START, GOAL) is None


@pytest.mark.parametrize("path, why", [
    # A straight line through the wall: 8-adjacent, but across occupied cells.
    ([[0, c] for c in range(8)], "cell 4 (0, 4) is occupied"),
    # Every fourth cell of the way: the first step jumps.
    (WAY[::4].tolist() + [[1, 7], [0, 7]], "step 1 jumps from (0, 0) to (4, 3)"),
    # Not from the vehicle's cell.
    (WAY[2:].tolist(), "it starts at (2, 2), not at the vehicle's cell (0, 0)"),
    # Halfway, at the wall's foot: the straight segment on to the goal would cross it.
    (WAY[:5].tolist(), "it ends at (4, 3), not at the goal cell (0, 7) (the segment on to the goal crosses "
                       "occupied cells)"),
    # Past the wall: the segment on would be clear, but the plan must still reach the goal.
    (WAY[:8].tolist(), "it ends at (3, 6), not at the goal cell (0, 7) (the segment on to the goal is clear, "
                       "but the plan must reach it)"),
    # Only the goal cell.
    ([[0, 7]], "it starts at (0, 7), not at the vehicle's cell (0, 0)"),
    # A cell twice: a step that stays.
    (WAY[:3].tolist() + [[2, 2]] + WAY[3:].tolist(), "step 3 stays at (2, 2)"),
    # Diagonally past the wall's foot: (3, 3) -> (4, 4) has (3, 4) occupied beside it.
    (WAY[:4].tolist() + WAY[5:].tolist(), "step 4 cuts the corner from (3, 3) to (4, 4)"),
])
def test_each_kind_of_invalid_path_says_what_is_wrong(path, why):
    p = np.array(path, dtype=np.int64)
    assert check_plan(p, GRID, START, GOAL) == why
    assert not is_valid_path(GRID, p, START, GOAL)  # the grid's own rule agrees


def test_the_corner_rule_is_the_grids_unless_told():
    occ = np.zeros((3, 3), dtype=bool)
    occ[0, 1] = True  # (0, 0) -> (1, 1) passes an occupied orthogonal neighbour
    path = np.array([[0, 0], [1, 1], [2, 2]])
    why = "step 1 cuts the corner from (0, 0) to (1, 1)"
    assert check_plan(path, Grid(occ), (0, 0), (2, 2)) == why
    assert check_plan(path, Grid(occ, corner_cutting=True), (0, 0), (2, 2)) is None
    assert check_plan(path, Grid(occ), (0, 0), (2, 2), corner_cut=True) is None
    assert check_plan(path, Grid(occ, corner_cutting=True), (0, 0), (2, 2), corner_cut=False) == why


def test_an_occupied_cell_after_a_jump_names_the_jump_first():
    path = np.array([[0, 0], [0, 2], [0, 4], [0, 5], [0, 6], [0, 7]])
    assert check_plan(path, GRID, START, GOAL) == "step 1 jumps from (0, 0) to (0, 2)"


def test_mutated_paths_are_refused_exactly_when_the_grid_refuses_them():
    # An independent rule (planning.grid.is_valid_path) on random damage to valid paths.
    rng = np.random.default_rng(20_27)
    refused = 0
    for k in range(150):
        grid = random_grid(12, 12, 0.25, rng, protected=[(0, 0), (11, 11)], solvable=True)
        path = solve("astar", grid, (0, 0), (11, 11), iterations=1).path.copy()
        i = int(rng.integers(len(path)))
        path[i] = np.clip(path[i] + rng.integers(-2, 3, size=2), 0, 11)
        if k % 3 == 0:
            path = path[: int(rng.integers(1, len(path) + 1))]
        why = check_plan(path, grid, (0, 0), (11, 11))
        assert (why is None) == is_valid_path(grid, path, (0, 0), (11, 11)), (k, path.tolist(), why)
        refused += why is not None
    assert 50 < refused < 150  # both answers were tried


#: Map seeds of the registered planners' check (each a different map).
SEEDS = (48_213_907, 1_902_771_455, 3_377_004_161, 77_001)
SIZE, DENSITY = 14, 0.25
#: Iterations an iterative planner gets (enough for each to find a path on these 14 x 14 maps, either corner rule).
ITERATIONS = 100


@pytest.mark.parametrize("name", sorted(registered()))
@pytest.mark.parametrize("corner_cutting", [False, True])
def test_every_registered_planners_paths_pass(name, corner_cutting):
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        goal = (SIZE - 1, int(rng.integers(SIZE // 2, SIZE)))
        # Solvable without cutting a corner (RRT's segments never touch an occupied corner, by design).
        solvable = random_grid(SIZE, SIZE, DENSITY, rng, protected=[(0, 0), goal], solvable=True)
        grid = Grid(solvable.occupied, corner_cutting=corner_cutting)
        result = solve(name, grid, (0, 0), goal, iterations=ITERATIONS, seed=seed)
        assert result.success, f"{name} found no path on map {seed}"
        assert check_plan(result.path, grid, (0, 0), goal) is None, (name, seed)
