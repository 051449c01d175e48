"""Grid geometry shared by every numba kernel file: the 8-move table, the
octile distance, lengths of cell paths, and the walk of a segment through
the cells it touches (collision check, line of sight, cells crossed).

Plain-array signatures only. Moves are :data:`planning.grid.MOVES` (clockwise
from north); numba freezes the module-level arrays below at compile time, so
the table is read once, here, from the one definition in planning.grid.

The plane of the segment walk: cell ``(r, c)`` occupies the unit square
``[r, r + 1) x [c, c + 1)``; a point is ``(y, x)`` = (row, col) in cells, so a
cell's centre is ``(r + 0.5, c + 0.5)``. Checks are conservative: a segment is
free only if every cell it touches is free, corner touches included. The
cells a free segment crosses therefore form a 4-connected walk of free cells,
valid under either corner rule; :func:`push_smoothed` turns L-shaped steps
into diagonals where the move table allows, so cell lengths compare fairly.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planning.grid import MOVES, MOVE_COSTS, SQRT2

#: Row and column step of move k, and its cost in cells (planning.grid's table).
DR = np.ascontiguousarray(MOVES[:, 0])
DC = np.ascontiguousarray(MOVES[:, 1])
COST = MOVE_COSTS.copy()
#: Move index of a unit step: ``DIR[(dr + 1) * 3 + dc + 1]`` (-1 for no move).
DIR = np.full(9, -1, np.int64)
for _k in range(8):
    DIR[(DR[_k] + 1) * 3 + DC[_k] + 1] = _k

#: Tolerance on the crossing parameter t in [0, 1] below which two crossings
#: count as one lattice-corner touch.
_TIE = 1e-9


@njit(cache=True, inline="always")
def direction(dr, dc):
    """Move index of the unit step (dr, dc); -1 if it is not one."""
    return DIR[(dr + 1) * 3 + dc + 1]


@njit(cache=True, inline="always")
def octile(r0, c0, r1, c1):
    """Octile distance (cells) between (r0, c0) and (r1, c1): the 8-move optimum on an empty grid."""
    dr = abs(r0 - r1)
    dc = abs(c0 - c1)
    if dr < dc:
        return (SQRT2 - 1.0) * dr + dc
    return (SQRT2 - 1.0) * dc + dr


@njit(cache=True, inline="always")
def cell_length(buf, m):
    """Length in cells of the walk buf[:m] ((m, 2) cells; a diagonal step costs sqrt(2))."""
    s = 0.0
    for i in range(1, m):
        if buf[i, 0] != buf[i - 1, 0] and buf[i, 1] != buf[i - 1, 1]:
            s += SQRT2
        else:
            s += 1.0
    return s


@njit(cache=True, inline="always")
def flat_length(path, count, cols):
    """Length in cells of the walk path[:count] of flat cells ``row * cols + col``."""
    length = 0.0
    if cols > 2:
        # A flat step of +-1 or +-cols is orthogonal, any other (+-cols +-1) diagonal.
        for i in range(count - 1):
            d = abs(path[i + 1] - path[i])
            length += 1.0 if (d == 1 or d == cols) else SQRT2
    else:  # two columns or one: a flat step of 1 can be diagonal
        for i in range(count - 1):
            a, b = path[i], path[i + 1]
            length += SQRT2 if (a // cols != b // cols and a % cols != b % cols) else 1.0
    return length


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


@njit(cache=True, inline="always")
def _start(y0, x0, y1, x1):
    """Traversal state of a segment: its first and last cell, then per axis
    (step, t of the first crossing, t per cell)."""
    r, c = int(math.floor(y0)), int(math.floor(x0))
    r1, c1 = int(math.floor(y1)), int(math.floor(x1))
    sr, tr, dtr = _setup(y0, y1, r)
    sc, tc, dtc = _setup(x0, x1, c)
    return r, c, r1, c1, sr, tr, dtr, sc, tc, dtc


@njit(cache=True, inline="always")
def _next_crossing(tr, tc):
    """The boundary the segment crosses next: 0 a row's, 1 a column's, 2 both at once (a lattice corner)."""
    if tr < tc - _TIE:
        return 0
    if tc < tr - _TIE:
        return 1
    return 2


@njit(cache=True)
def segment_free(occupied, y0, x0, y1, x1):
    """Whether the segment (y0, x0)-(y1, x1) touches only free in-grid cells."""
    r, c, r1, c1, sr, tr, dtr, sc, tc, dtc = _start(y0, x0, y1, x1)
    if _blocked(occupied, r, c) or _blocked(occupied, r1, c1):
        return False
    # At most |dr| + |dc| + 2 crossings: a bound, should rounding miss the last cell.
    for _ in range(abs(r1 - r) + abs(c1 - c) + 2):
        if r == r1 and c == c1:
            break
        k = _next_crossing(tr, tc)
        # Through a lattice corner: all four cells around it are touched.
        if k == 2 and (_blocked(occupied, r + sr, c) or _blocked(occupied, r, c + sc)):
            return False
        if k != 1:
            r += sr
            tr += dtr
        if k != 0:
            c += sc
            tc += dtc
        if _blocked(occupied, r, c):
            return False
    return True


@njit(cache=True)
def line_of_sight(occupied, r0, c0, r1, c1):
    """Whether the segment between the centres of cells (r0, c0) and (r1, c1)
    touches only free cells (the conservative supercover of :func:`segment_free`:
    where it passes exactly through a cell corner, both cells beside it count)."""
    return segment_free(occupied, r0 + 0.5, c0 + 0.5, r1 + 0.5, c1 + 0.5)


@njit(cache=True)
def push_smoothed(buf, m, r, c, allowed):
    """Append cell (r, c) to buf[:m]; replace an L-turn by an allowed diagonal. Returns new m."""
    if m > 0 and buf[m - 1, 0] == r and buf[m - 1, 1] == c:
        return m
    if m >= 2:
        ar, ac = buf[m - 2, 0], buf[m - 2, 1]
        dr, dc = r - ar, c - ac
        if abs(dr) == 1 and abs(dc) == 1:
            if allowed[ar, ac, direction(dr, dc)]:
                buf[m - 1, 0] = r
                buf[m - 1, 1] = c
                return m
    buf[m, 0] = r
    buf[m, 1] = c
    return m + 1


@njit(cache=True)
def walk_segment(buf, m, y0, x0, y1, x1, allowed):
    """Append the cells a free segment crosses to buf[:m] (4-connected, smoothed). Returns new m.

    The caller has checked :func:`segment_free`; ``buf`` must have room for
    ``|dr| + |dc| + 2`` more cells.
    """
    r, c, r1, c1, sr, tr, dtr, sc, tc, dtc = _start(y0, x0, y1, x1)
    m = push_smoothed(buf, m, r, c, allowed)
    for _ in range(abs(r1 - r) + abs(c1 - c) + 2):
        if r == r1 and c == c1:
            break
        k = _next_crossing(tr, tc)
        if k != 1:
            r += sr
            tr += dtr
        if k == 2:
            # Corner: go via the row neighbour (free, as segment_free checked).
            m = push_smoothed(buf, m, r, c, allowed)
        if k != 0:
            c += sc
            tc += dtc
        m = push_smoothed(buf, m, r, c, allowed)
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
