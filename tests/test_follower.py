"""The waypoint follower (controllers/follower.py), alone and flying the vehicle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.vehicle import cross_track, fly_square, make_controller, run_waypoints, square_waypoints
from sim.world.vehicle import make_world
from controllers.follower import WaypointFollower

DT = 1 / 48


def fly_kinematic(f: WaypointFollower, steps: int) -> np.ndarray:
    """Setpoints when the vehicle sits on its setpoint (perfect tracking)."""
    out = np.zeros((steps, 3))
    pos = f.setpoint.position.copy()
    for k in range(steps):
        out[k] = f.update(pos).position
        pos[:] = out[k]
    return out


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dt": 0.0}, "dt"),
        ({"speed": -5.0}, "speed"),
        ({"accel": 0.0}, "accel"),
        ({"acceptance_radius": -1.0}, "acceptance_radius"),
        ({"lookahead": 0.0}, "lookahead"),
        ({"arrive_speed": -0.1}, "arrive_speed"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    args = {"dt": DT}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        WaypointFollower(**args)


def test_bad_paths_raise():
    f = WaypointFollower(DT)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        f.set_path(np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        f.set_path(np.zeros((0, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        f.set_path(np.array([[0.0, math.inf, 0.0]]), np.zeros(3))
    with pytest.raises(ValueError, match="position"):
        f.set_path(np.ones((2, 3)), np.zeros(2))


def test_speed_profile_limits_and_stop_at_goal():
    f = WaypointFollower(DT, speed=5.0, accel=2.5)
    goal = np.array([30.0, 0.0, 2.0])
    f.set_path(goal[None], np.array([0.0, 0.0, 2.0]))
    speeds, prev = [], 0.0
    pos = np.array([0.0, 0.0, 2.0])
    for _ in range(48 * 15):
        sp = f.update(pos)
        pos = sp.position.copy()
        v = float(np.linalg.norm(sp.velocity))
        assert v <= 5.0 + 1e-9
        assert v - prev <= 2.5 * DT + 1e-9
        # Braking: v <= sqrt(2 a d) (one step of lag allowed).
        d = float(np.linalg.norm(goal - pos))
        assert v <= math.sqrt(2 * 2.5 * (d + 5.0 * DT)) + 1e-9
        speeds.append(v)
        prev = v
    assert max(speeds) == pytest.approx(5.0)
    assert np.allclose(pos, goal) and speeds[-1] == 0.0
    assert f.arrived and f.remaining == 0.0


def test_corners_are_arcs_within_the_acceptance_radius():
    f = WaypointFollower(DT, speed=5.0, accel=2.5, acceptance_radius=1.0)
    wps = square_waypoints(20.0)
    f.set_path(wps, np.array([0.0, 0.0, 2.0]))
    sps = fly_kinematic(f, 48 * 40)
    corners = wps[:-1]
    for c in corners:
        d = np.linalg.norm(sps - c, axis=1).min()
        assert d <= 1.0
    # On a 90 degree corner the arc radius is 1 m: speed sqrt(a R) = 1.58 m/s.
    near = np.linalg.norm(sps - corners[0], axis=1) < 0.5
    v = np.linalg.norm(np.diff(sps, axis=0), axis=1) / DT
    assert v[near[1:]].max() <= math.sqrt(2.5) + 0.05


def test_first_waypoint_behind_the_vehicle_is_skipped():
    f = WaypointFollower(DT)
    f.set_path(np.array([[-0.4, 0.0, 2.0], [10.0, 0.0, 2.0]]), np.array([0.0, 0.0, 2.0]))
    assert f.waypoints.tolist() == [[0.0, 0.0, 2.0], [10.0, 0.0, 2.0]]
    sps = fly_kinematic(f, 48)
    assert np.all(np.diff(sps[:, 0]) >= 0.0)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(0.5, 10)), min_size=1, max_size=6
    ),
    st.lists(
        st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(0.5, 10)), min_size=1, max_size=6
    ),
    st.integers(1, 400),
)
def test_setpoint_never_jumps_even_across_a_swap(path_a, path_b, swap_at):
    speed = 5.0
    f = WaypointFollower(DT, speed=speed)
    f.set_path(np.array(path_a), np.zeros(3))
    pos = f.setpoint.position.copy()
    prev = None
    for k in range(600):
        if k == swap_at:
            f.set_path(np.array(path_b), pos)
        sp = f.update(pos)
        if prev is not None:
            assert np.linalg.norm(sp.position - prev) <= speed * DT + 1e-6
        prev = sp.position.copy()
        pos[:] = prev
        assert np.all(np.isfinite(sp.velocity)) and np.all(np.isfinite(sp.acceleration))


def test_square_flight_tracks_and_stops():
    """20 m square at 5 m/s in PyBullet.

    Straight parts: samples farther than 3 m from every corner (the corner
    arcs end 1 m from the corner; 2 m more allow the turn's transient).
    """
    client, vehicle = make_world((0.0, 0.0, 2.0))
    try:
        _, pid = make_controller(vehicle)
        log, follower, corners = fly_square(vehicle, pid, speed=5.0, side=20.0, duration=30.0)
        xte, n = cross_track(log, corners, exclude=3.0)
        assert n > 400
        assert xte <= 0.5
        speed = np.linalg.norm(log.velocity, axis=1)
        assert 4.8 <= speed.max() <= 5.3
        assert np.linalg.norm(log.position[-1] - corners[0]) <= 0.2
        assert follower.arrived
        assert np.abs(log.position[:, 2] - 2.0).max() < 0.05
    finally:
        client.disconnect()


def test_path_swapped_mid_flight_gives_no_setpoint_jump():
    client, vehicle = make_world((0.0, 0.0, 2.0))
    try:
        _, pid = make_controller(vehicle)
        follower = WaypointFollower(vehicle.dt, speed=5.0)
        follower.set_path(np.array([[20.0, 0.0, 2.0], [20.0, 20.0, 2.0]]), vehicle.position)
        pid.reset(vehicle.position)
        swap_k = 4 * 48  # mid-segment, at full speed
        new = np.array([[9.0, 0.5, 2.0], [15.0, 8.0, 2.0], [5.0, 15.0, 2.0]])

        def swap(k: int, position: np.ndarray, velocity: np.ndarray) -> None:
            if k == swap_k:
                follower.set_path(new, position)

        log = run_waypoints(vehicle, follower, pid, 20 * 48, on_step=swap)
        jumps = np.linalg.norm(np.diff(log.setpoint, axis=0), axis=1)
        assert jumps[swap_k - 1] <= 5.0 * vehicle.dt + 1e-6
        assert jumps.max() <= 5.0 * vehicle.dt + 1e-6
        assert np.linalg.norm(log.position[-1] - new[-1]) <= 0.2
    finally:
        client.disconnect()


@pytest.mark.parametrize("heading_deg, speed", [(0.0, 3.0), (40.0, 4.5), (100.0, 2.0)])
def test_a_hold_with_the_vehicles_velocity_hands_it_on_to_the_next_path(heading_deg, speed):
    # After an evasion the plan is handed back from where the vehicle is: at
    # its speed along the new path, not from rest (which braked it in place).
    a = math.radians(heading_deg)
    vel = speed * np.array([math.cos(a), math.sin(a), 0.0])
    here = np.array([3.0, -2.0, 5.0])
    path = np.array([[13.0, -2.0, 5.0], [13.0, 20.0, 5.0]])  # due east first
    moving, resting = WaypointFollower(DT, speed=5.0), WaypointFollower(DT, speed=5.0)
    moving.hold(here, vel)
    resting.hold(here)
    moving.set_path(path, here)
    resting.set_path(path, here)
    first = moving.update(here).velocity.copy()
    along = speed * math.cos(a)  # the velocity's component along the new path
    expect = max(0.0, along)
    assert first[0] == pytest.approx(min(5.0, expect + moving.accel * DT), abs=0.05 + moving.accel * DT)
    assert resting.update(here).velocity[0] <= resting.accel * DT + 1e-9
    if along > 1.0:
        assert first[0] > resting.setpoint.velocity[0] + 0.5


def test_a_hold_rejects_a_non_finite_velocity():
    f = WaypointFollower(DT)
    with pytest.raises(ValueError, match="velocity"):
        f.hold(np.zeros(3), np.array([np.nan, 0.0, 0.0]))
