"""The shield's reach (flight version 3): the horizon covers braking from the speed flown, a body
whose velocity is not yet measured grows at the speed bound, what the static check flies instead
keeps clear of the threats, and an evasive move is held (sim/decide/safety.py, sim/sensing/tracks.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.decide.safety import SafetyMonitor
from sim.sensing.tracks import BodyTracker, ThreatSet
from worlds.tuning import TrackTuning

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


def _cross(dx: float, dy: float, young: bool) -> float:
    """Least distance (m) from a vehicle flying east at 8 m/s to a 5-cell body crossing its line
    northward at 3 m/s, ``dx`` m ahead and ``dy`` m south of it, seen every 0.5 s with its
    velocity not yet measured (zero): with ``young`` its reachable set grows at the 5 m/s bound."""
    mon = _monitor()
    p, v, cmd = np.zeros(2), np.array([8.0, 0.0]), np.array([8.0, 0.0])
    q = np.stack([dx + np.arange(-2.0, 3.0), np.full(5, -dy)], axis=1)
    least, evading, seen = np.inf, False, None
    for k in range(int(4.0 / DT)):
        t = k * DT
        if k % 24 == 0:
            seen = ThreatSet(q.copy(), np.zeros((5, 2)), np.full(5, t), np.full(5, 5.0 if young else 0.0))
        out = mon.check(t, p, v, cmd, seen, evading)
        evading = out is not None
        p, v = _step(p, v, cmd if out is None else out)
        q[:, 1] += 3.0 * DT
        least = min(least, float(np.hypot(*(q - p).T).min()))
    return least


@pytest.mark.parametrize("dx, dy", [(14.0, 3.0), (14.0, 4.0), (14.0, 6.0), (18.0, 3.0), (18.0, 6.0)])
def test_a_body_whose_velocity_is_unknown_is_kept_clear_of_as_if_it_moved_at_the_bound(dx, dy):
    # A truck first seen as the sliver it moved into (convoy, an agent at 8 m/s): its track is
    # born at rest. Predicted still, the vehicle runs into it; grown at the bound, it keeps clear.
    assert _cross(dx, dy, young=False) < 0.5  # a cell's centre within the vehicle's half cell: contact
    assert _cross(dx, dy, young=True) >= 1.3


def test_a_tracker_gives_its_unconfirmed_bodies_the_speed_bound_and_its_movers_none():
    tune = TrackTuning()
    tr = BodyTracker((0.0, 0.0), 1.0, tune)
    shape = (30, 40)
    seen = np.ones(shape, dtype=bool)
    tr.update(np.zeros(shape, dtype=bool), seen, 0.0)  # the street seen free
    for k in range(8):  # a 3 x 3 body going east at 2 m/s, a scan every 0.5 s
        raw = np.zeros(shape, dtype=bool)
        raw[10:13, 5 + k:8 + k] = True
        tr.update(raw, seen, 0.5 * (k + 1))
        s = tr.threats
        if k + 1 < tune.confirm:  # newborn: its cells, growing at the bound
            assert len(s.times) == 9 and np.all(s.spreads == tune.speed_bound)
        elif tr.movers.any():
            assert len(s.times) == 9 and np.all(s.spreads == 0.0) and s.velocities[0, 0] > 1.0
        else:  # confirmed, not yet away from where it was born: in the static map only
            assert len(s.times) == 0
    assert tr.movers.all()


def test_a_still_body_leaves_the_threats_once_confirmed():
    tune = TrackTuning()
    tr = BodyTracker((0.0, 0.0), 1.0, tune)
    shape = (20, 20)
    seen = np.ones(shape, dtype=bool)
    tr.update(np.zeros(shape, dtype=bool), seen, 0.0)
    raw = np.zeros(shape, dtype=bool)
    raw[5:7, 5:7] = True  # a radar popped up: it does not move
    counts = []
    for k in range(5):
        tr.update(raw, seen, 0.5 * (k + 1))
        counts.append(len(tr.threats.times))
    assert counts == [4] * (tune.confirm - 1) + [0] * (5 - tune.confirm + 1)


def test_the_brake_the_static_check_asks_for_is_checked_against_the_threats():
    # A vehicle at rest against a wall on its east, asked to go on into it (an agent steering
    # at the goal), with a patrol coming up the street beside the wall at 3 m/s: braking is what
    # the static check would fly, and the patrol runs into a braked vehicle.
    mon = _monitor()
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 21:] = True  # the wall from x = 1 m (origin -20 m)
    mon.set_static(occ, (-20.0, -20.0), 1.0)
    here, still, east = np.array([0.55, 0.0]), np.zeros(2), np.array([8.0, 0.0])
    ys = np.arange(-9.0, -4.0)
    patrol = ThreatSet(np.stack([np.full(5, -0.6), ys], axis=1), np.tile([0.0, 3.0], (5, 1)), np.zeros(5))
    quiet = ThreatSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
    brake = mon.check(0.0, here, still, east, quiet)
    assert brake is not None and np.hypot(*brake) < 1e-9  # no threat: the static check brakes
    out = mon.check(0.0, here, still, east, patrol)
    assert out is not None and out[1] > 1.0  # with it: away up the street, ahead of the patrol


def test_an_evasive_move_is_held_while_it_keeps_the_buffer():
    # A head-on front and a command at it: side-steps keep the buffer, and the command swings
    # from a little north to a little south. Evading, the move taken first is held; not
    # evading, the one nearest the command.
    mon = _monitor()
    front = ThreatSet(np.array([[4.0, 0.0]]), np.array([[-3.0, 0.0]]), np.zeros(1))
    here, still = np.zeros(2), np.zeros(2)
    north, south = np.array([5.0, 0.5]), np.array([5.0, -0.5])
    first = mon.check(0.0, here, still, north, front)
    assert first is not None and first[1] > 0.0
    held = mon.check(0.0, here, still, south, front, evading=True)
    assert np.allclose(held, first)
    fresh = mon.check(0.0, here, still, south, front, evading=False)
    assert fresh is not None and fresh[1] < 0.0
