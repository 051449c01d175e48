"""The PyBullet scene: bodies, kinematic threats and clearance queries."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from pybullet_utils.bullet_client import BulletClient

import worlds
from sim.world import threats
from sim.world.scene import PARKED_Z, Scene
from worlds.spec import loads

TEXT = """
[world]
extent = [30.0, 20.0]
cell_size = 1.0
altitude = [2.0, 6.0]
start = [1.5, 1.5]
goal = [28.5, 18.5]
[[box]]
name = "house"
center = [10.0, 10.0]
size = [4.0, 2.0]
height = 10.0
[[missile]]
name = "m"
radius = 1.0
speed = 2.0
path = [[20.0, 5.0], [20.0, 15.0]]
mode = "pingpong"
[[mover]]
name = "truck"
size = [2.0, 2.0]
height = 4.0
speed = 1.0
path = [[5.0, 15.0], [15.0, 15.0]]
[[radar]]
name = "r"
position = [25.0, 10.0]
radius = 2.0
appear = 3.0
disappear = 8.0
"""


@pytest.fixture()
def scene():
    s = Scene(loads(TEXT))
    yield s
    s.close()


def _sphere(client, pos, radius=0.25):
    col = client.createCollisionShape(p.GEOM_SPHERE, radius=radius)
    return client.createMultiBody(1.0, col, basePosition=list(pos))


def test_bodies_and_update(scene):
    assert scene.names == ("house", "truck", "m", "r")
    c = scene.client
    for t in (0.0, 2.5, 7.0):
        scene.update(t)
        pos, _ = c.getBasePositionAndOrientation(scene.body_of("m"))
        np.testing.assert_allclose(pos, threats.KINDS["missile"].pose(scene.spec.missiles[0], scene.spec, t), atol=1e-9)
        pos, _ = c.getBasePositionAndOrientation(scene.body_of("truck"))
        np.testing.assert_allclose(pos, threats.KINDS["mover"].pose(scene.spec.movers[0], scene.spec, t), atol=1e-9)
    with pytest.raises(KeyError, match="no obstacle named 'x'"):
        scene.body_of("x")


def test_radar_pops_up_and_parks(scene):
    c = scene.client
    rid = scene.body_of("r")
    for t, up in ((0.0, False), (3.0, True), (7.9, True), (8.0, False)):
        scene.update(t)
        z = c.getBasePositionAndOrientation(rid)[0][2]
        assert (z > 0) == up and (up or z == PARKED_Z)
        assert scene.active[-1] == up


def test_clearances_match_geometry(scene):
    c = scene.client
    veh = _sphere(c, [10.0, 13.0, 4.0])  # 2 m north of the house's north face (y = 11)
    scene.update(0.0)
    d = scene.clearances(veh, max_distance=50.0)
    assert d.shape == (4,)
    assert d[0] == pytest.approx(2.0 - 0.25, abs=1e-3)
    # truck box x in [4, 6], y in [14, 16], z in [0, 4]; the sphere centre is at z = 4
    assert d[1] == pytest.approx(math.hypot(10.0 - 6.0, 14.0 - 13.0) - 0.25, abs=1e-3)
    assert d[2] == pytest.approx(math.dist((10, 13, 4), threats.KINDS["missile"].pose(scene.spec.missiles[0], scene.spec, 0)) - 1.25,
                                 abs=1e-3)
    assert d[3] == math.inf  # radar down
    scene.update(4.0)
    d = scene.clearances(veh, max_distance=50.0)
    assert d[3] == pytest.approx(math.hypot(15.0, 3.0) - 2.0 - 0.25, abs=1e-2)
    # Far obstacles read inf under a small max_distance; the nearest is named.
    scene.update(0.0)
    d = scene.clearances(veh, max_distance=3.0)
    assert np.isfinite(d[0]) and not np.isfinite(d[3])
    dist, name = scene.min_clearance(veh, max_distance=3.0)
    assert name == "house" and dist == pytest.approx(1.75, abs=1e-3)


def test_penetration_is_negative_and_nothing_near_is_inf(scene):
    c = scene.client
    veh = _sphere(c, [10.0, 11.1, 4.0])
    assert scene.min_clearance(veh)[0] == pytest.approx(-0.15, abs=1e-3)
    c.resetBasePositionAndOrientation(veh, [28.0, 2.0, 4.0], [0, 0, 0, 1])
    assert scene.min_clearance(veh, max_distance=1.0) == (math.inf, "")


def test_given_client_is_not_closed():
    client = BulletClient(connection_mode=p.DIRECT)
    with Scene(worlds.load("static"), client=client) as s:
        assert len(s.obstacles) == len(s.spec.boxes)
    assert client.getNumBodies() == len(s.spec.boxes) + 1  # still connected: boxes and ground
    client.disconnect()


def test_battlefield_builds():
    with Scene(worlds.load("battlefield")) as s:
        w = s.spec
        assert len(s.obstacles) == len(w.boxes) + len(w.missiles) + len(w.radars)
        s.update(20.0)
        assert s.active.sum() == len(w.boxes) + len(w.missiles) + sum(
            threats.KINDS["radar"].active(r, 20.0) for r in w.radars)
