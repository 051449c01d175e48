"""Fuzz the sweep boundary (issue 11): sweep files, CLI flags, results files.

The contract: ``python -m benchmarks.sweep`` either runs correctly (exit 0,
every row in the CSV) or exits 2 with one line ``error: ...`` naming what is
wrong; never a traceback, and never a changed file it was not asked to write
(a refused call changes nothing at all). The explicit lists are the distinct
bad inputs counted for the issue; hypothesis then tries more.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import stat
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmarks import sweep
from benchmarks.runner.kinds import SWEEP
from benchmarks.runner.run import read

ROOT = Path(__file__).resolve().parents[1]
FUZZ = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
OK = 'scenarios = ["grid:6x6:0.2"]\nplanners = ["astar"]\nseeds = 2\niterations = 2\n'

#: Sweep file bodies that must be refused (body, words in the message).
BAD_FILES: list[tuple[str, str]] = [
    (OK + "speed = 3\n", "unknown key 'speed'"),
    ('scenarios = "grid:6x6:0.2"\n', "scenarios must be"),
    ("scenarios = []\n", "scenarios must be"),
    ("scenarios = [3]\n", "scenarios must be"),
    ("scenarios = [[\"grid:6x6:0.2\"]]\n", "scenarios must be"),
    ('scenarios = ["maze:6x6:0.2"]\nplanners = ["astar"]\nseeds = 1\n', "unknown scenario"),
    ('scenarios = ["grid:6by6:0.2"]\nplanners = ["astar"]\nseeds = 1\n', "RxC"),
    ('scenarios = ["grid:1x1:0.1"]\nplanners = ["astar"]\nseeds = 1\n', "2 x 2"),
    ('scenarios = ["grid:2000x2000:0.2"]\nplanners = ["astar"]\nseeds = 1\n', "at most 1000000 cells"),
    ('scenarios = ["grid:6x6:nan"]\nplanners = ["astar"]\nseeds = 1\n', "density"),
    ('scenarios = ["grid:6x6:inf"]\nplanners = ["astar"]\nseeds = 1\n', "density"),
    ('scenarios = ["grid:6x6:1.0"]\nplanners = ["astar"]\nseeds = 1\n', "density"),
    ('scenarios = ["grid:6x6:-0.1"]\nplanners = ["astar"]\nseeds = 1\n', "density"),
    ('scenarios = ["grid:6x6:0.2:4"]\nplanners = ["astar"]\nseeds = 1\n', "unknown scenario"),
    ('scenarios = ["dynamic:6x6:0.2:0"]\nplanners = ["astar"]\nseeds = 1\n', "PERIODS"),
    ('scenarios = ["dynamic:6x6:0.2:1001"]\nplanners = ["astar"]\nseeds = 1\n', "PERIODS"),
    ('scenarios = ["dynamic:6x6:0.2:x"]\nplanners = ["astar"]\nseeds = 1\n', "PERIODS"),
    ('scenarios = ["world:nosuch"]\nplanners = ["astar"]\nseeds = 1\n', "nosuch"),
    ('scenarios = ["world:"]\nplanners = ["astar"]\nseeds = 1\n', "give a world"),
    ('scenarios = ["world:/nonexistent/w.toml"]\nplanners = ["pdaco"]\nseeds = 1\n', "not found"),
    ('scenarios = ["grid:6x6:0.2\\nx"]\nplanners = ["astar"]\nseeds = 1\n', "printable"),
    ('scenarios = ["world:static"]\nseeds = 1\n[planners.x]\nname = "pdaco"\nparams = { n_ants = 3 }\n',
     "world file"),
    ('planners = "aco"\n', "planners must be"),
    ("planners = []\n", "planners must be"),
    ("planners = [1]\n", "planners must be"),
    ('planners = ["antz"]\n', "unknown planner"),
    ("planners = {}\n", "planners must be"),
    ("[planners]\nx = 3\n", "planners.x must be a table"),
    ("[planners.x]\nname = 5\n", "name must be a string"),
    ('[planners.x]\nname = "pdaco"\nparams = 3\n', "params a table"),
    ('[planners.x]\nname = "pdaco"\nparms = {}\n', "unknown key 'parms'"),
    ('[planners.x]\nname = "nope"\n', "unknown planner"),
    ('[planners.""]\nname = "aco"\n', "label"),
    ('[planners.x]\nname = "pdaco"\nparams = { no_such = 1 }\n', "no_such"),
    ('[planners.x]\nname = "pdaco"\nparams = { n_ants = { a = 1 } }\n', "nested"),
    ('[planners.x]\nname = "pdaco"\nparams = { n_ants = [1, 2] }\n', "number, string or boolean"),
    # The NaN examples (a sweep then reported 100 % success): refused before any run.
    ('[planners.x]\nname = "pdaco"\nparams = { alpha = nan }\n', "alpha must be a finite number"),
    ('[planners.x]\nname = "pdaco"\nparams = { beta = inf }\n', "beta"),
    ('[planners.x]\nname = "pdaco"\nparams = { c = nan }\n', "c "),
    ('[planners.x]\nname = "aco"\nparams = { q = inf }\n', "q "),
    ('[planners.x]\nname = "pso"\nparams = { w = nan }\n', "w must be a finite number"),
    ('[planners.x]\nname = "pso"\nparams = { n_particles = 2.7 }\n', "n_particles must be an integer"),
    ('[planners.x]\nname = "pso"\nparams = { c1 = inf }\n', "c1"),
    ('[planners.x]\nname = "rrt"\nparams = { step = inf }\n', "step"),
    ('[planners.x]\nname = "qlearning"\nparams = { shaping = nan }\n', "shaping"),
    ('[planners.x]\nname = "qlearning"\nparams = { goal_reward = inf }\n', "goal_reward"),
    ('[planners.x]\nname = "astar"\nparams = { beta = 0.0 }\n', "unknown parameter"),
    ('[planners.x]\nname = "pso"\nparams = { w = 1979-05-27 }\n', "number, string or boolean"),
    ('planners = ["aco", "aco"]\nscenarios = ["grid:6x6:0.2"]\nseeds = 1\n', "unique"),
    ("seeds = -1\n", "seeds"), ('seeds = "9-3"\n', "A <= B"), ('seeds = "0-999999999999"\n', "at most 100000"),
    ("seeds = 999999999999\n", "at most 100000"), ("seeds = 2.5\n", "seeds"), ("seeds = true\n", "seeds"),
    ('seeds = [1, "a"]\n', "seeds"), ("seeds = []\n", "no seed"), ('seeds = "a"\n', "seeds"),
    ("seeds = [-1]\n", "negative"), ('scenarios = ["grid:6x6:0.2"]\nplanners = ["astar"]\nseeds = 0\n', "no seed"),
    ("seeds = [18446744073709551615]\n", "2**63"),
    ("iterations = 0\n", "iterations must be"), ("iterations = 2.5\n", "iterations must be"),
    ('iterations = "10"\n', "iterations must be"), ("iterations = 10000000\n", "iterations must be"),
    ("iterations = true\n", "iterations must be"), ("iterations = -1\n", "iterations must be"),
    ("jobs = 0\n", "jobs must be"), ("jobs = 1000\n", "jobs must be"), ("jobs = 2.0\n", "jobs must be"),
    ('out = ""\n', "out must be"), ("out = 5\n", "out must be"), ('executor = "mpi"\n', "executor must be"),
    ("executor = 1\n", "executor must be"), ('scheduler = ""\n', "scheduler must be"),
    ("scenarios = [\n", "not valid TOML"), ("= 3\n", "not valid TOML"), ('x = "\\q"\n', "not valid TOML"),
    (OK + 'out = "/dev/full"\n', "is a device"), (OK + 'out = "."\n', "not a folder"),
    (OK + 'out = "afile/x.csv"\n', "is a file, not a folder"), (OK + 'out = "/proc/x.csv"\n', "cannot write"),
    (OK + 'out = "results.png"\n', "overwrite the results"),
]
#: Command lines that must be refused (argv, words). The base below supplies what is not given.
BASE = {"--scenarios": ["grid:6x6:0.2"], "--planners": ["astar"], "--seeds": ["2"], "--iterations": ["2"],
        "--executor": ["inline"], "--out": ["r.csv"]}
BAD_ARGV: list[tuple[dict[str, list[str] | None], str]] = [
    *[({"--seeds": [v]}, "seeds") for v in ["-1", "9-3", "0-999999999999", "abc", "1,,2", "", "2.5", "1e3", "0x10",
                                            "\u0663", "9" * 40, "1-", "-", "3-4-5", "0"]],
    *[({"--iterations": [v]}, "iterations") for v in ["0", "-1", "2.5", "abc", "10000000", "nan", ""]],
    *[({"--jobs": [v]}, "jobs") for v in ["0", "-2", "1000", "x"]],
    ({"--executor": ["mpi"]}, "executor"), ({"--executor": [""]}, "executor"),
    ({"--scheduler": ["tcp://x:1"]}, "dask"), ({"--scheduler": [""], "--executor": None}, "scheduler"),
    ({"--scheduler": ["tcp://a\nb:1"], "--executor": None}, "scheduler"),
    ({"--scenarios": ["maze:6x6:0.2"]}, "unknown scenario"), ({"--scenarios": ["grid:6by6:0.2"]}, "RxC"),
    ({"--scenarios": ["grid:6x6:1.5"]}, "density"), ({"--scenarios": ["world:atlantis"]}, "atlantis"),
    ({"--scenarios": ["grid:6x6"]}, "unknown scenario"), ({"--scenarios": ["dynamic:6x6:0.2:0"]}, "PERIODS"),
    ({"--scenarios": ["grid:5000x5000:0.2"]}, "cells"), ({"--scenarios": [""]}, "no scenario"),
    ({"--scenarios": ["grid:6x6:0.2", "world:nosuch"]}, "nosuch"),
    ({"--scenarios": ["grid:6x6:0.2\x07"]}, "printable"),
    ({"--planners": ["antz"]}, "unknown planner"), ({"--planners": [""]}, "no planner"),
    ({"--planners": ["pdaco,antz"]}, "antz"), ({"--planners": ["astar", "astar"]}, "unique"),
    ({"--out": ["."]}, "not a folder"), ({"--out": ["/dev/full"]}, "is a device"),
    ({"--out": ["/proc/x.csv"]}, "cannot write"), ({"--out": ["afile/x.csv"]}, "is a file, not a folder"),
    ({"--out": ["afile/a/b/x.csv"]}, "is a file, not a folder"), ({"--out": [""]}, "empty"),
    ({"--out": ["r.png"]}, "overwrite the results"), ({"--out": ["adir"]}, "is a folder"),
    ({"--out": ["x" * 300 + ".csv"]}, "--out"), ({"--out": ["/sys/x.csv"]}, "cannot write"),
    ({"--file": ["missing.toml"]}, "cannot read"), ({"--file": ["adir"]}, "not a regular file"),
    ({"--file": ["binary.toml"]}, "UTF-8"),
    ({"--bogus": []}, "unrecognized"), ({"--seeds": []}, "expected one argument"),
    ({"extra": []}, "unrecognized"), ({"--scenarios": None}, "no scenario"), ({"--planners": None}, "no planner"),
    ({"--seeds": None}, "no seed"), ({"--retry-failed=3": []}, "ignored explicit argument"),
    ({"--no-plot=1": []}, "ignored explicit argument"),
]
#: Results files (contents of --out) that must be refused and left byte for byte.
HEADER = ",".join(sweep.COLUMNS)
BAD_RESULTS: list[tuple[bytes, str]] = [
    (bytes(range(256)) * 8, "not UTF-8"),
    (b"a,b\n1,2\n3,4", "other columns"),
    (b"a,b\n1,2\n", "other columns"),
    (b"x", "other columns"),
    (b"\xef\xbb\xbf" + HEADER.encode() + b"\n", "other columns"),  # a BOM from a spreadsheet
    ("scenario,planner\n".encode("utf-16"), "not UTF-8"),
    ((",".join(sweep.COLUMNS[:19]) + "\n").encode(), "older sweep"),
    # Rows of an export whose database is not beside it: they would be lost.
    ((HEADER + "\n1,2,3\n").encode(), "no database"),
    ((HEADER + '\n"a\nb",' + "x," * 23 + "\n").encode(), "no database"),
    ((HEADER + "\n" + "," * (len(sweep.COLUMNS)) + "\n").encode(), "no database"),
    ((HEADER.replace("run_id", "run") + "\n").encode(), "other columns"),
    (b"\x00" * 64, "other columns"),
]


#: Databases (contents of --out r.db) that must be refused and left byte for byte.
BAD_DATABASES: list[tuple[bytes, str]] = [
    (b"scenario,planner\n1,2\n", "not a results database"),
    (bytes(range(256)) * 8, "not a results database"),
    (b"SQLite format 3\x00" + b"\x00" * 84, "not a results database"),
]


def _argv(over: dict[str, list[str] | None]) -> list[str]:
    opts = dict(BASE)
    opts.update(over)
    out: list[str] = []
    for flag, values in opts.items():
        if values is not None:
            out += [flag, *values] if flag.startswith("-") or values else [flag]
    return out + ["--quiet", "--no-plot"]


def _snapshot(root: Path) -> dict[str, tuple]:
    """Every path under root: kind, size and content hash (files)."""
    snap = {}
    for p in sorted(root.rglob("*")):
        st_ = os.lstat(p)
        digest = hashlib.sha256(p.read_bytes()).hexdigest() if stat.S_ISREG(st_.st_mode) else ""
        snap[str(p.relative_to(root))] = (stat.S_IFMT(st_.st_mode), st_.st_size, digest)
    return snap


@pytest.fixture
def playground(tmp_path, monkeypatch):
    """A working folder with a regular file, a folder and a binary file in it; the sweep runs there."""
    (tmp_path / "afile").write_text("keep me")
    (tmp_path / "adir").mkdir()
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00bad")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _refused(capsys, rc: int, words: str = "") -> str:
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err, err
    assert words in err, (words, err)
    return err


def count_bad_inputs() -> dict[str, int]:
    """Distinct bad inputs by boundary, for the issue's tally."""
    return {"sweep file": len({b for b, _ in BAD_FILES}),
            "sweep CLI": len({json.dumps(o, sort_keys=True) for o, _ in BAD_ARGV}),
            "results file": len({b for b, _ in BAD_RESULTS}) + len({b for b, _ in BAD_DATABASES})}


