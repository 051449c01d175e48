"""Numba kernels of the safety layer's per-step check (sim/decide/safety.py).

They repeat the numpy expressions of :class:`sim.decide.safety.SafetyMonitor`
operation for operation (so the chosen moves are the same), without the
(k, n, m) temporaries numpy needed: the check runs every control step, and
with a truck's body tracked as a few hundred front cells those temporaries
were most of a convoy flight's time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _toward(target0, target1, v, accel):
    """(dv0, dv1, u0, u1, t_acc): the velocity change to a target, its unit direction and the
    seconds it takes at ``accel`` m/s^2."""
    dv0 = target0 - v[0]
    dv1 = target1 - v[1]
    mag = math.hypot(dv0, dv1)
    div = mag if mag > 0 else 1.0
    return dv0, dv1, dv0 / div, dv1 / div, mag / accel


@njit(cache=True, inline="always")
def _driven(p, v, dv0, dv1, u0, u1, t_acc, half_a, tau):
    """(x, y) m at ``tau`` s of a vehicle accelerating along (u0, u1) until ``t_acc``, then holding."""
    ta = min(tau, t_acc)
    coast = max(tau - t_acc, 0.0)
    ta2 = ta * ta
    return (p[0] + (v[0] * tau + half_a * u0 * ta2 + dv0 * coast),
            p[1] + (v[1] * tau + half_a * u1 * ta2 + dv1 * coast))


@njit(cache=True)
def trajectories(p, v, targets, taus, accel, out):
    """Fill ``out`` (k, n, 2) with the positions (m) over ``taus`` (n,) s when velocity ``v`` (2,) m/s
    is driven to each of ``targets`` (k, 2) m/s at ``accel`` m/s^2 from ``p`` (2,) m; returns ``out``."""
    half_a = 0.5 * accel
    for i in range(targets.shape[0]):
        dv0, dv1, u0, u1, t_acc = _toward(targets[i, 0], targets[i, 1], v, accel)
        for j in range(taus.shape[0]):
            out[i, j, 0], out[i, j, 1] = _driven(p, v, dv0, dv1, u0, u1, t_acc, half_a, taus[j])
    return out


@njit(cache=True)
def front_clearances(traj, points, velocities, times, near, t, taus, spread, clearance, out):
    """Fill ``out`` (k, n) with the least distance (m) minus ``clearance`` from each sample of ``traj``
    (k, n, 2) m to the fronts with ``near`` (m,) set, each extrapolated from ``points`` (m, 2) m at
    ``velocities`` (m, 2) m/s since ``times`` (m,) s and widened by ``spread`` m/s; returns ``out``."""
    k, n = traj.shape[0], traj.shape[1]
    for i in range(k):
        for j in range(n):
            out[i, j] = np.inf
    for f in range(points.shape[0]):
        if not near[f]:
            continue
        base = t - times[f]
        for j in range(n):
            ahead = base + taus[j]
            px = points[f, 0] + velocities[f, 0] * ahead
            py = points[f, 1] + velocities[f, 1] * ahead
            widen = spread * ahead
            for i in range(k):
                dx = traj[i, j, 0] - px
                dy = traj[i, j, 1] - py
                # hypot(dx, dy) >= max(|dx|, |dy|): a front that cannot come
                # nearer than the nearest so far is skipped (the same minimum).
                if max(abs(dx), abs(dy)) - widen >= out[i, j]:
                    continue
                d = math.hypot(dx, dy) - widen
                if d < out[i, j]:
                    out[i, j] = d
    for i in range(k):
        for j in range(n):
            out[i, j] -= clearance
    return out


@njit(cache=True)
def near_fronts(points, velocities, times, t, p, reach, horizon, out):
    """Set ``out`` (m,) bool where a front extrapolated to ``t`` s lies within ``reach`` m plus its
    own travel over ``horizon`` s of ``p`` (2,) m; returns whether any does."""
    found = False
    for f in range(points.shape[0]):
        dt = max(0.0, t - times[f])
        x = points[f, 0] + velocities[f, 0] * dt
        y = points[f, 1] + velocities[f, 1] * dt
        near = math.hypot(x - p[0], y - p[1]) < reach + math.hypot(velocities[f, 0], velocities[f, 1]) * horizon
        out[f] = near
        found |= near
    return found


@njit(cache=True)
def command_clearance(p, v, cmd, taus, accel, points, velocities, times, t, reach, horizon, spread, clearance,
                      near, traj, clear):
    """The check of the commanded motion in one call: mark the fronts near ``p`` (:func:`near_fronts`
    into ``near`` (m,)); if any, the trajectory flying ``cmd`` (1, 2) m/s (:func:`trajectories` into
    ``traj`` (1, n, 2)) and its least clearance to them (:func:`front_clearances` into ``clear``
    (1, n)). Returns (whether any front is near, that least clearance in m; inf when none is)."""
    if not near_fronts(points, velocities, times, t, p, reach, horizon, near):
        return False, np.inf
    trajectories(p, v, cmd, taus, accel, traj)
    front_clearances(traj, points, velocities, times, near, t, taus, spread, clearance, clear)
    least = np.inf
    for j in range(clear.shape[1]):
        if clear[0, j] < least:
            least = clear[0, j]
    return True, least


@njit(cache=True)
def _nearest_square(x, y, r, c, near_r, near_c, x0, y0, cell):
    """Distance (m) from (x, y) m in cell (r, c) to the nearest of the squares ``near_r``, ``near_c``
    (rows, cols) name for that cell and its 8 neighbours."""
    rows, cols = near_r.shape
    best = np.inf
    for rr in range(max(r - 1, 0), min(r + 2, rows)):
        for cc in range(max(c - 1, 0), min(c + 2, cols)):
            left = x0 + near_c[rr, cc] * cell
            bottom = y0 + near_r[rr, cc] * cell
            dx = max(left - x, 0.0, x - left - cell)
            dy = max(bottom - y, 0.0, y - bottom - cell)
            d = math.hypot(dx, dy)
            if d < best:
                best = d
    return best


@njit(cache=True, inline="always")
def sample_cell(x, y, x0, y0, cell, rows, cols):
    """The cell (r, c) of the grid (origin ``x0``, ``y0`` m, ``cell`` m, ``rows`` x ``cols``) holding the
    sample (``x``, ``y``) m, its far edges included; (-1, -1) outside the grid."""
    if x < x0 or y < y0 or x > x0 + cols * cell or y > y0 + rows * cell:
        return -1, -1
    return min(int((y - y0) / cell), rows - 1), min(int((x - x0) / cell), cols - 1)


@njit(cache=True)
def static_clearances(traj, occupied, near_r, near_c, free_r, free_c, x0, y0, cell, radius, out):
    """Fill ``out`` (k, n) with the signed clearance (m) of each sample of ``traj`` (k, n, 2) m to the
    sensed occupancy ``occupied`` (rows, cols) bool: the distance to the nearest occupied cell's
    square minus ``radius``, or, inside one, minus the distance to the nearest free square too
    (how deep it is); -1 - ``radius`` outside the grid. ``near_r``, ``near_c`` and ``free_r``,
    ``free_c`` (rows, cols) hold every cell's nearest occupied and nearest free cell (distance
    transforms' indices); the nearest of those of the sample's cell and its 8 neighbours is taken,
    which is the nearest square to within a small fraction of a cell. Returns ``out``."""
    rows, cols = near_r.shape
    for i in range(traj.shape[0]):
        for j in range(traj.shape[1]):
            x = traj[i, j, 0]
            y = traj[i, j, 1]
            r, c = sample_cell(x, y, x0, y0, cell, rows, cols)
            if r < 0:
                out[i, j] = -1.0 - radius
            elif occupied[r, c]:
                out[i, j] = -_nearest_square(x, y, r, c, free_r, free_c, x0, y0, cell) - radius
            else:
                out[i, j] = _nearest_square(x, y, r, c, near_r, near_c, x0, y0, cell) - radius
    return out


@njit(cache=True)
def brake_after(p, v, targets, t_commit, taus, accel, out):
    """Fill ``out`` (k, n, 2) with the positions (m) over ``taus`` (n,) s when velocity ``v`` (2,) m/s
    is driven toward each of ``targets`` (k, 2) m/s at ``accel`` m/s^2 from ``p`` (2,) m for
    ``t_commit`` s, and the vehicle then brakes to a stop at ``accel`` (and stays); returns ``out``."""
    half_a = 0.5 * accel
    for i in range(targets.shape[0]):
        dv0, dv1, u0, u1, t_acc = _toward(targets[i, 0], targets[i, 1], v, accel)
        # The state when the braking starts.
        pc0, pc1 = _driven(p, v, dv0, dv1, u0, u1, t_acc, half_a, t_commit)
        ta = min(t_commit, t_acc)
        vc0 = v[0] + u0 * accel * ta
        vc1 = v[1] + u1 * accel * ta
        speed = math.hypot(vc0, vc1)
        t_stop = speed / accel
        b0 = vc0 / speed if speed > 0 else 0.0
        b1 = vc1 / speed if speed > 0 else 0.0
        for j in range(taus.shape[0]):
            tau = taus[j]
            if tau <= t_commit:
                out[i, j, 0], out[i, j, 1] = _driven(p, v, dv0, dv1, u0, u1, t_acc, half_a, tau)
            else:
                tb = min(tau - t_commit, t_stop)
                run = speed * tb - half_a * tb * tb
                out[i, j, 0] = pc0 + b0 * run
                out[i, j, 1] = pc1 + b1 * run
    return out
