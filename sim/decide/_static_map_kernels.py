"""Numba kernels of the safety layer's static map: scipy's feature transform, row by row, on demand.

The shield's static clearance (``_safety_kernels.static_clearances``) reads, for
a few cells round each predicted sample, the nearest occupied (or free) cell
that ``scipy.ndimage.distance_transform_edt(..., return_indices=True)`` names.
Two full transforms of the 300 x 300 sample grid cost about 3 ms a scan, most
of a battlefield flight's safety check, while a scan's checks read a few dozen
of its rows. scipy's algorithm (ni_morphology.c, ``_ComputeFT`` and
``_VoronoiFT``: Maurer, Qi and Raghavan 2003) is separable: a pass down every
column (the nearest feature in the column), then a pass along every row that
depends only on that row of the first pass. So the first pass is made for the
whole grid and the second only for the rows read, each repeating
``_VoronoiFT``'s arithmetic and the order it settles ties in, so that every
row made holds the indices scipy returns (tests/test_static_map.py compares
them on random grids).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sim.decide._safety_kernels import sample_cell


@njit(cache=True)
def column_pass(occupied, feature, above, below, out):
    """Fill ``out`` (rows, cols) int32 with the row of the nearest feature cell in each cell's column
    (features: the cells where ``occupied`` equals ``feature``), -1 when the column has none; of
    two equally near, the upper one (smaller row), as ``_VoronoiFT`` along a column settles it.
    ``above`` (rows, cols) int32 and ``below`` (cols,) int64 are scratch. Returns whether any cell
    is a feature. Both sweeps go row by row (the arrays' order): down for the nearest feature
    above each cell, then up for the one below."""
    rows, cols = occupied.shape
    for c in range(cols):
        above[0, c] = 0 if occupied[0, c] == feature else -1
        below[c] = -1
    for r in range(1, rows):
        for c in range(cols):
            above[r, c] = r if occupied[r, c] == feature else above[r - 1, c]
    for r in range(rows - 1, -1, -1):
        for c in range(cols):
            if occupied[r, c] == feature:
                below[c] = r
            up = above[r, c]
            if up < 0:
                out[r, c] = below[c]
            elif below[c] < 0 or r - up <= below[c] - r:
                out[r, c] = up
            else:
                out[r, c] = below[c]
    for c in range(cols):
        if below[c] >= 0:
            return True
    return False


@njit(cache=True)
def row_pass(r, colrow, out_r, out_c, g):
    """Row ``r`` of the feature transform (``_VoronoiFT`` along axis 1, rank 2, no sampling): each
    cell's nearest feature, from ``colrow`` (rows, cols), the first pass; written into row ``r`` of
    ``out_r``, ``out_c`` (rows, cols) int32. ``g`` (cols,) int64 is scratch (the envelope's sites)."""
    cols = colrow.shape[1]
    fr = colrow[r]
    l = -1
    for ii in range(cols):
        if fr[ii] >= 0:
            t = float(fr[ii] - r)
            wr = t * t
            while l >= 1:
                idx1 = g[l]
                idx2 = g[l - 1]
                a = float(idx1 - idx2)
                b = float(ii - idx1)
                c = a + b
                tu = float(fr[idx2] - r)
                tv = float(fr[idx1] - r)
                ur = tu * tu
                vr = tv * tv
                if c * vr - b * ur - a * wr - a * b * c <= 0.0:
                    break
                l -= 1
            l += 1
            g[l] = ii
    maxl = l
    if maxl < 0:
        return
    l = 0
    for ii in range(cols):
        t0 = float(fr[g[l]] - r)
        t1 = float(g[l] - ii)
        delta1 = t0 * t0 + t1 * t1
        while l < maxl:
            t0 = float(fr[g[l + 1]] - r)
            t1 = float(g[l + 1] - ii)
            delta2 = t0 * t0 + t1 * t1
            if delta1 <= delta2:
                break
            delta1 = delta2
            l += 1
        out_r[r, ii] = fr[g[l]]
        out_c[r, ii] = g[l]


@njit(cache=True)
def _ensure(r, colrow, out_r, out_c, done, g):
    """Rows ``r - 1`` to ``r + 1`` (those in the grid) made, once each (``done`` (rows,) bool)."""
    rows = colrow.shape[0]
    for rr in range(max(r - 1, 0), min(r + 2, rows)):
        if not done[rr]:
            row_pass(rr, colrow, out_r, out_c, g)
            done[rr] = True


@njit(cache=True)
def _first_pass(occupied, feature, col, out_r, out_c, done, above, below):
    """The first pass of one map (features: cells where ``occupied`` equals ``feature``); with no
    feature anywhere, every cell names the cell (-10**6, -10**6), as the safety layer's full
    transforms did (no free cell anywhere near)."""
    if not column_pass(occupied, feature, above, below, col):
        out_r[:] = -(10 ** 6)
        out_c[:] = -(10 ** 6)
        done[:] = True


@njit(cache=True)
def ensure_rows(traj, occupied, x0, y0, cell, made, near_col, near_r, near_c, near_done,
                free_col, free_r, free_c, free_done, above, g):
    """Make the rows of the nearest-occupied (``near_*``) and nearest-free (``free_*``) transforms
    that ``static_clearances`` reads for the samples of ``traj`` (k, n, 2) m, with the grid's
    origin ``x0``, ``y0`` (m) and ``cell`` (m) as there: round a sample's cell, the free map's rows
    when the cell is occupied, else the occupied map's. ``made`` (2,) bool: whether each map's
    first pass is made (made here on first need). Each map: ``*_col`` its first pass, ``*_r``,
    ``*_c`` (rows, cols) int32 the transform's indices, ``*_done`` (rows,) bool the rows made;
    ``above`` (rows, cols) int32 and ``g`` (cols,) int64 scratch (``g`` of both passes: each is
    done with it before the next begins)."""
    rows, cols = occupied.shape
    for i in range(traj.shape[0]):
        for j in range(traj.shape[1]):
            r, c = sample_cell(traj[i, j, 0], traj[i, j, 1], x0, y0, cell, rows, cols)
            if r < 0:
                continue
            if occupied[r, c]:
                if not made[1]:
                    _first_pass(occupied, False, free_col, free_r, free_c, free_done, above, g)
                    made[1] = True
                _ensure(r, free_col, free_r, free_c, free_done, g)
            else:
                if not made[0]:
                    _first_pass(occupied, True, near_col, near_r, near_c, near_done, above, g)
                    made[0] = True
                _ensure(r, near_col, near_r, near_c, near_done, g)
