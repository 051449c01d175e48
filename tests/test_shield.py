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


def _chase(speed: float, start: float = 16.5):
    """The safety_chase world (a truck running the vehicle down its lane) with the truck at ``speed``
    m/s and the vehicle starting at x = ``start`` m (farther: the truck is tracked longer first)."""
    import dataclasses
    from pathlib import Path

    spec = load(Path(__file__).parent / "data" / "worlds" / "safety_chase.toml")
    mv = spec.movers[0]
    spec = dataclasses.replace(spec, start=(start, 10.5),
                               movers=(dataclasses.replace(mv, path=dataclasses.replace(mv.path, speed=speed)),))
    with Mission(spec, route=[(start, 10.5), (58.5, 10.5)], seed=0) as m:
        return m.run()[0]


@pytest.mark.timeout(300)
@pytest.mark.parametrize("start", [16.5, 40.5])
def test_inside_the_speed_bound_a_chasing_truck_never_touches(start):
    result = _chase(4.0, start)  # under [tracks] speed_bound (5 m/s)
    assert result.outcome != "collision", result.reason
    assert result.over_bound == 0 and result.evades >= 1


@pytest.mark.timeout(300)
@pytest.mark.parametrize("speed", [8.0, 10.0])
def test_a_truck_faster_than_the_bound_is_reported_as_breaking_the_assumption(speed):
    # Tracked from 24 m off, the filter measures it over the bound before it strikes, if it
    # strikes. (From 12 m/s it moves past the gate of a track not yet confirmed between two
    # scans: never measured, and a contact then goes without the note; CHANGELOG, issue 27.)
    result = _chase(speed, 40.5)
    assert result.over_bound >= 1
    assert result.outcome != "collision" or "the shield's assumption was broken" in result.reason, result.reason


@pytest.mark.timeout(300)
def test_the_hunter_is_a_tracked_mover_and_no_wall_in_the_shields_static_map():
    # Battlefield A* 7081: before, the hunter's body in the last scan stood in the shield's static
    # map, and every fast move away "hit" it. Now its cells are a mover's: out of that map.
    from sim.flight.loop import Flight

    with Mission(load("battlefield"), planner="astar", seed=7081, dropout=0.1) as m:
        f = Flight(m)
        while f.t < 9.0:
            f.step()
        hunter = next(o for o in m.scene.obstacles if o.name == "hunter")
        xy = np.asarray(m.client.getBasePositionAndOrientation(hunter.body_id)[0][:2])
        p, tracks = m.perception, m.tracks
        r, c = (int(v) for v in p.frame.world_to_cell(xy, clip=True))
        assert tracks.movers.any() and tracks.moving_cells[r, c]
        k = p.sensor.samples
        fine = (slice(r * k, (r + 1) * k), slice(c * k, (c + 1) * k))
        assert p.sensor.fine[fine].any() and not p.shield_static[fine].any()
        # ...and the shield sees it as moving: a tracked point within its radius of the truth.
        pts = p.shield.points
        assert np.min(np.hypot(*(pts - xy).T)) < 2.5
