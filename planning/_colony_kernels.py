"""Numba kernels of the ant colony: ant walks (parallel over ants), the
global update (eqs. 2-3) and the local diffusion (eq. 4).

Plain-array signatures. Cells are flat indices ``row * cols + col``;
``tau`` is (rows, cols, 8) pheromone on the directed edge leaving a cell in
move direction k (clockwise from north, see planning.grid.MOVES).

Each ant draws from its own splitmix64 stream seeded by ``(base_seed, ant)``,
so a colony pass gives the same result whatever the thread count.
"""

from __future__ import annotations


import numpy as np
from numba import njit, prange

from planning.grid import MOVES, MOVE_COSTS, SQRT2

# The one move table (planning.grid): numba freezes these globals at compile time.
DR = np.ascontiguousarray(MOVES[:, 0])
DC = np.ascontiguousarray(MOVES[:, 1])
COST = MOVE_COSTS.copy()

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True, inline="always")
def _splitmix(state):
    """One splitmix64 step: returns (new_state, 64-bit output)."""
    state = state + _GOLDEN
    z = state
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return state, z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def _uniform(state):
    """Uniform float in [0, 1) with 53 random bits."""
    state, z = _splitmix(state)
    return state, float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def _walk(m, allowed, eta_b, tau, alpha, start, goal, max_steps, discard, base_seed, stamp, visit, paths):
    """Walk ant ``m`` from start; returns (path cell count, length in cells; inf if failed)."""
    cols = allowed.shape[1]
    state = np.uint64(base_seed) ^ (np.uint64(m + 1) * _M2)
    state, _ = _splitmix(state)
    weights = np.empty(8)
    cur = start
    pos = 0
    paths[m, 0] = start
    visit[m, start] = stamp
    steps = 0
    while cur != goal:
        if steps >= max_steps:
            return pos + 1, np.inf
        steps += 1
        r, c = cur // cols, cur % cols
        total = 0.0
        for k in range(8):
            w = 0.0
            if allowed[r, c, k]:
                nb = (r + DR[k]) * cols + c + DC[k]
                if visit[m, nb] != stamp:  # tabu: never revisit (nor re-enter a dead end)
                    t = tau[r, c, k]
                    w = (t if alpha == 1.0 else t**alpha) * eta_b[r + DR[k], c + DC[k]]
            weights[k] = w
            total += w
        if total <= 0.0:
            if discard or pos == 0:
                return pos + 1, np.inf
            pos -= 1  # backtrack; cur stays marked visited, so it is never re-entered
            cur = paths[m, pos]
            continue
        state, u = _uniform(state)
        x = u * total
        chosen = -1
        acc = 0.0
        for k in range(8):
            if weights[k] > 0.0:
                chosen = k
                acc += weights[k]
                if x < acc:
                    break
        cur = (r + DR[chosen]) * cols + c + DC[chosen]
        pos += 1
        paths[m, pos] = cur
        visit[m, cur] = stamp
    # Length of the walked path (backtracked cells are no longer on it).
    length = 0.0
    for i in range(pos):
        a, b = paths[m, i], paths[m, i + 1]
        if a // cols != b // cols and a % cols != b % cols:
            length += SQRT2
        else:
            length += 1.0
    return pos + 1, length


@njit(cache=True, parallel=True)
def colony_pass(allowed, eta_b, tau, alpha, start, goal, max_steps, discard, base_seed, stamp,
                visit, paths, counts, lengths):
    """All ants walk once (in parallel). Fills counts (n_ants,) and lengths (n_ants,)."""
    n_ants = counts.shape[0]
    for m in prange(n_ants):
        n, length = _walk(m, allowed, eta_b, tau, alpha, start, goal, max_steps, discard, base_seed, stamp,
                          visit, paths)
        counts[m] = n
        lengths[m] = length


@njit(cache=True)
def global_update(tau, rho, q, tau_min, paths, counts, lengths, cols):
    """Eqs. 2-3: evaporate every edge by (1 - rho), then each ant that
    reached the goal deposits Q / L_m on every edge it walked.

    Evaporation stops at ``tau_min``: over thousands of iterations
    (1 - rho)**t underflows to exactly 0, and an edge with no pheromone can
    never be chosen again (eq. 1), which exact arithmetic would not do.
    """
    flat = tau.reshape(-1)
    keep = 1.0 - rho
    for i in range(flat.shape[0]):
        v = flat[i] * keep
        flat[i] = v if v > tau_min else tau_min
    for m in range(counts.shape[0]):
        if not np.isfinite(lengths[m]) or lengths[m] <= 0.0:
            continue
        dep = q / lengths[m]
        for i in range(counts[m] - 1):
            a, b = paths[m, i], paths[m, i + 1]
            r, c = a // cols, a % cols
            k = _direction(b // cols - r, b % cols - c)
            tau[r, c, k] += dep


@njit(cache=True, inline="always")
def _direction(dr, dc):
    for k in range(8):
        if DR[k] == dr and DC[k] == dc:
            return k
    return -1


@njit(cache=True)
def diffuse(tau, allowed, path, count, sigma, cols):
    """Eq. 4 on one path (flat cells, ``count`` of them).

    For every edge i -> j of the path, in direction k, the two edges that
    leave i in the neighbouring directions k - 1 and k + 1 (mod 8) each
    receive ``sigma * tau[i, k]``, where those moves are allowed. The
    increments are read from the pheromone before any diffusion of this call.
    """
    n = count - 1
    if n <= 0 or sigma <= 0.0:
        return
    rs = np.empty(n, np.int64)
    cs = np.empty(n, np.int64)
    ks = np.empty(n, np.int64)
    amount = np.empty(n)
    for i in range(n):
        a, b = path[i], path[i + 1]
        r, c = a // cols, a % cols
        k = _direction(b // cols - r, b % cols - c)
        rs[i], cs[i], ks[i] = r, c, k
        amount[i] = sigma * tau[r, c, k]
    for i in range(n):
        r, c, k = rs[i], cs[i], ks[i]
        for kk in ((k + 7) % 8, (k + 1) % 8):
            if allowed[r, c, kk]:
                tau[r, c, kk] += amount[i]
