import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planning.changes import random_grid
from planning.grid import Grid
from planning.search import astar
from planning.smoothing import line_of_sight, prune


def exact_touches(a, b, n=4001):
    """Cells touched by the centre segment, by dense sampling plus corner neighbours."""
    t = np.linspace(0, 1, n)
    r = a[0] + 0.5 + t * (b[0] - a[0])
    c = a[1] + 0.5 + t * (b[1] - a[1])
    cells = set()
    for eps_r in (-1e-9, 1e-9):
        for eps_c in (-1e-9, 1e-9):
            cells |= set(zip(np.floor(r + eps_r).astype(int), np.floor(c + eps_c).astype(int)))
    return cells


def test_corner_passing_segments_check_both_cells():
    occ = np.zeros((3, 3), bool)
    occ[0, 1] = True
    g = Grid(occ)
    assert not line_of_sight(g, (1, 0), (0, 2))  # crosses (0, 1)
    # The diagonal (0,0)->(1,1) passes the corner shared with (0,1): blocked.
    assert not line_of_sight(g, (0, 0), (1, 1))
    assert line_of_sight(g, (1, 0), (2, 1))


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(0, 11), st.integers(0, 11), st.integers(0, 11), st.integers(0, 11))
def test_line_of_sight_is_conservative(seed, r0, c0, r1, c1):
    rng = np.random.default_rng(seed)
    g = random_grid(12, 12, 0.2, rng)
    touched = exact_touches((r0, c0), (r1, c1))
    free = all(not g.occupied[r, c] for r, c in touched if 0 <= r < 12 and 0 <= c < 12)
    if line_of_sight(g, (r0, c0), (r1, c1)):
        assert free


@pytest.mark.parametrize("seed", range(5))
def test_pruned_path_never_crosses_an_obstacle(seed):
    rng = np.random.default_rng(seed)
    g = random_grid(40, 40, 0.25, rng, protected=[(0, 0), (39, 39)], solvable=True)
    path, _ = astar(g, (0, 0), (39, 39))
    pr = prune(g, path)
    assert tuple(pr[0]) == (0, 0) and tuple(pr[-1]) == (39, 39)
    assert len(pr) < len(path)
    for a, b in zip(pr[:-1], pr[1:]):
        for r, c in exact_touches(tuple(a), tuple(b)):
            assert not g.occupied[r, c]
