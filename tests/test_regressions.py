"""Flights that once failed, flown again with the world files' nominal values.

Found by trying seeds the tests never used (issue 10): pdaco turned back and
ran out of time on the battlefield (seeds 100 and 103, the plan flipping
between routes every period), a truck ran into a hesitating vehicle in the
convoy (seed 213), and with 10 % of the rays lost both pdaco and A* collided
in the convoy (seed 1000). Plan commitment and the safety layer fixed them.
"""

from __future__ import annotations

import pytest

from sim.mission import Mission
from test_mission import assert_safe_arrival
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
