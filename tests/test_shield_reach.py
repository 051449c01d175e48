"""The shield's reach (flight version 3): the horizon covers braking from the speed flown, what the
static check flies instead keeps clear of the threats, and by a wall the buffer is what the vehicle
has (sim/decide/safety.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.decide.safety import SafetyMonitor
from sim.sensing.tracks import ThreatSet

DT = 1.0 / 48.0  # the control period, s
ACCEL = 4.0  # m/s^2


def _monitor() -> SafetyMonitor:
    return SafetyMonitor(clearance=1.3, accel=ACCEL, speed=8.0, vehicle_radius=0.25)


def _step(p, v, target):
    """A double integrator reaching ``target`` (m/s) at the acceleration limit: the new (p, v)."""
    dv = target - v
    n = math.hypot(*dv)
    a = dv / n * min(ACCEL, n / DT) if n > 0 else np.zeros(2)
    v = v + a * DT
    return p + v * DT, v


@pytest.mark.parametrize("speed, horizon", [(0.0, 1.5), (5.0, 1.5), (6.0, 1.75), (8.0, 2.25)])
def test_the_horizon_covers_braking_from_the_speed_flown(speed, horizon):
    # 0.25 s of commit plus speed / 4 m/s^2 to stop, never shorter than the 1.5 s set for cruise.
    mon = _monitor()
    v = np.array([speed, 0.0])
    mon.check(0.0, np.zeros(2), v, v, ThreatSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)))
    assert mon.horizon == pytest.approx(horizon)
    assert np.allclose(np.diff(mon.taus), mon.tuning.horizon / mon.tuning.samples)  # the same spacing
    assert mon.taus[-1] == pytest.approx(horizon) and mon._rest_taus[0] > horizon
    mon.check(0.0, np.zeros(2), np.zeros(2), v, ThreatSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)))
    assert mon.horizon == pytest.approx(1.5)  # from the speed flown, not the one asked for


def _by_a_wall(patrol_x: float) -> tuple[SafetyMonitor, ThreatSet]:
    """A monitor whose static map is a wall from x = 1 m (cells of 1 m, origin -20 m), and a
    5-cell patrol at ``patrol_x`` m coming north up the street beside it at 3 m/s from y = -9 m."""
    mon = _monitor()
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 21:] = True
    mon.set_static(occ, (-20.0, -20.0), 1.0)
    ys = np.arange(-9.0, -4.0)
    return mon, ThreatSet(np.stack([np.full(5, patrol_x), ys], axis=1), np.tile([0.0, 3.0], (5, 1)), np.zeros(5))


def test_the_brake_the_static_check_asks_for_is_checked_against_the_threats():
    # A vehicle at rest against a wall on its east, asked to go on into it (an agent steering
    # at the goal), with a patrol coming up the street beside the wall at 3 m/s: braking is what
    # the static check would fly, and the patrol runs into a braked vehicle.
    mon, patrol = _by_a_wall(-0.6)
    here, still, east = np.array([0.55, 0.0]), np.zeros(2), np.array([8.0, 0.0])
    quiet = ThreatSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    brake = mon.check(0.0, here, still, east, quiet)
    assert brake is not None and np.hypot(*brake) < 1e-9  # no threat: the static check brakes
    out = mon.check(0.0, here, still, east, patrol)
    assert out is not None and out[1] > 1.0  # with it: away up the street, ahead of the patrol


def test_parked_by_a_wall_the_vehicle_evades_along_it_and_holds_the_move():
    # An agent pressing east into a wall 5 cm away; a patrol comes north up the street along the
    # wall at 3 m/s. No move keeps half a metre from the wall, which once left only the last
    # resort, swapping between moves at each step (battlefield 41201's agent stood still until
    # the patrol struck); a move no nearer the wall than the vehicle is must be good.
    mon, patrol = _by_a_wall(-0.3)
    here, still, east = np.array([0.7, 0.0]), np.zeros(2), np.array([8.0, 0.0])
    assert mon._static_clearances(here.reshape(1, 1, 2), skip=False)[0, 0] == pytest.approx(0.05)
    first = mon.check(0.0, here, still, east, patrol)
    assert first is not None and first[1] > 1.0  # up the street, ahead of the patrol
    p, v, k, out = here.copy(), still.copy(), 0, first
    while out is not None and k < 48:  # flying it until handed back: the same move every step
        p, v = _step(p, v, out)
        k += 1
        out = mon.check(k * DT, p, v, east, patrol, evading=True)
        assert out is None or np.allclose(out, first), (k, out, first)
    assert k >= 6 and v[1] > 0.5  # held for a tenth of a second and more, moving up the street
