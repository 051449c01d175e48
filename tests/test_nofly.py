"""The patrolling no-fly zone: a threat kind added as one dataclass and one registry entry."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.world import threats
from sim.flight import Mission
from sim.world.scene import Scene
from worlds.spec import WorldError, load

WORLD = Path(__file__).parent / "data" / "worlds" / "nofly_patrol.toml"


def test_the_zone_is_a_registered_kind_that_patrols_its_path():
    spec = load(WORLD)
    (zone,) = spec.nofly
    kind = threats.KINDS["nofly"]
    assert kind.spec is type(zone) and not kind.solid and not kind.sensed_as_box
    # Back and forth along x in [14, 26] at 1 m/s: at 14 m at t = 0 and 26 s, at 26 m at t = 12 s.
    for t, x in ((0.0, 14.0), (5.0, 19.0), (12.0, 26.0), (17.0, 21.0), (24.0, 14.0)):
        np.testing.assert_allclose(kind.pose(zone, spec, t), [x, 10.5, spec.radar_height / 2], atol=1e-9)
    states = {s.name: s for s in threats.threat_states(spec, 5.0)}
    assert states["patrol"].kind == "nofly" and states["patrol"].radius == 2.5 and states["patrol"].active


def test_the_scene_moves_a_cylinder_the_vehicle_can_be_inside():
    spec = load(WORLD)
    with Scene(spec) as scene:
        (ob,) = scene.obstacles
        assert ob.kind == "nofly" and not ob.solid and scene.active.all()
        scene.update(7.0)
        pos, _ = scene.client.getBasePositionAndOrientation(ob.body_id)
        np.testing.assert_allclose(pos, [21.0, 10.5, spec.radar_height / 2], atol=1e-9)


@pytest.mark.parametrize("edit, needle", [
    ("radius = 2.5", "radius = -2.5"),
    ("speed = 1.0", "speed = 0.0"),
    ('mode = "pingpong"', 'mode = "circle"'),
    ("path = [[14.0, 10.5], [26.0, 10.5]]", "path = [[14.0, 10.5], [46.0, 10.5]]"),
    ("path = [[14.0, 10.5], [26.0, 10.5]]", "path = [[3.0, 10.5], [26.0, 10.5]]"),
])
def test_a_bad_zone_is_one_clear_error(tmp_path, edit, needle):
    f = tmp_path / "bad.toml"
    f.write_text(WORLD.read_text().replace(edit, needle))
    with pytest.raises(WorldError, match=r"\[\[nofly\]\] #1 'patrol'|inside nofly 'patrol'"):
        load(f)


@pytest.mark.parametrize("planner, seed", [("astar", 731_904_118), ("pdaco", 58_221_907)])
def test_a_flight_goes_around_the_patrol_without_contact(planner, seed):
    with Mission(load(WORLD), planner=planner, seed=seed) as m:
        result, log = m.run()
    assert result.arrived, result.reason
    j = log.names.index("patrol")
    assert np.isfinite(log.clearance[:, j]).any()  # it came within 10 m: the zone was in the way
    assert float(log.clearance[:, j].min()) > 0.0
    # The zone paces along the straight route (y = 10.5): the vehicle left it by more than the radius.
    assert float(np.abs(log.position[:, 1] - 10.5).max()) > 2.5
