"""planning._geometry: the one move table, octile distance, path lengths and segment walk of the kernels."""

import numpy as np
import pytest

from planning import _geometry as G
from planning.grid import MOVES, MOVE_COSTS, Grid, direction_of, octile, path_length

SEEDS = [int(s) for s in np.random.default_rng(5_512_093).integers(1_000, 2**31 - 1, size=3)]


def test_the_move_table_is_planning_grids():
    assert np.array_equal(np.stack([G.DR, G.DC], axis=1), MOVES)
    assert np.array_equal(G.COST, MOVE_COSTS)
    for k, (dr, dc) in enumerate(MOVES):
        assert G.direction(dr, dc) == k == direction_of(dr, dc)
    assert G.direction(0, 0) == -1


@pytest.mark.parametrize("seed", SEEDS)
def test_octile_and_lengths_agree_with_the_grid_model(seed):
    rng = np.random.default_rng(seed)
    for _ in range(50):
        a, b = rng.integers(0, 40, 2), rng.integers(0, 40, 2)
        assert G.octile(a[0], a[1], b[0], b[1]) == pytest.approx(octile(a, b), abs=1e-12)
    for cols in (1, 2, 3, 7):
        # A random 8-connected walk inside cols columns, as (m, 2) cells and as flat cells.
        walk = [(20, 0)]
        while len(walk) < 30:
            dr, dc = MOVES[rng.integers(0, 8)]
            r, c = walk[-1][0] + dr, walk[-1][1] + dc
            if 0 <= c < cols:
                walk.append((r, c))
        cells = np.array(walk, np.int64)
        flat = cells[:, 0] * cols + cells[:, 1]
        assert G.cell_length(cells, len(cells)) == pytest.approx(path_length(cells), abs=1e-9)
        assert G.flat_length(flat, len(flat), cols) == pytest.approx(path_length(cells), abs=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_line_of_sight_is_the_conservative_supercover(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((25, 30)) < 0.3
    for _ in range(500):
        r0, r1 = rng.integers(0, 25, 2)
        c0, c1 = rng.integers(0, 30, 2)
        seen = G.line_of_sight(occ, r0, c0, r1, c1)
        assert seen == G.line_of_sight(occ, r1, c1, r0, c0)  # symmetric
        assert seen == G.segment_free(occ, r0 + 0.5, c0 + 0.5, r1 + 0.5, c1 + 0.5)
        if seen:
            # The cells the segment crosses are free and form a valid walk.
            allowed = Grid(occ).allowed
            buf = np.empty((abs(r1 - r0) + abs(c1 - c0) + 3, 2), np.int64)
            m = G.walk_segment(buf, 0, r0 + 0.5, c0 + 0.5, r1 + 0.5, c1 + 0.5, allowed)
            assert tuple(buf[0]) == (r0, c0) and tuple(buf[m - 1]) == (r1, c1)
            assert not occ[buf[:m, 0], buf[:m, 1]].any()
            assert (np.abs(np.diff(buf[:m], axis=0)) <= 1).all()


def test_a_corner_touch_needs_both_cells_beside_it():
    occ = np.zeros((2, 2), bool)
    occ[0, 1] = True  # the diagonal (0, 0) -> (1, 1) passes exactly through the corner beside it
    assert not G.line_of_sight(occ, 0, 0, 1, 1)
    occ[0, 1] = False
    assert G.line_of_sight(occ, 0, 0, 1, 1)
