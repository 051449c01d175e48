"""The reactive safety layer (sim/decide/safety.py), with and without a planner above it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.flight import Mission
from sim.decide import _safety_kernels as K
from sim.decide.safety import SafetyMonitor
from sim.sensing.tracker import ThreatTracker
from worlds import load
from worlds.tuning import SafetyTuning, TrackerTuning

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
    mon = SafetyMonitor(clearance=1.3, accel=4.0, speed=6.0, vehicle_radius=0.25)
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


def test_two_touching_bodies_moving_apart_keep_their_own_directions():
    # Two trucks in one lane, touching (one 8-connected body), one going
    # north and one south: each front's cells must carry its own velocity.
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    seen = np.ones((40, 20), dtype=bool)
    for k in range(4):
        tr.update(box((40, 20), 20 + k, 8, 4, 3) | box((40, 20), 16 - k, 8, 4, 3), seen, float(k))
    north = tr.points[:, 1] > 22.0  # the truck going north (rows grow with y)
    south = tr.points[:, 1] < 18.0
    assert north.any() and south.any()
    assert np.all(tr.velocities[north, 1] > 0.5) and np.all(tr.velocities[south, 1] < -0.5)


def test_a_front_hidden_in_a_still_volume_is_remembered_and_one_in_the_open_is_not():
    seen = np.ones((60, 30), dtype=bool)
    disk = np.hypot(*(np.mgrid[0:60, 0:30] - np.array([30, 15])[:, None, None])) <= 8
    tuning = TrackerTuning(memory=1.0, hidden_memory=4.0)
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0, tuning=tuning)
    open_tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0, tuning=tuning)
    empty = np.zeros((60, 30), dtype=bool)
    tr.update(empty, seen, 0.0)  # all seen free first: the disk is a volume, not a building
    open_tr.update(empty, seen, 0.0)
    for k in range(1, 4):  # a 3x3 body moving south at 2 cells/s into the disk
        tr.update(box((60, 30), 44 - 2 * k, 14) | disk, seen, float(k))
        open_tr.update(box((60, 30), 44 - 2 * k, 14), seen, float(k))
    assert len(tr.points) and len(open_tr.points)
    for t in (4.0, 5.0):  # now inside the disk (the scan shows only the disk), or gone
        tr.update(disk, seen, t)
        open_tr.update(empty, seen, t)
    assert len(tr.points) > 0  # predicted inside the disk: kept past memory
    assert np.any(tr.velocities[:, 1] < -1.0)  # the front that went south into it
    at = tr.predicted(5.0)
    assert np.all(np.hypot(at[:, 0] - 15.5, at[:, 1] - 30.5) < 8 + 2.5)  # each kept one is predicted inside it
    assert len(open_tr.points) == 0  # predicted into cells seen free: dropped


def test_spread_makes_a_near_miss_an_evasion():
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    tr.points = np.array([[-6.0, 1.9]])
    tr.velocities = np.array([[4.0, 0.0]])  # passes 1.9 m north of a hovering vehicle (clearance 1.3)
    tr.times = np.array([0.0])
    here, still = np.zeros(2), np.zeros(2)
    exact = SafetyMonitor(clearance=1.3, accel=4.0, speed=6.0, vehicle_radius=0.25, tuning=SafetyTuning(spread=0.0))
    wary = SafetyMonitor(clearance=1.3, accel=4.0, speed=6.0, vehicle_radius=0.25, tuning=SafetyTuning(spread=0.5))
    assert exact.check(0.0, here, still, still, tr) is None
    v = wary.check(0.0, here, still, still, tr)
    assert v is not None
    hover_clear, evade_clear = exact._threat_clear(exact._trajectories(here, still, np.vstack([still, v])), tr, 0.0)
    assert evade_clear > hover_clear + 0.3  # the evasion opens the gap


@pytest.mark.parametrize("kwargs", [dict(memory=3.0, hidden_memory=2.0), dict(extent=0.0), dict(memory=-1.0)])
def test_tracker_rejects_bad_parameters(kwargs):
    with pytest.raises(ValueError):
        ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0, tuning=TrackerTuning(**kwargs))


def test_a_move_that_cannot_stop_short_of_a_sensed_building_is_the_last_resort():
    # A front as wide as the street comes east faster than any side-step
    # clears it; the vehicle flies east at 4 m/s with a building 3.5 m ahead.
    # Running ahead at full speed buys the most time from the front but
    # leaves no room to stop before the building. The layer must pick a
    # move after which the vehicle can still stop (a threat is only
    # predicted where it may be; the building is where it was seen).
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    ys = np.arange(-12.0, 12.5, 1.0)
    tr.points = np.stack([np.full_like(ys, -3.0), ys], axis=1)
    tr.velocities = np.tile([7.0, 0.0], (len(ys), 1))
    tr.times = np.zeros(len(ys))
    mon = SafetyMonitor(clearance=1.3, accel=4.0, speed=6.0, vehicle_radius=0.25)
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 24:] = True  # cells from x = 4 m (origin -20 m)
    mon.set_static(occ, (-20.0, -20.0), 1.0)
    here, vel = np.array([0.5, 0.5]), np.array([4.0, 0.0])
    v = mon.check(0.0, here, vel, vel, tr)
    assert v is not None
    moves = np.vstack([v, [6.0, 0.0]])
    stop = K.brake_after(here, vel, moves, mon.commit, mon._brake_taus, mon.accel,
                         np.empty((2, len(mon._brake_taus), 2)))
    static = mon._static_clearances(stop).min(axis=1)
    assert static[1] < 0.0  # running ahead could not stop: the test means something
    assert static[0] >= 0.0
    ahead = mon._threat_clear(mon._trajectories(here, vel, moves), tr, 0.0)
    assert ahead[1] > ahead[0]  # and running ahead was the threat's best answer


def _no_threats() -> ThreatTracker:
    return ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)


def _front(point, velocity) -> ThreatTracker:
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    tr.points, tr.velocities, tr.times = np.array([point], float), np.array([velocity], float), np.zeros(1)
    return tr


def test_of_the_moves_that_keep_clear_one_that_stops_in_the_threats_way_is_not_taken():
    # A missile coming north up a street at 3 m/s, 4.5 m behind a hovering vehicle
    # whose plan goes north: running ahead keeps clear for the 1.5 s horizon but
    # stops where the missile comes 2 s later (the pocket of battlefield 7064);
    # a move out of its line does not.
    tr = _front((0.0, -4.5), (0.0, 3.0))
    mon = SafetyMonitor(clearance=1.3, accel=4.0, speed=6.0, vehicle_radius=0.25)
    here, still, north = np.zeros(2), np.zeros(2), np.array([0.0, 1.0])
    v = mon.check(0.0, here, still, north, tr)
    assert v is not None and abs(v[0]) > 1.0, v
    mon._rest_taus = np.full(5, mon.horizon)  # without the check: running ahead, nearest the plan
    v = mon.check(0.0, here, still, north, tr)
    assert v is not None and abs(v[0]) < 1e-9 and v[1] > 0.0, v


@pytest.mark.parametrize("speed", [1.6, 1.9])
def test_a_front_too_slow_to_trap_a_vehicle_does_not_move_it_out_of_its_line(speed):
    # The same street with a truck at convoy speeds coming up behind a vehicle
    # creeping north: the truck gains less than the buffer on a vehicle that
    # starts running from rest (sqrt(2 * 4 m/s^2 * 0.5 m) = 2 m/s), so the
    # layer runs ahead, nearest the plan (checking it too held PDACO convoy
    # 1003 back from its lanes until time ran out).
    mon = SafetyMonitor(clearance=1.3, accel=4.0, speed=6.0, vehicle_radius=0.25)
    assert mon.trap_speed == pytest.approx(2.0)
    creep = np.array([0.0, 0.2])
    tr = _front((0.0, -(1.3 + 0.7 * 1.5 * (speed - 0.2))), (0.0, speed))  # contact within the horizon
    v = mon.check(0.0, np.zeros(2), creep, creep, tr)
    assert v is not None and abs(v[0]) < 1e-9 and v[1] > 0.0, v
    mon.trap_speed = 0.0  # every front checked: it would leave the street's line
    v = mon.check(0.0, np.zeros(2), creep, creep, tr)
    assert v is not None and abs(v[0]) > 1.0, v


@pytest.mark.parametrize("ahead, fires", [(3.0, True), (4.0, True), (9.0, False)])
def test_a_command_that_cannot_stop_short_of_a_building_is_overridden_without_any_threat(ahead, fires):
    # A replanned corner a metre ahead of a vehicle at cruise speed (battlefield
    # 9022): the follower asks to go on toward a building ahead at 5 m/s, and
    # flying that 0.25 s before braking takes 0.25 s * 5 m/s + (5 m/s)^2 / (2 * 4 m/s^2)
    # = 4.4 m; braking at once, 3.1 m.
    mon = SafetyMonitor(clearance=1.3, accel=4.0, speed=8.0, vehicle_radius=0.25)
    occ = np.zeros((40, 40), dtype=bool)
    occ[:, 20 + int(ahead):] = True  # a building from x = ahead m (origin -20 m)
    mon.set_static(occ, (-20.0, -20.0), 1.0)
    here, vel = np.array([0.0, 0.5]), np.array([5.0, 0.0])
    v = mon.check(0.0, here, vel, vel, _no_threats())
    if not fires:
        assert v is None
        return
    assert v is not None
    stop = K.brake_after(here, vel, np.vstack([v, vel]), mon.commit, mon._brake_taus, mon.accel,
                         np.empty((2, len(mon._brake_taus), 2)))
    static = mon._static_clearances(stop, skip=False).min(axis=1)
    assert static[1] < 0.0  # the command would not stop short
    assert static[0] >= 0.0 if ahead == 4.0 else static[0] > static[1]  # the override does, or goes less deep


@pytest.mark.parametrize("seed", [11, 3_407, 90_210, 1_234_567, 2_000_000_011])
def test_flying_along_a_street_or_hovering_by_a_wall_is_not_overridden(seed):
    rng = np.random.default_rng(seed)
    mon = SafetyMonitor(clearance=1.3, accel=4.0, speed=8.0, vehicle_radius=0.25)
    occ = np.zeros((40, 40), dtype=bool)
    occ[:17, :] = occ[23:, :] = True  # a 6 m street along x, its walls at y = -3 and 3 m
    mon.set_static(occ, (-20.0, -20.0), 1.0)
    for _ in range(20):
        y = rng.uniform(-2.0, 2.0)
        here, vel = np.array([rng.uniform(-10.0, 10.0), y]), np.array([rng.uniform(0.0, 6.0), 0.0])
        assert mon.check(0.0, here, vel, vel, _no_threats()) is None
        assert mon.check(0.0, here, np.zeros(2), np.zeros(2), _no_threats()) is None


@pytest.mark.parametrize("seed", [7, 2_024, 51_337, 880_001, 4_000_000_007])
def test_static_clearance_is_the_distance_to_the_nearest_sensed_square(seed):
    # Against brute force over every occupied (and, inside one, free) cell's
    # square: the clearance to sensed obstacles is geometric, not rounded to
    # whole cells (which made every move beside a building read as contact),
    # and signed (a sensed cell is coarser than the obstacle; how deep the
    # vehicle is in one tells a move that goes deeper).
    rng = np.random.default_rng(seed)
    occ = rng.random((30, 30)) < rng.uniform(0.01, 0.2)
    occ[rng.integers(30), rng.integers(30)] = True
    cell, x0, y0 = float(rng.choice([0.5, 1.0, 2.0])), -3.0, 2.0
    mon = SafetyMonitor(clearance=1.3, accel=4.0, speed=6.0, vehicle_radius=0.25)
    mon.set_static(occ, (x0, y0), cell)
    pts = np.stack([rng.uniform(x0, x0 + 30 * cell, (6, 12)), rng.uniform(y0, y0 + 30 * cell, (6, 12))], axis=-1)
    got = mon._static_clearances(pts)[:, 2:]  # the first two samples count as clear
    p = pts[:, 2:, None, :]

    def nearest(cells):  # distance (m) from every sample to the nearest square of ``cells``
        r, c = np.nonzero(cells)
        left, bottom = x0 + c * cell, y0 + r * cell
        dx = np.maximum(np.maximum(left - p[..., 0], p[..., 0] - left - cell), 0.0)
        dy = np.maximum(np.maximum(bottom - p[..., 1], p[..., 1] - bottom - cell), 0.0)
        return np.hypot(dx, dy).min(axis=-1)

    inside = occ[((pts[:, 2:, 1] - y0) // cell).astype(int), ((pts[:, 2:, 0] - x0) // cell).astype(int)]
    true = np.where(inside, -nearest(~occ), nearest(occ)) - 0.25  # inside: how deep, negative
    np.testing.assert_allclose(got, true, atol=1e-9)
    assert (got < -0.25).any() == inside.any()
    off = mon._static_clearances(np.array([[[x0 - 1.0, y0 + 1.0]] * 3]))
    assert off[0, 2] == -1.25  # off the grid counts as contact
    # A sliver narrower than half the sensor's sample pitch may hide past a
    # sensed cell: the blind band comes off every clearance.
    mon.set_static(occ, (x0, y0), cell, blind=cell / 6)
    np.testing.assert_allclose(mon._static_clearances(pts)[:, 2:], true - cell / 6, atol=1e-9)


@pytest.mark.parametrize("seed", [11, 90_210, 3_141_592])
def test_brake_after_matches_a_fine_integration_of_move_then_brake(seed):
    rng = np.random.default_rng(seed)
    p, v = rng.uniform(-5, 5, 2), rng.uniform(-6, 6, 2)
    targets = rng.uniform(-8, 8, (4, 2))
    accel, commit = 4.0, 0.25
    taus = np.linspace(0.1, 2.5, 9)
    got = K.brake_after(p, v, targets, commit, taus, accel, np.empty((4, 9, 2)))
    dt = 1e-4
    for i, target in enumerate(targets):
        x, u, t, k, want = p.copy(), v.copy(), 0.0, 0, np.zeros((9, 2))
        while k < 9:
            goal = target if t < commit else np.zeros(2)
            dv = goal - u
            step = min(np.hypot(*dv), accel * dt)
            if t >= commit and step >= np.hypot(*dv):
                u = np.zeros(2)  # stopped: stays
            elif step > 0:
                u = u + dv / np.hypot(*dv) * step
            x = x + u * dt
            t += dt
            if t >= taus[k] - 1e-12:
                want[k] = x
                k += 1
        np.testing.assert_allclose(got[i], want, atol=2e-3)


def test_the_planner_replans_during_an_evasion_only_once_it_has_lasted_the_patience():
    spec = load(DATA / "safety_chase.toml")  # a mover runs the vehicle down its lane: long evasions
    patience = spec.policy.evade_patience
    with Mission(spec, route=ROUTES["safety_chase"], seed=5) as m:
        result, log = m.run()
    assert result.outcome != "collision", result.reason
    during = [r.t for r in log.replans if r.reason == "evading"]
    assert during, "the test world must hold an evasion longer than the patience"
    dt = 1.0 / 48
    for t in during:
        assert any(a + patience - dt <= t <= b for a, b in log.evades), t
    long = [(a, b) for a, b in log.evades if b - a > patience + spec.sensor.period]
    assert all(any(a <= t <= b for t in during) for a, b in long)  # a long one is replanned in


#: Two scans a second apart of the hunter missile going south through
#: radar_west's cylinder (battlefield 5023, t = 10.6 and 11.6 s; rows north
#: first): ``#`` occupied in both, ``+`` only in the second (the missile's
#: front coming out of the cylinder's south edge, into a notch of its
#: rasterized edge), ``-`` only in the first (its back leaving the north edge).
HUNTER_SCANS = """
..###.-.........
..#####----###..
..#######--###..
.#########-###..
.#############..
##############..
##############..
##############..
##############..
.#########+###..
..#######..###..
..######........
................
"""


def test_a_missile_coming_out_of_a_radar_cylinder_moves_the_way_it_goes():
    lines = HUNTER_SCANS.strip().splitlines()
    art = np.array([list(r) for r in lines[::-1]])  # row 0 south
    old, new = np.isin(art, ["#", "-"]), np.isin(art, ["#", "+"])
    seen = np.ones(art.shape, dtype=bool)
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    tr.update(np.zeros(art.shape, dtype=bool), seen, 0.0)  # seen free first: a volume, not a building
    tr.update(old, seen, 1.0)
    tr.update(new, seen, 2.0)
    r, c = np.argwhere(art == "+")[0]
    front = np.hypot(tr.points[:, 0] - (c + 0.5), tr.points[:, 1] - (r + 0.5)) < 0.1
    assert front.any()
    vx, vy = tr.velocities[front][0]
    # From the nearest old cells alone (the notch's sides) it read (1, 0) m/s, east.
    assert vy < -abs(vx), (vx, vy)


#: Two scans a second apart of the hunter missile filling its street as it goes
#: south (battlefield 5033, t = 13.4 and 14.4 s; rows north first): ``B`` the
#: buildings either side (never seen free), the rest as in HUNTER_SCANS.
STREET_SCANS = """
....---......
...-----.....
...-##-#.....
BBB####-.....
BBB#####BBBBB
BBB#####BBBBB
BBB+++++BBBBB
BBB+++++BBBBB
BBB.+++.BBBBB
BBB.....BBBBB
BBB.....BBBBB
"""


def test_a_missile_filling_its_street_moves_along_it_not_away_from_the_buildings():
    lines = STREET_SCANS.strip().splitlines()
    art = np.array([list(r) for r in lines[::-1]])  # row 0 south
    building = art == "B"
    seen = np.ones(art.shape, dtype=bool)
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    tr.update(building, seen, 0.0)  # the street seen free first
    tr.update(np.isin(art, ["#", "-", "B"]), seen, 1.0)
    tr.update(np.isin(art, ["#", "+", "B"]), seen, 2.0)
    fresh = tr.times == 2.0
    assert fresh.any()
    vx, vy = tr.velocities[fresh].mean(axis=0)
    # From the nearest old cells of any kind (the buildings, for half the front) it read (1.8, -2.4) m/s.
    assert vy < -4.0 * abs(vx), (vx, vy)


@pytest.mark.parametrize("col", [9, 12, 15, 18])
def test_a_body_leaving_a_still_volume_moves_the_way_it_goes(col):
    # A 5x5 missile going south at 2 cells/s through a radar's disk and out of
    # its southern edge, at several offsets from its centre: every front found
    # south of the disk moves south (the vacated cells' check must not turn a
    # right estimate).
    seen = np.ones((60, 30), dtype=bool)
    disk = np.hypot(*(np.mgrid[0:60, 0:30] - np.array([30, 15])[:, None, None])) <= 8
    tr = ThreatTracker((0.0, 0.0), 1.0, max_speed=8.0)
    tr.update(np.zeros((60, 30), dtype=bool), seen, 0.0)  # seen free first: a volume, not a building
    found = []
    for k in range(1, 14):
        body = box((60, 30), 40 - 2 * k, col - 2, 5, 5)
        tr.update(body | disk, seen, float(k))
        fresh = tr.times == float(k)
        out = fresh & (tr.points[:, 1] < 22.0)  # fronts south of the disk
        if out.any():
            found.append(tr.velocities[out].mean(axis=0))
    assert found, "the body left the disk: a front south of it must be found"
    v = np.array(found)
    assert np.all(v[:, 1] < -0.5) and np.all(v[:, 1] < -np.abs(v[:, 0])), v  # south, not along the edge


def test_the_tracker_follows_a_missile_across_a_radar_cylinder():
    # The sensor sees through a radar's cylinder (sim/world/threats.py: transparent),
    # so inside it the missile is still a front moving south, where the
    # planner's occupancy holds the whole cylinder; without that it was hidden.
    from sim.flight import Flight

    spec = load(DATA / "safety_radar_crossing.toml")
    with Mission(spec, route=[(2.5, 10.5)], seed=5) as m:
        f = Flight(m)
        while f.t < 4.5:  # the missile at y = 30.5 - 3 t = 17: the cylinder's middle
            f.step()
        truth = np.array([20.5, 30.5 - 3.0 * f.t])
        at = m.tracker.predicted(f.t)
        near = np.hypot(*(at - truth).T) < 2.5
        assert near.any(), "the missile inside the cylinder must be tracked"
        assert np.all(m.tracker.velocities[near, 1] < -1.0)
        radar = m.grid_frame.world_to_cell((20.5, 21.0))
        assert m.sensor.raw[radar] and not m.sensor.raw_opaque[radar]