def test_the_suite_tries_enough_distinct_bad_inputs():
    counts = count_bad_inputs()
    assert counts["sweep file"] >= 75 and counts["sweep CLI"] >= 60 and counts["results file"] >= 12, counts


@pytest.mark.parametrize("body, words", BAD_FILES, ids=lambda x: x[:40] if isinstance(x, str) else None)
def test_a_bad_sweep_file_exits_2_and_changes_nothing(playground, capsys, body, words):
    (playground / "s.toml").write_text(body)
    before = _snapshot(playground)
    _refused(capsys, sweep.main(["--file", "s.toml", "--executor", "inline", "--quiet"]), words)
    assert _snapshot(playground) == before
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


@pytest.mark.parametrize("over, words", BAD_ARGV, ids=lambda x: json.dumps(x)[:40] if isinstance(x, dict) else None)
def test_a_bad_command_line_exits_2_and_changes_nothing(playground, capsys, over, words):
    before = _snapshot(playground)
    _refused(capsys, sweep.main(_argv(over)), words)
    assert _snapshot(playground) == before


@pytest.mark.parametrize("data, words", BAD_RESULTS, ids=lambda x: repr(x)[:30] if isinstance(x, bytes) else None)
def test_a_results_file_not_ours_is_refused_and_left_byte_for_byte(playground, capsys, data, words):
    (playground / "r.csv").write_bytes(data)
    before = _snapshot(playground)
    _refused(capsys, sweep.main(_argv({})), words)
    assert _snapshot(playground) == before


