"""benchmarks.arena: a quick arena end to end, resuming from the database, the summary's pairing, bad input."""

from __future__ import annotations

import csv
import datetime
import hashlib
import json
import math
import shutil
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from benchmarks import arena

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ROOT / "worlds"


def _read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _stable(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows without the columns that depend on the machine or the moment, by key."""
    # The checkout may change between two calls (commits during a test run): provenance is not the flight.
    skip = arena.VOLATILE_COLUMNS | {"commit", "dirty", "version", "run_id"}
    out = [{k: v for k, v in r.items() if k not in skip} for r in rows]
    return sorted(out, key=lambda r: tuple(r[k] for k in arena.KEY_COLUMNS))


def _drop_runs(db: Path, n: int) -> None:
    """Delete the last ``n`` runs written (as if the arena had been killed before them)."""
    with sqlite3.connect(db) as c:
        c.execute("PRAGMA foreign_keys = ON")
        c.execute("DELETE FROM runs WHERE ordinal > (SELECT MAX(ordinal) FROM runs) - ?", (n,))


# -- end to end -------------------------------------------------------------------------
# 2 worlds x 2 planners x 2 seeds, cut to 4 s of flight, in this process: the machinery, fast.
SHORT = ["--worlds", "static", "convoy", "--planners", "pdaco", "astar", "--seeds", "3,4", "--max-time", "4",
         "--executor", "inline", "--quiet"]
# The same flights to the end, in the process pool (slow).
FULL = ["--worlds", "static", "convoy", "--planners", "pdaco", "astar", "--seeds", "3,4", "--jobs", "2", "--quiet"]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("arena") / "flights.csv"
    code = arena.main(SHORT + ["--out", str(out)])
    return code, out


def test_quick_arena_writes_one_row_per_flight_with_provenance(short_run):
    code, out = short_run
    assert code == 0
    assert out.with_suffix(".db").read_bytes()[:16] == b"SQLite format 3\x00"
    rows = _read(out)
    assert len(rows) == 2 * 2 * 2
    assert {(r["world"], r["planner"], r["seed"]) for r in rows} == {
        (w, p, s) for w in ("static", "convoy") for p in ("pdaco", "astar") for s in ("3", "4")}
    assert len({r["run_id"] for r in rows}) == 8 and all(len(r["run_id"]) == 16 for r in rows)
    for r in rows:
        assert r["error"] == "", r["error"]
        assert r["outcome"] in ("arrived", "collision", "timeout")
        assert r["max_time"] == "4.0" and float(r["flight_time"]) <= 4.0 + 1e-9
        assert (r["outcome"] == "arrived") == (r["arrived"] == "True")
        assert r["dropout"] == "0.1" and r["nominal"] == "False"
        world_file = WORLDS / f"{r['world']}.toml"
        assert Path(r["world_file"]) == world_file.resolve()
        assert r["world_sha256"] == hashlib.sha256(world_file.read_bytes()).hexdigest()
        assert r["python"].count(".") == 2 and r["numpy"] == np.__version__
        assert r["host"] and r["version"] and r["flight_version"] == "4"
        assert datetime.datetime.fromisoformat(r["date"]).tzinfo is not None
        assert r["commit"] == "" or len(r["commit"]) == 40
        assert r["dirty"] in (("",) if r["commit"] == "" else ("True", "False"))
        assert float(r["flight_time"]) > 0 and float(r["distance"]) > 0
        assert 0 <= float(r["planning_share"]) <= 1
        assert int(r["reversals"]) >= int(r["plan_reversals"]) >= 0
    params = {r["planner"]: json.loads(r["planner_params"]) for r in rows}
    # The colony's full configuration, defaults included, not just what the world file sets.
    assert {"n_ants", "alpha", "beta", "rho", "c", "diffusion"} <= set(params["pdaco"])
    assert params["pdaco"]["diffusion"] is True
    assert int(next(r for r in rows if r["planner"] == "astar")["iterations"]) == 1


def test_quick_arena_summary_and_plot_are_named_after_the_database(short_run):
    _, out = short_run
    text = (out.parent / "flights_summary.md").read_text()
    table = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert [tuple(c.strip() for c in line.split("|")[1:3]) for line in table] == [
        ("static", "pdaco"), ("static", "astar"), ("convoy", "pdaco"), ("convoy", "astar")]
    for line in table:
        cells = [c.strip() for c in line.split("|")[1:-1]]
        assert cells[2] == "2"  # flights
        if cells[1] == "astar":
            assert cells[8] == "1 (reference)"
    png = out.parent / "flights.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (out.parent / "summary.md").exists() and not (out.parent / "arena.png").exists()


def test_an_interrupted_arena_resumes_the_missing_flights_and_gets_the_same_rows(short_run, tmp_path, capsys):
    _, out = short_run
    resumed = tmp_path / "flights.csv"
    shutil.copy(out.with_suffix(".db"), resumed.with_suffix(".db"))
    _drop_runs(resumed.with_suffix(".db"), 3)  # three flights lost to a kill
    assert arena.main(SHORT + ["--out", str(resumed)]) == 0
    again = _read(resumed)
    assert len(again) == 8
    # A flight is a function of its spec: same outcome, times, distance and clearance in another process.
    assert _stable(again) == _stable(_read(out))
    # Rows already there are not flown again: they keep their dates.
    dates = {r["run_id"]: r["date"] for r in _read(out)}
    assert {r["run_id"] for r in again} == set(dates)
    assert [r["date"] for r in again[:5]] == [dates[r["run_id"]] for r in again[:5]]
    # And a third call flies nothing.
    before = resumed.read_bytes()
    assert arena.main(SHORT + ["--out", str(resumed), "--no-plot"]) == 0
    assert resumed.read_bytes() == before
    capsys.readouterr()
    assert arena.main(["--summary-only", "--out", str(resumed), "--no-plot"]) == 0
    printed = capsys.readouterr().out
    assert "| convoy | pdaco |" in printed and "8 flights (0 errors)" in printed


@pytest.mark.slow
def test_full_flights_in_the_pool_pair_every_arrival_with_astar(tmp_path):
    out = tmp_path / "flights.csv"
    assert arena.main(FULL + ["--out", str(out)]) == 0
    rows = _read(out)
    assert len(rows) == 8 and all(r["error"] == "" for r in rows)
    arrived = {(r["world"], r["planner"], r["seed"]): float(r["flight_time"]) for r in rows if r["outcome"] == "arrived"}
    for s in arena.summarize(rows):
        if s["planner"] == "pdaco":
            pairs = [seed for seed in ("3", "4") if (s["world"], "pdaco", seed) in arrived
                     and (s["world"], "astar", seed) in arrived]
            assert s["time_ratio"].n == len(pairs)
            if pairs:
                ratios = [arrived[(s["world"], "pdaco", x)] / arrived[(s["world"], "astar", x)] for x in pairs]
                assert s["time_ratio"].median == pytest.approx(float(np.median(ratios)))
    # A flight flown again in another worker is the same flight.
    out2 = tmp_path / "again.csv"
    shutil.copy(out.with_suffix(".db"), out2.with_suffix(".db"))
    _drop_runs(out2.with_suffix(".db"), 4)
    assert arena.main(FULL + ["--out", str(out2), "--no-plot"]) == 0
    assert _stable(_read(out2)) == _stable(rows)


# -- the summary --------------------------------------------------------------------------
def _row(planner: str, seed: int, outcome: str = "arrived", t: float = 10.0, d: float = 50.0, **kw) -> dict:
    r = {c: "" for c in arena.COLUMNS}
    r.update(world="w", world_sha256="abc", planner=planner, planner_params="{}", seed=str(seed), dropout="0.1",
             nominal="False", max_time="", outcome=outcome,
             arrived=str(outcome == "arrived"), flight_time=repr(t), distance=repr(d), min_clearance="0.5",
             ambushes="0", reversals="0", planning_seconds="1.0", wall_seconds="4.0")
    r.update({k: str(v) for k, v in kw.items()})
    return r


def test_summary_pairs_each_flight_with_the_astar_flight_of_its_scenario():
    rows = [_row("astar", s, t=10.0, d=50.0) for s in range(4)]
    rows += [_row("pdaco", 0, t=11.0, d=55.0), _row("pdaco", 1, t=12.0, d=50.0), _row("pdaco", 2, t=13.0),
             _row("pdaco", 3, "timeout", t=90.0)]
    rows[2] = _row("astar", 2, "collision", t=5.0)  # no pair for seed 2
    # A flight on another world file version is not a pair either.
    rows.append(_row("pdaco", 9, t=100.0))
    rows.append(_row("astar", 9, t=10.0, world_sha256="other"))
    s = {x["planner"]: x for x in arena.summarize(rows)}
    pd = s["pdaco"]
    assert pd["time_ratio"].n == 2
    assert pd["time_ratio"].median == pytest.approx(1.15)
    assert pd["distance_ratio"].median == pytest.approx(1.05)
    assert 1.1 <= pd["time_ratio"].median_low <= pd["time_ratio"].median_high <= 1.2
    assert pd["arrived"][0] == 4 and pd["timeout"][0] == 1 and pd["flown"] == 5
    p, lo, hi = pd["arrived"][1]
    assert p == pytest.approx(0.8) and 0 < lo < p < hi < 1
    assert s["astar"]["collision"][0] == 1 and s["astar"]["reference"]


def test_summary_leaves_errors_out_of_the_rates_and_reads_reversals():
    rows = [_row("pdaco", 0, reversals=1), _row("pdaco", 1, reversals=3), _row("pdaco", 2, "error", t=math.nan)]
    (s,) = arena.summarize(rows)
    assert s["flights"] == 3 and s["flown"] == 2 and s["errors"] == 1
    assert s["arrived"][1][0] == 1.0
    assert s["reversals_max"] == 3 and s["reversals_mean"] == 2.0
    assert s["planning_share"] == pytest.approx(0.25)
    assert s["time_ratio"].n == 0  # no A* in the rows
    assert "3 / 2.00 |" in arena.summary_markdown([s])


# -- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("args, words", [
    (["--worlds", "atlantis"], "atlantis"),
    (["--planners", "teleport"], "unknown planner"),
    (["--dropout", "1.5"], "--dropout"),
    (["--seeds", "9-3"], "seeds"),
    (["--max-time", "-1"], "--max-time"),
    (["--jobs", "0"], "--jobs"),
    (["--frobnicate"], "unrecognized"),
    (["--scheduler", "tcp://x:1"], "--executor dask"),
])
def test_bad_input_is_one_line_and_exit_2_before_any_file(tmp_path, capsys, args, words):
    out = tmp_path / "sub" / "flights.csv"
    assert arena.main(args + ["--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and words in err[0]
    assert not out.exists() and not out.with_suffix(".db").exists()


def test_bad_output_paths(tmp_path, capsys):
    assert arena.main(["--out", str(tmp_path), "--worlds", "static", "--seeds", "1"]) == 2
    assert "folder" in capsys.readouterr().err
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    assert arena.main(["--out", str(other), "--worlds", "static", "--seeds", "1"]) == 2
    assert "other columns" in capsys.readouterr().err
    assert other.read_text() == "a,b\n1,2\n"
    # A CSV of the arena before the database: its rows are not in any database, so it is not overwritten.
    old = tmp_path / "old.csv"
    header = next(iter(arena.ARENA.older))
    old.write_text(",".join(header) + "\n" + ",".join("x" * len(header)) + "\n")
    assert arena.main(["--out", str(old), "--worlds", "static", "--seeds", "1"]) == 2
    assert "before the results database" in capsys.readouterr().err
    assert arena.main(["--summary-only", "--out", str(tmp_path / "none.csv")]) == 2
    assert "run the arena first" in capsys.readouterr().err
    notdb = tmp_path / "notdb.db"
    notdb.write_bytes(b"just text\n")
    assert arena.main(["--out", str(notdb), "--worlds", "static", "--seeds", "1"]) == 2
    assert "not a results database" in capsys.readouterr().err and notdb.read_bytes() == b"just text\n"
