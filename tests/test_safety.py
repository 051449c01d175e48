"""The reactive safety layer (sim/safety.py), with and without a planner above it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.mission import Mission
from sim.safety import SafetyMonitor, ThreatTracker
from worlds import load

DATA = Path(__file__).parent / "data" / "worlds"
#: The route each test world flies (no planner): hover, cross, run ahead.
ROUTES = {
    "safety_hover": [(10.5, 10.5)],
    "safety_crossing": [(2.5, 10.5), (38.5, 10.5)],
    "safety_chase": [(16.5, 10.5), (58.5, 10.5)],
}


def box(shape, r0, c0, h=3, w=3):
    a = np.zeros(shape, dtype=bool)
    a[r0:r0 + h, c0:c0 + w] = True
    return a


def test_tracker_estimates_direction_and_speed_of_a_moving_box():
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    seen = np.ones((30, 30), dtype=bool)
    wall = np.zeros((30, 30), dtype=bool)
    wall[:, 0] = True  # a static wall: never seen free, never moving
    for k in range(4):  # one cell east per second
        tr.update(box((30, 30), 10, 5 + k) | wall, seen, float(k))
    assert len(tr.points) > 0
    v = tr.velocities.mean(axis=0)
    assert v[0] > 0.5 and abs(v[1]) < 0.3  # east (x), not north
    assert not np.any(tr.points[:, 0] < 1.0)  # the wall lent nothing


def test_tracker_ignores_a_radar_popping_up_in_the_open():
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    seen = np.ones((40, 40), dtype=bool)
    base = box((40, 40), 0, 0, 2, 2)
    tr.update(base, seen, 0.0)
    tr.update(base, seen, 1.0)
    r = np.hypot(*np.mgrid[-20:20, -20:20]) <= 6  # a disk of 6 cells far from the box
    tr.update(base | np.roll(np.roll(r, 5, 0), 5, 1), seen, 2.0)
    assert len(tr.points) == 0


def test_monitor_is_quiet_when_clear_and_evades_sideways_from_a_head_on_threat():
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    tr.points = np.array([[4.0, 0.0]])
    tr.velocities = np.array([[-3.0, 0.0]])  # coming west at the vehicle
    tr.times = np.array([0.0])
    mon = SafetyMonitor(clearance=1.3, horizon=1.5, accel=4.0, speed=6.0, vehicle_radius=0.25)
    here, still = np.zeros(2), np.zeros(2)
    v = mon.check(0.0, here, still, still, tr)
    assert v is not None and abs(v[1]) > abs(v[0])  # a side-step, not a run along the threat's line
    tr.velocities = np.array([[0.0, 3.0]])  # going north, away from the vehicle's line
    tr.points = np.array([[6.0, 2.0]])
    assert mon.check(0.0, here, still, still, tr) is None


@pytest.mark.parametrize("world", sorted(ROUTES))
def test_no_contact_with_the_safety_layer_and_contact_without_it(world):
    spec = load(DATA / f"{world}.toml")
    with Mission(spec, route=ROUTES[world], seed=5) as m:
        safe, log = m.run()
    assert safe.outcome != "collision", safe.reason
    assert safe.min_clearance > 0.0 and safe.evades >= 1 and log.evades
    assert all(b is not None and b >= a for a, b in log.evades)
    with Mission(spec, route=ROUTES[world], seed=5, safety=False) as m:
        bare, _ = m.run()
    assert bare.outcome == "collision", "the test world must be dangerous without the safety layer"