@pytest.mark.parametrize("data, words", BAD_DATABASES, ids=lambda x: repr(x)[:30] if isinstance(x, bytes) else None)
def test_a_database_not_ours_is_refused_and_left_byte_for_byte(playground, capsys, data, words):
    (playground / "r.db").write_bytes(data)
    before = _snapshot(playground)
    _refused(capsys, sweep.main(_argv({"--out": ["r.db"]})), words)
    assert _snapshot(playground) == before


# -- hypothesis ----------------------------------------------------------------------
GOOD_SCENARIOS = ["grid:6x6:0.2", "grid:5x7:0.1", "dynamic:6x6:0.2:2", "grid:6x6:0.97", "grid:6x6:0.2 ",
                  " dynamic:5x5:0.1:1", "grid:2x2:0"]
BAD_SCENARIOS = ["grid:6x6", "grid:0x6:0.2", "grid:6x6:nan", "dynamic:6x6:0.2:0", "world:nosuch", "maze:1:2", ""]
GOOD_PLANNERS = ["astar", "dijkstra", "dstar-lite", "aco", "pdaco", "pso", "rrt", "qlearning", "dstar_lite", "PSO"]
BAD_PLANNERS = ["antz", "", "A_STAR"]
GOOD_SEEDS = ["1", "0-1", "3,5", "2", "7", "1,1"]
BAD_SEEDS = ["-1", "9-3", "0-999999999999", "x", "", "1,,2", "0"]


