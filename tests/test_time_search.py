"""Searches over time (planning/time_search.py): SIPP against space-time A* on random instances."""

from __future__ import annotations

import numpy as np
import pytest

from planning._geometry import DC, DR
from planning.grid import Grid
from planning.time_search import TICKS_DIAGONAL, TICKS_STRAIGHT, sipp, space_time_astar, unsafe_from_discs


def _instance(seed: int, size: int = 14, horizon: int = 60):
    rng = np.random.default_rng(seed)
    occ = rng.random((size, size)) < 0.15
    occ[0, 0] = occ[-1, -1] = False
    grid = Grid(occ)
    n = int(rng.integers(1, 7))
    p0 = rng.uniform(0, size - 1, (n, 2))
    vel = rng.uniform(-0.4, 0.4, (n, 2))
    ticks = np.arange(horizon + 1)[:, None, None]
    centers = p0[None] + vel[None] * ticks
    radii = np.broadcast_to(rng.uniform(0.6, 1.6, n), (horizon + 1, n))
    unsafe = unsafe_from_discs(grid, centers, radii)
    unsafe[:, 0, 0] = unsafe[:, 0, 0] & (np.arange(horizon + 1) > 3)  # the start safe at first
    return grid, unsafe, (0, 0), (size - 1, size - 1)


def _check_path(grid, unsafe, plan, start, goal):
    """Every step of a plan is a wait (1 tick) or a king move (2 or 3 ticks) with both cells safe throughout."""
    path = plan.path
    assert tuple(path[0]) == (0, *start) and tuple(path[-1, 1:]) == goal and path[-1, 0] == plan.arrival
    last = unsafe.shape[0] - 1
    for (t0, r0, c0), (t1, r1, c1) in zip(path[:-1], path[1:]):
        dr, dc = r1 - r0, c1 - c0
        if (dr, dc) == (0, 0):
            assert t1 > t0  # a wait, any number of ticks
        else:
            k = next(k for k in range(8) if (DR[k], DC[k]) == (dr, dc))
            assert grid.allowed[r0, c0, k]
            assert t1 - t0 == (TICKS_DIAGONAL if dr and dc else TICKS_STRAIGHT)
        for t in range(t0, t1 + 1):
            assert not unsafe[min(t, last), r0, c0] and not unsafe[min(t, last), r1, c1]


def test_sipp_arrives_as_early_as_space_time_astar_on_200_random_instances():
    both = fewer = 0
    for seed in range(200):
        grid, unsafe, s, g = _instance(seed)
        ref = space_time_astar(grid, unsafe, s, g)
        got = sipp(grid, unsafe, s, g)
        assert got.arrival == ref.arrival, seed
        if ref.arrival is not None:
            both += 1
            _check_path(grid, unsafe, ref, s, g)
            _check_path(grid, unsafe, got, s, g)
            fewer += got.expanded <= ref.expanded
    assert both >= 150  # most instances have a way through
    assert fewer >= 0.95 * both


def test_without_moving_bodies_the_arrival_is_the_static_optimum_in_ticks():
    grid = Grid(np.zeros((10, 10), bool))
    unsafe = np.zeros((1, 10, 10), bool)
    for f in (sipp, space_time_astar):
        plan = f(grid, unsafe, (0, 0), (9, 9))
        assert plan.arrival == 9 * TICKS_DIAGONAL
        plan = f(grid, unsafe, (0, 0), (0, 7))
        assert plan.arrival == 7 * TICKS_STRAIGHT


def test_a_crossing_body_is_waited_for():
    # A wall across column 5 with a gap at row 5, closed by a body for ticks 0-20: wait, then go.
    occ = np.zeros((11, 11), bool)
    occ[:, 5] = True
    occ[5, 5] = False
    grid = Grid(occ)
    unsafe = np.zeros((40, 11, 11), bool)
    unsafe[:21, 5, 5] = True
    free = sipp(grid, np.zeros((1, 11, 11), bool), (5, 0), (5, 10))
    plan = sipp(grid, unsafe, (5, 0), (5, 10))
    assert free.arrival == 20 and plan.arrival == 21 + 2 + 5 * 2  # into the gap from tick 21, then 5 cells
    assert plan.arrival == space_time_astar(grid, unsafe, (5, 0), (5, 10)).arrival
    assert any(a[1:].tolist() == b[1:].tolist() for a, b in zip(plan.path[:-1], plan.path[1:]))  # it waited


def test_no_way_and_bad_input():
    grid = Grid(np.zeros((5, 5), bool))
    closed = np.zeros((1, 5, 5), bool)
    closed[0, :, 2] = True
    assert sipp(grid, closed, (0, 0), (4, 4)).arrival is None
    assert space_time_astar(grid, closed, (0, 0), (4, 4)).arrival is None
    with pytest.raises(ValueError, match="unsafe must be"):
        sipp(grid, np.zeros((3, 4, 5), bool), (0, 0), (4, 4))
    with pytest.raises(ValueError, match="t_max"):
        sipp(grid, closed, (0, 0), (4, 4), t_max=-1)
