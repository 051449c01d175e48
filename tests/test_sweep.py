"""benchmarks.sweep: executors agree, resuming after a kill, failed runs, bad input."""

from __future__ import annotations

import csv
import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from benchmarks import sweep
from benchmarks.runner.database import ResultsDB
from benchmarks.runner.kinds import SWEEP
from benchmarks.sweep_runs import KEY_COLUMNS, TIMING_COLUMNS, RunSpec, parse_scenario, run

ROOT = Path(__file__).resolve().parents[1]


def _cfg(**kw) -> sweep.SweepConfig:
    base = dict(
        scenarios=["grid:12x12:0.25", "dynamic:10x10:0.2:2"],
        planners=[sweep.parse_planner(p) for p in ("pdaco", "aco", "astar")],
        seeds=(0, 1, 2),
        iterations=8,
    )
    base.update(kw)
    return sweep.SweepConfig(**base)


def _deterministic(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows without their timing columns, sorted by key."""
    out = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]
    return sorted(out, key=lambda r: tuple(r[k] for k in KEY_COLUMNS))


def _read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_dask_cluster_gives_the_rows_of_local_processes(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    specs = sweep.expand(_cfg())
    assert len(specs) == 2 * 3 * 3
    local = sweep.run_sweep(specs, tmp_path / "local.csv", executor="local", jobs=2, progress=False)
    # processes=False: the worker is a thread of this process, started in a
    # second; dask still pickles nothing but goes through the same executor interface.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        dask_rows = sweep.run_sweep(specs, tmp_path / "dask.csv", executor="dask", client=client, progress=False)
    inline = sweep.run_sweep(specs, tmp_path / "inline.csv", executor="inline", progress=False)
    assert len(local) == len(dask_rows) == len(specs)
    assert all(r["error"] == "" and r["success"] == "True" for r in local)
    assert _deterministic(dask_rows) == _deterministic(local) == _deterministic(inline)
    # And the file is what run_sweep returned.
    assert _deterministic(_read(tmp_path / "dask.csv")) == _deterministic(dask_rows)


def _db_rows(db: Path) -> list[tuple]:
    """(run_id, seed, date) of every run in the database, in the order written (a reader: no lock)."""
    if not db.exists():
        return []
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5) as c:
            return c.execute("SELECT run_id, seed, date FROM runs ORDER BY ordinal").fetchall()
    except sqlite3.OperationalError:  # the tables are not made yet
        return []


def test_a_killed_sweep_resumes_with_every_run_once(tmp_path):
    out = tmp_path / "sweep.db"
    seeds = 20
    cmd = [sys.executable, "-m", "benchmarks.sweep", "--scenarios", "grid:40x40:0.25", "--planners", "pdaco",
           "--seeds", str(seeds), "--iterations", "600", "--jobs", "1", "--out", str(out), "--quiet", "--no-plot"]
    # Its own session, so that the kill takes the worker process with it.
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if len(_db_rows(out)) >= 2:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    before = _db_rows(out)
    assert 2 <= len(before) < seeds
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    rows = _db_rows(out)
    counts = Counter(r[0] for r in rows)
    assert set(counts.values()) == {1}
    assert sorted(r[1] for r in rows) == list(range(seeds))
    # The runs written before the kill were kept, not rerun.
    assert rows[: len(before)] == before


def test_a_lost_csv_export_is_written_again_from_the_database(tmp_path):
    out = tmp_path / "sweep.csv"
    specs = sweep.expand(_cfg(scenarios=["grid:12x12:0.25"], planners=[sweep.parse_planner("aco")]))
    sweep.run_sweep(specs, out, executor="inline", progress=False)
    text = out.read_text()
    out.write_text(text[: len(text) - 20])  # a cut export is not the results: the database is
    rows = sweep.run_sweep(specs, out, executor="inline", progress=False)
    assert out.read_text() == text and len(rows) == len(specs)
    out.unlink()
    sweep.run_sweep(specs, out, executor="inline", progress=False)
    assert out.read_text() == text


def test_a_run_that_raises_is_a_failed_row_and_the_sweep_goes_on(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(
        'scenarios = ["grid:10x10:0.2", "grid:10x10:0.97"]\n'
        "seeds = 2\niterations = 5\n"
        "[planners.aco]\n"
        '[planners.few]\nname = "pdaco"\nparams = { n_ants = 3 }\n'
    )
    out = tmp_path / "r.csv"
    assert sweep.main(["--file", str(f), "--executor", "inline", "--out", str(out), "--quiet"]) == 0
    rows = {(r["scenario"], r["planner"], r["seed"]): r for r in _read(out)}
    assert len(rows) == 2 * 2 * 2
    ok = rows[("grid:10x10:0.2", "aco", "0")]
    assert ok["success"] == "True" and ok["error"] == ""
    assert '"n_ants":3' in rows[("grid:10x10:0.2", "few", "1")]["params"]
    unsolvable = rows[("grid:10x10:0.97", "aco", "0")]
    assert unsolvable["success"] == "False" and unsolvable["error"].startswith("UnsolvableError:")
    assert (tmp_path / "r_summary.md").read_text().count("| grid:10x10:") == 4
    assert (tmp_path / "r.png").stat().st_size > 0
    assert "8 runs (4 failed; --retry-failed runs them again)" in capsys.readouterr().out


def test_unknown_or_nested_planner_parameters_exit_2_before_any_run(tmp_path, capsys):
    for params, words in [("{ no_such_parameter = 1 }", "no_such_parameter"), ("{ n_ants = { a = 1 } }", "nested"),
                          ("{ n_ants = [1, 2] }", "must be a number, string or boolean")]:
        f = tmp_path / "bad.toml"
        f.write_text('scenarios = ["grid:10x10:0.2"]\nseeds = 2\niterations = 5\n'
                     f'[planners.broken]\nname = "pdaco"\nparams = {params}\n')
        out = tmp_path / "r.csv"
        assert sweep.main(["--file", str(f), "--executor", "inline", "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("error: ") and words in err and "planners.broken" in err
        assert not out.exists()


def test_a_failed_run_is_done_and_rows_are_pure():
    spec = RunSpec("grid:10x10:0.2", "aco", 3, 5)
    a, b = run(spec), run(spec)
    # The time series: its times are wall seconds, its best lengths a function of the spec.
    pa, pb = a.pop("progress"), b.pop("progress")
    assert [(p["iteration"], p["best_length"]) for p in pa] == [(p["iteration"], p["best_length"]) for p in pb]
    assert [p["iteration"] for p in pa] == [1, 2, 3, 4, 5] and all(x["time"] < y["time"] for x, y in zip(pa, pa[1:]))
    assert {k: v for k, v in a.items() if k not in TIMING_COLUMNS} == {k: v for k, v in b.items()
                                                                       if k not in TIMING_COLUMNS}
    bad = run(RunSpec("grid:10x10:0.2", "aco", 3, 0))
    assert bad["success"] is False and "iterations" in bad["error"]


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--scenarios", "maze:20x20:0.25", "--planners", "aco", "--seeds", "2"], "unknown scenario"),
        (["--scenarios", "grid:20by20:0.25", "--planners", "aco", "--seeds", "2"], "RxC"),
        (["--scenarios", "grid:20x20:1.5", "--planners", "aco", "--seeds", "2"], "density"),
        (["--scenarios", "world:atlantis", "--planners", "aco", "--seeds", "2"], "atlantis"),
        (["--scenarios", "grid:20x20:0.25", "--planners", "antz", "--seeds", "2"], "unknown planner"),
        (["--scenarios", "grid:20x20:0.25", "--planners", "aco", "--seeds", "9-3"], "seeds"),
        (["--scenarios", "grid:20x20:0.25", "--planners", "aco"], "no seed"),
        (["--scenarios", "grid:20x20:0.25", "--planners", "aco", "--seeds", "2", "--executor", "mpi"], "executor"),
        (["--scenarios", "grid:20x20:0.25", "--planners", "aco", "--seeds", "2", "--executor", "inline",
          "--scheduler", "tcp://x:1"], "dask"),
        (["--bogus"], "unrecognized"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, words):
    assert sweep.main(argv + ["--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize(
    "body, words",
    [
        ('scenarios = ["grid:10x10:0.2"]\nplanners = ["aco"]\nseeds = 2\nspeed = 3\n', "unknown key 'speed'"),
        ('scenarios = "grid:10x10:0.2"\n', "scenarios must be"),
        ('iterations = 0\n', "iterations must be"),
        ('[planners.x]\nname = "pdaco"\nparms = {}\n', "unknown key 'parms'"),
        ('[planners.x]\nname = "nope"\n', "unknown planner"),
        ("scenarios = [\n", "not valid TOML"),
    ],
)
def test_bad_sweep_file_is_one_line_and_exit_2(tmp_path, capsys, body, words):
    f = tmp_path / "s.toml"
    f.write_text(body)
    assert sweep.main(["--file", str(f), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err


def test_a_results_file_of_other_columns_is_refused(tmp_path, capsys):
    out = tmp_path / "x.csv"
    out.write_text("a,b\n1,2\n")
    argv = ["--scenarios", "grid:10x10:0.2", "--planners", "aco", "--seeds", "1", "--out", str(out)]
    assert sweep.main(argv + ["--executor", "inline"]) == 2
    assert "other columns" in capsys.readouterr().err


def test_seeds_and_scenarios_parse():
    assert sweep.parse_seeds(3) == (0, 1, 2)
    assert sweep.parse_seeds("3") == (0, 1, 2)
    assert sweep.parse_seeds("5-7") == (5, 6, 7)
    assert sweep.parse_seeds("4,1,4") == (4, 1)
    assert sweep.parse_seeds([2, 9]) == (2, 9)
    sc = parse_scenario("dynamic:20x30:0.25:4")
    assert (sc.kind, sc.rows, sc.cols, sc.density, sc.periods) == ("dynamic", 20, 30, 0.25, 4)
    assert parse_scenario("dynamic:20x20:0.25").periods == 8
    assert parse_scenario("world:battlefield").world == "battlefield"


def test_example_sweep_files_are_valid():
    files = sorted((ROOT / "benchmarks" / "sweeps").glob("*.toml"))
    assert files
    for f in files:
        cfg = sweep.SweepConfig(**sweep.load_file(f))
        assert sweep.expand(cfg)


def test_a_flight_goes_through_the_same_path(tmp_path):
    # A* flies the static world in about a second, so this is not marked slow.
    specs = sweep.expand(_cfg(scenarios=["world:static"], planners=[sweep.parse_planner("astar")], seeds=(0,)))
    assert specs[0].iterations == 1
    (row,) = sweep.run_sweep(specs, tmp_path / "f.csv", executor="inline", progress=False)
    assert row["error"] == "" and row["arrived"] == "True" and row["unit"] == "m"
    assert float(row["min_clearance"]) > 0 and float(row["optimum"]) > 0


# -- issue 11: stale results, files not ours, bounds -------------------------------
def _grid_argv(out, *extra):
    return ["--scenarios", "grid:10x10:0.2", "--seeds", "2", "--iterations", "3", "--executor", "inline",
            "--quiet", "--no-plot", "--out", str(out), *extra]


def _variant_file(path, params):
    path.write_text('scenarios = ["grid:10x10:0.2"]\nseeds = 2\niterations = 3\n'
                    f'[planners.pdaco]\nparams = {params}\n')
    return path


def test_changed_parameters_under_the_same_label_are_refused_not_reused(tmp_path, capsys):
    out = tmp_path / "r.csv"
    argv = ["--executor", "inline", "--quiet", "--no-plot", "--out", str(out)]
    assert sweep.main(["--file", str(_variant_file(tmp_path / "a.toml", "{ n_ants = 50 }")), *argv]) == 0
    before = out.read_bytes()
    capsys.readouterr()
    f = _variant_file(tmp_path / "b.toml", "{ n_ants = 1, beta = 0.0 }")
    assert sweep.main(["--file", str(f), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "other parameters" in err and "stale" in err and "n_ants" in err
    assert out.read_bytes() == before
    # The same definition again resumes: nothing reruns, nothing is written.
    assert sweep.main(["--file", str(_variant_file(tmp_path / "c.toml", "{ n_ants = 50 }")), *argv]) == 0
    assert out.read_bytes() == before
    # A fresh file gets the new definition.
    assert sweep.main(["--file", str(f), *argv[:-1], str(tmp_path / "new.csv")]) == 0
    rows = _read(tmp_path / "new.csv")
    assert all('"n_ants":1' in r["params"] and '"beta":0.0' in r["params"] for r in rows)


def test_the_run_id_covers_defaults_world_file_and_version(tmp_path, monkeypatch):
    import benchmarks.sweep_runs as sr

    a = RunSpec("grid:10x10:0.2", "pdaco", 0, 5, name="pdaco")
    b = RunSpec("grid:10x10:0.2", "pdaco", 0, 5, name="pdaco", params=(("n_ants", 50),))
    c = RunSpec("grid:10x10:0.2", "pdaco", 0, 5, name="pdaco", params=(("n_ants", 49),))
    assert a.run_id == b.run_id != c.run_id  # 50 is the default: the same run
    assert RunSpec("grid:10x10:0.20", "pdaco", 0, 5, name="pdaco").run_id == a.run_id  # same definition
    assert len({RunSpec("grid:10x10:0.2", "pdaco", s, i).run_id for s in (0, 1) for i in (5, 6)}) == 4
    world = tmp_path / "w.toml"
    world.write_text((ROOT / "worlds" / "static.toml").read_text())
    w1 = RunSpec(f"world:{world}", "astar", 0, 1)
    w1.run_id  # computed once, before the edit
    with open(world, "a") as fh:
        fh.write("\n# an edit\n")
    w2 = RunSpec(f"world:{world}", "astar", 0, 1)
    assert w1.run_id != w2.run_id and w1.definition["world_sha256"] != w2.definition["world_sha256"]
    monkeypatch.setattr(sr, "project_version", lambda: "9.9.9")
    assert RunSpec("grid:10x10:0.2", "pdaco", 0, 5).run_id != a.run_id
    monkeypatch.undo()
    monkeypatch.setattr(sr, "flight_version", lambda: 5)
    assert RunSpec("grid:10x10:0.2", "pdaco", 0, 5).run_id != a.run_id


def test_a_changed_world_file_under_an_old_csv_is_refused(tmp_path):
    world = tmp_path / "w.toml"
    world.write_text((ROOT / "worlds" / "static.toml").read_text())
    out = tmp_path / "f.db"
    (old,) = sweep.expand(_cfg(scenarios=[f"world:{world}"], planners=[sweep.parse_planner("astar")], seeds=(0,)))
    with ResultsDB(out, SWEEP.layout) as db:  # a row as a finished flight leaves it (no flight flown here)
        db.write(SWEEP.record(old, run(RunSpec("grid:10x10:0.2", "astar", 0, 1))))
    before = out.read_bytes()
    with open(world, "a") as fh:
        fh.write("\n# moved a building\n")
    (new,) = sweep.expand(_cfg(scenarios=[f"world:{world}"], planners=[sweep.parse_planner("astar")], seeds=(0,)))
    with pytest.raises(sweep.SweepError, match="world file"):
        sweep.run_sweep([new], out, executor="inline", progress=False)
    assert out.read_bytes() == before


def test_failed_rows_count_as_done_unless_retry_failed(tmp_path):
    out = tmp_path / "r.csv"
    specs = sweep.expand(_cfg(scenarios=["grid:10x10:0.2"], planners=[sweep.parse_planner("astar")], seeds=(0, 1)))
    with ResultsDB(out.with_suffix(".db"), SWEEP.layout) as db:  # seed 0 failed once (say, out of memory)
        db.write(SWEEP.record(specs[0], {**run(specs[0]), "success": False, "error": "MemoryError: "}))
    rows = sweep.run_sweep(specs, out, executor="inline", progress=False)
    assert [r["error"] for r in rows] == ["MemoryError: ", ""]
    rows = sweep.run_sweep(specs, out, executor="inline", progress=False, retry_failed=True)
    assert [r["error"] for r in rows] == ["", ""] and all(r["success"] == "True" for r in rows)
    assert len(_read(out)) == 2  # the rerun replaced the failed row (its primary key): no duplicate
    assert sweep.main(_grid_argv(out, "--planners", "astar", "--retry-failed")) == 0


def test_a_results_file_not_ours_is_never_modified(tmp_path, capsys):
    cases = {
        "binary.csv": bytes(range(256)) * 4,
        "foreign.csv": b"a,b\n1,2\n3,4",  # no final newline: its last line must survive
        "header-only-other.csv": b"x",
        "old.csv": (",".join(SWEEP.BEFORE[:19]) + "\n").encode(),
        "main.csv": (",".join(SWEEP.BEFORE) + "\n" + "1,2,3\n").encode(),
        "ragged.csv": (",".join(sweep.COLUMNS) + "\n" + "1,2,3\n").encode(),  # rows, but no database beside
        "text.db": b"scenario,planner\n",
    }
    for name, data in cases.items():
        f = tmp_path / name
        f.write_bytes(data)
        assert sweep.main(_grid_argv(f, "--planners", "astar")) == 2, name
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "left as it is" in err, (name, err)
        assert f.read_bytes() == data, name
        assert not (tmp_path / f"{f.stem}_summary.md").exists()


@pytest.mark.parametrize("seeds", ["0-999999999999", "999999999999", "0-100000", "0,1,99999999999999999999999"])
@pytest.mark.timeout(60)  # a hang guard: expanding the set first would run for hours
def test_huge_seed_sets_are_refused_at_once(tmp_path, capsys, seeds):
    assert sweep.main(_grid_argv(tmp_path / "x.csv", "--planners", "aco", "--seeds", seeds)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "seeds" in err
    assert not (tmp_path / "x.csv").exists()


def test_bad_output_paths_exit_2_before_any_run(tmp_path, capsys):
    (tmp_path / "afile").write_text("keep")
    (tmp_path / "folder.csv").mkdir()
    for out, words in [(tmp_path, "is a folder"), (tmp_path / "folder.csv", "is a folder"),
                       (tmp_path / "afile" / "x.csv", "is a file, not a folder"),
                       (tmp_path / "afile" / "deeper" / "x.csv", "is a file, not a folder"),
                       ("/proc/x.csv", "cannot write"), ("/proc/nope/x.csv", "cannot write"),
                       ("/dev/full", "is a device"), ("", "empty")]:
        assert sweep.main(_grid_argv(out, "--planners", "aco")) == 2, out
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("error: --out") and words in err, (out, err)
    assert (tmp_path / "afile").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "folder.csv"]


@pytest.mark.parametrize("planner", ["astar", "pdaco"])
def test_a_missing_world_exits_2_before_any_run(tmp_path, capsys, planner):
    out = tmp_path / "x.csv"
    argv = ["--scenarios", "grid:10x10:0.2", "world:nosuch", "--planners", planner, "--seeds", "1",
            "--executor", "inline", "--out", str(out)]
    assert sweep.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nosuch" in err
    assert not out.exists()
