"""Generated towns (worlds/town.py, worlds/generate.py) and their difficulty metrics (worlds/difficulty.py)."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from worlds import generate as cli
from worlds import raster
from worlds.difficulty import measure, shortest_path
from worlds.reader import WorldError
from worlds.spec import loads
from worlds.town import TownError, TownSettings, generate

DEFAULT = TownSettings()
DENSE = TownSettings(density=1.0)
FAST = TownSettings(missiles=8, movers=6, nofly=4, radars=8, threat_speed=3.0)
NARROW = TownSettings(street_width=3.0, block_pitch=9.0, alley_share=0.0, density=1.0)
EXTREME = TownSettings(density=1.0, street_width=3.0, missiles=8, movers=6, nofly=4, radars=8, threat_speed=3.0)


def _attempts(text: str) -> int:
    return int(re.search(r"attempts = (\d+)", text).group(1))


def _recheck(spec) -> None:
    """Reachable at every time on a step other than the generator's (half of it, offset)."""
    step = raster.check_step(spec) / 2.0
    times = np.arange(step / 2, spec.mission.time_limit, step)
    assert raster.blocked_times(spec, times, spec.vehicle.radius + 0.25).size == 0, spec.name


def test_the_same_settings_and_seed_give_the_same_text_and_seeds_differ():
    a, b = generate(DEFAULT, 5), generate(TownSettings(), 5)
    assert a == b
    assert generate(DEFAULT, 6) != a
    assert generate(DENSE, 5) != a
    assert "seed = 5" in a and "density = 0.6" in a and "path_ratio" in a


@pytest.mark.parametrize("settings, seeds", [(DEFAULT, range(50)), (DENSE, range(50, 70)),
                                             (FAST, range(80, 90)), (NARROW, range(100, 115)),
                                             (EXTREME, range(120, 125))])
def test_generated_towns_load_and_stay_solvable_at_every_time(settings, seeds):
    for seed in seeds:
        text = generate(settings, seed)
        spec = loads(text, source=f"town_{seed}.toml")
        assert spec.name == f"town_{seed}" and spec.scenario == type(spec.scenario)()
        _recheck(spec)
        speeds = [x.path.speed for x in (*spec.missiles, *spec.movers, *spec.nofly)]
        assert spec.tracks.speed_bound >= max(speeds, default=0.0)
        assert spec.tracks.speed_bound >= 5.0
        for r in spec.radars:  # the radar_field rule: 10 m from start and goal
            assert min(math.dist(r.position, spec.start), math.dist(r.position, spec.goal)) - r.radius >= 10.0


def test_threat_rasters_agree_with_the_specs_footprint_distance():
    spec = loads(generate(FAST, 3))
    x, y = raster.centres(spec)
    for t in (2.6, 11.3):
        occ = raster.threat_occupancy(spec, np.array([t]), 0.5)[0]
        ref = np.zeros(spec.shape, dtype=bool)
        for th in spec.threats:
            ref |= np.vectorize(lambda px, py: th.footprint_distance((px, py), t) <= 0.5)(x, y)
        assert np.array_equal(occ, ref)


def test_speeds_follow_threat_speed_and_the_bound_covers_them():
    spec = loads(generate(TownSettings(threat_speed=20.0, missiles=4), 1))
    speeds = [x.path.speed for x in (*spec.missiles, *spec.movers, *spec.nofly)]
    assert all(0.75 * 100 - 1e-9 <= v <= 1.25 * 100 + 1e-9 for v in speeds)
    assert spec.tracks.speed_bound >= 1.05 * max(speeds) - 1e-6


def test_an_open_town_without_threats_is_straight_and_unexposed():
    empty = TownSettings(density=0.0, missiles=0, movers=0, radars=0, nofly=0)
    m = measure(loads(generate(empty, 0)))
    assert m["density"] == 0.0 and m["exposure"] == 0.0
    assert 1.0 <= m["path_ratio"] <= 1.0824 + 1e-9
    assert m["tortuosity"] == pytest.approx(0.0, abs=1e-9)


def test_denser_towns_have_longer_paths_on_average_and_gaps_no_narrower_than_streets():
    quiet = dict(missiles=0, movers=0, radars=0, nofly=0, alley_share=0.0)
    ratios = {}
    for d in (0.2, 0.6, 1.0):
        ms = [measure(loads(generate(TownSettings(density=d, **quiet), s))) for s in range(8)]
        ratios[d] = np.mean([m["path_ratio"] for m in ms])
        assert all(m["narrowest_gap"] >= 6.0 - 1.0 for m in ms)
    assert ratios[0.2] <= ratios[0.6] <= ratios[1.0]


