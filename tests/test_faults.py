"""The faults of ``[faults]``: wind and gusts, false cells of the sensor, noise on the state read,
each seeded from the mission seed, and none of them changing a flight while switched off."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import sim.run
from controllers.gains import design_gains
from sim.flight import Flight, Mission
from sim.sensing.sensor import Sensor
from sim.sensing.state_estimate import StateEstimate
from sim.world.scene import Scene
from sim.world.vehicle import CONTROL_HZ, make_world
from sim.world.wind import Wind
from worlds import WorldError, load, loads
from worlds.faults import with_faults
from worlds.scenario import fault_streams, streams

DT = 1.0 / CONTROL_HZ

SCENE = """
[world]
extent = [30.0, 30.0]
cell_size = 1.0
altitude = [2.0, 6.0]
start = [0.3, 0.3]
goal = [29.7, 29.7]
[sensor]
range = 100.0
samples = 3
margin = 0.0
[[box]]
name = "b0"
center = [10.0, 10.0]
size = [6.0, 4.0]
height = 10.0
[[box]]
name = "b1"
center = [20.0, 22.0]
size = [5.0, 7.0]
height = 10.0
[[radar]]
name = "r0"
position = [22.0, 8.0]
radius = 3.0
"""


# -- the wind process --------------------------------------------------------
def test_gusts_have_the_std_and_the_lag_one_autocorrelation_of_the_process():
    sigma, tau, n = 2.0, 0.2, 100_000
    w = Wind(3.0, 30.0, sigma, tau, DT, np.random.default_rng(1))
    xs = np.empty((n, 2))
    for i in range(n):
        xs[i] = w.step()
    g = xs - w.mean
    a = math.exp(-DT / tau)
    # about n (1 - a) / (1 + a) = 5,200 independent samples: the std is good to about 1 %
    np.testing.assert_allclose(g.std(axis=0), sigma, rtol=0.05)
    np.testing.assert_allclose(g.mean(axis=0), 0.0, atol=0.1)
    for axis in range(2):
        r1 = np.corrcoef(g[:-1, axis], g[1:, axis])[0, 1]
        assert abs(r1 - a) < 0.01, (r1, a)
    assert abs(np.corrcoef(g[:, 0], g[:, 1])[0, 1]) < 0.05  # the axes are independent


def test_no_gust_is_the_constant_mean_toward_the_direction():
    w = Wind(5.0, 90.0, 0.0, 2.0, DT, np.random.default_rng(0))
    for _ in range(100):
        v = w.step()
    np.testing.assert_allclose(v, (0.0, 5.0), atol=1e-12)
    assert Wind.of(load("static").faults, DT, np.random.default_rng(0)) is None


def test_bad_wind_settings_are_refused():
    with pytest.raises(ValueError, match="gust_time"):
        Wind(1.0, 0.0, 1.0, 0.0, DT, np.random.default_rng(0))
    with pytest.raises(ValueError, match="speed"):
        Wind(-1.0, 0.0, 1.0, 1.0, DT, np.random.default_rng(0))


def _hover(wind: Wind | None, seconds: float):
    """(x positions (m), one per period; kp (1/s^2); the vehicle) of a vehicle holding (0, 0, 2) under the
    mission's own PD loop."""
    client, v = make_world((0.0, 0.0, 2.0), wind=wind)
    try:
        gains = design_gains(2.0, 1.0, v.mass, v.drag, CONTROL_HZ)
        pid = gains.make_pid(6.0)
        hold, ff, xs = np.array([0.0, 0.0, 2.0]), np.zeros(3), []
        for _ in range(int(seconds * CONTROL_HZ)):
            pos, _vel = v.read_state()
            v.step(pid.update(hold, pos, np.zeros(3), ff))
            xs.append(v.read_state()[0][0])
        return np.array(xs), gains.kp, v
    finally:
        client.disconnect()


