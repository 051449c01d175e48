"""Gain design and loop prediction with python-control (controllers/tuning.py)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest

from controllers.tuning import (
    analyse,
    close_loop,
    controller_ss,
    design_gains,
    discrete_plant,
    plant_tf,
)


def test_default_design_is_stable_with_margins_and_small_overshoot():
    rep = analyse(design_gains(2.0, 0.8))
    assert np.max(np.abs(np.linalg.eigvals(rep.closed.A))) < 1.0
    assert rep.phase_margin_deg >= 45.0
    assert rep.gain_margin_db >= 6.0
    assert rep.overshoot_pct <= 10.0
    assert 0.0 < rep.settling_time_s < 5.0
    assert rep.y[-1] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("bandwidth", [1.0, 2.0, 3.0])
@pytest.mark.parametrize("damping", [0.75, 0.9, 1.0])
@pytest.mark.parametrize("integral_ratio", [0.0, 0.05])
def test_design_space_meets_requirements(bandwidth, damping, integral_ratio):
    rep = analyse(design_gains(bandwidth, damping, integral_ratio=integral_ratio), duration=30.0)
    assert rep.phase_margin_deg >= 45.0
    assert rep.overshoot_pct <= 10.0


def test_plant_is_mass_with_drag():
    P = plant_tf(2.0, 0.6)
    assert sorted(np.real(P.poles())) == pytest.approx([-0.3, 0.0])
    # High-frequency gain 1/s^2 per unit acceleration.
    w = 1e3
    assert abs(P(1j * w)) * w * w == pytest.approx(1.0, rel=1e-3)
    Pd = discrete_plant(2.0, 0.6, 1 / 48)
    assert Pd.dt == pytest.approx(1 / 48)


@pytest.mark.parametrize("ki", [0.0, 0.7])
def test_controller_state_space_matches_pid_class(ki):
    """The prediction model is the PID as implemented, sample for sample."""
    gains = design_gains(2.0, 0.8)
    gains = type(gains)(kp=gains.kp, ki=ki, kd=gains.kd, tf=gains.tf, dt=gains.dt)
    pid = gains.make_pid(math.inf, n_axes=1)
    K = controller_ss(gains)
    rng = np.random.default_rng(3)
    n = 200
    r = np.cumsum(rng.normal(size=n))
    y = np.cumsum(rng.normal(size=n))
    # The PID's derivative history starts at the first measurement; so does
    # the state space when its previous-measurement state starts at y[0].
    x0 = np.zeros(K.nstates)
    x0[-1] = y[0]
    resp = ct.forced_response(K, np.arange(n) * gains.dt, np.vstack([r, y]), x0)
    u_ss = np.asarray(resp.outputs).reshape(-1)
    u_pid = np.array([float(pid.update(np.array([r[k]]), np.array([y[k]]))[0]) for k in range(n)])
    assert np.allclose(u_pid, u_ss, atol=1e-9)


def test_closed_loop_dc_gain_is_one():
    closed, closed_u, loop = close_loop(design_gains(), 1.0, 0.3)
    assert float(np.real(ct.dcgain(closed))) == pytest.approx(1.0, abs=1e-9)
    assert float(np.real(ct.dcgain(closed_u))) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mass": 0.0}, "mass"),
        ({"mass": -1.0}, "mass"),
        ({"drag": -0.1}, "drag"),
        ({"bandwidth": 0.0}, "bandwidth"),
        ({"bandwidth": 40.0}, "Nyquist"),
        ({"damping": -0.5}, "damping"),
        ({"control_hz": 0.0}, "control_hz"),
        ({"integral_ratio": -0.1}, "integral_ratio"),
        ({"drag": 50.0}, "drag per mass"),
    ],
)
def test_bad_design_parameters_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        design_gains(**kwargs)


def test_bad_plant_and_limits_raise():
    with pytest.raises(ValueError, match="mass"):
        plant_tf(0.0, 0.3)
    with pytest.raises(ValueError, match="accel_limit"):
        design_gains().make_pid(-1.0)
    with pytest.raises(ValueError, match="duration"):
        analyse(design_gains(), duration=0.0)
