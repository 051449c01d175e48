"""The packed path table moves every path-following body where PathSpec.position puts it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import worlds
from sim.world import threats
from sim.world.path_table import PathTable
from sim.world.scene import PARKED_Z, Scene
from worlds.scenario import draw
from worlds.schema import PathSpec

coord = st.floats(-200.0, 200.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coord, coord)


@st.composite
def paths(draw_):
    pts = draw_(st.lists(point, min_size=2, max_size=9))
    if draw_(st.booleans()):
        pts.insert(draw_(st.integers(1, len(pts) - 1)), pts[draw_(st.integers(0, len(pts) - 1))])  # a zero-length segment
    if all(p == pts[0] for p in pts):
        pts[-1] = (pts[0][0] + 1.0, pts[0][1])
    return PathSpec(points=tuple(pts), speed=draw_(st.floats(1e-3, 80.0)),
                    mode=draw_(st.sampled_from(["loop", "pingpong"])), phase=draw_(st.floats(0.0, 1e3)))


@settings(max_examples=200, deadline=None)
@given(st.lists(paths(), min_size=1, max_size=6), st.lists(st.floats(-10.0, 1e4), min_size=1, max_size=8))
def test_positions_equal_pathspec_position(specs, times):
    table = PathTable(specs, [float(k) for k in range(len(specs))])
    for t in times:
        got = table.positions(t)
        want = np.array([p.position(t) for p in specs])
        np.testing.assert_allclose(got[:, :2], want, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(got[:, 2], np.arange(len(specs), dtype=float))


def test_positions_write_into_a_given_buffer():
    spec = PathSpec(points=((0.0, 0.0), (10.0, 0.0)), speed=2.0)
    table = PathTable([spec], [3.0])
    out = np.full((1, 3), np.nan)
    assert table.positions(1.0, out=out) is out
    np.testing.assert_array_equal(out, [[2.0, 0.0, 3.0]])


def test_one_height_per_path_is_required():
    spec = PathSpec(points=((0.0, 0.0), (10.0, 0.0)), speed=2.0)
    with pytest.raises(ValueError, match="one height per path"):
        PathTable([spec, spec], [1.0])


@pytest.mark.parametrize("world", ["battlefield", "convoy", "popup", "static"])
@pytest.mark.parametrize("seed", [17, 4242, 90001])
def test_scene_bodies_sit_where_their_kind_puts_them(world, seed):
    spec = draw(worlds.load(world), seed)
    rng = np.random.default_rng(seed)
    with Scene(spec) as scene:
        for t in np.concatenate([[0.0], rng.uniform(0.0, 300.0, 12)]):
            scene.update(t)
            for o, (kind, item) in zip(scene.obstacles, threats.bodies(spec)):
                pos = scene.client.getBasePositionAndOrientation(o.body_id)[0]
                if kind.active is not None and not kind.active(item, t):
                    assert pos[2] == PARKED_Z
                else:
                    np.testing.assert_allclose(pos, kind.pose(item, spec, t), rtol=0, atol=1e-9)
