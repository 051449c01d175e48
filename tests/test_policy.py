"""The plan policy (sim/decide/policy.py) on plain grids: no PyBullet, no flight.

The corridors layout (tests/data/worlds/corridors.toml): a 40 x 24 m world of
1 m cells, a block over rows 6-18 and columns 8-31 with a corridor on each
side, the goal at the east end. The policy is built as the flight builds it
and handed situations and proposals directly.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planning.grid import Grid
from planning.search import astar
from sim.decide.policy import (CARRY_ON, Decision, Hold, HoldKind, PlanPolicy, Proposal, Reason, Situation,
                               cos_deg)
from sim.world.frame import GridFrame
from worlds.tuning import PolicyTuning

FRAME = GridFrame((0.0, 0.0), 1.0, (24, 40))
GOAL_XY = np.array([37.5, 12.5])
GOAL = (12, 37)
ALTITUDE = 2.5
BRAKE = 2.5  # the follower's braking, m/s^2
NO_THREATS = (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
#: The south corridor's plan, as waypoint cells: round the block's south side to the goal.
SOUTH = np.array([[12, 2], [5, 7], [5, 32], [12, 37]])


def _block() -> np.ndarray:
    occ = np.zeros(FRAME.shape, dtype=bool)
    occ[6:19, 8:32] = True  # the world's block, as sensed
    return occ


def _policy(tuning: PolicyTuning = PolicyTuning(), margin: float = 0.05) -> PlanPolicy:
    return PlanPolicy(FRAME, GOAL_XY, ALTITUDE, BRAKE, margin, tuning)


def _situation(policy: PlanPolicy, occ: np.ndarray, here: np.ndarray, velocity: np.ndarray | None = None,
               crossing: np.ndarray | None = None, t: float = 1.0, trigger: Reason | None = None,
               threats=NO_THREATS) -> Situation:
    """What the flight hands the policy: the plan checked before the start is freed, as the cycle does."""
    crossing = np.zeros(FRAME.shape, dtype=bool) if crossing is None else crossing
    occ = occ | crossing
    held = occ.copy()
    blocked = policy.plan.blocked(held, here)
    start = policy.plan.cell_of(here)
    occ[start] = held[start] = False
    return Situation(t, here, velocity, trigger, occ, Grid(occ), held, crossing, start, blocked, threats)


def _astar(s: Situation) -> Proposal:
    path, length = astar(s.grid, s.start, GOAL)
    return Proposal(path, length)


def _fly_south(policy: PlanPolicy) -> None:
    policy.plan.adopt(SOUTH.copy(), SOUTH.copy(), np.array([2.5, 12.5, ALTITUDE]), to_goal=True)


def test_decisions_and_reasons_are_the_logs_words():
    # The log (and every result read from it) keeps its strings.
    assert [d.value for d in Decision] == ["kept", "switched", "blocked", "new", "none", "invalid"]
    assert Reason.NO_PATH == "no path" and f"{Reason.YIELD}" == "yield"
    assert cos_deg(90.0) == 0.0 and cos_deg(60.0) == np.cos(np.radians(60.0))


def test_the_first_plan_is_new_and_a_valid_plan_is_kept_unless_clearly_shorter():
    policy = _policy()
    here = np.array([2.5, 12.5, ALTITUDE])
    s = _situation(policy, _block(), here)
    v = policy.decide(s, _astar(s))
    assert (v.decision, v.reason) == (Decision.NEW, Reason.PERIOD)
    assert v.command.waypoints is not None and np.allclose(v.command.waypoints[-1, :2], GOAL_XY)
    assert policy.plan.to_goal and np.array_equal(policy.plan.waypoints, v.command.waypoints)
    # The same path again: kept, the follower carries on.
    s = _situation(policy, _block(), here)
    v = policy.decide(s, _astar(s))
    assert (v.decision, v.reason, v.command) == (Decision.KEPT, Reason.PERIOD, CARRY_ON)
    # A path shorter by more than the margin replaces it.
    s = _situation(policy, np.zeros(FRAME.shape, dtype=bool), here)
    v = policy.decide(s, _astar(s))
    assert v.decision is Decision.SWITCHED and v.command.waypoints is not None


def test_a_blocked_plan_is_replaced_and_with_no_path_the_vehicle_holds_or_takes_refuge():
    policy = _policy()
    _fly_south(policy)
    here = np.array([2.5, 12.5, ALTITUDE])
    occ = _block()
    occ[0:6, 20] = True  # the south corridor closed
    s = _situation(policy, occ, here)
    assert s.blocked
    v = policy.decide(s, _astar(s))
    assert (v.decision, v.reason) == (Decision.BLOCKED, Reason.BLOCKED)
    assert v.command.waypoints[:, 1].min() > 12.0  # by the north corridor now
    # Walled in on a free square: no path; the roomiest reachable cell is its middle.
    walled = np.ones(FRAME.shape, dtype=bool)
    walled[2:11, 2:11] = False
    s = _situation(policy, walled, np.array([2.5, 2.5, ALTITUDE]))
    v = policy.decide(s, Proposal(None, np.inf))
    assert (v.decision, v.reason) == (Decision.BLOCKED, Reason.NO_PATH)
    assert tuple(policy.plan.cells[-1]) == (6, 6) and not policy.plan.to_goal
    # Already there: it holds where it is, and the plan is dropped.
    s = _situation(policy, walled, np.array([6.5, 6.5, ALTITUDE]))
    v = policy.decide(s, Proposal(None, np.inf))
    assert v.decision is Decision.NONE and np.array_equal(v.command.point, s.position)
    assert policy.plan.cells is None and policy.plan.waypoints is None


def test_a_replacement_turning_sharply_at_speed_is_sharp_and_one_ahead_is_not():
    policy = _policy()
    here = np.array([2.5, 2.5, 2.5])  # cell (2, 2), flying east at 5 m/s
    east = np.array([5.0, 0.0, 0.0])
    ahead = np.array([[2, 2], [2, 12], [10, 20]])
    north = np.array([[2, 2], [12, 2], [20, 10]])
    assert not policy.sharp(ahead, here, east)
    assert policy.sharp(north, here, east)
    # Slowly, any turn is flown.
    assert not policy.sharp(north, here, np.array([2.0, 0.0, 0.0]))
    # Waypoints within 1.5 cells of the vehicle do not set its direction.
    assert policy.sharp(np.array([[3, 3], [12, 2]]), here, east)
    # The thresholds are the tuning's: with a 100-degree limit the 90-degree turn is flown.
    assert not _policy(PolicyTuning(brake_turn=100.0)).sharp(north, here, east)


def test_a_sharp_replacement_at_speed_waits_until_the_vehicle_has_braked():
    policy = _policy()
    here = np.array([4.5, 2.5, ALTITUDE])  # cell (2, 4), flying east at 5 m/s
    east_way = np.array([[2, 4], [2, 30], [12, 37]])  # a plan to the goal ends at its cell
    policy.plan.adopt(east_way.copy(), east_way.copy(), here, to_goal=True)
    occ = np.zeros(FRAME.shape, dtype=bool)
    occ[6:19, 8:32] = True
    occ[0:6, 12] = True  # a wall across the south corridor: the way is north, round the block's west end
    s = _situation(policy, occ, here, velocity=np.array([5.0, 0.0, 0.0]))
    v = policy.decide(s, _astar(s))
    assert (v.decision, v.reason) == (Decision.BLOCKED, Reason.BRAKE)
    np.testing.assert_allclose(v.command.point[:2], [4.5 + 25.0 / 5.0, 2.5])  # v^2 / (2 a) on
    assert policy.hold.kind is HoldKind.BRAKE
    # Braked: the replacement is flown, the hold ends.
    s = _situation(policy, occ, here + [5.0, 0.0, 0.0], velocity=np.zeros(3), t=2.5)
    v = policy.decide(s, _astar(s))
    assert (v.decision, v.reason) == (Decision.BLOCKED, Reason.BLOCKED) and policy.hold is None
    assert v.command.waypoints is not None


def test_a_way_round_a_little_longer_is_taken_unless_the_vehicle_already_waits():
    # The plan runs along the south corridor; a predicted crossing closes its
    # exit; the way round the crossing is 1.13-1.16 times as long: under
    # yield_ratio, over yield_stay.
    cross = np.zeros(FRAME.shape, dtype=bool)
    cross[0:12, 33:35] = True
    for x in (9.5, 12.5, 14.5):
        here, east = np.array([x, 3.5, ALTITUDE]), np.array([1.0, 0.0, 0.0])
        for waiting in (False, True):
            policy = _policy()
            _fly_south(policy)
            if waiting:
                policy.hold = Hold(HoldKind.YIELD, 0.5, here + [0.2, 0.0, 0.0])
            held = policy.plan.rest(_block(), policy.plan.cell_of(here), here)[1]
            s = _situation(policy, _block(), here, velocity=east, crossing=cross)
            proposal = _astar(s)
            assert 1.05 * held < proposal.length < 1.2 * held
            v = policy.decide(s, proposal)
            if waiting:
                assert (v.reason, v.decision, v.command) == (Reason.YIELD, Decision.KEPT, CARRY_ON), (x, v)
            else:
                assert v.decision is Decision.BLOCKED and policy.hold is None, (x, v)
    # Without the hysteresis (yield_stay = yield_ratio) the waiting vehicle leaves too: the test can fail.
    policy = _policy(PolicyTuning(yield_stay=1.2))
    _fly_south(policy)
    policy.hold = Hold(HoldKind.YIELD, 0.5, here + [0.2, 0.0, 0.0])
    s = _situation(policy, _block(), here, velocity=east, crossing=cross)
    assert policy.decide(s, _astar(s)).decision is Decision.BLOCKED


def test_a_plan_blocked_only_by_a_crossing_with_nowhere_to_wait_is_flown_on():
    cross = np.zeros(FRAME.shape, dtype=bool)
    cross[:, 33:35] = True  # across the whole world: no way round it at all
    policy = _policy()
    _fly_south(policy)
    here, east = np.array([12.5, 3.5, ALTITUDE]), np.array([4.0, 0.0, 0.0])
    # A front now where it would stop: nowhere to wait.
    threats = (np.array([[12.5 + 16.0 / 5.0, 3.5]]), np.zeros((1, 2)), np.array([1.0]))
    s = _situation(policy, _block(), here, velocity=east, crossing=cross, threats=threats)
    proposal = _astar(s)
    assert proposal.cells is None
    v = policy.decide(s, proposal)
    assert (v.decision, v.reason, v.command) == (Decision.KEPT, Reason.CROSSING, CARRY_ON)
    assert policy.through_crossing
    # Flying knowingly through it, the watch does not replan for the crossing; otherwise it does.
    look = _block()
    assert not policy.watch(look.copy(), cross, here)
    policy.through_crossing = False
    assert policy.watch(look.copy(), cross, here)


def test_once_waiting_only_a_way_about_as_short_is_taken():
    policy = _policy()
    t = policy.tuning
    assert 1.0 < t.yield_stay < t.yield_ratio
    held = 88.4
    # 1.197 times as long, just under the ratio, is taken by a vehicle not waiting ...
    assert policy.takes_way_round(1.197 * held, held, waiting=False)
    # ... and not by one already waiting (regression: battlefield PDACO 14051).
    assert not policy.takes_way_round(1.197 * held, held, waiting=True)
    for waiting in (False, True):
        assert policy.takes_way_round(1.02 * held, held, waiting)
        assert not policy.takes_way_round(1.5 * held, held, waiting)
        # One that turns back must be shorter by the switch margin (battlefield PDACO 14055).
        assert not policy.takes_way_round(102.2, 99.2, waiting, turns_back=True)
        assert not policy.takes_way_round(0.97 * held, held, waiting, turns_back=True)
        assert policy.takes_way_round(0.9 * held, held, waiting, turns_back=True)


def test_a_way_turns_back_when_it_sets_off_more_than_90_degrees_from_the_plan():
    policy = _policy()
    here = np.array([12.5, 3.5, 2.5])  # cell (3, 12), the plan running east
    plan = np.array([[3, 12], [3, 30], [12, 37]])
    assert policy.turns_back(np.array([[3, 12], [3, 5], [20, 5]]), plan, here)  # west
    assert not policy.turns_back(np.array([[3, 12], [10, 20]]), plan, here)  # north-east
    assert not policy.turns_back(np.array([[3, 12], [20, 12]]), plan, here)  # north: 90 degrees
    assert not policy.turns_back(None, plan, here)  # no way at all
    # Waypoints within 1.5 cells do not set the direction.
    assert policy.turns_back(np.array([[3, 13], [3, 2]]), plan, here)


def test_the_vehicle_waits_only_where_its_braking_brings_it_in_sight_and_clear():
    policy = _policy()
    occ = np.zeros(FRAME.shape, dtype=bool)
    none = np.zeros(FRAME.shape, dtype=bool)
    here, east = np.array([2.5, 2.5, 2.5]), np.array([4.0, 0.0, 0.0])
    stop = policy.stop_point(0.0, occ, here, east, none, NO_THREATS)
    # 4 m/s braking at the follower's 2.5 m/s^2: 3.2 m on, at the cruise altitude.
    np.testing.assert_allclose(stop[:2], [2.5 + 16.0 / 5.0, 2.5])
    assert stop[2] == ALTITUDE
    wall = occ.copy()
    wall[:, 4] = True  # across the way, between it and the stop
    assert policy.stop_point(0.0, wall, here, east, none, NO_THREATS) is None
    assert not wall[2, 2]  # the vehicle's own cell restored
    crossing = none.copy()
    crossing[2, 8] = True  # a front passes 2.8 m from the stop
    assert policy.stop_point(0.0, occ, here, east, crossing, NO_THREATS) is None
    # With yield_keep under 2.8 m, that front is far enough.
    assert _policy(PolicyTuning(yield_keep=2.0)).stop_point(0.0, occ, here, east, crossing, NO_THREATS) is not None


@pytest.mark.parametrize("bad", [dict(brake_accel=0.0), dict(switch_margin=1.0)])
def test_bad_arguments_are_refused(bad):
    args = dict(brake_accel=BRAKE, switch_margin=0.05) | bad
    with pytest.raises(ValueError):
        PlanPolicy(FRAME, GOAL_XY, ALTITUDE, args["brake_accel"], args["switch_margin"])


def test_a_bad_tuning_value_is_refused_naming_its_key():
    with pytest.raises(ValueError, match="PolicyTuning: .*'yield_ratio'"):
        PolicyTuning(yield_ratio=0.5)
    assert replace(PolicyTuning(), yield_ratio=2.0).yield_ratio == 2.0
