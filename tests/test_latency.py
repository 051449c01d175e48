"""The world does not wait for the planner: a replan's result flown after its cost (sim/decide/latency.py)."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest

from planning.api import PLANNERS, planner_class
from planning.grid import Grid
from sim.decide.latency import Latency, ahead
from sim.flight import Flight, Mission
from worlds import load


def test_delay_by_mode():
    assert Latency("none", 5.0, 1e-3).delay(1000, 2.0) == 0.0
    assert Latency("model", 2.0, 1e-3).delay(1000, 99.0) == pytest.approx(2.0)
    assert Latency("wall", 3.0).delay(1e9, 0.25) == pytest.approx(0.75)
    assert not Latency("model", 0.0).waits and Latency("model", 0.0).delay(1e6, 1.0) == 0.0


@pytest.mark.parametrize("kw, needle", [
    (dict(mode="fast"), "latency must be one of none, model, wall"),
    (dict(scale=-1.0), "scale must be a non-negative"),
    (dict(scale=math.nan), "scale must be a non-negative"),
    (dict(work_seconds=True), "work_seconds must be"),
])
def test_bad_latency_is_refused(kw, needle):
    with pytest.raises(ValueError, match=needle):
        Latency(**kw)


def test_ahead_walks_the_path_flown():
    wp = np.array([[0.0, 0.0, 5.0], [10.0, 0.0, 5.0], [10.0, 10.0, 5.0]])
    here = np.array([1.0, 0.5, 5.0])
    assert np.allclose(ahead(here, wp, 2.0, 3.0), [5.0, 0.0, 5.0])
    assert np.allclose(ahead(here, wp, 8.0, 7.0), [10.0, 5.0, 5.0])  # round the corner
    assert np.allclose(ahead(here, wp, 8.0, 100.0), [10.0, 10.0, 5.0])  # no further than its end
    assert np.allclose(ahead(here, None, 0.0, 3.0), here) and np.allclose(ahead(here, wp, 2.0, 0.0), here)


def test_every_planner_counts_its_work():
    grid = Grid(np.zeros((12, 12), dtype=bool))
    for name in PLANNERS:
        cls = planner_class(name)
        assert cls.work_unit and 0 < cls.work_seconds < 1.0, name
        p = cls(seed=1)
        p.reset(grid, (0, 0), (11, 11))
        p.iterate()
        first = p.work_done
        p.iterate()
        assert first > 0 and p.work_done > first, name
    a = planner_class("astar")(seed=0)
    a.reset(grid.with_occupied(np.eye(12, k=4, dtype=bool)), (0, 0), (11, 11))
    a.iterate()
    assert a.work_done == 144 - 8  # the free cells bound a search


def test_a_planner_declaring_no_cost_is_refused():
    from planning.api import Planner

    with pytest.raises(TypeError, match="work_seconds must be positive"):
        type("Free", (Planner,), {"work_seconds": 0.0, "_reset": lambda s: None, "_iterate": lambda s: None})


def _fly(world: str, planner: str, seed: int, **kw) -> tuple:
    with Mission(load(world), planner=planner, seed=seed, dropout=0.1, **kw) as m:
        res, log = m.run()
    return res, log


def test_model_latency_flies_the_same_flight_twice_and_waits_for_each_result():
    kw = dict(latency="model", latency_scale=3000.0)
    a, la = _fly("convoy", "pdaco", 4, **kw)
    b, lb = _fly("convoy", "pdaco", 4, **kw)
    assert np.array_equal(la.position, lb.position) and a.outcome == b.outcome
    delays = np.array([r.delay for r in la.replans])
    assert (delays > 0).all() and delays.max() > 0.5  # 3000 x a colony's ~2 ms
    # Until the first result is flown the vehicle hovers where it started.
    first = la.replans[0].delay
    early = np.asarray(la.t) < first - 1e-6
    assert early.any()
    assert np.linalg.norm(np.asarray(la.position)[early, :2] - np.asarray(la.position)[0, :2], axis=1).max() < 0.05
    # No two results overlap: the planner is busy until its result is flown.
    t0 = np.array([r.t for r in la.replans])
    assert np.all(t0[1:] >= t0[:-1] + delays[:-1] - 1e-6)
    assert a.min_clearance > 0  # the shield flew the waits


def test_zero_scale_and_none_fly_as_before():
    ref, lref = _fly("static", "astar", 2)
    for kw in (dict(latency="model", latency_scale=0.0), dict(latency="none", latency_scale=50.0)):
        res, log = _fly("static", "astar", 2, **kw)
        assert np.array_equal(log.position, lref.position) and res.outcome == ref.outcome
        assert all(r.delay == 0 for r in log.replans)


def test_the_planner_plans_from_where_the_vehicle_will_be():
    mission = Mission(load("battlefield"), planner="astar", seed=3, latency="model", latency_scale=5000.0)
    try:
        flight = Flight(mission, max_time=12.0)
        starts = []
        while not flight.step():
            pending = mission.cycle.pending
            if pending is not None and (not starts or starts[-1][0] != pending.t):
                starts.append((pending.t, pending.start, pending.ready))
        _, log = flight.result()
    finally:
        mission.close()
    frame = mission.grid_frame
    t = np.asarray(log.t)
    pos = np.asarray(log.position)
    later = [s for s in starts[2:] if s[2] < t[-1]]
    assert later
    # The start cells lie nearer, on the whole, where the vehicle was when each result was flown
    # than where it was when the planner started.
    to_plan, to_ready = [], []
    for t_plan, cell, ready in later:
        c = np.asarray(frame.cell_to_world(cell))
        to_plan.append(np.linalg.norm(c - pos[np.searchsorted(t, t_plan), :2]))
        to_ready.append(np.linalg.norm(c - pos[min(np.searchsorted(t, ready), len(t) - 1), :2]))
    assert np.mean(to_ready) < 0.75 * np.mean(to_plan)


def test_world_file_sets_the_latency(tmp_path):
    text = (load("static").source and open(load("static").source).read())
    path = tmp_path / "slow.toml"
    path.write_text(text.replace("[mission]", "[mission]\nlatency = \"model\"\nlatency_scale = 2000.0", 1))
    with Mission(load(path), planner="astar", seed=1) as m:
        assert m.latency == Latency("model", 2000.0, planner_class("astar").work_seconds)
        assert m.meta["inputs"]["latency"] == "model" and m.meta["inputs"]["latency_scale"] == 2000.0


def test_run_id_keeps_old_flights_and_names_the_latency():
    from benchmarks.runner.flight_task import FlightRun

    old = FlightRun.make("static", "astar", 1, 0.1)
    assert old.latency == "none" and FlightRun(**{**old.__dict__, "latency_scale": 7.0}).run_id == old.run_id
    model = FlightRun.make("static", "astar", 1, 0.1, latency="model", latency_scale=10.0)
    assert model.run_id != old.run_id
    assert FlightRun(**{**model.__dict__, "latency_scale": 20.0}).run_id != model.run_id


def test_model_latency_flies_the_same_in_this_process_and_in_two_workers(tmp_path):
    from benchmarks.arena import expand, run_arena

    flights = expand(["static"], ["astar", "pdaco"], [1, 2], 0.1, latency="model", latency_scale=20000.0)
    inline = run_arena(flights, tmp_path / "inline.db", executor="inline", progress=False)
    pool = run_arena(flights, tmp_path / "pool.db", jobs=2, executor="local", progress=False)
    keys = ("outcome", "flight_time", "distance", "min_clearance", "replans", "evades")
    assert [[r[k] for k in keys] for r in inline] == [[r[k] for k in keys] for r in pool]
    assert all(f.latency == "model" and f.latency_scale == 20000.0 for f in flights)


def test_the_gymnasium_env_takes_the_latency():
    pytest.importorskip("gymnasium")
    from sim.env import FlightEnv

    env = FlightEnv("static", planner="astar", latency="model", latency_scale=1e5)
    try:
        assert env.flight.mission.latency.mode == "model" and env.flight.mission.latency.scale == 1e5
        env.reset(seed=2)
        for _ in range(10):
            env.step(np.zeros(2))
        assert env.flight.mission.cycle.pending is not None  # its first plan still on its way
    finally:
        env.close()
    for bad in (dict(latency="soon"), dict(latency_scale=-1.0)):
        with pytest.raises(ValueError):
            FlightEnv("static", **bad)


def test_a_logged_latency_flight_replays_the_same_and_bad_latency_is_refused(capsys, tmp_path):
    import json

    import sim.run

    log = tmp_path / "l.json"
    rc = sim.run.main(["--world", "static", "--seed", "3", "--planner", "astar", "--no-video", "--quiet",
                       "--max-time", "6", "--latency", "model", "--latency-scale", "50000", "--log", str(log)])
    assert rc in (0, 1)
    data = json.loads(log.read_text())
    assert data["inputs"]["latency"] == "model" and data["inputs"]["latency_scale"] == 50000.0
    assert any(r["delay"] > 0 for r in data["replans"])
    capsys.readouterr()
    sim.run.main(["--replay", str(log), "--quiet"])
    assert "replay matches the log" in capsys.readouterr().out
    assert sim.run.main(["--replay", str(log), "--latency", "none"]) == 2
    assert "drop --latency" in capsys.readouterr().err
    data["inputs"]["latency"] = "later"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert sim.run.main(["--replay", str(bad), "--quiet"]) == 2
    assert "key 'latency' must be one of none, model, wall" in capsys.readouterr().err
    for flags, needle in ((["--latency", "soon"], "invalid choice"), (["--latency-scale", "-2"], "--latency-scale")):
        with pytest.raises(SystemExit) if flags[0] == "--latency" else contextlib.nullcontext():  # argparse exits 2
            rc = sim.run.main(["--world", "static", "--no-video", "--quiet", *flags])
            assert rc == 2
        assert needle in capsys.readouterr().err



def test_wall_latency_waits_the_measured_time_times_the_scale():
    res, log = _fly("static", "astar", 5, latency="wall", latency_scale=2000.0)
    dt = 1.0 / 48
    waited = [(r.delay, r.seconds * 2000.0) for r in log.replans if r.iterations]
    assert waited and all(w >= cost - 1e-3 and w <= cost + dt + 1e-3 for w, cost in waited)  # flown at the next step
    assert res.outcome in ("arrived", "timeout", "collision")
