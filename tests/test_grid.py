import math

import numpy as np
import pytest

from planning.grid import MOVES, SQRT2, Grid, direction_of, is_valid_path, octile, path_length


def test_moves_are_clockwise_neighbours():
    # k-1 and k+1 must be 45 degrees either side of k (PDACO's diffusion relies on it).
    angles = np.degrees(np.arctan2(MOVES[:, 1], -MOVES[:, 0])) % 360
    assert np.allclose(np.diff(angles), 45)


def test_corner_rule():
    occ = np.zeros((3, 3), bool)
    occ[0, 1] = True
    g = Grid(occ)
    ne = direction_of(-1, 1)
    assert not g.move_allowed((1, 0), ne)  # (1,0)->(0,1) blocked cell
    assert not g.move_allowed((1, 1), direction_of(-1, -1))  # passes the corner (0,1)
    gc = Grid(occ, corner_cutting=True)
    assert gc.move_allowed((1, 1), direction_of(-1, -1))
    assert not gc.move_allowed((1, 1), direction_of(-1, 0))


def test_no_move_leaves_the_grid():
    g = Grid(np.zeros((4, 5), bool))
    for k, (dr, dc) in enumerate(MOVES):
        for r in range(4):
            for c in range(5):
                inside = 0 <= r + dr < 4 and 0 <= c + dc < 5
                assert g.allowed[r, c, k] == inside


def test_octile_and_length():
    assert octile((0, 0), (3, 5)) == pytest.approx(3 * SQRT2 + 2)
    assert path_length([(0, 0), (1, 1), (1, 2)]) == pytest.approx(SQRT2 + 1)
    assert path_length([(0, 0)]) == 0.0


def test_is_valid_path():
    occ = np.zeros((3, 3), bool)
    occ[1, 1] = True
    g = Grid(occ)
    assert is_valid_path(g, [(0, 0), (0, 1), (0, 2), (1, 2), (2, 2)], (0, 0), (2, 2))
    assert not is_valid_path(g, [(0, 0), (1, 1), (2, 2)], (0, 0), (2, 2))  # through an obstacle
    assert not is_valid_path(g, [(0, 0), (0, 2)], (0, 0), (0, 2))  # a jump
    assert not is_valid_path(g, [(0, 1), (1, 2)], (0, 1), (1, 2))  # corner cut past (1, 1)
    assert is_valid_path(Grid(occ, corner_cutting=True), [(0, 1), (1, 2)], (0, 1), (1, 2))
    assert not is_valid_path(g, [(0, 0), (0, 1)], (0, 0), (2, 2))  # does not reach the goal
    assert not is_valid_path(g, [(0, 0), (0, 0), (0, 1)], (0, 0), (0, 1))  # standing still


@pytest.mark.parametrize(
    "occ, match",
    [
        (np.zeros(5, bool), "2-D"),
        (np.zeros((0, 3), bool), "empty"),
        (np.full((2, 2), 3), "0/1"),
    ],
)
def test_bad_grids(occ, match):
    with pytest.raises(ValueError, match=match):
        Grid(occ)


def test_bad_cells():
    occ = np.zeros((4, 4), bool)
    occ[2, 2] = True
    g = Grid(occ)
    with pytest.raises(ValueError, match="outside the grid of 4 x 4"):
        g.check_cell((4, 0), "start")
    with pytest.raises(ValueError, match="goal .* is on an obstacle"):
        g.check_cell((2, 2), "goal")
    with pytest.raises(ValueError, match="pair of integers"):
        g.check_cell("ab", "start")


def test_grid_is_immutable_copy():
    occ = np.zeros((3, 3), bool)
    g = Grid(occ)
    occ[0, 0] = True
    assert not g.occupied[0, 0]
    with pytest.raises(ValueError):
        g.occupied[0, 0] = True


def _numpy_path_length(path):
    """The numpy definition path_length's kernel must equal to the bit."""
    p = np.asarray(path, dtype=np.int64).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    d = np.abs(np.diff(p, axis=0))
    return float(np.sum(np.where((d[:, 0] > 0) & (d[:, 1] > 0), math.sqrt(2.0), d.max(axis=1).astype(float))))


@pytest.mark.parametrize("seed", [31, 4096, 777_777])
def test_path_length_equals_numpys_sum_to_the_bit(seed):
    rng = np.random.default_rng(seed)
    for n in list(range(0, 140)) + [int(v) for v in rng.integers(140, 6000, 60)]:
        path = np.cumsum(rng.integers(-2, 3, (n, 2)), axis=0)
        assert path_length(path) == _numpy_path_length(path)