def mostly(good, bad):
    """``good`` about five times in six, else ``bad``: most fuzzed sweeps then get as far as running."""
    return st.integers(0, 5).flatmap(lambda i: bad if i == 5 else good)


SCENARIOS = mostly(st.sampled_from(GOOD_SCENARIOS), st.sampled_from(BAD_SCENARIOS))
PLANNER_NAMES = mostly(st.sampled_from(GOOD_PLANNERS), st.sampled_from(BAD_PLANNERS))
SEEDS = mostly(st.sampled_from(GOOD_SEEDS), st.one_of(st.sampled_from(BAD_SEEDS), st.text(max_size=4)))
ITERATIONS = mostly(st.integers(1, 3).map(str), st.sampled_from(["2.5", "x", "10000000", "", "0", "-1"]))
OUTS = mostly(st.sampled_from(["r.csv", "sub/dir/r.csv", "r", "r.CSV"]),
              st.sampled_from(["afile/r.csv", "adir", ".", "/dev/full", "r.png"]))


@st.composite
def command_lines(draw):
    over: dict[str, list[str] | None] = {
        "--scenarios": draw(st.lists(SCENARIOS, min_size=1, max_size=2)),
        "--planners": draw(st.lists(PLANNER_NAMES, min_size=1, max_size=2, unique=True)),
        "--seeds": [draw(SEEDS)],
        "--iterations": [draw(ITERATIONS)],
        "--out": [draw(OUTS)],
    }
    if draw(st.integers(0, 9)) == 9:
        over[draw(st.sampled_from(["--scenarios", "--planners", "--seeds"]))] = None
    if draw(st.booleans()):
        over["--retry-failed"] = []
    return over


