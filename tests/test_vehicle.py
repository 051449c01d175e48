"""The point-mass quadrotor in PyBullet (sim/world/vehicle.py) and the step test
of the designed loop against python-control's prediction."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from pybullet_utils.bullet_client import BulletClient

from benchmarks.vehicle import step_response
from controllers.tuning import analyse, design_gains, step_figures
from sim.world.vehicle import GRAVITY, Vehicle


@pytest.fixture
def client():
    c = BulletClient(connection_mode=p.DIRECT)
    yield c
    c.disconnect()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"radius": 0.0}, "radius"),
        ({"drag": -0.1}, "drag"),
        ({"max_thrust_ratio": 1.0}, "max_thrust_ratio"),
        ({"max_thrust_ratio": -2.0}, "max_thrust_ratio"),
        ({"max_tilt_deg": 0.0}, "max_tilt_deg"),
        ({"max_tilt_deg": 95.0}, "max_tilt_deg"),
        ({"max_tilt_deg": -10.0}, "max_tilt_deg"),
        ({"control_hz": 50}, r"does not divide the physics rate 240 Hz; choose one of \[1, 2, 3"),
        ({"control_hz": 0}, "control_hz"),
        ({"physics_hz": 240.5}, "physics_hz"),
        ({"yaw_min_speed": -1.0}, "yaw_min_speed"),
        ({"position": (0.0, 1.0)}, "position"),
    ],
)
def test_bad_parameters_raise(client, kwargs, match):
    args = {"position": (0.0, 0.0, 1.0)}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Vehicle(client, **args)


def test_hover_holds_still_and_damping_is_ours(client):
    v = Vehicle(client, (1.0, 2.0, 3.0))
    info = client.getDynamicsInfo(v.body, -1)
    assert info[0] == pytest.approx(1.0)  # mass
    for _ in range(96):
        v.step(np.zeros(3))
    assert np.allclose(v.position, [1.0, 2.0, 3.0], atol=1e-6)
    assert v.substeps == 5 and v.dt == pytest.approx(1 / 48)


def test_linear_drag_decays_velocity(client):
    v = Vehicle(client, (0.0, 0.0, 5.0), mass=2.0, drag=0.8)
    v.reset((0.0, 0.0, 5.0), (4.0, 0.0, 0.0))
    t = 2.0
    for _ in range(int(t * v.control_hz)):
        v.step(np.zeros(3))
    # m v' = -b v: v = v0 exp(-b t / m) (semi-implicit Euler at 240 Hz: ~0.1 % off).
    assert v.velocity[0] == pytest.approx(4.0 * math.exp(-0.8 * t / 2.0), rel=2e-3)
    assert abs(v.velocity[2]) < 1e-6


def test_thrust_and_tilt_limits(client):
    v = Vehicle(client, (0.0, 0.0, 1.0), mass=1.5, max_thrust_ratio=2.0, max_tilt_deg=30.0)
    w = 1.5 * GRAVITY
    th = v.command(np.array([0.0, 0.0, 100.0]))
    assert th.tolist() == pytest.approx([0.0, 0.0, 2.0 * w]) and v.saturated
    th = v.command(np.array([100.0, 0.0, 0.0]))
    assert math.degrees(math.atan2(th[0], th[2])) == pytest.approx(30.0)
    assert th[2] == pytest.approx(w) and v.saturated
    th = v.command(np.array([0.0, 0.0, -20.0]))
    assert th.tolist() == [0.0, 0.0, 0.0]
    th = v.command(np.array([3.0, -4.0, 1.0]))  # inside the envelope
    assert th.tolist() == pytest.approx([4.5, -6.0, 1.5 * (1.0 + GRAVITY)]) and not v.saturated
    assert np.linalg.norm(v.command(np.array([30.0, 30.0, 9.0]))) <= 2.0 * w + 1e-9
    with pytest.raises(ValueError, match="finite"):
        v.command(np.array([math.nan, 0.0, 0.0]))


def test_visual_yaws_toward_travel_and_sphere_does_not_spin(client):
    v = Vehicle(client, (0.0, 0.0, 2.0))
    for _ in range(48):
        v.step(np.array([0.0, 2.0, 0.0]))
    v.step(np.zeros(3))
    _, q = client.getBasePositionAndOrientation(v.body)
    roll, pitch, yaw = client.getEulerFromQuaternion(q)
    assert yaw == pytest.approx(math.pi / 2, abs=1e-3)
    assert abs(roll) < 1e-6 and abs(pitch) < 1e-6
    # Only the spin of one control step's lever arm remains (micro rad/s).
    assert np.allclose(client.getBaseVelocity(v.body)[1], 0.0, atol=1e-4)
    # The attitude reset must not eat the velocity: 1 s at 2 m/s^2 against
    # drag 0.3 1/s, then one coasting step.
    v_end = (2.0 / 0.3) * (1.0 - math.exp(-0.3)) * math.exp(-0.3 / 48)
    assert v.velocity[1] == pytest.approx(v_end, rel=1e-2)
    assert len(client.getVisualShapeData(v.body)) == 7  # plate, 2 arms, 4 rotors


def test_body_answers_closest_point_queries_and_worlds_coexist():
    a = BulletClient(connection_mode=p.DIRECT)
    b = BulletClient(connection_mode=p.DIRECT)
    try:
        va = Vehicle(a, (0.0, 0.0, 1.0))
        vb = Vehicle(b, (0.0, 0.0, 1.0))
        box = a.createMultiBody(0, a.createCollisionShape(p.GEOM_BOX, halfExtents=[0.5, 0.5, 0.5]), basePosition=[2.0, 0, 1.0])
        pts = a.getClosestPoints(va.body, box, 5.0)
        assert pts and pts[0][8] == pytest.approx(2.0 - 0.5 - 0.25, abs=1e-3)
        for _ in range(24):
            va.step(np.array([1.0, 0.0, 0.0]))
            vb.step(np.array([-1.0, 0.0, 0.0]))
        assert va.position[0] > 0.1 and vb.position[0] < -0.1
    finally:
        a.disconnect()
        b.disconnect()


def test_one_metre_step_matches_python_control_prediction():
    """Overshoot and settling time of the real vehicle within 20 % of the prediction.

    The default design (2 rad/s, damping 0.8) predicts an overshoot of about
    0.17 %; 20 % of that is 0.03 percentage points, below what the 240 Hz
    Euler integration may move, so below 1 % predicted the overshoot is
    compared with an absolute tolerance of 0.2 percentage points. A second,
    less damped design (0.65) has a few per cent of overshoot and is held to
    the relative 20 %.
    """
    for damping in (0.8, 0.65):
        gains = design_gains(2.0, damping)
        pred = analyse(gains)
        t, x = step_response(gains)
        sim = step_figures(t, x, 1.0)
        assert np.allclose(t, pred.t)
        assert pred.peak_accel < 6.0  # linear: inside the PID and tilt limits
        if pred.overshoot_pct < 1.0:
            assert abs(sim["overshoot_pct"] - pred.overshoot_pct) <= 0.2
        else:
            assert sim["overshoot_pct"] == pytest.approx(pred.overshoot_pct, rel=0.2)
        assert sim["settling_time_s"] == pytest.approx(pred.settling_time_s, rel=0.2)
        assert np.max(np.abs(x - pred.y)) < 0.01
