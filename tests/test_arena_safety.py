"""The arena's --no-safety and the shield's intervention share (issue 27): the setting in the rows and
the run ids, the share against the log's evasions, the summary's columns, an older database still read."""

from __future__ import annotations

import csv
import sqlite3
from pathlib import Path

import pytest

from benchmarks import arena
from benchmarks.runner.flight_task import FlightRun
from sim.flight import Mission
from worlds import load

#: A convoy flight in which the safety layer steps in (seed 0, the arena's dropout: one evasion), cut to 8 s.
WORLD, SEED, MAX_TIME = "convoy", 0, 8.0
ARGS = ["--worlds", WORLD, "--planners", "astar", "--seeds", f"{SEED}-{SEED}", "--max-time", str(MAX_TIME),
        "--executor", "inline", "--quiet", "--no-plot"]


def _read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    """The same flight with and without the safety layer, into one database."""
    out = tmp_path_factory.mktemp("arena") / "flights.csv"
    assert arena.main(ARGS + ["--out", str(out)]) == 0
    assert arena.main(ARGS + ["--out", str(out), "--no-safety"]) == 0
    return out


def test_no_safety_rows_record_the_setting_and_no_intervention(both):
    rows = {r["safety"]: r for r in _read(both)}
    assert set(rows) == {"True", "False"} and rows["True"]["run_id"] != rows["False"]["run_id"]
    bare = rows["False"]
    assert bare["error"] == "" and float(bare["intervention_share"]) == 0.0 and bare["evades"] == "0"
    with sqlite3.connect(both.with_suffix(".db")) as c:
        assert sorted(r[0] for r in c.execute("SELECT safety FROM experiments")) == [0, 1]


def test_the_share_with_safety_matches_the_logs_evasion_time_within_a_control_period(both):
    row = next(r for r in _read(both) if r["safety"] == "True")
    share = float(row["intervention_share"])
    assert 0.0 < share <= 1.0 and int(row["evades"]) >= 1
    # The same flight flown here, with its log: the row's share is this flight's.
    flight = FlightRun.make(WORLD, "astar", SEED, arena.DEFAULT_DROPOUT, max_time=MAX_TIME)
    with Mission(load(flight.world_file), planner="astar", seed=SEED, dropout=flight.dropout) as m:
        result, log = m.run(max_time=MAX_TIME)
        dt = m.vehicle.dt
    assert result.intervention_share == pytest.approx(share, abs=1e-12)
    evading = sum(b - a for a, b in log.evades)
    assert abs(result.intervention_share * result.flight_time - evading) <= dt


def test_a_run_id_with_the_layer_on_is_the_one_recorded_before_the_setting_existed():
    # The flights of an older database are not flown again: the setting joins the id only when off.
    on = FlightRun.make("static", "astar", 1, 0.1)
    # (the latency fields, later still, join it only when the latency is not "none")
    before = {k: v for k, v in on.__dict__.items() if k not in ("safety", "latency", "latency_scale")}
    from benchmarks.runner.identity import run_hash

    assert on.run_id == run_hash({"kind": "flight", **{k: v for k, v in before.items()
                                                       if k not in ("world_file", "flight_limit")}})
    assert FlightRun(**{**on.__dict__, "safety": False}).run_id != on.run_id


def test_the_summary_shows_the_shield_share_per_world_and_planner(both, capsys):
    assert arena.main(["--summary-only", "--out", str(both), "--no-plot"]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")]
    head = [c.strip() for c in lines[0].split("|")[1:-1]]
    assert "safety" in head and "shield % of flight time (all / max)" in head
    cells = {c[head.index("safety")]: c for c in ([x.strip() for x in line.split("|")[1:-1]] for line in lines[1:])}
    shield = head.index("shield % of flight time (all / max)")
    assert cells["False"][shield] == "0.0 / 0.0"
    share = 100 * float(next(r for r in _read(both) if r["safety"] == "True")["intervention_share"])
    assert cells["True"][shield] == f"{share:.1f} / {share:.1f}"
    text = (both.parent / "flights_summary.md").read_text()
    assert "Safety layer: off in 1 of the 2 flights" in text


def test_a_database_before_the_setting_reads_with_the_layer_on_and_is_resumed(both, tmp_path):
    old = tmp_path / "flights.csv"
    db = old.with_suffix(".db")
    with sqlite3.connect(both.with_suffix(".db")) as src, sqlite3.connect(db) as dst:
        src.backup(dst)
    with sqlite3.connect(db) as c:  # as an arena before issue 27 wrote it: the layer on, no new columns
        c.execute("PRAGMA foreign_keys = ON")
        c.execute("DELETE FROM experiments WHERE safety = 0")
        for table, col in (("experiments", "safety"), ("runs", "intervention_share"), ("runs", "invalid")):
            c.execute(f'ALTER TABLE {table} DROP COLUMN "{col}"')
    header = arena.ARENA.rewritten[0]
    old.write_text(",".join(header) + "\n")  # its export, as that arena wrote it
    rows = arena.runner.read(arena.ARENA, db)
    assert len(rows) == 1 and rows[0]["safety"] == "True" and rows[0]["intervention_share"] == ""
    date = rows[0]["date"]
    # Written to again: it gains the columns, and the flight already there is not flown again.
    assert arena.main(ARGS + ["--out", str(old)]) == 0
    again = _read(old)
    assert len(again) == 1 and again[0]["date"] == date and again[0]["safety"] == "True"
    with sqlite3.connect(db) as c:
        assert {"intervention_share", "invalid"} <= {r[1] for r in c.execute("PRAGMA table_info(runs)")}
        assert "safety" in {r[1] for r in c.execute("PRAGMA table_info(experiments)")}
