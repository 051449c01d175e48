"""The shield under commands that fly at danger: the Gymnasium agent steering straight at the goal, and
the adversary planners (benchmarks/adversary_planners.py). Arrival is not asked; contact is."""

from __future__ import annotations

import numpy as np
import pytest

from sim.flight import Mission
from worlds import load

gym = pytest.importorskip("gymnasium")
import sim.env  # noqa: E402,F401  (registers the ids)


@pytest.mark.timeout(300)
@pytest.mark.parametrize("world, seed", [("pdaco/Static-v0", 0), ("pdaco/Static-v0", 3), ("pdaco/Battlefield-v0", 1)])
def test_an_agent_steering_straight_at_the_goal_through_the_pillars_is_kept_out_of_contact(world, seed):
    # Before, each step's braked stop was allowed half a cell deeper than the vehicle already
    # was: the agent crept into a pillar (Static seeds 0-3 all touched p11 or p6 within 4 s).
    env = gym.make(world, safety=True, max_time=12.0)
    obs, info = env.reset(seed=seed)
    done, outcome = False, None
    while not done:
        g = obs["goal"]
        obs, _, term, trunc, info = env.step((g / max(float(np.linalg.norm(g)), 1e-9)).astype(np.float32))
        done = term or trunc
    env.close()
    assert info["outcome"] != "collision", info


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["StraightThrough", "RandomWalk", "ChaseNearest"])
def test_an_adversary_planner_flies_without_contact(name):
    with Mission(load("battlefield"), planner=f"benchmarks.adversary_planners:{name}", seed=38001, dropout=0.1) as m:
        result, log = m.run(max_time=40.0)
    assert result.outcome != "collision", result.reason
    if name == "StraightThrough":  # its line crosses buildings: never flown
        assert result.invalid > 0 and result.distance < 10.0
