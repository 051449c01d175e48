"""Flights that once failed, flown again with the world files' nominal values.

Found by trying seeds the tests never used (issue 10): pdaco turned back and
ran out of time on the battlefield (seeds 100 and 103, the plan flipping
between routes every period), a truck ran into a hesitating vehicle in the
convoy (seed 213), and with 10 % of the rays lost both pdaco and A* collided
in the convoy (seed 1000). Plan commitment and the safety layer fixed them.
"""

from __future__ import annotations

import pytest

from conftest import assert_safe_arrival
from sim.flight import Mission
from worlds import load


@pytest.mark.parametrize("world, planner, seed, dropout", [
    ("battlefield", "pdaco", 100, None),
    ("battlefield", "pdaco", 103, None),
    ("convoy", "pdaco", 213, None),
    ("convoy", "pdaco", 1000, 0.1),
    ("convoy", "astar", 1000, 0.1),
])
def test_known_failure_now_arrives_without_contact(world, planner, seed, dropout):
    with Mission(load(world), planner=planner, seed=seed, dropout=dropout, nominal=True) as m:
        result, log = m.run()
    assert result.nominal
    assert_safe_arrival(result, log)
    assert result.reversals <= 2


#: Drawn scenarios (``--seed``, ``--dropout 0.1``) that collided: before the
#: safety layer's rework (c8a3979), evading 6 s into a dead end and a radar
#: (battlefield 1010) and evading into a wall from a radar read as a mover
#: (popup 1099); at steps of the rework, braking in a truck's lane after an
#: evasion (convoy 1089), drifting into a building whose face the raw
#: samples missed (battlefield 1005) and stopping in front of a missile
#: because every fast move "hit" a building within 1.5 s (battlefield 3025).
#: Then the tracker: the hunter missile coming out of radar_west's cylinder was
#: read as moving east along the cylinder's edge, not south down its street,
#: and ran into both planners' vehicles (battlefield 5023). Then, at 0fc709c:
#: a replan's corner 2 m ahead at 5 m/s overshot into a building with no
#: threat near (battlefield A* 9022); the hunter filling its street read as
#: moving east, away from the buildings beside it (battlefield 5033); evading
#: into the pocket of the hunter's street below radar_west (battlefield A*
#: 5003 and 7064). At 7a02321: that rest check, applied to trucks too, held
#: the vehicle back from the convoy's lanes until time ran out (convoy PDACO
#: 1003, A* 1034). With the crossing map (sim/sensing/crossing.py): PDACO 3006, before
#: the wait for a crossing ("yield"), took the long way round each predicted
#: crossing of the hunter's line until time ran out; A* 13025, its plan
#: blocked at 5 m/s, took a replacement turning 90 degrees where it was,
#: overshot the corner and touched b22 (it arrives once a sharp replacement
#: waits until the vehicle has braked, "brake").
#: PDACO 13065 took the long way round each predicted crossing and flipped
#: back until time ran out (4 reversals on the plan); it arrives once a plan
#: with nowhere near to wait is flown on through the crossing ("crossing").
#: PDACO 14051 and 14055 turned back three times on the plan at 0115101: for a
#: way round just under ``[policy] yield_ratio`` times as long while waiting for a crossing,
#: for a hunter's growth 17 m off closing each way across its street in turn,
#: and for a way round a predicted crossing as long as the plan, which the
#: hunter closed next (they turn back at most twice now that the wait has
#: hysteresis, only the growth within the vehicle's reach blocks the plan
#: flown, and a way that turns back must be clearly shorter).
@pytest.mark.slow
@pytest.mark.parametrize("world, planner, seed", [
    ("battlefield", "pdaco", 1010),
    ("popup", "pdaco", 1099),
    ("convoy", "astar", 1089),
    ("battlefield", "astar", 1005),
    ("battlefield", "pdaco", 3025),
    ("battlefield", "pdaco", 5023),
    ("battlefield", "astar", 5023),
    ("battlefield", "astar", 9022),
    ("battlefield", "pdaco", 5033),
    ("battlefield", "astar", 5003),
    ("battlefield", "astar", 7064),
    ("convoy", "pdaco", 1003),
    ("convoy", "astar", 1034),
    ("battlefield", "pdaco", 3006),
    ("battlefield", "astar", 13025),
    ("battlefield", "pdaco", 13065),
    ("battlefield", "pdaco", 14051),
    ("battlefield", "pdaco", 14055),
])
def test_drawn_scenario_the_old_safety_layer_failed_now_arrives_without_contact(world, planner, seed):
    with Mission(load(world), planner=planner, seed=seed, dropout=0.1) as m:
        result, log = m.run()
    assert not result.nominal
    assert_safe_arrival(result, log)
    # On the plan, as the slow suite asserts: with the crossing map convoy
    # PDACO 1003 turns back 3 times, twice of them while evading trucks.
    assert result.plan_reversals <= 2, (result.reversals, result.plan_reversals)
