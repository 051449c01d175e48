"""Numba kernel of the sensor's inflation (sim/sensing/sensor.py ``Sensor._rasterize``).

A cell is occupied when some hit sample lies within the inflation radius
of it, measured in *levels*: a sample ``m`` steps outside the cell's own
samples along x and ``n`` along y is within reach when ``(m, n)`` is one of
the sensor's inflation levels, a set closed downward (a nearer sample is
within reach too). So per fine row the nearest hit along x is enough, and
the test is separable: O(samples x cells) instead of numpy's stack of
shifted boolean arrays per level (the same answer, cell for cell; the tests
compare the two).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _level(s, cell, k):
    """Steps from fine index ``s`` to the nearest of cell ``cell``'s own ``k`` samples (0 inside)."""
    lo = cell * k
    if s < lo:
        return lo - s
    if s >= lo + k:
        return s - (lo + k - 1)
    return 0


@njit(cache=True)
def inflate(fine, k, reach, ur0, ur1, uc0, uc1, out):
    """Fill ``out`` (ur1 - ur0, uc1 - uc0) bool with the inflated occupancy of cells [ur0, ur1) x [uc0, uc1).

    Parameters
    ----------
    fine : (rows * k, cols * k) bool
        Sample hits; samples beyond it count as free.
    k : int
        Samples per cell side.
    reach : (m_max + 1,) int64
        ``reach[m]``: the largest y level within reach of a sample at x
        level ``m`` (non-increasing in m).
    """
    m_max = reach.shape[0] - 1
    ni, nj = fine.shape
    i0, i1 = max(0, ur0 * k - m_max), min(ni, ur1 * k + m_max)
    none = m_max + 1
    xl = np.empty((i1 - i0, uc1 - uc0), np.int64)  # least x level of a hit in row i around cell C
    for i in range(i0, i1):
        for cc in range(uc1 - uc0):
            c = uc0 + cc
            best = none
            for j in range(max(0, c * k - m_max), min(nj, c * k + k + m_max)):
                if fine[i, j]:
                    lv = _level(j, c, k)
                    if lv < best:
                        best = lv
            xl[i - i0, cc] = best
    for rr in range(ur1 - ur0):
        r = ur0 + rr
        for cc in range(uc1 - uc0):
            hit = False
            for i in range(max(0, r * k - m_max), min(ni, r * k + k + m_max)):
                m = xl[i - i0, cc]
                if m <= m_max and reach[m] >= _level(i, r, k):
                    hit = True
                    break
            out[rr, cc] = hit
    return out
