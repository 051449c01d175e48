"""The safety layer's static map made row by row equals scipy's full feature transforms, ties included."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from sim.decide import _static_map_kernels as SK
from sim.decide.static_map import StaticMap


def _grids():
    rng = np.random.default_rng(29)
    for shape in ((1, 1), (1, 7), (7, 1), (5, 5), (17, 23), (40, 31), (64, 64)):
        for density in (0.02, 0.2, 0.5, 0.9):
            for _ in range(4):
                yield rng.random(shape) < density
    # Blocks like buildings (many equally near cells) and a single cell.
    g = np.zeros((60, 60), dtype=bool)
    g[10:20, 5:25] = g[30:50, 30:34] = g[44, 10] = True
    yield g
    one = np.zeros((9, 9), dtype=bool)
    one[4, 4] = True
    yield one


def _full(occupied: np.ndarray, feature: bool) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = occupied.shape
    col = np.empty((rows, cols), dtype=np.int32)
    above = np.empty_like(col)
    out_r, out_c = np.empty_like(col), np.empty_like(col)
    g = np.empty(cols, dtype=np.int64)
    SK.column_pass(occupied, feature, above, g, col)
    for r in range(rows):
        SK.row_pass(r, col, out_r, out_c, g)
    return out_r, out_c


@pytest.mark.parametrize("feature", [True, False])
def test_rows_equal_scipy(feature):
    n = 0
    for occ in _grids():
        if not (occ == feature).any():
            continue
        want = ndimage.distance_transform_edt(occ != feature, return_distances=False, return_indices=True)
        got_r, got_c = _full(occ, feature)
        assert np.array_equal(got_r, want[0]) and np.array_equal(got_c, want[1]), occ.shape
        n += 1
    assert n > 50


def test_prepare_makes_the_rows_read():
    rng = np.random.default_rng(3)
    occ = rng.random((30, 40)) < 0.3
    m = StaticMap(occ.shape)
    m.take(occ)
    traj = rng.uniform(-1.0, 21.0, size=(5, 8, 2))
    _, near_r, near_c, free_r, free_c = m.prepare(traj, 0.0, 0.0, 0.5)
    want_near = ndimage.distance_transform_edt(~occ, return_distances=False, return_indices=True)
    want_free = ndimage.distance_transform_edt(occ, return_distances=False, return_indices=True)
    for x, y in traj.reshape(-1, 2):
        if not (0.0 <= x <= 20.0 and 0.0 <= y <= 15.0):
            continue
        r, c = min(int(y / 0.5), 29), min(int(x / 0.5), 39)
        rr = slice(max(r - 1, 0), r + 2)
        got, want = ((free_r, free_c), want_free) if occ[r, c] else ((near_r, near_c), want_near)
        assert np.array_equal(got[0][rr], want[0][rr]) and np.array_equal(got[1][rr], want[1][rr])


def test_no_free_cell():
    m = StaticMap((4, 4))
    m.take(np.ones((4, 4), dtype=bool))
    _, _, _, free_r, free_c = m.prepare(np.full((1, 1, 2), 1.0), 0.0, 0.0, 1.0)
    assert (free_r == -(10 ** 6)).all() and (free_c == -(10 ** 6)).all()
