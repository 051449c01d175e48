import numpy as np
import pytest

from planning.changes import UnsolvableError, connected, dynamic_sequence, random_grid, toggle, translate
from planning.grid import Grid

START, GOAL = (0, 0), (19, 19)


@pytest.mark.parametrize("direction, shift", [("up", (-1, 0)), ("down", (1, 0)), ("left", (0, -1)), ("right", (0, 1))])
def test_translate_moves_every_obstacle_one_cell(direction, shift):
    rng = np.random.default_rng(0)
    g = random_grid(20, 20, 0.25, rng)
    moved = translate(g, direction, rng)
    dr, dc = shift
    for r, c in np.argwhere(g.occupied):
        nr, nc = r + dr, c + dc
        if 0 <= nr < 20 and 0 <= nc < 20:
            assert moved.occupied[nr, nc]
    # Cells that did not come from inside the map are the entering row/column.
    back = np.roll(moved.occupied, (-dr, -dc), axis=(0, 1))
    inner = np.ones((20, 20), bool)
    if dr:
        inner[0 if dr == -1 else -1, :] = False
    if dc:
        inner[:, 0 if dc == -1 else -1] = False
    assert np.array_equal(back[inner], g.occupied[inner])


def test_entering_row_follows_density():
    rng = np.random.default_rng(1)
    g = Grid(np.zeros((200, 200), bool))
    moved = translate(g, "right", rng, density=0.3)
    assert moved.occupied[:, 1:].sum() == 0
    assert 0.2 < moved.occupied[:, 0].mean() < 0.4


def test_toggle_changes_exactly_the_requested_counts():
    rng = np.random.default_rng(2)
    g = random_grid(30, 30, 0.25, rng, protected=[START, GOAL])
    free, obst = int((~g.occupied).sum()) - 2, int(g.occupied.sum())
    t = toggle(g, rng, fraction=0.1, protected=[START, GOAL])
    became_obst = int((t.occupied & ~g.occupied).sum())
    became_free = int((~t.occupied & g.occupied).sum())
    assert became_obst == round(0.1 * free)
    assert became_free == round(0.1 * obst)


def test_protected_cells_stay_free_and_solvable_stays_solvable():
    rng = np.random.default_rng(3)
    g = random_grid(20, 20, 0.3, rng, protected=[START, GOAL], solvable=True)
    assert connected(g, START, GOAL)
    for grid, what in dynamic_sequence(g, 20, rng, protected=[START, GOAL]):
        assert not grid.occupied[START] and not grid.occupied[GOAL], what
        assert connected(grid, START, GOAL), what


def test_unsolvable_raises_clearly():
    rng = np.random.default_rng(4)
    with pytest.raises(UnsolvableError, match="no sample in 5 tries"):
        random_grid(20, 20, 0.9, rng, protected=[START, GOAL], solvable=True, max_tries=5)


def test_same_seed_same_sequence():
    def run(seed):
        rng = np.random.default_rng(seed)
        g = random_grid(15, 15, 0.25, rng, protected=[(0, 0), (14, 14)], solvable=True)
        return [x.occupied.copy() for x, _ in dynamic_sequence(g, 6, rng, protected=[(0, 0), (14, 14)])]

    assert all(np.array_equal(a, b) for a, b in zip(run(5), run(5)))


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda rng: random_grid(0, 5, 0.2, rng), "at least one row"),
        (lambda rng: random_grid(5, 5, 1.5, rng), "density"),
        (lambda rng: translate(Grid(np.zeros((3, 3), bool)), "north", rng), "direction"),
        (lambda rng: toggle(Grid(np.zeros((3, 3), bool)), rng, fraction=2.0), "fraction"),
        (lambda rng: random_grid(5, 5, 0.2, rng, protected=[(9, 9)]), "outside"),
    ],
)
def test_bad_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call(np.random.default_rng(0))