def test_a_hovering_vehicle_drifts_downwind_and_the_loop_holds_it_at_the_offset_the_drag_predicts():
    xs, kp, v = _hover(Wind(4.0, 0.0, 0.0, 2.0, DT, np.random.default_rng(0)), 8.0)
    still, _, _ = _hover(None, 2.0)
    assert np.abs(still).max() < 1e-6  # still air: it stays put
    assert xs[CONTROL_HZ // 2] > 0.05  # pushed downwind (+x) within half a second
    # The PD loop does not know the wind: it settles where its spring balances the wind's b w.
    offset = v.drag * 4.0 / (v.mass * kp)
    assert xs.max() < 1.2 * offset  # no run-away
    np.testing.assert_allclose(xs[-CONTROL_HZ:], offset, rtol=0.03)


# -- flights in wind --------------------------------------------------------
def _fly(spec, seed: int = 3, max_time: float | None = None, planner: str = "astar"):
    with Mission(spec, planner=planner, seed=seed) as m:
        return m.run(max_time)


def test_a_flight_in_a_steady_4_m_s_wind_arrives_and_a_gusty_one_flies_the_same_twice():
    spec = load("static")
    result, _ = _fly(with_faults(spec, {"wind_speed": 4.0, "wind_direction": 135.0}))
    assert result.arrived, result.reason
    gusty = with_faults(spec, {"wind_speed": 2.0, "gust": 1.0})
    (r1, log1), (r2, log2) = _fly(gusty, max_time=6.0), _fly(gusty, max_time=6.0)
    np.testing.assert_array_equal(log1.position, log2.position)
    _, calm = _fly(spec, max_time=6.0)
    n = min(len(calm.position), len(log1.position))
    assert np.abs(calm.position[:n] - log1.position[:n]).max() > 0.05  # the wind moved it


# -- the sensor's false cells ---------------------------------------------------
def _truth(inflation: float | None = None) -> np.ndarray:
    """The scene's occupancy read without noise."""
    with Scene(loads(SCENE)) as scene:
        return Sensor(scene, inflation=inflation).scan_full().occupied.copy()


def test_false_cells_come_at_their_rates_fresh_each_scan():
    p_on, p_off, scans = 0.1, 0.3, 20
    truth = _truth(0.0)
    noisy = with_faults(loads(SCENE), {"false_occupied": p_on, "false_free": p_off})
    with Scene(noisy) as scene:
        s = Sensor(scene, inflation=0.0, noise_rng=np.random.default_rng(5))
        on = off = 0
        last = None
        for _ in range(scans):
            seen = s.scan_full().occupied
            on += int((seen & ~truth).sum())
            off += int((~seen & truth).sum())
            if last is not None:
                assert (seen != last).any()  # drawn afresh, not cached with the still bodies' rays
            last = seen.copy()
    assert truth.sum() > 40  # the boxes and the radar were seen
    for count, n, p in ((on, int((~truth).sum()) * scans, p_on), (off, int(truth.sum()) * scans, p_off)):
        sd = math.sqrt(n * p * (1 - p))
        assert abs(count - n * p) < 4.5 * sd, (count, n * p, sd)


def test_false_cells_reach_the_planners_grid_and_the_opaque_view_alike():
    truth, truth_inflated = _truth(0.0), _truth()
    with Scene(with_faults(loads(SCENE), {"false_occupied": 0.05})) as scene:
        s = Sensor(scene, noise_rng=np.random.default_rng(2))
        s.scan_full()
        invented = s.raw & ~truth
        assert invented.sum() == s.false_cells[0] > 0
        assert s.raw_opaque[invented].all()  # the tracker's view has them too
        assert s.occupied[invented].all() and (s.occupied & ~truth_inflated).sum() > invented.sum()  # grown


# -- state noise -------------------------------------------------------------------
def test_the_follower_reads_the_noisy_state_and_the_books_keep_the_truth():
    spec = with_faults(load("static"), {"position_noise": 0.3, "velocity_noise": 0.2})
    with Mission(spec, planner="astar", seed=3) as m:
        seen, truth = [], []
        setpoint = m.autopilot.setpoint

        def spy(position, velocity):
            seen.append(np.concatenate([position, velocity]))
            truth.append(np.concatenate(m.vehicle.read_state()))
            return setpoint(position, velocity)

        m.autopilot.setpoint = spy
        flight = Flight(m, max_time=4.0)
        flown = []
        while not flight.step():
            flown.append(m.vehicle.position)
        log = flight.log
    err = np.array(seen) - np.array(truth)
    np.testing.assert_allclose(err[:, :3].std(axis=0), 0.3, rtol=0.2)
    np.testing.assert_allclose(err[:, 3:].std(axis=0), 0.2, rtol=0.2)
    # the log's flown track (and the monitor, which reads the same state) is the truth
    np.testing.assert_array_equal(np.asarray(log.position)[:len(flown)], np.array(flown))


def test_state_estimate_without_noise_is_none_and_its_draws_are_seeded():
    assert StateEstimate.of(load("static").faults, np.random.default_rng(0)) is None
    a = StateEstimate(0.5, 0.1, np.random.default_rng(4))
    b = StateEstimate(0.5, 0.1, np.random.default_rng(4))
    pa, va = a.update(np.ones(3), np.zeros(3))
    pb, vb = b.update(np.ones(3), np.zeros(3))
    np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(va, vb)
    assert (pa != 1.0).all()


# -- seeding and the defaults --------------------------------------------------------
def test_fault_streams_leave_the_flights_streams_alone():
    scen, plan, sens = np.random.SeedSequence(7).spawn(3)
    got = streams(7)
    assert got[1] == int(plan.generate_state(2, np.uint64)[0] >> np.uint64(1))
    assert got[2] == int(sens.generate_state(2, np.uint64)[0] >> np.uint64(1))
    assert got[0].entropy == scen.entropy and got[0].spawn_key == scen.spawn_key
    a, b = fault_streams(7), fault_streams(7)
    assert a.wind.random() == b.wind.random() and a.sensor.random() != fault_streams(8).sensor.random()


def test_faults_switched_off_fly_the_flight_without_faults():
    spec = load("static")
    off = with_faults(spec, {"wind_direction": 90.0, "gust_time": 5.0})  # settings of nothing switched on
    assert off.faults != spec.faults and not off.faults.any
    with Mission(off, planner="astar", seed=3) as m:
        assert m.vehicle.wind is None and m.estimate is None and not m.sensor._noisy
    (r1, l1), (r2, l2) = _fly(spec, max_time=6.0), _fly(off, max_time=6.0)
    np.testing.assert_array_equal(l1.position, l2.position)
    np.testing.assert_array_equal(l1.setpoint, l2.setpoint)


def test_with_faults_checks_each_key():
    spec = load("static")
    with pytest.raises(WorldError, match="did you mean 'wind_speed'"):
        with_faults(spec, {"wind_sped": 3.0})
    with pytest.raises(WorldError, match="'false_free'"):
        with_faults(spec, {"false_free": 0.9})
    assert with_faults(spec, {}) is spec


# -- the command line and the replay -------------------------------------------------
@pytest.mark.parametrize("flag, value", [("--wind", "31"), ("--gust", "-1"), ("--sensor-noise", "x"),
                                         ("--state-noise", "nan"), ("--wind-direction", "400")])
def test_bad_fault_flags_are_one_line_and_exit_2(capsys, flag, value, tmp_path):
    assert sim.run.main(["--world", "static", flag, value, "--no-video", "--log", str(tmp_path / "a.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {flag} must be a number in") and "\n" not in err


def test_a_logged_faulty_flight_replays_the_same(capsys, tmp_path):
    log = tmp_path / "f.json"
    rc = sim.run.main(["--world", "static", "--seed", "3", "--planner", "astar", "--no-video", "--quiet",
                       "--max-time", "3", "--wind", "3", "--gust", "1", "--sensor-noise", "0.01",
                       "--state-noise", "0.1", "--velocity-noise", "0.05", "--log", str(log)])
    assert rc in (0, 1)
    faults = json.loads(log.read_text())["inputs"]["faults"]
    assert faults["wind_speed"] == 3.0 and faults["false_free"] == 0.01 and faults["velocity_noise"] == 0.05
    assert faults["position_noise"] == 0.1
    capsys.readouterr()
    sim.run.main(["--replay", str(log), "--quiet"])
    assert "replay matches the log" in capsys.readouterr().out
    assert sim.run.main(["--replay", str(log), "--wind", "2"]) == 2
    assert "drop --wind" in capsys.readouterr().err
    data = json.loads(log.read_text())
    data["inputs"]["faults"]["gust"] = 99.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert sim.run.main(["--replay", str(bad), "--quiet"]) == 2
    assert "inputs: [faults]: key 'gust'" in capsys.readouterr().err


def test_flight_env_takes_faults_checked():
    pytest.importorskip("gymnasium")
    from sim.env import FlightEnv

    with pytest.raises(ValueError, match="did you mean 'gust'"):
        FlightEnv("static", faults={"gusts": 1.0})
    env = FlightEnv("static", faults={"wind_speed": 2.0, "position_noise": 0.1})
    try:
        m = env.flight.mission
        assert m.vehicle.wind is not None and m.estimate is not None
        env.reset(seed=4)
        assert env.flight.mission.vehicle.wind is not None  # kept across resets
    finally:
        env.close()
