"""Numba kernels of the ant colony: ant walks, the global update (eqs. 2-3),
the local diffusion (eq. 4), and the options of ``pdaco-plus`` (edge
heuristics from a cost-to-go, MAX-MIN bounds, elitist and best-only
deposits, local reset, the greedy seed path).

Plain-array signatures. Cells are flat indices ``row * cols + col``;
``tau`` is (rows, cols, 8) pheromone on the directed edge leaving a cell in
move direction k (clockwise from north, see planning.grid.MOVES).

The walk reads one (rows, cols, 8) array of choice weights
``tau**alpha * eta**beta`` (Stuetzle's "choice info"), filled once per pass
by :func:`choice_weights`; a weight is 0 where the move is not allowed, so
the walk needs no move table. ``eta`` is per edge (rows, cols, 8): for the
paper's Euclidean heuristic it is the target cell's value, copied.

Each ant draws from its own splitmix64 stream seeded by ``(base_seed, ant)``,
so a colony pass gives the same result serially (:func:`colony_pass`, the
default) or in threads (:func:`colony_pass_parallel`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from planning._geometry import COST, DC, DR, direction, flat_length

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
def move_offsets(cols):
    """(8,) int64 flat offset ``dr * cols + dc`` of each move."""
    off = np.empty(8, np.int64)
    for k in range(8):
        off[k] = DR[k] * cols + DC[k]
    return off


@njit(cache=True)
def _walk(m, choice, eta_b, start, goal, max_steps, discard, base_seed, stamp, vis, paths, off, weights):
    """Walk ant ``m`` from start; returns (path cell count, length in cells; inf if failed).

    ``off`` (8,) int64 holds the flat offset of each move (:func:`move_offsets`);
    ``weights`` (8,) float is scratch (the caller's: no allocation per walk).

    ``vis`` (n,) int32 is the tabu list as visit stamps: a cell is tabu when
    it holds ``stamp``, which must be unique to this walk.

    ``choice`` (rows, cols, 8) holds ``tau**alpha * eta**beta`` per edge, 0
    where the move is not allowed; or, with ``eta_b`` (rows, cols, 8) not
    None and alpha = 1, it is ``tau`` and the walk multiplies the two
    itself (the same products, with no choice array to fill first). A
    weight that is not > 0 (0, or nan from bad parameters) is never
    chosen, so a walk cannot leave the grid. Cells
    stay flat indices throughout (a move is a flat offset): no division per step.
    """
    cols = choice.shape[1]
    ch = choice.reshape(-1)
    if eta_b is not None:
        eb = eta_b.reshape(-1)
    pth = paths[m]
    state = np.uint64(base_seed) ^ (np.uint64(m + 1) * _M2)
    state, _ = _splitmix(state)
    cur = start
    pos = 0
    pth[0] = start
    vis[start] = stamp
    steps = 0
    while cur != goal:
        if steps >= max_steps:
            return pos + 1, np.inf
        steps += 1
        base = cur * 8
        total = 0.0
        for k in range(8):
            if eta_b is None:
                w = ch[base + k]
            else:
                w = ch[base + k] * eb[base + k]
            if w > 0.0:
                if vis[cur + off[k]] == stamp:  # tabu: never revisit (nor re-enter a dead end)
                    w = 0.0
            else:
                w = 0.0
            weights[k] = w
            total += w
        if not total > 0.0:
            if discard or pos == 0:
                return pos + 1, np.inf
            pos -= 1  # backtrack; cur stays marked visited, so it is never re-entered
            cur = pth[pos]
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
        cur += off[chosen]
        pos += 1
        pth[pos] = cur
        vis[cur] = stamp
    # Length of the walked path (backtracked cells are no longer on it).
    return pos + 1, flat_length(pth, pos + 1, cols)


@njit(cache=True)
def choice_weights(tau, eta_b, alpha, out):
    """``out = tau**alpha * eta_b`` on every edge (rows, cols, 8); eta_b is 0 where a move is not allowed."""
    t = tau.reshape(-1)
    e = eta_b.reshape(-1)
    o = out.reshape(-1)
    if alpha == 1.0:
        for i in range(t.shape[0]):
            o[i] = t[i] * e[i]
    else:
        for i in range(t.shape[0]):
            o[i] = t[i] ** alpha * e[i]


@njit(cache=True)
def colony_pass(choice, start, goal, max_steps, discard, base_seed, stamp, visit, paths, counts, lengths):
    """All ants walk once, one after the other. Fills counts (n_ants,) and lengths (n_ants,).

    They share the tabu row ``visit[0]`` (n,) int32, ant m stamping it with
    ``stamp + m``: one hot row instead of one per ant.
    """
    _serial_walks(choice, None, start, goal, max_steps, discard, base_seed, stamp, visit, paths, counts, lengths)


@njit(cache=True)
def _serial_walks(choice, eta_b, start, goal, max_steps, discard, base_seed, stamp, visit, paths, counts, lengths):
    """The ants of :func:`colony_pass` one after the other, with :func:`_walk`'s ``choice``/``eta_b`` rule."""
    vis = visit[0]
    off, weights = move_offsets(choice.shape[1]), np.empty(8)
    for m in range(counts.shape[0]):
        counts[m], lengths[m] = _walk(m, choice, eta_b, start, goal, max_steps, discard, base_seed, stamp + m, vis,
                                      paths, off, weights)


@njit(cache=True, parallel=True)
def colony_pass_parallel(choice, start, goal, max_steps, discard, base_seed, stamp, visit, paths, counts,
                         lengths):
    """As :func:`colony_pass`, the ants in numba threads (same result: one stream per ant);
    ``visit`` is (n_ants, n), a tabu row per ant."""
    for m in prange(counts.shape[0]):
        n, length = _walk(m, choice, None, start, goal, max_steps, discard, base_seed, stamp + m, visit[m], paths,
                          move_offsets(choice.shape[1]), np.empty(8))
        counts[m] = n
        lengths[m] = length


@njit(cache=True)
def flat_directions(cols):
    """(2 cols + 3,) move index of each flat step ``b - a`` (at ``b - a + cols + 1``), -1 for none.

    With more than two columns every unit move has its own flat offset, so
    an edge's direction needs no division (which cost most of a deposit).
    """
    out = np.full(2 * cols + 3, -1, np.int64)
    if cols > 2:
        for k in range(8):
            out[DR[k] * cols + DC[k] + cols + 1] = k
    return out


@njit(cache=True, inline="always")
def _edge(a, b, cols, flat_dir):
    """Flat index, into a (rows * cols * 8) array, of the edge leaving flat cell ``a`` toward ``b``."""
    if cols > 2:
        return a * 8 + flat_dir[b - a + cols + 1]
    r, c = a // cols, a % cols
    return a * 8 + direction(b // cols - r, b % cols - c)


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
    flat_dir = flat_directions(cols)
    for m in range(counts.shape[0]):
        if not np.isfinite(lengths[m]) or lengths[m] <= 0.0:
            continue
        dep = q / lengths[m]
        for i in range(counts[m] - 1):
            flat[_edge(paths[m, i], paths[m, i + 1], cols, flat_dir)] += dep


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
        k = direction(b // cols - r, b % cols - c)
        rs[i], cs[i], ks[i] = r, c, k
        amount[i] = sigma * tau[r, c, k]
    for i in range(n):
        r, c, k = rs[i], cs[i], ks[i]
        for kk in ((k + 7) % 8, (k + 1) % 8):
            if allowed[r, c, kk]:
                tau[r, c, kk] += amount[i]


# -- pdaco-plus options ------------------------------------------------------------
@njit(cache=True)
def cell_eta_to_edges(eta_cell_b, allowed, out):
    """Edge heuristic from a cell one: ``out[r, c, k] = eta_cell_b[target of k]``, 0 where not allowed."""
    rows, cols = allowed.shape[0], allowed.shape[1]
    for r in range(rows):
        for c in range(cols):
            for k in range(8):
                if allowed[r, c, k]:
                    out[r, c, k] = eta_cell_b[r + DR[k], c + DC[k]]
                else:
                    out[r, c, k] = 0.0


@njit(cache=True)
def detour_eta(h, allowed, beta, out):
    """``out[r, c, k] = exp(-beta * (cost_k + h[j] - h[i]))`` for the move i -> j.

    ``h`` (rows, cols) is the exact cost-to-go (cells, inf where cut off from
    the goal), so the exponent is the move's excess over the optimum: 0 on
    every optimal move, positive on any other (2 - sqrt(2) = 0.586 cells for
    a sidestep in open space). 0 where the move is not allowed or leads to a
    cell cut off from the goal.
    """
    rows, cols = allowed.shape[0], allowed.shape[1]
    for r in range(rows):
        for c in range(cols):
            hi = h[r, c]
            for k in range(8):
                w = 0.0
                if allowed[r, c, k] and np.isfinite(hi):
                    hj = h[r + DR[k], c + DC[k]]
                    if np.isfinite(hj):
                        x = COST[k] + hj - hi
                        w = np.exp(-beta * (x if x > 0.0 else 0.0))
                out[r, c, k] = w
    return out


@njit(cache=True)
def inverse_eta(h, allowed, beta, out):
    """``out[r, c, k] = max(h[j], 0.5) ** -beta`` for the move to j (eq. 1 with the true
    distance in place of the Euclidean one); 0 where not allowed or cut off."""
    rows, cols = allowed.shape[0], allowed.shape[1]
    for r in range(rows):
        for c in range(cols):
            for k in range(8):
                w = 0.0
                if allowed[r, c, k]:
                    hj = h[r + DR[k], c + DC[k]]
                    if np.isfinite(hj):
                        w = (1.0 / (hj if hj > 0.5 else 0.5)) ** beta
                out[r, c, k] = w


@njit(cache=True)
def global_update_plus(tau, rho, q, tau_floor, paths, counts, lengths, cols, best_only, elite, elite_count,
                       elite_length, elite_weight):
    """Eqs. 2-3 with the options: evaporation (floor ``tau_floor``), then the
    deposits of every ant that arrived (or of the iteration's best alone,
    ``best_only``), then ``elite_weight * q / elite_length`` on every edge of
    the ``elite`` path (flat cells, ``elite_count`` of them; the incumbent)."""
    flat = tau.reshape(-1)
    keep = 1.0 - rho
    for i in range(flat.shape[0]):
        v = flat[i] * keep
        flat[i] = v if v > tau_floor else tau_floor
    best = -1
    if best_only:
        bl = np.inf
        for m in range(counts.shape[0]):
            if lengths[m] < bl:
                bl = lengths[m]
                best = m
    for m in range(counts.shape[0]):
        if not np.isfinite(lengths[m]) or lengths[m] <= 0.0 or (best_only and m != best):
            continue
        dep = q / lengths[m]
        for i in range(counts[m] - 1):
            a, b = paths[m, i], paths[m, i + 1]
            r, c = a // cols, a % cols
            tau[r, c, direction(b // cols - r, b % cols - c)] += dep
    if elite_weight > 0.0 and elite_count > 1 and np.isfinite(elite_length) and elite_length > 0.0:
        dep = elite_weight * q / elite_length
        for i in range(elite_count - 1):
            a, b = elite[i], elite[i + 1]
            r, c = a // cols, a % cols
            tau[r, c, direction(b // cols - r, b % cols - c)] += dep


@njit(cache=True)
def clamp(tau, lo, hi):
    """MAX-MIN bounds: every edge into [lo, hi]."""
    flat = tau.reshape(-1)
    for i in range(flat.shape[0]):
        v = flat[i]
        flat[i] = lo if v < lo else (hi if v > hi else v)


@njit(cache=True)
def local_reset(tau, changed, radius, value):
    """Set every edge leaving a cell within Chebyshev ``radius`` of a cell of
    ``changed`` (rows, cols) bool to ``value`` (if negative: to the mean of
    those edges before the reset); returns the number of cells reset."""
    rows, cols = changed.shape
    mark = np.zeros((rows, cols), np.bool_)
    for r in range(rows):
        for c in range(cols):
            if changed[r, c]:
                for rr in range(max(r - radius, 0), min(r + radius + 1, rows)):
                    for cc in range(max(c - radius, 0), min(c + radius + 1, cols)):
                        mark[rr, cc] = True
    if value < 0.0:
        total = 0.0
        count = 0
        for r in range(rows):
            for c in range(cols):
                if mark[r, c]:
                    for k in range(8):
                        total += tau[r, c, k]
                    count += 8
        if count == 0:
            return 0
        value = total / count
    n = 0
    for r in range(rows):
        for c in range(cols):
            if mark[r, c]:
                n += 1
                for k in range(8):
                    tau[r, c, k] = value
    return n


@njit(cache=True)
def greedy_descent(h, allowed, start, goal):
    """Optimal path (flat cells) down the exact cost-to-go ``h`` from start;
    empty if start is cut off. Ties go to the lowest move index."""
    rows, cols = allowed.shape[0], allowed.shape[1]
    out = np.empty(rows * cols, np.int64)
    if not np.isfinite(h[start // cols, start % cols]):
        return out[:0]
    cur = start
    n = 0
    out[0] = cur
    while cur != goal and n < rows * cols - 1:
        r, c = cur // cols, cur % cols
        best, bk = np.inf, -1
        for k in range(8):
            if allowed[r, c, k]:
                v = COST[k] + h[r + DR[k], c + DC[k]]
                if v < best:
                    best, bk = v, k
        if bk < 0:
            return out[:0]
        cur = (r + DR[bk]) * cols + c + DC[bk]
        n += 1
        out[n] = cur
    return out[: n + 1]


@njit(cache=True)
def raise_path(tau, path, count, value, cols):
    """Every edge of a path (flat cells) to at least ``value``."""
    for i in range(count - 1):
        a, b = path[i], path[i + 1]
        r, c = a // cols, a % cols
        k = direction(b // cols - r, b % cols - c)
        if tau[r, c, k] < value:
            tau[r, c, k] = value


@njit(cache=True)
def paper_iteration(choice, tau, eta_b, alpha, allowed, start, goal, max_steps, discard, base_seed, stamp,
                    visit, paths, counts, lengths, rho, q, tau_min, sigma, cols):
    """One iteration of the paper's colony in one call: the walks (:func:`colony_pass`), the global
    update (:func:`global_update`) and eq. 4's diffusion on the best path (:func:`diffuse`, when an
    ant arrived and ``sigma`` > 0). Returns the best ant (the first of least length) and whether it
    arrived.

    With alpha = 1 (the paper's) the walks multiply ``tau`` by ``eta_b``
    edge by edge as they go, which are the products :func:`choice_weights`
    would have stored, so ``choice`` is not filled (a pass over the
    (rows, cols, 8) arrays saved); otherwise it is, first.
    """
    if alpha == 1.0:
        _serial_walks(tau, eta_b, start, goal, max_steps, discard, base_seed, stamp, visit, paths, counts, lengths)
    else:
        choice_weights(tau, eta_b, alpha, choice)
        colony_pass(choice, start, goal, max_steps, discard, base_seed, stamp, visit, paths, counts, lengths)
    best = np.argmin(lengths)
    found = np.isfinite(lengths[best])
    global_update(tau, rho, q, tau_min, paths, counts, lengths, cols)
    if found:
        diffuse(tau, allowed, paths[best], counts[best], sigma, cols)
    return best, found
