"""Numba kernels of RRT and the continuous-plane geometry PSO shares.

Plain-array signatures only. The plane: cell ``(r, c)`` occupies the unit
square ``[r, r + 1) x [c, c + 1)``; a point is ``(y, x)`` = (row, col) in
cells; a cell's centre is ``(r + 0.5, c + 0.5)``. ``occupied`` is the Grid's
(rows, cols) bool array, ``allowed`` its (rows, cols, 8) move table.

Collision checks are conservative: a segment is free only if every cell it
touches is free, corner touches included. Because of that, the cells a free
segment crosses form a 4-connected walk of free cells, which is valid under
either corner rule; :func:`_push_smoothed` then turns L-shaped steps into
diagonals where ``allowed`` permits, so cell lengths compare fairly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning.grid import MOVES, SQRT2

# The one move table (planning.grid): numba freezes these globals at compile time.
DR = np.ascontiguousarray(MOVES[:, 0])
DC = np.ascontiguousarray(MOVES[:, 1])

#: Tolerance on the crossing parameter t in [0, 1] below which two crossings
#: count as one lattice-corner touch.
_TIE = 1e-9


@njit(cache=True, inline="always")
def _blocked(occupied, r, c):
    return r < 0 or c < 0 or r >= occupied.shape[0] or c >= occupied.shape[1] or occupied[r, c]


@njit(cache=True, inline="always")
def _setup(p0, p1, cell):
    """Amanatides-Woo traversal constants along one axis: step, t of first crossing, t per cell."""
    d = p1 - p0
    if d > 0.0:
        return 1, (cell + 1.0 - p0) / d, 1.0 / d
    if d < 0.0:
        return -1, (p0 - cell) / (-d), 1.0 / (-d)
    return 0, np.inf, np.inf


@njit(cache=True)
def segment_free(occupied, y0, x0, y1, x1):
    """Whether the segment (y0, x0)-(y1, x1) touches only free in-grid cells."""
    r, c = int(math.floor(y0)), int(math.floor(x0))
    r1, c1 = int(math.floor(y1)), int(math.floor(x1))
    if _blocked(occupied, r, c) or _blocked(occupied, r1, c1):
        return False
    sr, tr, dtr = _setup(y0, y1, r)
    sc, tc, dtc = _setup(x0, x1, c)
    guard = abs(r1 - r) + abs(c1 - c) + 2
    while (r != r1 or c != c1) and guard > 0:
        guard -= 1
        if tr < tc - _TIE:
            r += sr
            tr += dtr
        elif tc < tr - _TIE:
            c += sc
            tc += dtc
        else:
            # Through a lattice corner: all four cells around it are touched.
            if _blocked(occupied, r + sr, c) or _blocked(occupied, r, c + sc):
                return False
            r += sr
            c += sc
            tr += dtr
            tc += dtc
        if _blocked(occupied, r, c):
            return False
    return True


@njit(cache=True)
def _push_smoothed(buf, m, r, c, allowed):
    """Append cell (r, c) to buf[:m]; replace an L-turn by an allowed diagonal. Returns new m."""
    if m > 0 and buf[m - 1, 0] == r and buf[m - 1, 1] == c:
        return m
    if m >= 2:
        ar, ac = buf[m - 2, 0], buf[m - 2, 1]
        dr, dc = r - ar, c - ac
        if abs(dr) == 1 and abs(dc) == 1:
            for k in range(8):
                if DR[k] == dr and DC[k] == dc:
                    if allowed[ar, ac, k]:
                        buf[m - 1, 0] = r
                        buf[m - 1, 1] = c
                        return m
                    break
    buf[m, 0] = r
    buf[m, 1] = c
    return m + 1


@njit(cache=True)
def walk_segment(buf, m, y0, x0, y1, x1, allowed):
    """Append the cells a free segment crosses to buf[:m] (4-connected, smoothed). Returns new m.

    The caller has checked :func:`segment_free`; ``buf`` must have room for
    ``|dr| + |dc| + 2`` more cells.
    """
    r, c = int(math.floor(y0)), int(math.floor(x0))
    r1, c1 = int(math.floor(y1)), int(math.floor(x1))
    m = _push_smoothed(buf, m, r, c, allowed)
    sr, tr, dtr = _setup(y0, y1, r)
    sc, tc, dtc = _setup(x0, x1, c)
    guard = abs(r1 - r) + abs(c1 - c) + 2
    while (r != r1 or c != c1) and guard > 0:
        guard -= 1
        if tr < tc - _TIE:
            r += sr
            tr += dtr
        elif tc < tr - _TIE:
            c += sc
            tc += dtc
        else:
            # Corner: go via the row neighbour (free, as segment_free checked).
            r += sr
            tr += dtr
            m = _push_smoothed(buf, m, r, c, allowed)
            c += sc
            tc += dtc
        m = _push_smoothed(buf, m, r, c, allowed)
    return m


@njit(cache=True)
def remove_loops(buf, m, cols, seen):
    """Cut every loop out of the cell walk buf[:m] in place. Returns the new m.

    ``seen`` is an int64 scratch array of rows*cols entries, all -1 on entry
    and on exit. Cutting a loop keeps every remaining step a step of the
    original walk, so validity is preserved and the length never grows.
    """
    out = 0
    for i in range(m):
        idx = buf[i, 0] * cols + buf[i, 1]
        j = seen[idx]
        if j >= 0:
            for q in range(j + 1, out):
                seen[buf[q, 0] * cols + buf[q, 1]] = -1
            out = j + 1
        else:
            buf[out, 0] = buf[i, 0]
            buf[out, 1] = buf[i, 1]
            seen[idx] = out
            out += 1
    for q in range(out):
        seen[buf[q, 0] * cols + buf[q, 1]] = -1
    return out


@njit(cache=True)
def cell_length(buf, m):
    """Length in cells of the walk buf[:m] (a diagonal step costs sqrt(2))."""
    s = 0.0
    for i in range(1, m):
        if buf[i, 0] != buf[i - 1, 0] and buf[i, 1] != buf[i - 1, 1]:
            s += SQRT2
        else:
            s += 1.0
    return s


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
        m = remove_loops(buf, m, cols, seen)
        length = cell_length(buf, m)
        if length < best_len:
            best_len = length
            best = buf[:m].copy()
    return best, best_len, reached
