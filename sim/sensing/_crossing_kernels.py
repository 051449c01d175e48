"""Numba kernel of the crossing map (sim/sensing/crossing.py): cells a tracked front
passes while the vehicle would be there."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def crossing_cells(arrive, points, velocities, ages, x0, y0, cell, radius, window, lookahead, out):
    """Set ``out`` (rows, cols) bool where a front passes within ``radius`` m of a cell's centre
    while the vehicle could be there.

    Parameters
    ----------
    arrive : ndarray, shape (rows, cols)
        Seconds until the vehicle can reach each cell (inf: cut off).
    points, velocities : ndarray, shape (m, 2)
        Front positions (m) when seen and their velocities (m/s).
    ages : ndarray, shape (m,)
        Seconds since each was seen.
    x0, y0, cell : float
        World position (m) of cell (0, 0)'s lower-left corner; cell width (m).
    radius, window, lookahead : float
        Metres a front must keep from a cell's centre; seconds either side of
        the vehicle's arrival; seconds ahead a front is extrapolated.
    out : ndarray of bool, shape (rows, cols)

    Returns
    -------
    out
    """
    rows, cols = arrive.shape[0], arrive.shape[1]
    for f in range(points.shape[0]):
        vx, vy = velocities[f, 0], velocities[f, 1]
        # The front now, and where it is ``lookahead`` s on (a straight line).
        ax = points[f, 0] + vx * ages[f]
        ay = points[f, 1] + vy * ages[f]
        bx, by = ax + vx * lookahead, ay + vy * lookahead
        c0 = max(0, int(math.floor((min(ax, bx) - radius - x0) / cell)))
        c1 = min(cols - 1, int(math.floor((max(ax, bx) + radius - x0) / cell)))
        r0 = max(0, int(math.floor((min(ay, by) - radius - y0) / cell)))
        r1 = min(rows - 1, int(math.floor((max(ay, by) + radius - y0) / cell)))
        vv = vx * vx + vy * vy
        for r in range(r0, r1 + 1):
            cy = y0 + (r + 0.5) * cell
            for c in range(c0, c1 + 1):
                if out[r, c]:
                    continue
                ta = arrive[r, c]
                if not ta <= lookahead + window:  # also inf and nan
                    continue
                lo = max(0.0, ta - window)
                hi = min(lookahead, ta + window)
                cx = x0 + (c + 0.5) * cell
                # The time in [lo, hi] the front comes nearest the centre.
                tau = lo
                if vv > 0.0:
                    tau = min(max(((cx - ax) * vx + (cy - ay) * vy) / vv, lo), hi)
                dx = ax + vx * tau - cx
                dy = ay + vy * tau - cy
                if dx * dx + dy * dy <= radius * radius:
                    out[r, c] = True
    return out
