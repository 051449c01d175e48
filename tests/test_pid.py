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


def _numpy_law(pid_state, sp, y, rate, ff):
    """The law as numpy wrote it before the kernel, operation for operation: the kernel's reference."""
    kp, ki, kd, dt, alpha, lo, hi, integ, y_prev, yd = pid_state
    e = sp - y
    tmp = (y - y_prev) * ((1.0 - alpha) / dt)
    yd[:] = yd * alpha + tmp
    y_prev[:] = y
    tmp = (-yd if rate is None else rate - yd) * kd
    u = kp * e + tmp
    if ff is not None:
        u = u + ff
    cand = ki * e * dt + integ
    u = u + cand
    keep = ~(((u > hi) & (e > 0.0)) | ((u < lo) & (e < 0.0)))
    integ[:] = np.where(keep, cand, integ)
    return np.clip(u - cand + integ, lo, hi)


@pytest.mark.parametrize("seed", [3, 70_001, 5_555_555])
def test_the_kernel_law_equals_the_numpy_law_to_the_bit(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 5))
    kp, ki, kd = (rng.uniform(0.0, 10.0, n) for _ in range(3))
    dt, tf = float(rng.uniform(0.001, 0.1)), float(rng.uniform(0.0, 0.2))
    lo = -rng.uniform(0.5, 5.0, n)
    pid = PID(kp, ki, kd, dt, tf=tf, out_min=lo, out_max=-lo, n_axes=n)
    y0 = rng.normal(size=n)
    pid.reset(y0)
    state = (kp, ki, kd, dt, pid.alpha, lo, -lo, np.zeros(n), y0.copy(), np.zeros(n))
    for _ in range(400):
        sp, y = rng.normal(size=n) * 3, rng.normal(size=n) * 3
        rate = rng.normal(size=n) if rng.random() < 0.5 else None
        ff = rng.normal(size=n) if rng.random() < 0.5 else None
        np.testing.assert_array_equal(pid.update(sp, y, rate, ff), _numpy_law(state, sp, y, rate, ff))


def test_an_input_of_the_wrong_shape_is_refused():
    pid = PID(1.0, 0.0, 0.1, 0.02)
    with pytest.raises(ValueError, match="shape"):
        pid.update(np.zeros(2), np.zeros(3))
