"""Numba kernels of RRT: trees grown in the continuous plane, nearest
neighbours by square buckets.

Plain-array signatures only. The plane, the collision check of a segment
(:func:`segment_free`) and the cells it crosses (:func:`walk_segment`, then
:func:`remove_loops` and :func:`cell_length`) are planning._geometry's:
cell ``(r, c)`` occupies the unit square ``[r, r + 1) x [c, c + 1)``; a point
is ``(y, x)`` = (row, col) in cells. ``occupied`` is the Grid's (rows, cols)
bool array, ``allowed`` its (rows, cols, 8) move table.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning._geometry import cell_length, remove_loops, segment_free, walk_segment

__all__ = ["cell_length", "remove_loops", "rrt_batch", "segment_free", "walk_segment"]


@njit(cache=True)
def _nearest(ny, nx, head, nxt, bcols, bsize, box, qy, qx):
    """Nearest node to (qy, qx) (exact) by ring search over square buckets of side ``bsize``.

    ``box`` = (min row, max row, min col, max col) of the non-empty buckets;
    rings are clipped to it, so a query far from the tree stays cheap.
    """
    qbr = int(qy / bsize)
    qbc = int(qx / bsize)
    r0, r1, c0, c1 = box[0], box[1], box[2], box[3]
    k0 = max(0, r0 - qbr, qbr - r1, c0 - qbc, qbc - c1)
    kmax = max(qbr - r0, r1 - qbr, qbc - c0, c1 - qbc)
    bd = np.inf
    bi = -1
    for k in range(k0, kmax + 1):
        for br in range(max(qbr - k, r0), min(qbr + k, r1) + 1):
            if br == qbr - k or br == qbr + k:
                lo, hi, stride = max(qbc - k, c0), min(qbc + k, c1), 1
            else:
                # Inner rows of the ring: only its two end columns.
                lo, hi, stride = qbc - k, qbc + k, max(1, 2 * k)
            bc = lo
            while bc <= hi:
                if c0 <= bc <= c1:
                    i = head[br * bcols + bc]
                    while i >= 0:
                        d = (ny[i] - qy) ** 2 + (nx[i] - qx) ** 2
                        if d < bd:
                            bd, bi = d, i
                        i = nxt[i]
                bc += stride
        # Every bucket of ring k + 1 lies at least k * bsize from the query.
        if bi >= 0 and bd <= (k * bsize) ** 2:
            break
    return bi, bd


@njit(cache=True, inline="always")
def _insert(head, nxt, box, bcols, bsize, i, y, x):
    br, bc = int(y / bsize), int(x / bsize)
    nxt[i] = head[br * bcols + bc]
    head[br * bcols + bc] = i
    box[0] = min(box[0], br)
    box[1] = max(box[1], br)
    box[2] = min(box[2], bc)
    box[3] = max(box[3], bc)


@njit(cache=True)
def _tree_path(ny, nx, parent, chain, goal_node, allowed, cols, seen):
    """(buffer (cap, 2) int64, count m): the cells walked from the root to ``goal_node``
    along the tree's segments, loops removed (``chain`` and ``seen`` are scratch)."""
    n = 0
    u = goal_node
    while u >= 0:
        chain[n] = u
        n += 1
        u = parent[u]
    cap = 2
    for i in range(n - 1, 0, -1):
        a, b = chain[i], chain[i - 1]
        cap += abs(int(math.floor(ny[a])) - int(math.floor(ny[b]))) + abs(int(math.floor(nx[a])) - int(math.floor(nx[b]))) + 3
    buf = np.empty((cap, 2), np.int64)
    m = 0
    for i in range(n - 1, 0, -1):
        a, b = chain[i], chain[i - 1]
        m = walk_segment(buf, m, ny[a], nx[a], ny[b], nx[b], allowed)
    return buf, remove_loops(buf, m, cols, seen)


@njit(cache=True)
def rrt_batch(occupied, allowed, sy, sx, gy, gx, n_trees, max_nodes, max_samples, step, goal_bias, seed):
    """Grow ``n_trees`` independent RRTs from (sy, sx) to (gy, gx); keep the shortest cell path.

    Each tree samples uniformly in the plane (the goal with probability
    ``goal_bias``), steers from the nearest node by at most ``step`` cells,
    keeps the new node if the segment is free, and stops when a node within
    ``step`` of the goal sees it, or after ``max_nodes`` nodes or
    ``max_samples`` samples. Nearest-neighbour queries use square buckets
    (exact, not approximate). Returns (path (k, 2) int64, length in cells,
    trees that reached the goal); an empty path and inf if none did.
    """
    np.random.seed(seed)
    rows, cols = occupied.shape
    bsize = max(1.0, step)
    brows = int(rows / bsize) + 1
    bcols = int(cols / bsize) + 1
    head = np.empty(brows * bcols, np.int64)
    box = np.empty(4, np.int64)
    nxt = np.empty(max_nodes + 1, np.int64)
    ny = np.empty(max_nodes + 1)
    nx = np.empty(max_nodes + 1)
    parent = np.empty(max_nodes + 1, np.int64)
    chain = np.empty(max_nodes + 1, np.int64)
    seen = np.full(rows * cols, -1, np.int64)
    best = np.empty((0, 2), np.int64)
    best_len = np.inf
    reached = 0
    for _ in range(n_trees):
        head[:] = -1
        ny[0], nx[0], parent[0] = sy, sx, -1
        box[0], box[1], box[2], box[3] = brows, -1, bcols, -1
        _insert(head, nxt, box, bcols, bsize, 0, sy, sx)
        count = 1
        goal_node = -1
        samples = 0
        while count < max_nodes and samples < max_samples:
            samples += 1
            if np.random.random() < goal_bias:
                qy, qx = gy, gx
            else:
                qy, qx = np.random.random() * rows, np.random.random() * cols
            bi, bd = _nearest(ny, nx, head, nxt, bcols, bsize, box, qy, qx)
            d = math.sqrt(bd)
            if d < 1e-9:
                continue
            f = min(1.0, step / d)
            py, px = ny[bi] + (qy - ny[bi]) * f, nx[bi] + (qx - nx[bi]) * f
            if not segment_free(occupied, ny[bi], nx[bi], py, px):
                continue
            ny[count], nx[count], parent[count] = py, px, bi
            _insert(head, nxt, box, bcols, bsize, count, py, px)
            count += 1
            dg = math.sqrt((py - gy) ** 2 + (px - gx) ** 2)
            if dg <= step and segment_free(occupied, py, px, gy, gx):
                ny[count], nx[count], parent[count] = gy, gx, count - 1
                goal_node = count
                count += 1
                break
        if goal_node < 0:
            continue
        reached += 1
        buf, m = _tree_path(ny, nx, parent, chain, goal_node, allowed, cols, seen)
        length = cell_length(buf, m)
        if length < best_len:
            best_len = length
            best = buf[:m].copy()
    return best, best_len, reached
