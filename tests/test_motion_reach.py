"""The motion inflation blocks the current plan only where the vehicle can be before it is renewed.

A mover's growth (sim/sensing/prediction.py) says where it may be before the sensor
looks again. The planner keeps clear of all of it (without the far growth
convoy A* 14028 and 14095 timed out among the trucks), but far from the
vehicle the claim is moot as a block on the plan already flown: there it
closed every way across a hunter's street in turn (PDACO battlefield 14055
turned back three times).
"""

from pathlib import Path

import numpy as np
import pytest

from sim.flight import Mission
from worlds import load

LORRY = Path(__file__).parent / "data" / "worlds" / "gate_lorry.toml"
SEED = 94613


def _growth(position, reach=None):
    """After three scans of the lorry driving east, seen from ``position``: the distances
    (m) of the growth's cells, of those of them that block no plan, and the reach (m)."""
    p = np.array(position, dtype=float)
    with Mission(load(LORRY), planner="astar", seed=SEED, safety=False) as m:
        if reach is not None:
            m.perception.reach = reach
        for t in (0.0, 0.5, 1.0):
            m.scene.update(t)
            occ = m.cycle.sense(t, p)
        seen = m.perception
        assert not (seen.extra & ~occ).any()  # the planner keeps clear of all of it
        # What the sensor saw and the crossing map still block a plan, far or not.
        assert not (seen.far_extra & (m.sensor.occupied | seen.crossing)).any()
        assert not (seen.far_extra & ~seen.extra).any()

        def dist(mask):
            cells = np.argwhere(mask)
            xy = m.grid_frame.cell_to_world(cells) if len(cells) else np.zeros((0, 2))
            return np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])

        grown_alone = seen.extra & ~m.sensor.occupied & ~seen.crossing
        return dist(grown_alone), dist(seen.far_extra), seen.reach


def test_the_reach_is_where_the_vehicle_can_be_before_the_next_growth():
    with Mission(load(LORRY), planner="astar", seed=SEED, safety=False) as m:
        v = m.spec.vehicle
        assert m.perception.reach == pytest.approx(
            v.max_speed * m.inflator.horizon + m.sensor.inflation + np.sqrt(2.0) * m.spec.cell_size)
        assert m.perception.reach < 2.0 * v.max_speed * m.inflator.horizon + 5.0  # metres, not the whole map


def test_growth_near_the_vehicle_blocks_plans_and_growth_beyond_its_reach_does_not():
    # Beside the lorry's front (about 7 m off): the growth within the reach
    # blocks a plan, that beyond it does not.
    grown, free, reach = _growth([30.0, 21.0, 2.5])
    assert np.count_nonzero(grown <= reach) > 0
    assert len(free) == np.count_nonzero(grown > reach) > 0
    assert free.min() > reach


def test_growth_far_from_the_vehicle_is_planned_round_but_blocks_no_plan():
    # 25 m east of the lorry's front: grown (the planner keeps clear), blocking nothing.
    grown, free, reach = _growth([48.0, 21.0, 2.5])
    assert len(grown) > 0 and grown.min() > reach
    assert len(free) == len(grown)
    # With no reach, all of it blocks (the test can fail).
    grown, free, _ = _growth([48.0, 21.0, 2.5], reach=np.inf)
    assert len(grown) > 0 and len(free) == 0