@FUZZ
@given(command_lines())
def test_fuzzed_command_lines_run_correctly_or_exit_2(playground, capsys, over):
    for p in ("r.csv", "r.CSV", "r.db", "r", "r_summary.md", "sub"):
        if (playground / p).is_file():
            (playground / p).unlink()
    before = _snapshot(playground)
    rc = sweep.main(_argv(over))
    out = capsys.readouterr()
    if rc == 2:
        assert out.err.count("\n") == 1 and out.err.startswith("error: "), out.err
        assert _snapshot(playground) == before
        return
    assert rc == 0, out.err
    csv_path = Path(over["--out"][0])
    if csv_path.suffix.lower() == ".csv":
        rows = list(csv.DictReader(open(csv_path, newline="")))
    else:  # the database itself
        rows = read(SWEEP, csv_path)
    assert rows and all(len(r) == len(sweep.COLUMNS) and len(r["run_id"]) == 16 for r in rows)
    for r in rows:
        assert r["success"] in ("True", "False")
        if r["success"] == "True":
            assert math.isfinite(float(r["length"])) and float(r["gap_pct"]) >= -1e-9
    # Only the results, the summary and their folder are new; nothing else changed.
    stem = csv_path.with_suffix("") if csv_path.suffix else csv_path
    mine = {str(csv_path), f"{stem}.db", f"{stem}_summary.md", *(str(p) for p in csv_path.parents if str(p) != ".")}
    after = _snapshot(playground)
    assert {k: v for k, v in after.items() if k not in mine} == {k: v for k, v in before.items() if k not in mine}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


