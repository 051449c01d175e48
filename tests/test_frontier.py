"""The frontier: generated towns along axes, flown by planners, summarised with intervals and breaking points."""

from __future__ import annotations

import sqlite3

import pytest

from benchmarks import frontier
from benchmarks.frontier_axes import AXES, BASE, axis, parse_levels, settings_for
from benchmarks.frontier_summary import BREAK_ARRIVAL, breaking_points, curves, first_failures, tables
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.flight_task import FlightRun
from worlds.town import TownSettings


def test_every_axis_moves_the_town_it_says():
    assert set(AXES) >= {"threat-speed", "density", "latency", "dropout", "wind"}
    for ax in AXES.values():
        assert ax.unit and ax.doc and list(ax.levels) == sorted(ax.levels) and ax.base < ax.levels[0]
        for level in (ax.base,) + ax.levels:
            TownSettings.from_mapping(settings_for({ax.name: level}))  # every level is a valid town
    assert settings_for({}) == dict(BASE)
    assert settings_for({"latency": 1000.0})["latency_scale"] == 1000.0
    assert settings_for({"latency": 0.0})["latency"] == "none"
    assert settings_for({"wind": 8.0})["gust"] == pytest.approx(2.0)


@pytest.mark.parametrize("text, needle", [
    ("1,x", "numbers separated by commas"), ("", "no level"), ("2,1", "increasing"), ("1,1", "once"),
    ("9", "outside the threat-speed axis's range"), ("nan", "outside"),
])
def test_bad_levels_are_refused(text, needle):
    with pytest.raises(RunnerError, match=needle):
        parse_levels(axis("threat-speed"), text)


def test_points_walk_one_axis_or_a_grid():
    assert frontier.points([("density", (0.8, 1.0))]) == [{}, {"density": 0.8}, {"density": 1.0}]
    grid = frontier.points([("threat-speed", (1.0, 1.5)), ("latency", (1000.0,))], with_base=False)
    assert grid == [{"threat-speed": 1.0, "latency": 1000.0}, {"threat-speed": 1.5, "latency": 1000.0}]


def test_flights_are_labelled_but_keyed_by_what_they_fly(tmp_path):
    pts = frontier.points([("threat-speed", (1.5,))])
    flights = frontier.expand(pts, ["astar", "pdaco"], [3, 4], tmp_path)
    assert [(f.seed, f.axis, f.planner) for f in flights[:4]] == [
        (3, "base", "astar"), (3, "base", "pdaco"), (3, "threat-speed", "astar"), (3, "threat-speed", "pdaco")]
    f = flights[2]
    assert f.level == 1.5 and f.dropout == BASE["dropout"] and "path_ratio" in f.metrics
    plain = FlightRun(**{k: v for k, v in f.__dict__.items() if k in FlightRun.__dataclass_fields__})
    assert f.run_id == plain.run_id  # the labels are not part of what is flown
    again = frontier.expand(pts, ["astar", "pdaco"], [3, 4], tmp_path)
    assert [g.run_id for g in again] == [g.run_id for g in flights]  # the towns are the seed's, every time
    assert len({g.world_sha256 for g in flights}) == 4


def _rows(axis_name: str, level: float, planner: str, arrived: int, n: int, time: float = 20.0) -> list[dict]:
    return [{"axis": axis_name, "level": str(level), "axis2": "", "planner": planner, "seed": str(s),
             "outcome": "arrived" if s < arrived else "timeout", "flight_time": str(time),
             "min_clearance": "0.5"} for s in range(n)]


def test_breaking_point_is_the_first_level_whose_upper_bound_is_below_90_percent():
    rows = (_rows("base", 0.0, "astar", 30, 30) + _rows("threat-speed", 1.0, "astar", 25, 30)
            + _rows("threat-speed", 1.5, "astar", 10, 30) + _rows("base", 0.0, "rrt", 30, 30, 30.0)
            + _rows("threat-speed", 1.0, "rrt", 30, 30, 24.0) + _rows("threat-speed", 1.5, "rrt", 29, 30))
    cs = curves(rows)
    bp = breaking_points(cs)
    assert bp[("threat-speed", "astar")] == 1.5  # 25 of 30 is not yet broken: its upper bound is 0.93
    pts = cs[("threat-speed", "astar")]
    assert [p["level"] for p in pts] == [AXES["threat-speed"].base, 1.0, 1.5]
    first = next(p for p in pts if p["arrival"][2] < BREAK_ARRIVAL)
    assert bp[("threat-speed", "astar")] == first["level"]
    assert bp[("threat-speed", "rrt")] is None
    rrt = cs[("threat-speed", "rrt")]
    assert rrt[0]["time_ratio"][0] == pytest.approx(1.5) and rrt[1]["time_ratio"][0] == pytest.approx(24 / 20)
    text = tables(cs)
    assert "| A* | 1 |" in text and "| RRT | > 1.5 |" in text
    fails = first_failures(rows, cs)
    assert [(r["planner"], r["level"], r["seed"]) for r in fails] == [("astar", "1.5", "10"), ("rrt", "1.5", "29")]


def test_a_small_frontier_runs_resumes_and_records_its_points(tmp_path):
    db = tmp_path / "f.db"
    args = ["--axis", "density", "--levels", "1.0", "--seeds", "1", "--planners", "astar", "--out", str(db),
            "--executor", "inline", "--quiet"]
    assert frontier.main(args) == 0
    with sqlite3.connect(db) as c:
        got = sorted(c.execute("SELECT axis, level, density, path_ratio FROM experiments").fetchall())
        assert [g[:2] for g in got] == [("base", 0.0), ("density", 1.0)]
        assert all(g[2] > 0 and g[3] >= 1.0 for g in got)
        n = c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    assert n == 2
    assert frontier.main(args) == 0  # resumed: nothing flown again
    with sqlite3.connect(db) as c:
        assert c.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 2


@pytest.mark.parametrize("args, needle", [
    (["--seeds", "1"], "give --axis NAME"),
    (["--all", "--axis", "wind"], "--all walks every axis"),
    (["--axis", "wind", "--axis2", "wind"], "another axis"),
    (["--axis", "wind", "--levels2", "1"], "--levels2 needs --axis2"),
    (["--axis", "wind", "--levels", "99"], "outside the wind axis's range"),
    (["--axis", "wind", "--seeds", "x"], "seeds"),
    (["--axis", "wind", "--flight-limit", "-1"], "--flight-limit"),
    (["--axis", "wind", "--frames", "2"], "with --page"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, needle):
    assert frontier.main(args + ["--out", str(tmp_path / "x.db"), "--executor", "inline"]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_the_grid_of_two_axes_has_its_own_table():
    from benchmarks.frontier_summary import grid_table

    rows = [{"axis": "threat-speed", "level": "1.5", "axis2": "latency", "level2": "1000", "planner": "astar",
             "outcome": "arrived" if s < 3 else "collision"} for s in range(4)]
    text = grid_table(rows)
    assert "| A* | threat-speed = 1.5, latency = 1000 | 4 | 75 [" in text and "| 25 [" in text
    assert grid_table(rows[:0]) == ""
