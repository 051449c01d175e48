"""Numba kernels of the searches over time: space-time A* and SIPP on a ticked grid.

Time is in integer ticks. A king move takes ``DUR[k]`` ticks (2 straight, 3
diagonal: sqrt(2) x 2 rounded up) and a wait one tick. ``unsafe`` is (T + 1,
rows, cols) bool: a cell is unsafe at tick t when a forecast body covers it
then (ticks past T read tick T: the world is still after the horizon). A move
from u departing at t arriving at v at t + d needs both cells safe over every
tick of [t, t + d] (the vehicle is somewhere between them throughout), in both
searches alike, so their earliest arrivals are the same. Cells are flattened
to ``idx = row * cols + col``; ``allowed`` is the static Grid's (rows, cols, 8)
move table (bounds, static obstacles, the corner rule).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from planning._geometry import DC, DR

#: Ticks of move k (the 8 king moves in planning._geometry's order): 2 straight, 3 diagonal.
DUR = np.array([2 if DR[k] == 0 or DC[k] == 0 else 3 for k in range(8)], dtype=np.int64)


@njit(cache=True, inline="always")
def _h(r, c, gr, gc):
    """Ticks of the fastest obstacle-free way (admissible, consistent)."""
    dr, dc = abs(r - gr), abs(c - gc)
    return 2 * max(dr, dc) + min(dr, dc)


@njit(cache=True, inline="always")
def _safe(unsafe, last, t0, t1, r, c):
    for t in range(t0, t1 + 1):
        if unsafe[min(t, last), r, c]:
            return False
    return True


@njit(cache=True)
def _grow(a, n):
    b = np.empty(max(2 * a.shape[0], n), a.dtype)
    b[: a.shape[0]] = a
    return b


@njit(cache=True)
def _push(keys, vals, size, key, v):
    """Push onto a min-heap of int64 keys; returns the (maybe grown) arrays."""
    if size[0] == keys.shape[0]:
        keys, vals = _grow(keys, size[0] + 1), _grow(vals, size[0] + 1)
    i = size[0]
    size[0] = i + 1
    while i > 0:
        p = (i - 1) >> 1
        if key < keys[p]:
            keys[i], vals[i] = keys[p], vals[p]
            i = p
        else:
            break
    keys[i], vals[i] = key, v
    return keys, vals


@njit(cache=True)
def _pop(keys, vals, size):
    top = vals[0]
    n = size[0] - 1
    size[0] = n
    lk, lv = keys[n], vals[n]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= n:
            break
        if c + 1 < n and keys[c + 1] < keys[c]:
            c += 1
        if keys[c] < lk:
            keys[i], vals[i] = keys[c], vals[c]
            i = c
        else:
            break
    if n > 0:
        keys[i], vals[i] = lk, lv
    return top


@njit(cache=True)
def space_time_astar(allowed, unsafe, start, goal, t_max):
    """A* over (cell, tick) states with waits; returns (arrival tick or -1, expansions, path (m, 3)
    of (tick, row, col) states from the start to the goal)."""
    rows, cols = allowed.shape[0], allowed.shape[1]
    n, last = rows * cols, unsafe.shape[0] - 1
    gr, gc = goal // cols, goal % cols
    seen = np.zeros((t_max + 1) * n, np.bool_)
    parent = np.full((t_max + 1) * n, -1, np.int64)
    keys, vals, size = np.empty(1024, np.int64), np.empty(1024, np.int64), np.zeros(1, np.int64)
    big = np.int64(t_max + 2)
    expanded, found = 0, -1
    if unsafe[0, start // cols, start % cols]:
        return -1, 0, np.empty((0, 3), np.int64)
    seen[start] = True
    keys, vals = _push(keys, vals, size, _h(start // cols, start % cols, gr, gc) * big + big - 1, start)
    while size[0] > 0:
        s = _pop(keys, vals, size)
        t, u = s // n, s % n
        expanded += 1
        if u == goal:
            found = s
            break
        ur, uc = u // cols, u % cols
        for k in range(9):
            if k == 8:
                vr, vc, d = ur, uc, 1  # wait
            else:
                if not allowed[ur, uc, k]:
                    continue
                vr, vc, d = ur + DR[k], uc + DC[k], DUR[k]
            a = t + d
            if a > t_max:
                continue
            v = vr * cols + vc
            sv = a * n + v
            if seen[sv] or not (_safe(unsafe, last, t, a, ur, uc) and _safe(unsafe, last, t, a, vr, vc)):
                continue
            seen[sv] = True
            parent[sv] = s
            keys, vals = _push(keys, vals, size, (a + _h(vr, vc, gr, gc)) * big + (big - 1 - a), sv)
    if found < 0:
        return -1, expanded, np.empty((0, 3), np.int64)
    m, s = 1, found
    while parent[s] >= 0:
        s = parent[s]
        m += 1
    path = np.empty((m, 3), np.int64)
    s = found
    for i in range(m - 1, -1, -1):
        path[i, 0], path[i, 1], path[i, 2] = s // n, (s % n) // cols, (s % n) % cols
        s = parent[s]
    return found // n, expanded, path


@njit(cache=True)
def _reach(u, cols, unsafe, t_max, lo, hi, st, en, g, parent, depart, cell, closed, m):
    """Make cell ``u``'s safe intervals (its states, from index ``m``) the first time the search
    reaches it; returns the (maybe grown) state arrays and the new state count."""
    if lo[u] >= 0:
        return st, en, g, parent, depart, cell, closed, m
    last, r, c = unsafe.shape[0] - 1, u // cols, u % cols
    lo[u] = m
    t = 0
    while t <= last:
        if unsafe[t, r, c]:
            t += 1
            continue
        s0 = t
        while t <= last and not unsafe[t, r, c]:
            t += 1
        if m == st.shape[0]:
            st, en, g = _grow(st, m + 1), _grow(en, m + 1), _grow(g, m + 1)
            parent, depart, cell, closed = _grow(parent, m + 1), _grow(depart, m + 1), _grow(cell, m + 1), \
                _grow(closed, m + 1)
        st[m], en[m], g[m], parent[m], depart[m], cell[m], closed[m] = \
            s0, (t - 1 if t <= last else t_max), t_max + 1, -1, -1, u, False
        m += 1
    hi[u] = m
    return st, en, g, parent, depart, cell, closed, m


@njit(cache=True)
def sipp(allowed, unsafe, start, goal, t_max):
    """Safe-interval path planning over (cell, safe interval) states; returns (arrival tick or -1,
    expansions, path (m, 3) of (tick, row, col): each cell with the tick it is entered, and a
    departure state where the vehicle waits). A cell's safe intervals are made when the search
    first reaches it (:func:`_reach`: most of the grid never is)."""
    rows, cols = allowed.shape[0], allowed.shape[1]
    n = rows * cols
    gr, gc = goal // cols, goal % cols
    lo, hi = np.full(n, -1, np.int64), np.zeros(n, np.int64)
    st, en, g, parent, depart, cell = (np.empty(1024, np.int64), np.empty(1024, np.int64), np.empty(1024, np.int64),
                                       np.empty(1024, np.int64), np.empty(1024, np.int64), np.empty(1024, np.int64))
    closed = np.zeros(1024, np.bool_)
    st, en, g, parent, depart, cell, closed, m = _reach(start, cols, unsafe, t_max, lo, hi, st, en, g, parent,
                                                        depart, cell, closed, 0)
    if hi[start] == lo[start] or st[lo[start]] > 0:
        return -1, 0, np.empty((0, 3), np.int64)
    keys, vals, size = np.empty(1024, np.int64), np.empty(1024, np.int64), np.zeros(1, np.int64)
    big = np.int64(t_max + 2)
    g[lo[start]] = 0
    keys, vals = _push(keys, vals, size, _h(start // cols, start % cols, gr, gc) * big + big - 1, lo[start])
    expanded, found = 0, -1
    while size[0] > 0:
        s = _pop(keys, vals, size)
        if closed[s]:
            continue
        closed[s] = True
        expanded += 1
        u = cell[s]
        if u == goal:
            found = s
            break
        ur, uc = u // cols, u % cols
        for k in range(8):
            if not allowed[ur, uc, k]:
                continue
            vr, vc, d = ur + DR[k], uc + DC[k], DUR[k]
            v = vr * cols + vc
            st, en, g, parent, depart, cell, closed, m = _reach(v, cols, unsafe, t_max, lo, hi, st, en, g, parent,
                                                                depart, cell, closed, m)
            for j in range(lo[v], hi[v]):
                if st[j] > en[s]:
                    break  # later intervals open after u's closes
                t_dep = max(g[s], st[j])
                a = t_dep + d
                if a > min(en[s], en[j]) or a > t_max or closed[j] or a >= g[j]:
                    continue
                g[j], parent[j], depart[j] = a, s, t_dep
                keys, vals = _push(keys, vals, size, (a + _h(vr, vc, gr, gc)) * big + (big - 1 - a), j)
    if found < 0:
        return -1, expanded, np.empty((0, 3), np.int64)
    return g[found], expanded, _sipp_path(found, g, parent, depart, cell, cols)


@njit(cache=True)
def _sipp_path(found, g, parent, depart, cell, cols):
    count, s = 1, found
    while parent[s] >= 0:
        count += 1 + (depart[s] > g[parent[s]])  # a wait adds its departure state
        s = parent[s]
    path = np.empty((count, 3), np.int64)
    i, s = count - 1, found
    while True:
        path[i, 0], path[i, 1], path[i, 2] = g[s], cell[s] // cols, cell[s] % cols
        i -= 1
        p = parent[s]
        if p < 0:
            break
        if depart[s] > g[p]:
            path[i, 0], path[i, 1], path[i, 2] = depart[s], cell[p] // cols, cell[p] % cols
            i -= 1
        s = p
    return path


@njit(cache=True)
def raster_discs(centres, radii, out):
    """Mark in ``out`` (T + 1, rows, cols) bool every cell whose centre lies within ``radii[t, j]`` of
    ``centres[t, j]`` ((T + 1, n, 2) cells, (T + 1, n) cells), visiting only each disc's bounding box."""
    steps, n = centres.shape[0], centres.shape[1]
    rows, cols = out.shape[1], out.shape[2]
    for t in range(steps):
        for j in range(n):
            cr, cc, rad = centres[t, j, 0], centres[t, j, 1], radii[t, j]
            r0, r1 = max(0, int(np.ceil(cr - rad))), min(rows - 1, int(np.floor(cr + rad)))
            c0, c1 = max(0, int(np.ceil(cc - rad))), min(cols - 1, int(np.floor(cc + rad)))
            rad2 = rad * rad
            for r in range(r0, r1 + 1):
                dr2 = (r - cr) * (r - cr)
                for c in range(c0, c1 + 1):
                    if dr2 + (c - cc) * (c - cc) <= rad2:
                        out[t, r, c] = True