VALUES = st.one_of(st.integers(-3, 5), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                   st.text(max_size=5), st.lists(st.integers(0, 3), max_size=2))
GOOD_PARAMS = {"aco": {"n_ants": st.integers(1, 20), "alpha": st.floats(0, 3), "beta": st.floats(0, 9)},
               "pdaco": {"n_ants": st.integers(1, 20), "c": st.floats(0, 2)},
               "pso": {"w": st.floats(0, 2), "n_particles": st.integers(1, 30), "c1": st.floats(0, 3)},
               "rrt": {"step": st.floats(0.5, 5), "goal_bias": st.floats(0, 0.9), "n_trees": st.integers(1, 5)},
               "qlearning": {"shaping": st.floats(0, 2), "gamma": st.floats(0.5, 1)}}
BAD_PARAM = st.fixed_dictionaries({}, optional={
    "n_ants": VALUES, "w": VALUES, "step": VALUES, "shaping": VALUES, "bogus": VALUES,
    "alpha": st.dictionaries(st.just("a"), st.integers(0, 2), min_size=1)})


@st.composite
def planner_table(draw):
    name = draw(st.sampled_from(sorted(GOOD_PARAMS)))
    if draw(st.integers(0, 3)) == 3:
        return draw(PLANNER_NAMES), draw(BAD_PARAM)
    names = draw(st.lists(st.sampled_from(sorted(GOOD_PARAMS[name])), max_size=2, unique=True))
    return name, {k: draw(GOOD_PARAMS[name][k]) for k in names}


@st.composite
def sweep_files(draw):
    keys: dict[str, object] = {
        "scenarios": draw(mostly(st.lists(SCENARIOS, min_size=1, max_size=2), VALUES)),
        "seeds": draw(mostly(st.one_of(st.integers(1, 3), SEEDS, st.lists(st.integers(0, 9), min_size=1, max_size=3)),
                             st.one_of(st.integers(-1, 0), VALUES))),
        "iterations": draw(mostly(st.integers(1, 3), st.one_of(st.integers(-1, 0), VALUES))),
        "out": draw(mostly(st.sampled_from(["r.csv", "results/r.csv"]),
                           st.one_of(st.sampled_from(["/dev/full", "afile/x.csv", "adir", ""]), VALUES))),
    }
    if draw(st.integers(0, 5)) == 5:
        keys[draw(st.sampled_from(["jobs", "executor", "scheduler", "speed"]))] = draw(VALUES)
    if draw(st.integers(0, 5)) == 5:
        del keys[draw(st.sampled_from(sorted(keys)))]
    lines = [f"{k} = {_toml_value(v)}" for k, v in keys.items()]
    if draw(st.booleans()):
        lines.append(f"planners = {_toml_value(draw(st.lists(PLANNER_NAMES, min_size=1, max_size=2, unique=True)))}")
    else:
        for i in range(draw(st.integers(1, 2))):
            name, params = draw(planner_table())
            lines.append(f"[planners.v{i}]")
            lines.append(f"name = {_toml_value(name)}")
            lines.append(f"params = {_toml_value(params)}")
    return "\n".join(lines) + "\n"


@FUZZ
@given(sweep_files())
def test_fuzzed_sweep_files_run_correctly_or_exit_2(playground, capsys, body):
    # What the sweep may write: the outputs the file names (a drawn odd name is a
    # name the user gave) and their summaries.
    try:
        named = tomllib.loads(body).get("out")
    except tomllib.TOMLDecodeError:
        named = None
    allowed = ("r.csv", "r.db", "r_summary.md", "results")
    if isinstance(named, str) and named and "/" not in named and "\0" not in named:
        allowed += (named, Path(named).stem + "_summary.md", Path(named).stem + ".db")
    for p in allowed:
        path = playground / p
        if path.is_file():
            path.unlink()
    (playground / "s.toml").write_text(body)
    before = _snapshot(playground)
    rc = sweep.main(["--file", "s.toml", "--executor", "inline", "--quiet", "--no-plot"])
    out = capsys.readouterr()
    if rc == 2:
        assert out.err.count("\n") == 1 and out.err.startswith("error: "), out.err
        assert _snapshot(playground) == before
        return
    assert rc == 0, out.err
    after = _snapshot(playground)
    changed = {k for k in set(after) | set(before) if after.get(k) != before.get(k)}
    assert all(k.startswith(allowed) for k in changed), changed
