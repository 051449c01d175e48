"""Numba kernel of :func:`planning.grid.path_length`, with numpy's summation.

Every planner's iteration measures its path, so the numpy version (a diff,
a where and a sum: about 50 us) was a tenth of a colony iteration. The sum
here is numpy's pairwise summation step for step, so the lengths are the
same to the last bit and equal-length paths compare as they always did.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_SQRT2 = math.sqrt(2.0)  # planning.grid.SQRT2 (that module imports this one)


@njit(cache=True)
def _block_sum(a, lo, n):
    """numpy's pairwise sum of a block of at most 128 values: 8 running sums, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r = np.empty(8)
    for j in range(8):
        r[j] = a[lo + j]
    i = 8
    while i < n - (n % 8):
        for j in range(8):
            r[j] += a[lo + i + j]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True)
def _pairwise_sum(a, lo, n):
    """numpy's ``pairwise_sum`` of ``a[lo:lo + n]`` (float64, contiguous): the same additions in the
    same order. numpy halves a long run (at a multiple of 8) and adds the halves' sums; the halving
    is walked here with an explicit stack (numba's cache cannot load a recursive function)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    f_lo = np.empty(96, np.int64)
    f_n = np.empty(96, np.int64)
    f_join = np.zeros(96, np.bool_)
    vals = np.empty(96)
    top, nv = 0, 0
    f_lo[0], f_n[0], f_join[0] = lo, n, False
    top = 1
    while top > 0:
        top -= 1
        flo, fn, join = f_lo[top], f_n[top], f_join[top]
        if join:  # both halves are summed: left + right, as the recursion adds them
            nv -= 1
            right = vals[nv]
            vals[nv - 1] = vals[nv - 1] + right
        elif fn <= 128:
            vals[nv] = _block_sum(a, flo, fn)
            nv += 1
        else:
            n2 = fn // 2
            n2 -= n2 % 8
            f_lo[top], f_n[top], f_join[top] = flo, fn, True
            f_lo[top + 1], f_n[top + 1], f_join[top + 1] = flo + n2, fn - n2, False
            f_lo[top + 2], f_n[top + 2], f_join[top + 2] = flo, n2, False
            top += 3
    return vals[0]


@njit(cache=True)
def cells_length(p, steps):
    """Length in cells of the path ``p`` (k, 2) int64: a diagonal step counts sqrt(2), any other its
    largest coordinate change; ``steps`` (>= k - 1,) float64 is scratch."""
    k = p.shape[0]
    if k < 2:
        return 0.0
    for i in range(k - 1):
        dr = abs(p[i + 1, 0] - p[i, 0])
        dc = abs(p[i + 1, 1] - p[i, 1])
        steps[i] = _SQRT2 if (dr > 0 and dc > 0) else float(max(dr, dc))
    return _pairwise_sum(steps, 0, k - 1)
