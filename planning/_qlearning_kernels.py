"""Numba kernels of tabular Q-learning on the 8-connected grid.

Plain-array signatures only. States are flat cells ``idx = row * cols +
col``; ``Q`` is (rows * cols, 8) float64, one column per move in
:data:`planning.grid.MOVES` order; ``allowed`` is the Grid's (rows, cols, 8)
move table. Rewards are in cells: ``-cost`` of a move, ``block_reward``
for a blocked move (the agent stays), ``goal_reward`` on arrival.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from planning._geometry import COST, DC, DR, octile


@njit(cache=True, inline="always")
def _greedy_random_ties(q, s):
    """argmax_a Q[s, a], ties broken uniformly at random (reservoir)."""
    best = -np.inf
    a_best = 0
    ties = 0
    for a in range(8):
        v = q[s, a]
        if v > best:
            best, a_best, ties = v, a, 1
        elif v == best:
            ties += 1
            if np.random.random() * ties < 1.0:
                a_best = a
    return a_best


@njit(cache=True)
def _potential(s, cols, gr, gc):
    """Minus the octile distance (cells) from flat cell ``s`` to the goal."""
    return -octile(s // cols, s % cols, gr, gc)


@njit(cache=True)
def episode(allowed, q, start, goal, alpha, gamma, epsilon, block_reward, goal_reward, shaping, max_steps, seed):
    """One epsilon-greedy episode from ``start`` with Q-learning updates in place.

    ``shaping`` weighs the potential-based term ``gamma * phi(s') - phi(s)``
    with ``phi`` = minus the octile distance to the goal (Ng, Harada and
    Russell 1999: it leaves the optimal policy unchanged). Ends at the goal
    or after ``max_steps`` moves. Returns (steps, reached).
    """
    np.random.seed(seed)
    cols = allowed.shape[1]
    gr, gc = goal // cols, goal % cols
    s = start
    for t in range(max_steps):
        if np.random.random() < epsilon:
            a = np.random.randint(8)
        else:
            a = _greedy_random_ties(q, s)
        r, c = s // cols, s % cols
        if allowed[r, c, a]:
            s2 = (r + DR[a]) * cols + c + DC[a]
            rew = -COST[a]
        else:
            s2 = s
            rew = block_reward
        if shaping != 0.0:
            phi2 = 0.0 if s2 == goal else _potential(s2, cols, gr, gc)
            rew += shaping * (gamma * phi2 - _potential(s, cols, gr, gc))
        if s2 == goal:
            target = rew + goal_reward
        else:
            m = q[s2, 0]
            for b in range(1, 8):
                if q[s2, b] > m:
                    m = q[s2, b]
            target = rew + gamma * m
        q[s, a] += alpha * (target - q[s, a])
        s = s2
        if s == goal:
            return t + 1, True
    return max_steps, False


@njit(cache=True)
def greedy_path(allowed, q, start, goal):
    """Follow argmax Q over the allowed moves (lowest index on ties) from ``start``.

    Returns the cell path (k, 2) int64, or an empty array if the walk hits a
    dead end or revisits a cell (a loop) before the goal.
    """
    rows, cols = allowed.shape[0], allowed.shape[1]
    visited = np.zeros(rows * cols, np.bool_)
    out = np.empty((rows * cols, 2), np.int64)
    s = start
    m = 0
    while True:
        r, c = s // cols, s % cols
        out[m, 0], out[m, 1] = r, c
        m += 1
        if s == goal:
            return out[:m].copy()
        visited[s] = True
        best = -np.inf
        a_best = -1
        for a in range(8):
            if allowed[r, c, a] and q[s, a] > best:
                best, a_best = q[s, a], a
        if a_best < 0:
            return np.empty((0, 2), np.int64)
        s = (r + DR[a_best]) * cols + c + DC[a_best]
        if visited[s]:
            return np.empty((0, 2), np.int64)
