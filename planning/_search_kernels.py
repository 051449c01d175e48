"""Numba kernels of the optimal searches: a binary heap, A*/Dijkstra, D* Lite.

Plain-array signatures only. Cells are flattened to ``idx = row * cols + col``.
``allowed`` is the Grid's (rows, cols, 8) move table; ``occupied`` its
(rows, cols) bool array. Costs are in cells.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning._geometry import COST, DC, DR, octile

INF = np.inf


# -- a binary min-heap on (key1, key2) with int payloads ------------------
# The arrays are sized by the caller; these never grow them.
@njit(cache=True, inline="always")
def _less(a1, a2, b1, b2):
    return a1 < b1 or (a1 == b1 and a2 < b2)


@njit(cache=True)
def _new_heap(n):
    """Empty heap arrays (keys, keys, values, size) for a search over ``n`` cells:
    every relaxation pushes at most once, so 8 n + 1 slots never overflow."""
    cap = 8 * n + 1
    return np.empty(cap), np.empty(cap), np.empty(cap, np.int64), np.zeros(1, np.int64)


@njit(cache=True, inline="always")
def _fpush(k1, k2, val, size, key1, key2, v):
    """Push onto a heap whose arrays are large enough (no growth check)."""
    i = size[0]
    size[0] = i + 1
    while i > 0:
        p = (i - 1) >> 1
        if _less(key1, key2, k1[p], k2[p]):
            k1[i] = k1[p]
            k2[i] = k2[p]
            val[i] = val[p]
            i = p
        else:
            break
    k1[i] = key1
    k2[i] = key2
    val[i] = v


@njit(cache=True, inline="always")
def _fpop(k1, k2, val, size):
    """Pop the top value of a heap (keys dropped)."""
    tv = val[0]
    n = size[0] - 1
    size[0] = n
    if n == 0:
        return tv
    l1, l2, lv = k1[n], k2[n], val[n]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= n:
            break
        if c + 1 < n and _less(k1[c + 1], k2[c + 1], k1[c], k2[c]):
            c += 1
        if _less(k1[c], k2[c], l1, l2):
            k1[i] = k1[c]
            k2[i] = k2[c]
            val[i] = val[c]
            i = c
        else:
            break
    k1[i] = l1
    k2[i] = l2
    val[i] = lv
    return tv


# -- A* and Dijkstra ----------------------------------------------------------
@njit(cache=True)
def astar_kernel(allowed, start, goal, use_heuristic):
    """Best-first search from ``start`` to ``goal`` (flat indices).

    Returns (path (k, 2) int64, length); an empty path and inf if unreachable.
    With ``use_heuristic`` False it is Dijkstra's algorithm.
    """
    rows, cols = allowed.shape[0], allowed.shape[1]
    n = rows * cols
    g = np.full(n, INF)
    parent = np.full(n, -1, np.int64)
    closed = np.zeros(n, np.bool_)
    k1, k2, val, size = _new_heap(n)
    gr, gc = goal // cols, goal % cols
    g[start] = 0.0
    h0 = octile(start // cols, start % cols, gr, gc) if use_heuristic else 0.0
    _fpush(k1, k2, val, size, h0, 0.0, start)
    while size[0] > 0:
        u = _fpop(k1, k2, val, size)
        if closed[u]:
            continue
        closed[u] = True
        if u == goal:
            break
        ur, uc = u // cols, u % cols
        for k in range(8):
            if not allowed[ur, uc, k]:
                continue
            vr, vc = ur + DR[k], uc + DC[k]
            v = vr * cols + vc
            if closed[v]:
                continue
            nd = g[u] + COST[k]
            if nd < g[v]:
                g[v] = nd
                parent[v] = u
                h = octile(vr, vc, gr, gc) if use_heuristic else 0.0
                # Tie-break on larger g (key2 = -g): goes deeper first, fewer expansions.
                _fpush(k1, k2, val, size, nd + h, -nd, v)
    if not closed[goal]:
        return np.empty((0, 2), np.int64), INF
    m = 1
    u = goal
    while u != start:
        u = parent[u]
        m += 1
    path = np.empty((m, 2), np.int64)
    u = goal
    for i in range(m - 1, -1, -1):
        path[i, 0] = u // cols
        path[i, 1] = u % cols
        if i > 0:
            u = parent[u]
    return path, g[goal]


@njit(cache=True)
def cost_to_go_kernel(allowed, occupied, goal):
    """Dijkstra from ``goal`` over all cells: (rows, cols) cost-to-go, inf if cut off.

    Moves are symmetric under the corner rule between free cells, so the
    forward move table serves the reverse search.
    """
    rows, cols = allowed.shape[0], allowed.shape[1]
    n = rows * cols
    g = np.full(n, INF)
    closed = np.zeros(n, np.bool_)
    k1, k2, val, size = _new_heap(n)
    g[goal] = 0.0
    _fpush(k1, k2, val, size, 0.0, 0.0, goal)
    while size[0] > 0:
        u = _fpop(k1, k2, val, size)
        if closed[u]:
            continue
        closed[u] = True
        ur, uc = u // cols, u % cols
        for k in range(8):
            if not allowed[ur, uc, k]:
                continue
            v = (ur + DR[k]) * cols + uc + DC[k]
            nd = g[u] + COST[k]
            if nd < g[v]:
                g[v] = nd
                _fpush(k1, k2, val, size, nd, 0.0, v)
    out = g.reshape(rows, cols)
    for r in range(rows):
        for c in range(cols):
            if occupied[r, c]:
                out[r, c] = INF
    return out


# -- D* Lite (Koenig and Likhachev 2002, optimised version, Fig. 4) -----------
@njit(cache=True, inline="always")
def _edge(allowed, occupied, ur, uc, k):
    """Cost of move k out of (ur, uc): inf if the move or the source is blocked."""
    if occupied[ur, uc] or not allowed[ur, uc, k]:
        return INF
    return COST[k]


@njit(cache=True, inline="always")
def _dsl_key(g, rhs, u, cols, sr, sc, km):
    # Keys are snapped to units of 1e-9 cells: sums of sqrt(2) taken in another
    # order differ in the last bits, and a tie lost to rounding would end the
    # loop too early.
    m = min(g[u], rhs[u])
    if m == INF:
        return INF, INF
    return math.floor((m + octile(u // cols, u % cols, sr, sc) + km) * 1e9 + 0.5), math.floor(m * 1e9 + 0.5)


@njit(cache=True, inline="always")
def _dsl_update_vertex(g, rhs, inq, qk1, qk2, u, cols, sr, sc, km, k1, k2, val, size):
    # Lazy heap: the entry whose key equals (qk1, qk2)[u] while inq[u] is live.
    if g[u] != rhs[u]:
        a, b = _dsl_key(g, rhs, u, cols, sr, sc, km)
        if not inq[u] or a != qk1[u] or b != qk2[u]:
            inq[u] = True
            qk1[u] = a
            qk2[u] = b
            _fpush(k1, k2, val, size, a, b, u)
    else:
        inq[u] = False


@njit(cache=True)
def dsl_compute(allowed, occupied, g, rhs, inq, qk1, qk2, k1, k2, val, size, start, km):
    """ComputeShortestPath of the optimised D* Lite.

    Returns (expanded, done). The heap never grows here: when fewer than 16
    free slots are left it returns ``done = False`` and the caller grows the
    arrays and calls again (the state is consistent between expansions).
    """
    rows, cols = occupied.shape
    sr, sc = start // cols, start % cols
    cap = k1.shape[0]
    expanded = 0
    while True:
        # Drop stale entries so the top is the true TopKey.
        while size[0] > 0:
            v = val[0]
            if inq[v] and qk1[v] == k1[0] and qk2[v] == k2[0]:
                break
            _fpop(k1, k2, val, size)
        if size[0] == 0:
            break
        if size[0] + 16 > cap:
            return expanded, False
        s1, s2 = _dsl_key(g, rhs, start, cols, sr, sc, km)
        t1, t2 = k1[0], k2[0]
        if not (_less(t1, t2, s1, s2) or rhs[start] > g[start]):
            break
        u = val[0]
        n1, n2 = _dsl_key(g, rhs, u, cols, sr, sc, km)
        ur, uc = u // cols, u % cols
        expanded += 1
        if _less(t1, t2, n1, n2):
            qk1[u] = n1
            qk2[u] = n2
            _fpop(k1, k2, val, size)
            _fpush(k1, k2, val, size, n1, n2, u)
        elif g[u] > rhs[u]:
            g[u] = rhs[u]
            inq[u] = False
            _fpop(k1, k2, val, size)
            for k in range(8):
                # Predecessors of u: cells p with an allowed move into u (symmetric table).
                if not allowed[ur, uc, k]:
                    continue
                pr, pc = ur + DR[k], uc + DC[k]
                p = pr * cols + pc
                c = _edge(allowed, occupied, pr, pc, (k + 4) % 8)
                if rhs[p] > c + g[u]:
                    rhs[p] = c + g[u]
                    _dsl_update_vertex(g, rhs, inq, qk1, qk2, p, cols, sr, sc, km, k1, k2, val, size)
        else:
            g_old = g[u]
            g[u] = INF
            # Its predecessors, then u itself: re-derive rhs where it came through u.
            for j in range(9):
                if j < 8:
                    if not allowed[ur, uc, j]:
                        continue
                    pr, pc = ur + DR[j], uc + DC[j]
                    p = pr * cols + pc
                    recompute = rhs[p] == _edge(allowed, occupied, pr, pc, (j + 4) % 8) + g_old
                else:
                    p = u
                    recompute = True
                if recompute and rhs[p] != 0.0:  # rhs is 0 only at the goal
                    rhs[p] = _min_succ(allowed, occupied, g, p, cols)
                _dsl_update_vertex(g, rhs, inq, qk1, qk2, p, cols, sr, sc, km, k1, k2, val, size)
    return expanded, True


@njit(cache=True)
def _min_succ(allowed, occupied, g, p, cols):
    pr, pc = p // cols, p % cols
    best = INF
    for k in range(8):
        c = _edge(allowed, occupied, pr, pc, k)
        if c < INF:
            v = (pr + DR[k]) * cols + pc + DC[k]
            t = c + g[v]
            if t < best:
                best = t
    return best


@njit(cache=True)
def dsl_repair(allowed, occupied, g, rhs, inq, qk1, qk2, k1, k2, val, size, start, km, goal, changed):
    """Recompute rhs of every cell whose out-edges may have changed.

    ``changed`` is an (m,) array of flat indices of cells whose occupancy
    flipped. An edge's cost depends on its two end cells and, for a
    diagonal, the two corner cells, so every affected source lies in the
    3 x 3 block around a changed cell. The heap must have 9 m free slots.
    """
    rows, cols = occupied.shape
    sr, sc = start // cols, start % cols
    for i in range(changed.shape[0]):
        cr, cc = changed[i] // cols, changed[i] % cols
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                r, c = cr + dr, cc + dc
                if r < 0 or c < 0 or r >= rows or c >= cols:
                    continue
                u = r * cols + c
                if u != goal:
                    rhs[u] = _min_succ(allowed, occupied, g, u, cols)
                _dsl_update_vertex(g, rhs, inq, qk1, qk2, u, cols, sr, sc, km, k1, k2, val, size)


@njit(cache=True)
def dsl_extract(allowed, occupied, g, rhs, start, goal, cols):
    """Greedy path from start along argmin(c + g); empty if rhs(start) is inf.

    The optimised loop may stop with the start overconsistent (g inf, rhs
    final), so existence and length are read from rhs(start).
    """
    n = g.shape[0]
    out = np.empty((n, 2), np.int64)
    u = start
    m = 0
    out[0, 0] = u // cols
    out[0, 1] = u % cols
    m = 1
    if rhs[start] == INF:
        return out[:0]
    while u != goal and m < n:
        ur, uc = u // cols, u % cols
        best = INF
        nxt = -1
        for k in range(8):
            c = _edge(allowed, occupied, ur, uc, k)
            if c < INF:
                v = (ur + DR[k]) * cols + uc + DC[k]
                t = c + g[v]
                if t < best:
                    best = t
                    nxt = v
        if nxt < 0:
            return out[:0]
        u = nxt
        out[m, 0] = u // cols
        out[m, 1] = u % cols
        m += 1
    if u != goal:
        return out[:0]
    return out[:m].copy()
