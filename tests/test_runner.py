"""benchmarks.runner: the database schema (OMPL's), its guards, the executors, and the kill paths."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from benchmarks import arena, results, sweep
from benchmarks.runner import identity, provenance
from benchmarks.runner.database import OMPL_EXPERIMENT_COLUMNS, ResultsDB
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.kinds import ARENA
from benchmarks.runner.tasks import Call, check_importable
from benchmarks.runner.workers import watch_parent
from benchmarks.sweep_summary import summarize
from sim.flight.version import FLIGHT_VERSION

ROOT = Path(__file__).resolve().parents[1]
#: One world, one planner, short flights in this process: a database in a few seconds.
TINY = ["--worlds", "static", "--planners", "astar", "pdaco", "--seeds", "0,1", "--max-time", "2",
        "--executor", "inline", "--quiet", "--no-plot"]
#: The arrival rate per planner and world (docs/benchmark_database.md).
ARRIVAL_SQL = """
SELECT e.name AS world, p.name AS planner, COUNT(*) AS flights,
       ROUND(100.0 * AVG(r.arrived), 1) AS arrived_pct
FROM runs r JOIN experiments e ON r.experimentid = e.id JOIN plannerConfigs p ON r.plannerid = p.id
WHERE r.outcome != (SELECT value FROM enums WHERE name = 'outcome' AND description = 'error')
GROUP BY e.name, p.name ORDER BY e.name, p.name
"""


@pytest.fixture(scope="module")
def tiny_db(tmp_path_factory) -> Path:
    db = tmp_path_factory.mktemp("runner") / "tiny.db"
    assert arena.main(TINY + ["--out", str(db)]) == 0
    return db


def _columns(c: sqlite3.Connection, table: str) -> list[str]:
    return [r[1] for r in c.execute(f'PRAGMA table_info("{table}")')]


# -- the database -----------------------------------------------------------------------
def test_the_database_is_in_omps_benchmark_schema(tiny_db):
    with sqlite3.connect(tiny_db) as c:
        tables = {r[0] for r in c.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        assert {"experiments", "plannerConfigs", "runs", "progress", "enums"} <= tables
        exp = _columns(c, "experiments")
        assert exp[:12] == [n for n, _ in OMPL_EXPERIMENT_COLUMNS] == [
            "id", "name", "totaltime", "timelimit", "memorylimit", "runcount", "version", "hostname", "cpuinfo",
            "date", "seed", "setup"]
        assert exp[12:15] == ["kind", "world", "world_file"]
        assert _columns(c, "plannerConfigs")[:3] == ["id", "name", "settings"]
        assert _columns(c, "runs")[:3] == ["id", "experimentid", "plannerid"]
        assert {"outcome", "arrived", "flight_time", "distance", "min_clearance", "replans", "evades",
                "reversals", "planning_seconds", "wall_seconds", "commit", "flight_version"} <= set(_columns(c, "runs"))
        assert _columns(c, "progress") == ["runid", "time", "x", "y", "speed", "distance", "clearance"]
        # Every flight has its time series: a point a second of flight, the last at its end.
        series = c.execute("SELECT r.flight_time, MAX(g.time), COUNT(*) FROM progress g JOIN runs r ON g.runid = r.id "
                           "GROUP BY g.runid").fetchall()
        assert len(series) == 4 and all(t == pytest.approx(last) and n >= 2 for t, last, n in series)
        assert c.execute("SELECT name, runcount, timelimit FROM experiments").fetchall() == [("static", 4, 2.0)]
        assert c.execute("SELECT value, description FROM enums WHERE name = 'outcome' ORDER BY value").fetchall() \
            == list(enumerate(("arrived", "collision", "timeout", "error")))
        settings = dict(c.execute("SELECT name, settings FROM plannerConfigs"))
        assert {"n_ants", "alpha", "beta", "rho"} <= set(json.loads(settings["pdaco"]))
        # The run id is the primary key: resuming is a key lookup.
        for rid, run_id in c.execute("SELECT id, run_id FROM runs"):
            assert rid == identity.row_id(run_id)
        rows = c.execute(ARRIVAL_SQL).fetchall()
    assert [r[:3] for r in rows] == [("static", "astar", 2), ("static", "pdaco", 2)]
    assert all(0.0 <= r[3] <= 100.0 for r in rows)


def test_unknown_outcomes_are_refused_at_write_time(tmp_path):
    (spec,) = arena.expand(["static"], ["astar"], [0], 0.1, max_time=1.0)
    with ResultsDB(tmp_path / "r.db", ARENA.layout) as db:
        with pytest.raises(RunnerError, match="'crashed' is not one of arrived, collision, timeout, error"):
            db.write(ARENA.record(spec, {"outcome": "crashed", "wall_seconds": 1.0}))
        assert db.rows() == [] and not db.has(spec.run_id)
        db.write(ARENA.record(spec, {"outcome": "timeout", "wall_seconds": 1.0}))
        assert db.has(spec.run_id) and db.rows()[0]["outcome"] == "timeout"


def test_a_second_writer_is_refused_and_rows_are_never_duplicated(tmp_path, tiny_db):
    db = tmp_path / "copy.db"
    db.write_bytes(tiny_db.read_bytes())
    with ResultsDB(db, ARENA.layout):
        with pytest.raises(RunnerError, match="being written by another run"):
            ResultsDB(db, ARENA.layout)
        # The arena itself is refused too, before flying anything.
        proc = subprocess.run([sys.executable, "-m", "benchmarks.arena", *TINY, "--out", str(db)], cwd=ROOT,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2 and "being written by another run" in proc.stderr
        assert [line for line in proc.stderr.splitlines() if "error" in line] == proc.stderr.splitlines()[-1:]
    # Writing the same run again replaces its row (the primary key), it never adds one.
    with ResultsDB(db, ARENA.layout) as d:
        row = d.rows()[0]
        spec = arena.expand(["static"], [row["planner"]], [row["seed"]], 0.1, max_time=2.0)[0]
        assert spec.run_id == row["run_id"]
        d.write(ARENA.record(spec, {**{k: row[k] for k in ARENA.layout.run_names()[6:]}}))
        assert Counter(r["run_id"] for r in d.rows()).most_common(1)[0][1] == 1 and len(d.rows()) == 4


def test_a_database_of_another_kind_is_refused(tmp_path, tiny_db, capsys):
    db = tmp_path / "arena.db"
    db.write_bytes(tiny_db.read_bytes())
    assert sweep.main(["--scenarios", "grid:6x6:0.2", "--planners", "astar", "--seeds", "1", "--iterations", "1",
                       "--executor", "inline", "--quiet", "--no-plot", "--out", str(db)]) == 2
    err = capsys.readouterr().err
    assert "other columns than the sweep writes" in err and "left as it is" in err
    assert db.read_bytes() == tiny_db.read_bytes()


def test_the_results_page_has_the_provenance_header(tmp_path, tiny_db, capsys):
    page = tmp_path / "page.md"
    assert results.main([str(tiny_db), "--out", str(page), "--title", "Static"]) == 0
    text = page.read_text()
    assert text.startswith("# Static\n")
    commit = provenance.git_commit()
    for words in ("Project version: `", f"flight version: `{FLIGHT_VERSION}`", "- Dates: ", "Hosts: `",
                  "`python -m benchmarks.arena --worlds static", "| static | astar | 2 |",
                  f"`{commit}`" if commit else "Commit: none recorded"):
        assert words in text, words
    assert results.main([str(tmp_path / "none.db")]) == 2
    assert "run the arena or the sweep first" in capsys.readouterr().err
    assert results.main([str(tiny_db), "--out", str(tiny_db)]) == 2


def test_the_sweep_gap_counts_valid_runs_only():
    def row(success: bool, gap: float) -> dict[str, str]:
        return {"scenario": "grid:6x6:0.2", "planner": "bad", "success": str(success), "error": "",
                "gap_pct": repr(gap), "plan_seconds": "0.1", "iteration_ms": "1.0", "min_clearance": ""}

    # A planner returning invalid paths shorter than the optimum has no gap, not a negative one.
    (s,) = summarize([row(False, -13.9), row(False, -13.9)])
    assert s["success"] == 0.0 and math.isnan(s["gap"][0])
    (s,) = summarize([row(False, -13.9), row(True, 5.0)])
    assert s["gap"][0] == 5.0 and s["success"] == 0.5


# -- identity and provenance --------------------------------------------------------------
def test_one_run_id_and_one_full_parameter_set():
    pd = identity.planner_settings("pdaco", {"c": 1.0})
    assert pd["c"] == 1.0 and "n_ants" in pd and pd["diffusion"] is True
    rrt = identity.planner_settings("rrt", {"n_trees": 3})
    assert rrt["n_trees"] == 3 and "goal_bias" in rrt and "seed" not in rrt
    assert identity.settings_json({"b": np.int64(1), "a": None}) == '{"a":null,"b":1}'
    assert identity.run_hash({"a": 1, "b": 2}) == identity.run_hash({"b": 2, "a": 1}) != identity.run_hash({"a": 2})
    a = arena.expand(["static"], ["astar"], [0], 0.1)[0]
    assert len({a.run_id, arena.expand(["static"], ["astar"], [1], 0.1)[0].run_id,
                arena.expand(["static"], ["astar"], [0], 0.2)[0].run_id,
                arena.expand(["static"], ["astar"], [0], 0.1, nominal=True)[0].run_id,
                arena.expand(["static"], ["pdaco"], [0], 0.1)[0].run_id}) == 5
    assert a.flight_version == provenance.flight_version() == 4 and a.version == provenance.project_version()


def test_provenance_block(tmp_path):
    assert provenance.git_commit(tmp_path) is None and provenance.git_dirty(tmp_path) is None
    f = tmp_path / "w.toml"
    f.write_bytes(b"abc")
    assert identity.file_sha256(f) == hashlib.sha256(b"abc").hexdigest()
    p = provenance.provenance()
    assert set(p) | {"date"} == set(provenance.PROVENANCE_COLUMNS)
    assert p["flight_version"] == 4 and p["numpy"] == np.__version__


def test_tasks_from_main_are_refused_before_any_run():
    def local() -> None: ...

    local.__module__ = "__main__"
    with pytest.raises(RunnerError, match="__main__"):
        check_importable(Call(local))
    check_importable(Call(math.sqrt, (4.0,)))
    (spec,) = arena.expand(["static"], ["astar"], [0], 0.1)
    check_importable(spec)
    assert type(spec).__module__ == "benchmarks.runner.flight_task"


# -- kill paths ---------------------------------------------------------------------------------
def _runs(db: Path) -> list[tuple]:
    if not db.exists():
        return []
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5) as c:
            return c.execute("SELECT run_id, seed, date FROM runs ORDER BY ordinal").fetchall()
    except sqlite3.OperationalError:
        return []


def _children(pid: int) -> set[int]:
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.add(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_killed_arena_leaves_no_orphans_and_resumes_without_losing_or_duplicating(tmp_path):
    out = tmp_path / "flights.csv"
    db = out.with_suffix(".db")
    seeds = 12
    cmd = [sys.executable, "-m", "benchmarks.arena", "--worlds", "static", "--planners", "astar",
           "--seeds", f"0-{seeds - 1}", "--max-time", "6", "--jobs", "2", "--out", str(out), "--quiet", "--no-plot"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            workers |= _children(proc.pid)
            if len(_runs(db)) >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the arena ended before it could be killed"
        workers |= _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)  # the arena alone: its workers get no signal
    finally:
        proc.wait(timeout=30)
    assert len(workers) >= 2  # the pool's workers (and the resource tracker)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not [p for p in workers if _alive(p)], "pool workers outlived the killed arena"
    before = _runs(db)
    assert 2 <= len(before) < seeds
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = _runs(db)
    assert sorted(r[1] for r in rows) == list(range(seeds))  # every flight, each once
    assert len({r[0] for r in rows}) == seeds
    assert rows[: len(before)] == before  # those written before the kill were kept, not flown again
    with open(out, newline="") as f:
        assert sorted(int(r["seed"]) for r in csv.DictReader(f)) == list(range(seeds))


def test_ctrl_c_writes_the_flights_under_way_and_exits_130(tmp_path):
    db = tmp_path / "flights.db"
    # Enough flights that the arena cannot finish them all between its first row and the signal
    # (12 did once, on a quiet machine: the signal found the arena done and it exited 0).
    seeds = 40
    cmd = [sys.executable, "-m", "benchmarks.arena", "--worlds", "static", "--planners", "astar",
           "--seeds", f"0-{seeds - 1}", "--max-time", "6", "--jobs", "2", "--out", str(db), "--quiet", "--no-plot"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            workers |= _children(proc.pid)
            if len(_runs(db)) >= 1:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the arena ended before it could be interrupted"
        at_signal = len(_runs(db))
        proc.send_signal(signal.SIGINT)  # Ctrl-C: to the arena; its workers ignore it
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted: finished flights are in" in err and "run the same command to resume" in err
    after = _runs(db)
    assert at_signal <= len(after) < seeds and len({r[0] for r in after}) == len(after)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not [p for p in workers if _alive(p)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = _runs(db)
    assert sorted(r[1] for r in rows) == list(range(seeds)) and rows[: len(after)] == after


def test_the_watchdog_ends_a_worker_whose_parent_is_gone():
    # A child that starts a grandchild running the watchdog, then dies: the grandchild must end.
    code = ("import os, sys, subprocess, time\n"
            "g = subprocess.Popen([sys.executable, '-c', 'import os, time\\n"
            "from benchmarks.runner.workers import watch_parent\\n"
            "watch_parent(os.getppid(), 0.05)\\n"
            "time.sleep(60)'])\n"
            "print(g.pid, flush=True)\n"
            "time.sleep(0.5)\n"
            "os._exit(0)\n")
    child = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    grandchild = int(child.stdout.split()[0])
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and _alive(grandchild):
        time.sleep(0.05)
    assert not _alive(grandchild)
    assert watch_parent(os.getppid(), 0.05).daemon  # and it never ends a process whose parent is there


# -- Dask: a real scheduler, separate worker processes, the CLI run with python -m -------------------------
def test_the_arena_runs_on_a_real_dask_scheduler_from_python_m(tmp_path, tiny_db):
    pytest.importorskip("dask.distributed")
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", "0",
                               "--dashboard-address", ":0", "--scheduler-file", str(sched_file)],
                              cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not sched_file.exists():
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard"], cwd=ROOT, env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "dask.csv"
        argv = [a for a in TINY if a not in ("--executor", "inline")]
        done = subprocess.run([sys.executable, "-m", "benchmarks.arena", *argv, "--executor", "dask",
                               "--scheduler", address, "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=30)
    with open(out, newline="") as f:
        got = {r["run_id"]: r for r in csv.DictReader(f)}
    with ResultsDB(tiny_db, ARENA.layout, write=False) as d:
        want = {r["run_id"]: r for r in d.rows()}
    assert set(got) == set(want) and all(r["error"] == "" for r in got.values())
    fields = ("outcome", "arrived", "flight_time", "distance", "min_clearance", "replans", "iterations")
    for k, r in got.items():
        assert [r[f] for f in fields] == [str(want[k][f]) if not isinstance(want[k][f], float) else repr(want[k][f])
                                          for f in fields]
