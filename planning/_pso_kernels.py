"""Numba kernels of the PSO baseline: decoding particles into cell paths.

Plain-array signatures only. A particle is ``K`` via-points, ``(K, 2)``
float (row, col) in cells. ``snap`` is (rows, cols, 2) int: for each cell the
nearest free cell that can reach the goal, so every via-point lands where a
path exists. Consecutive points (start, via-points, goal) are joined by the
straight segment between cell centres when every cell it touches is free
(walked as in :mod:`planning._geometry`), otherwise by an A* repair; each
repair is a penalised "infeasible part".
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning._geometry import cell_length, push_smoothed, remove_loops, segment_free, walk_segment
from planning._search_kernels import astar_kernel


@njit(cache=True)
def _grow(buf, m, extra):
    if m + extra <= buf.shape[0]:
        return buf
    nb = np.empty((max(2 * buf.shape[0], m + extra), 2), np.int64)
    nb[:m] = buf[:m]
    return nb


@njit(cache=True)
def decode(occupied, allowed, snap, via, sr, sc, gr, gc, seen):
    """Cell path of one particle.

    Returns (path (k, 2) int64, length in cells, number of A* repairs); an
    empty path and inf if a repair found no path (goal cut off).
    """
    rows, cols = occupied.shape
    k = via.shape[0]
    pts = np.empty((k + 2, 2), np.int64)
    pts[0, 0], pts[0, 1] = sr, sc
    n = 1
    for i in range(k):
        r = min(rows - 1, max(0, int(math.floor(via[i, 0]))))
        c = min(cols - 1, max(0, int(math.floor(via[i, 1]))))
        r, c = snap[r, c, 0], snap[r, c, 1]
        if r != pts[n - 1, 0] or c != pts[n - 1, 1]:
            pts[n, 0], pts[n, 1] = r, c
            n += 1
    if gr != pts[n - 1, 0] or gc != pts[n - 1, 1]:
        pts[n, 0], pts[n, 1] = gr, gc
        n += 1
    buf = np.empty((4 * (rows + cols), 2), np.int64)
    buf[0, 0], buf[0, 1] = sr, sc
    m = 1
    repairs = 0
    for i in range(n - 1):
        ar, ac, br, bc = pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1]
        if segment_free(occupied, ar + 0.5, ac + 0.5, br + 0.5, bc + 0.5):
            buf = _grow(buf, m, abs(br - ar) + abs(bc - ac) + 3)
            m = walk_segment(buf, m, ar + 0.5, ac + 0.5, br + 0.5, bc + 0.5, allowed)
        else:
            repairs += 1
            sub, _ = astar_kernel(allowed, ar * cols + ac, br * cols + bc, True)
            if sub.shape[0] == 0:
                return np.empty((0, 2), np.int64), np.inf, repairs
            buf = _grow(buf, m, sub.shape[0])
            for j in range(1, sub.shape[0]):
                m = push_smoothed(buf, m, sub[j, 0], sub[j, 1], allowed)
    m = remove_loops(buf, m, cols, seen)
    return buf[:m].copy(), cell_length(buf, m), repairs


@njit(cache=True)
def evaluate_swarm(occupied, allowed, snap, pos, sr, sc, gr, gc, penalty):
    """Decode every particle of ``pos`` (P, K, 2).

    Returns (fitness (P,), length (P,)) where fitness = length + penalty *
    repairs (cells); both inf for a particle with no path.
    """
    rows, cols = occupied.shape
    p = pos.shape[0]
    fit = np.empty(p)
    length = np.empty(p)
    seen = np.full(rows * cols, -1, np.int64)
    for i in range(p):
        _, ln, rep = decode(occupied, allowed, snap, pos[i], sr, sc, gr, gc, seen)
        length[i] = ln
        fit[i] = ln + penalty * rep
    return fit, length


@njit(cache=True)
def decode_one(occupied, allowed, snap, via, sr, sc, gr, gc):
    """:func:`decode` with its own scratch array; returns (path, length)."""
    seen = np.full(occupied.shape[0] * occupied.shape[1], -1, np.int64)
    path, ln, _ = decode(occupied, allowed, snap, via, sr, sc, gr, gc, seen)
    return path, ln
