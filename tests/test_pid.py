"""The discrete PID (controllers/pid.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.pid import PID


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"kp": -1.0}, "kp"),
        ({"ki": -0.1}, "ki"),
        ({"kd": math.nan}, "kd"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.02}, "dt"),
        ({"tf": -0.01}, "tf"),
        ({"out_min": 1.0, "out_max": 1.0}, "out_min < out_max"),
        ({"out_min": 2.0, "out_max": -2.0}, "out_min < out_max"),
        ({"kp": [1.0, 2.0]}, r"shape \(3,\)"),
        ({"n_axes": 0}, "n_axes"),
    ],
)
def test_bad_parameters_raise(kwargs, match):
    args = {"kp": 1.0, "ki": 0.0, "kd": 0.0, "dt": 0.02}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        PID(**args)


def test_proportional_and_integral_backward_euler():
    pid = PID(kp=2.0, ki=1.0, kd=0.0, dt=0.1, n_axes=1)
    outs = [float(pid.update(np.array([1.0]), np.array([0.0]))[0]) for _ in range(5)]
    # u_k = kp e + ki dt (k + 1) e: the integral includes the current sample.
    assert outs == pytest.approx([2.0 + 0.1 * (k + 1) for k in range(5)])


def test_derivative_on_measurement_no_kick_on_setpoint_jump():
    pid = PID(kp=0.0, ki=0.0, kd=1.0, dt=0.02, tf=0.05)
    y = np.zeros(3)
    pid.update(np.zeros(3), y)
    u = pid.update(np.array([5.0, -3.0, 1.0]), y)
    assert np.all(u == 0.0)


def test_filtered_derivative_tracks_ramp_slope():
    dt, tf = 0.02, 0.05
    pid = PID(kp=0.0, ki=0.0, kd=1.0, dt=dt, tf=tf, n_axes=1)
    slope = 2.0
    a = tf / (tf + dt)
    for k in range(200):
        u = float(pid.update(np.zeros(1), np.array([slope * k * dt]))[0])
    # -kd * filtered rate -> -slope; first-order approach with pole a.
    assert u == pytest.approx(-slope, abs=1e-6)
    pid.reset()
    pid.update(np.zeros(1), np.zeros(1))
    u1 = float(pid.update(np.zeros(1), np.array([slope * dt]))[0])
    assert u1 == pytest.approx(-(1 - a) * slope)


def test_setpoint_rate_cancels_derivative_when_tracking():
    pid = PID(kp=1.0, ki=0.0, kd=2.0, dt=0.02, tf=0.0, n_axes=1)
    v = 3.0
    for k in range(10):
        x = np.array([v * k * 0.02])
        u = pid.update(x, x, setpoint_rate=np.array([v]))
    assert float(u[0]) == pytest.approx(0.0, abs=1e-9)


def test_output_limits_and_feedforward():
    pid = PID(kp=10.0, ki=0.0, kd=0.0, dt=0.02, out_min=[-1, -2, -3], out_max=[1, 2, 3])
    u = pid.update(np.array([5.0, -5.0, 0.0]), np.zeros(3), feedforward=np.array([0.0, 0.0, 10.0]))
    assert u.tolist() == [1.0, -2.0, 3.0]


def test_anti_windup_integral_does_not_grow_in_saturation():
    pid = PID(kp=1.0, ki=5.0, kd=0.0, dt=0.02, out_min=-1.0, out_max=1.0, n_axes=1)
    for _ in range(500):
        pid.update(np.array([10.0]), np.zeros(1))
    assert abs(float(pid.integral[0])) <= 1.0 + 5.0 * 0.02 * 10.0
    # Once the error reverses the output leaves saturation at once.
    u = float(pid.update(np.array([-0.5]), np.zeros(1))[0])
    assert u < 1.0


def test_update_reuses_its_output_buffer():
    pid = PID(kp=1.0, ki=0.1, kd=0.5, dt=0.02, tf=0.05)
    a = pid.update(np.ones(3), np.zeros(3))
    b = pid.update(np.ones(3), np.zeros(3))
    assert a is b


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-100, 100), min_size=20, max_size=20),
    st.lists(st.floats(-100, 100), min_size=20, max_size=20),
)
def test_output_always_within_limits(refs, meas):
    pid = PID(kp=4.0, ki=1.0, kd=3.0, dt=1 / 48, tf=0.05, out_min=-6.0, out_max=6.0, n_axes=1)
    for r, y in zip(refs, meas):
        u = float(pid.update(np.array([r]), np.array([y]))[0])
        assert -6.0 <= u <= 6.0