def test_a_threat_on_the_route_counts_as_exposure():
    m = measure(loads(generate(TownSettings(movers=6, density=1.0), 2)))
    assert 0.0 < m["exposure"] <= 1.0


def test_shortest_path_respects_the_corner_rule():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[0, 1] = blocked[1, 0] = True
    assert shortest_path(blocked, (0, 0), (2, 2)) is None  # the only way out cuts a corner


@pytest.mark.parametrize("change, words", [
    ({"densty": 0.5}, "unknown key 'densty'; did you mean 'density'?"),
    ({"density": 1.5}, "key 'density' must lie in [0, 1]"),
    ({"street_width": 2.0}, "key 'street_width' must lie in [3, 50]"),
    ({"block_pitch": 8.0}, "block_pitch"),
    ({"latency": "fast"}, "key 'latency' must be one of none, model, wall"),
])
def test_settings_are_checked_where_they_enter(change, words):
    with pytest.raises(WorldError, match=re.escape(words)):
        TownSettings.from_mapping(change)


def test_settings_made_directly_are_checked_too():
    with pytest.raises(WorldError, match="must be whole metres"):
        replace(DEFAULT, extent=(60.5, 60.0))


def test_impossible_settings_raise_a_clear_error():
    blocked = TownSettings(street_width=3.0, block_pitch=7.0, density=1.0, alley_share=0.0, nofly=30,
                           nofly_radius=(3.0, 3.0))
    with pytest.raises(TownError, match="no solvable town in 50 draws"):
        generate(blocked, 0)


def _cli(capsys, *argv):
    rc = cli.main(list(argv))
    err = capsys.readouterr().err
    return rc, err


@pytest.mark.parametrize("argv, words", [
    (["--seed", "1", "--set", "densty=0.5", "--metrics"], "unknown key 'densty'"),
    (["--seed", "1", "--set", "density=2", "--metrics"], "must lie in [0, 1]"),
    (["--seeds", "4-2", "--metrics"], "seeds 4-2"),
    (["--seed", "1"], "give --out"),
])
def test_cli_refuses_bad_input_with_one_line(capsys, argv, words):
    rc, err = _cli(capsys, *argv)
    assert rc == 2 and words in err and err.count("\n") == 1


def test_cli_refuses_a_folder_as_the_file_target_before_the_work(capsys, tmp_path):
    rc, err = _cli(capsys, "--seed", "1", "--out", str(tmp_path))
    assert rc == 2 and "not a regular file" in err and err.count("\n") == 1
    (tmp_path / "town_3.toml").mkdir()
    rc, err = _cli(capsys, "--seeds", "2-3", "--out", str(tmp_path))
    assert rc == 2 and not (tmp_path / "town_2.toml").exists()  # checked before any world was written


def test_cli_writes_one_file_or_a_folder_of_them(capsys, tmp_path):
    target = tmp_path / "one.toml"
    target.write_text("old")
    assert cli.main(["--seed", "4", "--set", "movers=1", "--out", str(target)]) == 0
    assert target.read_text() == generate(TownSettings(movers=1), 4)
    settings = tmp_path / "hard.toml"
    settings.write_text("density = 1.0\nlatency = 'model'\n")
    assert cli.main(["--seeds", "0-1", "--settings", str(settings), "--out", str(tmp_path / "many"),
                     "--metrics"]) == 0
    out = capsys.readouterr().out
    assert "path_ratio" in out and len(out.strip().splitlines()) == 3
    spec = loads((tmp_path / "many" / "town_1.toml").read_text())
    assert spec.mission.latency == "model" and spec.name == "town_1"
    assert sorted(p.name for p in (tmp_path / "many").iterdir()) == ["town_0.toml", "town_1.toml"]


def test_a_flight_on_a_generated_town_arrives_without_contact():
    from sim.flight import Mission

    spec = loads(generate(DEFAULT, 0), source="town_0.toml")
    with Mission(spec, planner="astar", seed=0) as mission:
        result, _ = mission.run()
    assert result.outcome == "arrived", result.reason
    assert result.min_clearance > 0.0


def test_the_generator_reference_is_current():
    from worlds import town_doc

    assert town_doc.main(["--check"]) == 0, "run python -m worlds.town_doc"
