import numpy as np
import pytest

from planning.api import solve
from planning.changes import dynamic_sequence, random_grid
from planning.grid import Grid, is_valid_path, path_length
from planning.search import DStarLite, astar, cost_to_go, dijkstra


def test_astar_reproduces_movingai_arena(arena, arena_scenarios):
    assert len(arena_scenarios) > 100
    for start, goal, optimal in arena_scenarios:
        path, length = astar(arena, start, goal)
        assert length == pytest.approx(optimal, abs=1e-4), (start, goal)
        assert is_valid_path(arena, path, start, goal)
        assert path_length(path) == pytest.approx(length)


def test_dijkstra_and_cost_to_go_agree_with_astar(arena, arena_scenarios):
    goal = arena_scenarios[-1][1]
    field = cost_to_go(arena, goal)
    for start, g, optimal in arena_scenarios[-30:]:
        assert dijkstra(arena, start, g)[1] == pytest.approx(astar(arena, start, g)[1])
    for start, _, _ in arena_scenarios[::10]:
        assert field[start] == pytest.approx(astar(arena, start, goal)[1])


def test_unreachable_goal():
    occ = np.zeros((5, 5), bool)
    occ[:, 2] = True
    g = Grid(occ)
    assert astar(g, (0, 0), (0, 4)) == (None, float("inf"))
    assert np.isinf(cost_to_go(g, (0, 4))[0, 0])
    d = DStarLite(g, (0, 0), (0, 4))
    assert d.plan() == (None, float("inf"))
    r = solve("astar", g, (0, 0), (0, 4), iterations=2)
    assert not r.success and r.path.shape == (0, 2)


@pytest.mark.parametrize("seed", range(4))
def test_dstar_lite_equals_astar_after_every_change(seed):
    rng = np.random.default_rng(seed)
    start, goal = (0, 0), (39, 39)
    grid = random_grid(40, 40, 0.25, rng, protected=[start, goal], solvable=True)
    d = DStarLite(grid, start, goal)
    for g, _ in dynamic_sequence(grid, 12, rng, protected=[start, goal]):
        d.update(g)
        path, length = d.plan()
        assert length == pytest.approx(astar(g, start, goal)[1], abs=1e-9)
        assert is_valid_path(g, path, start, goal)
        assert path_length(path) == pytest.approx(length)


def test_dstar_lite_follows_a_moving_start_and_blocked_paths():
    rng = np.random.default_rng(11)
    start, goal = (0, 0), (29, 29)
    grid = random_grid(30, 30, 0.2, rng, protected=[start, goal], solvable=True)
    d = DStarLite(grid, start, goal)
    path, _ = d.plan()
    for step in range(1, 12):
        pos = tuple(path[1])
        # Block a cell on the remaining path (not the next one) now and then.
        occ = grid.occupied.copy()
        if step % 3 == 0 and len(path) > 4:
            occ[tuple(path[3])] = True
        occ[pos] = False
        occ[goal] = False
        new = Grid(occ)
        if astar(new, pos, goal)[0] is None:
            continue
        grid = new
        d.update(grid, pos)
        path, length = d.plan()
        assert length == pytest.approx(astar(grid, pos, goal)[1], abs=1e-9)
        assert is_valid_path(grid, path, pos, goal)


@pytest.mark.parametrize("seed", [48_611, 1_370_265_113])
def test_dstar_lite_repair_is_local(seed):
    rng = np.random.default_rng(seed)
    start, goal = (0, 0), (99, 99)
    grid = random_grid(100, 100, 0.25, rng, protected=[start, goal], solvable=True)
    d = DStarLite(grid, start, goal)
    path, _ = d.plan()
    first = d.expanded
    assert first > 1000
    d.update(grid.with_occupied(grid.occupied.copy()))  # the same cells: nothing to expand
    d.plan()
    assert d.expanded == 0
    # Block path cells next to the start (where a vehicle's sensor finds changes;
    # D* Lite searches from the goal, so only the start's end is searched again).
    occ = grid.occupied.copy()
    blocked = 0
    for cell in path[2:20]:
        occ[tuple(cell)] = True
        if astar(Grid(occ), start, goal)[0] is None:
            occ[tuple(cell)] = False  # that one would cut every path
            continue
        blocked += 1
        if blocked == 3:
            break
    assert blocked == 3
    new = Grid(occ)
    d.update(new)
    repaired, length = d.plan()
    assert 0 < d.expanded < first / 4
    assert length == pytest.approx(astar(new, start, goal)[1], abs=1e-9)
    assert is_valid_path(new, repaired, start, goal)
