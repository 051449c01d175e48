"""Scenarios drawn from the seed (worlds/scenario.py), their replay, and the log's clearances."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from sim import run
from sim.flight import Mission
from worlds import available, load
from worlds.scenario import describe, draw, streams
from worlds.spec import endpoint_problem, pops_up_on_route

#: Seeds from a wide range (the arena's 1000-1099 stay unused by tests).
SEEDS = [int(s) for s in np.random.default_rng(20261215).integers(2000, 2**31 - 1, 20)]


@pytest.mark.parametrize("world", available())
def test_same_seed_same_scenario(world):
    spec = load(world)
    for s in SEEDS[:5]:
        assert draw(spec, s) == draw(spec, s)
        assert describe(draw(spec, s)) == describe(draw(spec, s))


def test_different_seeds_give_different_threat_schedules():
    spec = load("battlefield")
    schedules = {tuple((r.appear, r.position) for r in draw(spec, s).radars) for s in SEEDS}
    phases = {tuple(m.path.phase for m in draw(spec, s).missiles) for s in SEEDS}
    assert len(schedules) == len(SEEDS) and len(phases) == len(SEEDS)
    popup = load("popup")
    fields = {tuple(r.position for r in draw(popup, s).radars) for s in SEEDS}
    assert len(fields) == len(SEEDS)
    convoy = load("convoy")
    lanes = {tuple(m.path.points[0] + (m.path.speed,) for m in draw(convoy, s).movers) for s in SEEDS}
    assert len(lanes) == len(SEEDS)


@pytest.mark.parametrize("world", available())
def test_drawn_scenarios_stay_within_their_ranges_and_rules(world):
    spec = load(world)
    sc = spec.scenario
    for s in SEEDS:
        d = draw(spec, s)
        assert endpoint_problem(d) == ""
        assert math.dist(d.start, spec.start) <= sc.start_jitter + 1e-9
        assert math.dist(d.goal, spec.goal) <= sc.goal_jitter + 1e-9
        for m0, m1 in zip(spec.missiles + spec.movers, d.missiles + d.movers):
            ratio = m1.path.speed / m0.path.speed
            assert sc.speed_scale[0] - 1e-6 <= ratio <= sc.speed_scale[1] + 1e-6
            assert 0.0 <= m1.path.phase <= m1.path.cycle + 1e-6
        nominal = {r.name: r for r in spec.radars if not r.field}
        for r in d.radars:
            if r.field or r == nominal.get(r.name):
                continue  # field radars follow the field's rule; a nominal fallback is the file's
            assert math.dist(r.position, nominal[r.name].position) <= sc.radar_shift + 1e-6
            assert not pops_up_on_route(r.position, r.radius, r.appear, d.start, d.goal,
                                        spec.vehicle.cruise_speed, sc.keep_clear, sc.route_clearance)


def test_streams_are_independent_and_fixed():
    a = streams(12345)
    assert a[1:] == streams(12345)[1:] and a[1] != a[2]
    assert streams(12346)[1] != a[1]
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError):
            streams(bad)


def test_nominal_flies_the_file_and_seed_draws():
    spec = load("battlefield")
    with Mission(spec, seed=SEEDS[0], nominal=True) as m:
        assert m.spec == spec and m.meta["scenario"] == "nominal"
    with Mission(spec, seed=SEEDS[0]) as m:
        assert m.spec == draw(spec, SEEDS[0]) and m.spec.drawn_seed == SEEDS[0]
    with pytest.raises(ValueError, match="already drawn"):
        draw(draw(spec, 1), 2)


def test_same_seed_same_flight_different_seed_different_flight():
    def positions(seed):
        with Mission(load("convoy"), seed=seed, dropout=0.1) as m:
            return m.run(max_time=8.0)[1].position

    a, b, c = positions(SEEDS[1]), positions(SEEDS[1]), positions(SEEDS[2])
    assert np.array_equal(a, b)
    assert not (a.shape == c.shape and np.allclose(a, c))


def test_replay_flies_the_logged_flight_again(tmp_path, capsys):
    log = tmp_path / "convoy.json"
    argv = ["--world", "convoy", "--seed", str(SEEDS[3]), "--no-video", "--quiet", "--log", str(log),
            "--max-time", "12", "--dropout", "0.1"]
    first = run.main(argv)
    capsys.readouterr()
    data = json.loads(log.read_text())
    assert data["scenario"]["seed"] == SEEDS[3] and data["inputs"]["dropout"] == 0.1
    again = tmp_path / "again.json"
    assert run.main(["--replay", str(log), "--quiet", "--log", str(again)]) == first
    assert "replay matches the log" in capsys.readouterr().out
    replayed = json.loads(again.read_text())
    assert replayed["position"] == data["position"] and replayed["scenario"] == data["scenario"]


@pytest.mark.parametrize("extra, message", [
    (["--seed", "3"], "drop --seed"),
    (["--nominal"], "drop --nominal"),
])
def test_replay_refuses_flags_it_takes_from_the_log(tmp_path, capsys, extra, message):
    log = tmp_path / "s.json"
    assert run.main(["--world", "static", "--no-video", "--quiet", "--log", str(log), "--max-time", "1"]) == 1
    capsys.readouterr()
    assert run.main(["--replay", str(log), "--quiet"] + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_replay_of_a_file_that_is_not_a_log_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"t": []}')
    assert run.main(["--replay", str(bad), "--quiet"]) == 2
    assert "not a flight log" in capsys.readouterr().err


def test_log_clearances_are_null_when_far_never_minus_one(tmp_path):
    log = tmp_path / "b.json"
    run.main(["--world", "battlefield", "--seed", str(SEEDS[4]), "--no-video", "--quiet", "--log", str(log),
              "--max-time", "4"])
    data = json.loads(log.read_text())
    flat = [x for row in data["clearance"] for x in row]
    assert None in flat  # most obstacles are far at any time
    numbers = [x for x in flat if x is not None]
    assert numbers and min(numbers) > 0.0  # below 0 would be contact, and -1 means nothing any more
    assert "null" in data["clearance_note"]


def test_a_world_without_ranges_flies_the_same_threats_on_every_seed():
    spec = load("battlefield")
    fixed = replace(spec, scenario=type(spec.scenario)())
    assert draw(fixed, SEEDS[0]).radars == draw(fixed, SEEDS[1]).radars == spec.radars
