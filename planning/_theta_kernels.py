"""Numba kernels of Theta* (Daniel, Nash, Koenig and Felner, JAIR 39, 2010):
line of sight along the supercover of a segment, the search, and tracing a
polyline into the 8-connected cells it crosses.

Plain-array signatures. Cells are flat indices ``row * cols + col``; a
cell's centre is the point (row, col), so the cell spans row +- 0.5 and
col +- 0.5. ``allowed`` is the Grid's (rows, cols, 8) move table.

A segment between two cell centres crosses the row boundaries at
``t = (2 i + 1) / (2 |d_row|)`` and the column boundaries at
``t = (2 j + 1) / (2 |d_col|)``; comparing ``(2 i + 1) |d_col|`` with
``(2 j + 1) |d_row|`` in integers gives the cells it crosses in order, an
orthogonal step at each boundary and a diagonal step where it passes
exactly through a cell corner. The segment is in line of sight when every
one of those steps is an allowed move: all crossed cells are free and, at a
corner, the grid's corner rule holds (without corner cutting, both cells
beside the corner are free: the conservative supercover of
planning/_geometry.py). The traced cells are therefore a valid
8-connected path.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning._geometry import COST, DC, DR, direction
from planning._search_kernels import _fpop, _fpush, _new_heap


@njit(cache=True)
def trace(allowed, r0, c0, r1, c1, out, n):
    """Append to ``out`` (flat cells, from index ``n``) the cells after (r0, c0) that
    the segment to (r1, c1) crosses; returns the new count, or -1 at the first
    step that is not an allowed move (no line of sight)."""
    cols = allowed.shape[1]
    dr, dc = r1 - r0, c1 - c0
    sr = 1 if dr > 0 else (-1 if dr < 0 else 0)
    sc = 1 if dc > 0 else (-1 if dc < 0 else 0)
    adr, adc = abs(dr), abs(dc)
    i = 0
    j = 0
    r, c = r0, c0
    while i < adr or j < adc:
        if i < adr and j < adc:
            a = (2 * i + 1) * adc
            b = (2 * j + 1) * adr
            if a == b:
                mr, mc = sr, sc
                i += 1
                j += 1
            elif a < b:
                mr, mc = sr, 0
                i += 1
            else:
                mr, mc = 0, sc
                j += 1
        elif i < adr:
            mr, mc = sr, 0
            i += 1
        else:
            mr, mc = 0, sc
            j += 1
        k = direction(mr, mc)
        if not allowed[r, c, k]:
            return -1
        r += mr
        c += mc
        if out.shape[0] > 0:
            out[n] = r * cols + c
        n += 1
    return n


@njit(cache=True)
def line_of_sight(allowed, r0, c0, r1, c1):
    """Whether every step along the segment between two cell centres is an allowed move."""
    return trace(allowed, r0, c0, r1, c1, np.empty(0, np.int64), 0) >= 0


@njit(cache=True, inline="always")
def _dist(a, b, cols):
    dr = a // cols - b // cols
    dc = a % cols - b % cols
    return math.sqrt(dr * dr + dc * dc)


@njit(cache=True)
def theta_star(allowed, start, goal):
    """Theta* from ``start`` to ``goal`` (flat cells), Euclidean heuristic.

    Returns (waypoints (k,) flat cells from start to goal, length in cells);
    an empty array and inf if the goal is unreachable. Each expansion of u
    relaxes a neighbour v through u's parent when it sees v (path 2 of
    Theta*), else through u (path 1, as A*).
    """
    rows, cols = allowed.shape[0], allowed.shape[1]
    n = rows * cols
    g = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.bool_)
    k1, k2, val, size = _new_heap(n)
    empty = np.empty(0, np.int64)
    g[start] = 0.0
    parent[start] = start
    _fpush(k1, k2, val, size, _dist(start, goal, cols), 0.0, start)
    while size[0] > 0:
        u = _fpop(k1, k2, val, size)
        if closed[u]:
            continue
        closed[u] = True
        if u == goal:
            break
        ur, uc = u // cols, u % cols
        p = parent[u]
        pr, pc = p // cols, p % cols
        for k in range(8):
            if not allowed[ur, uc, k]:
                continue
            vr, vc = ur + DR[k], uc + DC[k]
            v = vr * cols + vc
            if closed[v]:
                continue
            if p != u and trace(allowed, pr, pc, vr, vc, empty, 0) >= 0:
                cand = g[p] + _dist(p, v, cols)
                par = p
            else:
                cand = g[u] + COST[k]
                par = u
            if cand < g[v]:
                g[v] = cand
                parent[v] = par
                _fpush(k1, k2, val, size, cand + _dist(v, goal, cols), -cand, v)
    if not closed[goal]:
        return np.empty(0, np.int64), np.inf
    m = 1
    u = goal
    while u != start:
        u = parent[u]
        m += 1
    out = np.empty(m, np.int64)
    u = goal
    for i in range(m - 1, -1, -1):
        out[i] = u
        u = parent[u]
    return out, g[goal]


@njit(cache=True)
def pull_string(allowed, waypoints):
    """Greedy line-of-sight pruning of a polyline (flat cells): each kept point
    is joined to the farthest later point it sees. Never longer (triangle inequality)."""
    cols = allowed.shape[1]
    k = waypoints.shape[0]
    keep = np.empty(k, np.int64)
    keep[0] = waypoints[0]
    m = 1
    a = 0
    while a < k - 1:
        b = k - 1
        ar, ac = waypoints[a] // cols, waypoints[a] % cols
        while b > a + 1 and trace(allowed, ar, ac, waypoints[b] // cols, waypoints[b] % cols,
                                  np.empty(0, np.int64), 0) < 0:
            b -= 1
        keep[m] = waypoints[b]
        m += 1
        a = b
    return keep[:m]


@njit(cache=True)
def polyline_length(points, cols):
    """Euclidean length (cells) of a polyline of flat cells."""
    total = 0.0
    for i in range(points.shape[0] - 1):
        total += _dist(points[i], points[i + 1], cols)
    return total


@njit(cache=True)
def trace_polyline(allowed, waypoints):
    """The cells (flat) of a polyline whose segments are all in line of sight,
    start included; an empty array if a segment is not.

    Each segment's crossed cells (its supercover traversal) are taken in
    order, and two orthogonal steps that turn are merged into the diagonal
    between their ends wherever that move is allowed, so the path stays a
    valid 8-connected one inside the supercover, passes through every
    waypoint, and does not staircase along oblique segments.
    """
    cols = allowed.shape[1]
    total = 1
    for i in range(waypoints.shape[0] - 1):
        a, b = waypoints[i], waypoints[i + 1]
        total += abs(a // cols - b // cols) + abs(a % cols - b % cols)
    out = np.empty(total, np.int64)
    seg = np.empty(total, np.int64)
    out[0] = waypoints[0]
    n = 1
    for i in range(waypoints.shape[0] - 1):
        a, b = waypoints[i], waypoints[i + 1]
        seg[0] = a
        m = trace(allowed, a // cols, a % cols, b // cols, b % cols, seg, 1)
        if m < 0:
            return np.empty(0, np.int64)
        j = 0
        while j < m - 1:
            if j + 2 <= m - 1:
                p, q = seg[j], seg[j + 2]
                dr, dc = q // cols - p // cols, q % cols - p % cols
                if abs(dr) == 1 and abs(dc) == 1 and allowed[p // cols, p % cols, direction(dr, dc)]:
                    out[n] = q
                    n += 1
                    j += 2
                    continue
            out[n] = seg[j + 1]
            n += 1
            j += 1
    return out[:n]
