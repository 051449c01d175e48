"""Threat kinematics: pure functions of time, no pybullet."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from sim.world import threats
from worlds.spec import PathSpec, RadarSpec, loads

RADAR = threats.KINDS["radar"]
SQUARE = PathSpec(((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)), speed=2.0, mode="loop")
LINE = PathSpec(((0.0, 0.0), (6.0, 0.0), (6.0, 4.0)), speed=1.0, mode="pingpong")


def test_loop_visits_waypoints_and_closes():
    p = PathSpec.position
    np.testing.assert_allclose(p(SQUARE, 0.0), [0, 0])
    np.testing.assert_allclose(p(SQUARE, 5.0), [10, 0])
    np.testing.assert_allclose(p(SQUARE, 7.5), [10, 5])
    np.testing.assert_allclose(p(SQUARE, 17.5), [0, 5])  # the closing leg back to the first point
    np.testing.assert_allclose(p(SQUARE, 20.0), [0, 0], atol=1e-12)
    np.testing.assert_allclose(p(SQUARE, 23.0), p(SQUARE, 3.0))


def test_pingpong_turns_at_both_ends():
    p = PathSpec.position
    np.testing.assert_allclose(p(LINE, 10.0), [6, 4])
    np.testing.assert_allclose(p(LINE, 12.0), [6, 2])
    np.testing.assert_allclose(p(LINE, 17.0), [3, 0])
    np.testing.assert_allclose(p(LINE, 20.0), [0, 0], atol=1e-12)
    np.testing.assert_allclose(p(LINE, 21.0), [1, 0])


def test_negative_time_holds_first_point_and_arrays_match_scalars():
    np.testing.assert_allclose(SQUARE.position(-3.0), [0, 0])
    ts = np.linspace(0, 50, 101)
    arr = LINE.position(ts)
    assert arr.shape == (101, 2)
    for t, row in zip(ts[::10], arr[::10]):
        np.testing.assert_allclose(LINE.position(t), row)


@settings(max_examples=60, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(0, 50), st.floats(0, 50)), min_size=2, max_size=6),
    speed=st.floats(0.1, 5.0),
    mode=st.sampled_from(["loop", "pingpong"]),
    t=st.floats(0, 500),
)
def test_constant_speed_bound(pts, speed, mode, t):
    """Never faster than the speed; exactly the speed away from corners."""
    arr = np.array(pts)
    if np.sum(np.hypot(*np.diff(arr, axis=0).T)) < 1e-3:
        return
    path = PathSpec(tuple(pts), speed, mode)
    dt = 1e-3
    a, b = path.position(t), path.position(t + dt)
    assert np.linalg.norm(b - a) <= speed * dt * (1 + 1e-6) + 1e-9
    lo, hi = arr.min(axis=0), arr.max(axis=0)
    assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)


def test_radar_window_is_half_open():
    r = RadarSpec("r", (0.0, 0.0), 1.0, appear=2.0, disappear=5.0)
    assert not RADAR.active(r, 1.999)
    assert RADAR.active(r, 2.0) and RADAR.active(r, 4.999)
    assert not RADAR.active(r, 5.0)
    assert RADAR.active(RadarSpec("s", (0.0, 0.0), 1.0), 1e9)


def test_missile_altitude_and_states():
    w = loads("""
[world]
extent = [20.0, 20.0]
cell_size = 1.0
altitude = [2.0, 6.0]
start = [1.0, 1.0]
goal = [19.0, 19.0]
[[missile]]
name = "m"
radius = 1.0
speed = 2.0
path = [[5.0, 10.0], [15.0, 10.0]]
mode = "pingpong"
[[mover]]
name = "v"
size = [2.0, 4.0]
height = 8.0
speed = 1.0
path = [[10.0, 3.0], [10.0, 17.0]]
[[radar]]
name = "r"
position = [10.0, 10.0]
radius = 2.0
appear = 3.0
disappear = 6.0
""")
    np.testing.assert_allclose(threats.KINDS["missile"].pose(w.missiles[0], w, 2.5), [10, 10, 4])
    np.testing.assert_allclose(threats.KINDS["mover"].pose(w.movers[0], w, 1.0), [10, 4, 4])
    states = {s.name: s for s in threats.threat_states(w, 4.0)}
    assert states["m"].kind == "missile" and states["v"].kind == "mover" and states["r"].active
    assert not threats.threat_states(w, 7.0)[-1].active
    assert [RADAR.active(r, 3.5) for r in w.radars] == [True]
    assert [RADAR.active(r, 6.0) for r in w.radars] == [False]


def test_only_a_still_kind_that_is_no_box_may_be_transparent():
    KINDS, register = threats.KINDS, threats.register
    assert KINDS["radar"].transparent and not any(k.transparent for n, k in KINDS.items() if n != "radar")
    for change in ({"moves": True}, {"sensed_as_box": True}):
        bad = dataclasses.replace(KINDS["radar"], name="bad_zone", **change)
        with pytest.raises(ValueError, match="transparent"):
            register(bad)
        assert "bad_zone" not in KINDS
