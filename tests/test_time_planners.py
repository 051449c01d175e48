"""Planners that plan in time (planning/time_planners.py) and how the flight flies their plans
(sim/decide/timed_policy.py): on plain grids and forecasts, then in the convoy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planning.api import Planner, benchmark_names, make_planner, planner_class
from planning.forecast import Forecast
from planning.grid import Grid
from planning.time_planners import SIPPPlanner, SpaceTimeAStarPlanner, timed_cells
from planning.time_search import TICKS_DIAGONAL, TICKS_STRAIGHT
from sim.decide.planner_guard import PlannerFault
from sim.decide.policy import CARRY_ON, Decision, Proposal, Reason, Situation
from sim.decide.replanner import Replanner
from sim.decide.timed_policy import TimedPolicy, first_wait
from sim.flight import Mission
from sim.world.frame import GridFrame
from worlds import load

EMPTY = Grid(np.zeros((20, 20), dtype=bool))


def _crossing(speed: float = 2.0, cruise: float = 2.0, radius: float = 2.0, row: float = 0.0) -> Forecast:
    """One disc coming down column 10 (from row ``row``) across the straight way along row 10."""
    return Forecast(0.0, np.array([[row, 10.0]]), np.array([[speed, 0.0]]), np.array([radius]), np.zeros(1),
                    np.zeros(1), cruise)


def _entries(cells: np.ndarray, waits: np.ndarray, tick: float) -> np.ndarray:
    """(k,) ticks at which each cell of a timed plan is entered (a move 2 ticks straight, 3 diagonal)."""
    step = np.abs(np.diff(cells, axis=0)).sum(axis=1)
    dur = np.where(step == 2, TICKS_DIAGONAL, TICKS_STRAIGHT)
    return np.concatenate([[0], np.cumsum(dur + np.round(waits[:-1] / tick).astype(int))])


def _plan(cls, forecast, start=(10, 0), goal=(10, 19), grid=EMPTY, **params):
    p = cls(seed=0, **params)
    p.forecast = forecast
    p.reset(grid, start, goal)
    p.iterate()
    return p


def test_timed_cells_merge_a_wait_into_its_cell():
    path = np.array([[0, 1, 1], [2, 1, 2], [5, 1, 2], [7, 1, 3], [10, 2, 4]])
    cells, waits = timed_cells(path, tick=0.5)
    assert cells.tolist() == [[1, 1], [1, 2], [1, 3], [2, 4]]
    assert waits.tolist() == [0.0, 1.5, 0.0, 0.0]
    assert first_wait(waits) == 1 and first_wait(np.zeros(4)) == 3 and first_wait(None) == 0


def test_with_no_mover_the_plan_is_the_fastest_way_and_waits_nowhere():
    for cls in (SIPPPlanner, SpaceTimeAStarPlanner):
        p = _plan(cls, Forecast.empty(cruise=2.0))
        assert p.best is not None and p.best_waits.shape == (len(p.best),) and not p.best_waits.any()
        assert tuple(p.best[0]) == (10, 0) and tuple(p.best[-1]) == (10, 19) and len(p.best) == 20
    p = _plan(SIPPPlanner, None)  # no forecast at all (outside a flight): the same
    assert len(p.best) == 20 and not p.best_waits.any()


@pytest.mark.parametrize("row", [2.0, 4.0, 6.0])
def test_a_crossing_mover_is_waited_for_or_passed_never_met(row):
    # The mover comes down column 10 at 2 cells/s; the vehicle (2 cells/s) would meet it there.
    fc = _crossing(row=row)
    p = _plan(SIPPPlanner, fc, z=0.0, slack=0.0)
    cells, waits = p.best, p.best_waits
    tick = 1.0 / (TICKS_STRAIGHT * fc.cruise)
    enter = _entries(cells, waits, tick)
    leave = np.append(enter[1:], enter[-1])  # a cell is held until the next is entered
    for (r, c), a, b in zip(cells, enter, leave):
        for k in range(a, b + 1):
            centre = fc.centres[0] + fc.velocities[0] * k * tick
            assert math.hypot(r - centre[0], c - centre[1]) > fc.radii[0], (r, c, k)
    reference = _plan(SpaceTimeAStarPlanner, fc, z=0.0, slack=0.0)
    assert len(reference.best) >= 2  # the reference finds a way too


def test_sipp_and_space_time_astar_arrive_together_through_movers():
    rng = np.random.default_rng(30)
    work = np.zeros(2)
    for _ in range(20):
        n = int(rng.integers(1, 5))
        fc = Forecast(0.0, rng.uniform(0, 20, (n, 2)), rng.uniform(-2, 2, (n, 2)), rng.uniform(0.5, 2.5, n),
                      np.zeros(n), rng.uniform(0, 0.3, n), 2.0)
        a = _plan(SIPPPlanner, fc, horizon=6.0)
        b = _plan(SpaceTimeAStarPlanner, fc, horizon=6.0)
        assert (a.best is None) == (b.best is None)
        if a.best is not None:
            ta, tb = _entries(a.best, a.best_waits, 0.25)[-1], _entries(b.best, b.best_waits, 0.25)[-1]
            assert ta == tb  # the same earliest arrival, in ticks (0.25 s each)
            work += a._work(), b._work()
    assert work[0] < work[1]  # states expanded: SIPP's fewer


def test_a_start_inside_a_passing_disc_waits_for_it_and_one_that_stays_is_no_way():
    # The mover covers the start and its neighbours, leaving northward at 2 cells/s.
    leaving = Forecast(0.0, np.array([[10.0, 1.0]]), np.array([[-2.0, 0.0]]), np.array([3.0]), np.zeros(1),
                       np.zeros(1), 2.0)
    p = _plan(SIPPPlanner, leaving, z=0.0, slack=0.0)
    assert p.best is not None and tuple(p.best[-1]) == (10, 19) and p.best_waits[0] > 0
    staying = Forecast(0.0, np.array([[10.0, 1.0]]), np.zeros((1, 2)), np.array([3.0]), np.zeros(1), np.zeros(1), 2.0)
    p = _plan(SIPPPlanner, staying)
    assert p.best is None and p.best_waits is None and p.best_length == math.inf


def test_the_planner_facts_and_parameters():
    for name in ("sipp", "space-time-astar", "st-astar"):
        cls = planner_class(name)
        assert cls.reads_forecast and cls.plans_in_time and cls.one_shot
        assert "plans in time" in cls.describe()
    assert not any(planner_class(n).plans_in_time for n in ("astar", "pdaco", "dstar-lite", "rrt"))
    assert "sipp" in benchmark_names() and "space-time-astar" not in benchmark_names()  # the reference is named
    assert "reference only" in planner_class("space-time-astar").describe()
    with pytest.raises(ValueError, match="horizon"):
        make_planner("sipp", horizon=0.0)
    with pytest.raises(ValueError, match="slack"):
        make_planner("sipp", slack=-1.0)
    with pytest.raises(TypeError, match="must read the forecast"):
        type("Blind", (SIPPPlanner,), {"reads_forecast": False})


class _BadWaits(SIPPPlanner):
    name = "bad-waits"

    def _iterate(self):
        path = super()._iterate()
        self.best_waits = np.array([-1.0])
        return path


def test_a_timed_plan_with_malformed_waits_is_the_planners_fault():
    r = Replanner(_BadWaits(seed=0), 1)
    try:
        with pytest.raises(PlannerFault, match="best_waits"):
            r.turn(EMPTY, (10, 0), (10, 19), Forecast.empty(cruise=2.0))
    finally:
        r.close()


# -- the timed policy on a plain grid ---------------------------------------------------------------
FRAME = GridFrame((0.0, 0.0), 1.0, (20, 20))
GOAL_XY = np.array([19.5, 10.5])
ALT = 2.5


def _situation(policy: TimedPolicy, here=(0.5, 10.5), velocity=(0.0, 0.0, 0.0), trigger=None) -> Situation:
    occ = np.zeros(FRAME.shape, dtype=bool)
    pos = np.array([*here, ALT])
    start = policy.plan.cell_of(pos)
    none = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)
    return Situation(1.0, pos, np.array(velocity), trigger, occ, Grid(occ), occ.copy(), occ.copy(), start,
                     policy.plan.blocked(occ, pos), none)


def _row(waits_at: dict[int, float], start: int = 0) -> Proposal:
    """Along row 10 from column ``start`` to the goal, waiting ``waits_at[i]`` s in its i-th cell."""
    cells = np.array([[10, c] for c in range(start, 20)])
    waits = np.zeros(len(cells))
    for i, w in waits_at.items():
        waits[i] = w
    return Proposal(cells, 19.0 - start, waits)


def test_a_timed_plan_is_flown_to_its_first_wait_and_held_there():
    policy = TimedPolicy(FRAME, GOAL_XY, ALT, 2.5, 0.05)
    v = policy.decide(_situation(policy), _row({6: 2.0}))
    assert v.decision is Decision.NEW and v.command.waypoints is not None
    assert np.allclose(v.command.waypoints[-1, :2], [6.5, 10.5]) and not policy.plan.to_goal
    # Waiting nowhere: to the goal point itself.
    v = policy.decide(_situation(policy, here=(3.5, 10.5)), _row({}, start=3))
    assert v.decision is Decision.SWITCHED and policy.plan.to_goal
    assert np.allclose(v.command.waypoints[-1, :2], GOAL_XY)
    # The same way again: kept, the follower carries on.
    v = policy.decide(_situation(policy, here=(4.5, 10.5)), _row({}, start=4))
    assert v.decision is Decision.KEPT and v.command is CARRY_ON


def test_a_wait_where_the_vehicle_is_holds_its_cell_and_no_path_brakes():
    policy = TimedPolicy(FRAME, GOAL_XY, ALT, 2.5, 0.05)
    s = _situation(policy, here=(0.7, 10.5))
    v = policy.decide(s, _row({0: 1.5}))
    assert v.reason is Reason.WAIT and np.allclose(v.command.waypoints, [[0.5, 10.5, ALT]])
    v = policy.decide(s, _row({0: 1.0}))
    assert (v.decision, v.reason, v.command) == (Decision.KEPT, Reason.WAIT, CARRY_ON)
    v = policy.decide(_situation(policy, velocity=(2.0, 0.0, 0.0)), Proposal(None, math.inf, None))
    assert v.reason is Reason.NO_PATH and v.command.point[0] == pytest.approx(0.5 + 2.0 * 2.0 / 5.0)
    bad = Proposal(np.array([[10, 0], [10, 5]]), 5.0, np.zeros(2))  # a jump: no way to fly
    assert policy.decide(_situation(policy), bad).decision is Decision.INVALID


def test_a_short_look_at_the_static_grid_ignores_the_crossing_map():
    policy = TimedPolicy(FRAME, GOAL_XY, ALT, 2.5, 0.05)
    policy.decide(_situation(policy), _row({}))
    occ = np.zeros(FRAME.shape, dtype=bool)
    crossing = occ.copy()
    crossing[10, 12] = True
    assert not policy.watch(occ.copy(), crossing, np.array([0.5, 10.5, ALT]))
    occ[10, 12] = True
    assert policy.watch(occ, crossing, np.array([0.5, 10.5, ALT]))


# -- in flight ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [3001, 3002])
def test_sipp_crosses_the_convoy_without_contact_and_without_the_crossing_rules(seed):
    spec = load("convoy")
    with Mission(spec, planner="sipp", seed=seed) as m:
        res, log = m.run()
        p, sensor = m.perception, m.perception.sensor
        assert isinstance(m.policy, TimedPolicy) and m.cycle.timed
        p.scan(float(log.t[-1]) + 0.5, log.position[-1])  # a full scan (a short look renews only the sensor)
        assert not (p.static_occupancy() & ~sensor.occupied).any()  # the movers' cells left out
        assert np.array_equal(sensor.inflated(sensor.fine), sensor.occupied)
    assert res.arrived and res.outcome == "arrived", res.reason
    reasons = {r.reason for r in log.replans}
    assert not reasons & {Reason.YIELD, Reason.CROSSING, Reason.BRAKE}


def test_a_snapshot_planner_still_flies_the_snapshot_policy():
    with Mission(load("convoy"), planner="astar", seed=3001) as m:
        m.run(max_time=2.0)
        assert not isinstance(m.policy, TimedPolicy) and not m.cycle.timed
        assert isinstance(m.planner, Planner) and not m.planner.plans_in_time


@pytest.mark.slow
@pytest.mark.parametrize("world", ["battlefield", "convoy", "popup", "static"])
def test_sipp_arrives_without_contact_in_every_shipped_world(world):
    for seed in (3101, 3102):
        with Mission(load(world), planner="sipp", seed=seed, dropout=0.1) as m:
            res, _ = m.run()
        assert res.arrived, f"{world} seed {seed}: {res.reason}"
