"""The steppable flight (sim/flight/loop.py) and its parts: the same flight as
Mission.run, reset(seed) rebuilding a seed's flight, the monitor's books,
the log writer, the frame clock and the velocity hold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.decide.autopilot import VelocityHold
from sim.flight import Flight
from sim.video.frames import FrameClock
from sim.flight import Mission
from sim.flight.log import LogWriter
from sim.flight.monitor import FlightMonitor
from worlds import load

#: Scenario seeds from a wide range (not the arena's 1000-1099).
SEEDS = [int(s) for s in np.random.default_rng(771133).integers(5000, 2**31 - 1, 2)]
SAME = ("arrived", "reason", "flight_time", "distance", "replans", "min_clearance", "min_clearance_to",
        "frames", "ambushes", "outcome", "reversals", "plan_reversals", "evades", "kept", "switched", "blocked")


def stepped(flight: Flight, steps: int | None = None):
    n = 0
    while not flight.step():
        n += 1
        if steps is not None and n == steps:
            return None
    return flight.result()


def replans(log) -> list[tuple]:
    return [(r.t, r.reason, r.iterations, r.length, r.waypoints, r.decision) for r in log.replans]


@pytest.mark.parametrize("world", ["static", "convoy"])
def test_stepping_a_flight_gives_the_same_flight_as_run(world):
    spec = load(world)
    with Mission(spec, seed=SEEDS[0]) as m:
        ran, ran_log = m.run(max_time=6.0)
    with Mission(spec, seed=SEEDS[0]) as m:
        flight = Flight(m, max_time=6.0)
        res, log = stepped(flight)
    assert flight.done and flight.t == pytest.approx(res.flight_time)
    assert np.array_equal(ran_log.position, log.position) and np.array_equal(ran_log.velocity, log.velocity)
    assert np.array_equal(ran_log.clearance, log.clearance)
    assert replans(ran_log) == replans(log) and ran_log.evades == log.evades
    assert {k: getattr(ran, k) for k in SAME} == {k: getattr(res, k) for k in SAME}
    assert len(log.t) == round(res.flight_time * 48)


def test_reset_with_a_seed_flies_that_seeds_flight_and_without_one_flies_its_own_again():
    spec = load("static")
    with Mission(spec, seed=SEEDS[1]) as m:
        fresh = stepped(Flight(m, max_time=3.0))[1].position
    flight = Flight(Mission(spec, seed=SEEDS[0]), max_time=3.0)
    try:
        assert stepped(flight, steps=30) is None
        flight.reset(SEEDS[1])  # mid-flight: a new world for the other seed
        assert flight.mission.seed == SEEDS[1] and flight.k == 0
        again = stepped(flight)[1].position
        assert np.array_equal(again, fresh)
        flight.reset()  # its own seed again, from the start
        assert np.array_equal(stepped(flight)[1].position, fresh)
    finally:
        flight.mission.close()


def test_a_finished_flight_refuses_to_step_and_an_unfinished_one_has_no_result():
    with Mission(load("static"), seed=SEEDS[0]) as m:
        flight = Flight(m, max_time=0.1)
        with pytest.raises(RuntimeError, match="not over"):
            flight.result()
        assert stepped(flight)[0].outcome == "timeout"
        with pytest.raises(RuntimeError, match="reset"):
            flight.step()


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), 1e9, True, "10"])
def test_a_bad_time_limit_is_refused(bad):
    with Mission(load("static"), seed=SEEDS[0]) as m:
        with pytest.raises(ValueError, match="max_time"):
            Flight(m, max_time=bad)


def test_flight_velocity_command_flies_that_velocity():
    with Mission(load("static"), seed=SEEDS[0], safety=False) as m:
        flight = Flight(m, max_time=4.0)
        for _ in range(3 * 48):
            flight.step(np.array([0.0, 1.0]))  # north at 1 m/s
        v = m.vehicle.read_state()[1]
        assert v[1] == pytest.approx(1.0, abs=0.05) and abs(v[0]) < 0.05 and abs(v[2]) < 0.05


# -- the monitor ----------------------------------------------------------------------
def test_monitor_excuses_an_ambush_until_the_vehicle_is_clear_then_counts_it():
    names = ("box", "radar")
    mon = FlightMonitor(names, np.array([True, False]), np.zeros(3), reach=3.0)
    mon.observe(0.0, np.array([1.0, 0.0, 0.0]), np.array([2.0, np.inf]))
    assert mon.distance == 1.0 and mon.min_clearance == 2.0 and not mon.contact
    mon.switched(0.5, np.array([True, True]), np.array([2.0, -0.2]))  # on around the vehicle
    assert mon.ambushes == [(0.5, "radar", -0.2)]
    mon.observe(0.5, np.array([1.0, 0.0, 0.0]), np.array([2.0, -0.2]))
    assert not mon.contact and mon.min_clearance == 2.0  # excused while inside
    mon.observe(0.6, np.array([1.0, 0.0, 0.0]), np.array([2.0, 0.5]))  # clear of it once
    mon.observe(0.7, np.array([1.0, 0.0, 0.0]), np.array([2.0, -0.1]))  # back in: a collision
    assert mon.contact and mon.min_clearance_to == "radar" and mon.min_clearance == pytest.approx(-0.1)


def test_monitor_excuses_entering_an_ambush_just_outside_within_the_reaction_time_only():
    """A radar on 0.6 m ahead is entered before the vehicle can react (popup 3007): still the
    ambush; entering it after the reaction time, or again after leaving it, is a collision."""
    for late, contact in ((0.3, False), (0.9, True)):
        mon = FlightMonitor(("radar",), np.array([False]), np.zeros(3), reach=3.0, reaction=0.6)
        mon.switched(1.0, np.array([True]), np.array([0.6]))
        for t in np.arange(1.0, 1.0 + late - 1e-9, 0.1):  # outside, closing in
            mon.observe(float(t), np.zeros(3), np.array([0.6]))
        mon.observe(1.0 + late, np.zeros(3), np.array([-0.2]))
        assert mon.contact is contact and len(mon.ambushes) == 1
    mon = FlightMonitor(("radar",), np.array([False]), np.zeros(3), reach=3.0, reaction=0.6)
    mon.switched(1.0, np.array([True]), np.array([0.6]))
    mon.observe(1.3, np.zeros(3), np.array([-0.2]))  # in within the reaction time: the ambush
    mon.observe(2.0, np.zeros(3), np.array([0.1]))  # out after it
    assert not mon.contact
    mon.observe(2.1, np.zeros(3), np.array([-0.1]))  # back in: a collision
    assert mon.contact and mon.min_clearance == pytest.approx(-0.1)


def test_monitor_radar_switching_on_beyond_reach_is_no_ambush_and_counts_at_once():
    mon = FlightMonitor(("radar",), np.array([False]), np.zeros(3), reach=1.0, reaction=0.6)
    mon.switched(2.0, np.array([True]), np.array([1.5]))
    mon.observe(2.0, np.zeros(3), np.array([-0.01]))
    assert mon.ambushes == [] and mon.contact


def test_monitor_counts_reaching_the_floor_as_a_collision_with_the_ground():
    mon = FlightMonitor(("box",), np.array([True]), np.array([0.0, 0.0, 2.0]), reach=1.0, floor=0.25)
    mon.observe(0.0, np.array([0.0, 0.0, 0.3]), np.array([5.0]))
    assert not mon.contact and mon.min_clearance == 5.0  # near the ground is no clearance to it
    mon.observe(0.1, np.array([0.0, 0.0, 0.2]), np.array([5.0]))
    assert mon.contact and mon.min_clearance_to == "ground" and mon.min_clearance == pytest.approx(-0.05)


@pytest.mark.parametrize("kw, what", [({"reach": -1.0}, "reach"), ({"active": np.ones(3, bool)}, "active"),
                                      ({"floor": float("nan")}, "floor"), ({"floor": -1.0}, "floor"),
                                      ({"reaction": -0.1}, "reaction"), ({"reaction": float("inf")}, "reaction")])
def test_monitor_refuses_bad_arguments(kw, what):
    args = {"names": ("a", "b"), "active": np.ones(2, bool), "position": np.zeros(3), "reach": 1.0} | kw
    with pytest.raises(ValueError, match=what):
        FlightMonitor(**args)


# -- the log writer, the frame clock, the velocity hold --------------------------------
def test_log_writer_grows_by_chunks_and_trims_to_what_was_written():
    w = LogWriter(("a", "b"), max_samples=25, chunk=10)
    assert len(w.log.t) == 10
    for k in range(23):
        w.append(k * 0.1, np.full(3, k), np.zeros(3), np.ones(3), np.array([k, np.inf]))
        assert len(w.log.t) == min(25, 10 * (k // 10 + 1))
    assert w.flown.shape == (23, 3) and w.flown[-1, 0] == 22
    log = w.finish()
    assert log.position.shape == (23, 3) and log.clearance.shape == (23, 2) and np.isinf(log.clearance[:, 1]).all()
    w2 = LogWriter(("a",), max_samples=1, chunk=10)
    w2.append(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(1))
    with pytest.raises(RuntimeError, match="full"):
        w2.append(0.1, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(1))
    with pytest.raises(ValueError, match="chunk"):
        LogWriter(("a",), max_samples=5, chunk=0)


@pytest.mark.parametrize("fps", [1, 7, 24, 48])
def test_frame_clock_gives_fps_frames_per_simulated_second(fps):
    clock = FrameClock(fps)
    due = [k for k in range(1, 10 * 48 + 1) if clock.due(k / 48)]  # 10 s at the control rate
    assert abs(len(due) - 10 * fps) <= 1  # one at t = 0 (the first sample) and at each 1 / fps
    assert due[0] == 1
    gaps = np.diff(due) / 48
    assert gaps.max() <= 1 / fps + 1 / 48 + 1e-9 and gaps.min() >= 1 / fps - 1 / 48 - 1e-9


@pytest.mark.parametrize("bad", [0, -3, 2.5, True])
def test_frame_clock_refuses_bad_rates(bad):
    with pytest.raises(ValueError, match="fps"):
        FrameClock(bad)


def test_velocity_hold_limits_the_horizontal_acceleration_and_holds_altitude():
    hold = VelocityHold(gain=4.0, max_accel=3.0, kp=2.0, kd=1.0, drag_per_mass=0.0, altitude=5.0)
    out = hold.command(np.array([0.0, 0.0, 4.0]), np.zeros(3), np.array([10.0, 0.0]), np.zeros(3))
    assert math.hypot(out[0], out[1]) == pytest.approx(3.0) and out[0] > 0
    assert out[2] == pytest.approx(2.0)  # kp x 1 m below
    with pytest.raises(ValueError, match="gain"):
        VelocityHold(gain=float("nan"), max_accel=3.0, kp=2.0, kd=1.0, drag_per_mass=0.0, altitude=5.0)


def test_reset_with_a_bad_seed_is_refused_and_keeps_the_flight():
    with Mission(load("static"), seed=SEEDS[0]) as m:
        flight = Flight(m, max_time=1.0)
        for bad in (-1, 2.5, True):
            with pytest.raises(ValueError, match="seed"):
                flight.reset(bad)
        assert flight.mission is m and m.client.isConnected()
        assert stepped(flight)[0].outcome == "timeout"
