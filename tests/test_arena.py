"""benchmarks.arena: a quick arena end to end, resuming, the summary's pairing, bad input."""

from __future__ import annotations

import csv
import datetime
import hashlib
import json
import math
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
    skip = arena.VOLATILE_COLUMNS | {"commit", "dirty", "version"}
    out = [{k: v for k, v in r.items() if k not in skip} for r in rows]
    return sorted(out, key=lambda r: tuple(r[k] for k in arena.KEY_COLUMNS))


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
    rows = _read(out)
    assert len(rows) == 2 * 2 * 2
    assert {(r["world"], r["planner"], r["seed"]) for r in rows} == {
        (w, p, s) for w in ("static", "convoy") for p in ("pdaco", "astar") for s in ("3", "4")}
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
        assert r["host"] and r["version"] not in ("",)
        assert datetime.datetime.fromisoformat(r["date"]).tzinfo is not None
        assert r["commit"] == "None" or len(r["commit"]) == 40
        assert r["dirty"] in (("None",) if r["commit"] == "None" else ("True", "False"))
        assert float(r["flight_time"]) > 0 and float(r["distance"]) > 0
        assert 0 <= float(r["planning_share"]) <= 1
        assert int(r["backtracks"]) >= 0
    params = {r["planner"]: json.loads(r["planner_params"]) for r in rows}
    # The colony's full configuration, defaults included, not just what the world file sets.
    assert {"n_ants", "alpha", "beta", "rho", "c", "diffusion"} <= set(params["pdaco"])
    assert params["pdaco"]["diffusion"] is True
    assert int(next(r for r in rows if r["planner"] == "astar")["iterations"]) == 1


def test_quick_arena_summary_and_plot(short_run):
    _, out = short_run
    text = (out.parent / arena.SUMMARY_NAME).read_text()
    table = [line for line in text.splitlines() if line.startswith("| ") and "---" not in line][1:]
    assert [tuple(c.strip() for c in line.split("|")[1:3]) for line in table] == [
        ("static", "pdaco"), ("static", "astar"), ("convoy", "pdaco"), ("convoy", "astar")]
    for line in table:
        cells = [c.strip() for c in line.split("|")[1:-1]]
        assert cells[2] == "2"  # flights
        if cells[1] == "astar":
            assert cells[8] == "1 (reference)"
    png = out.parent / arena.PLOT_NAME
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_an_interrupted_arena_resumes_the_missing_flights_and_gets_the_same_rows(short_run, tmp_path, capsys):
    _, out = short_run
    full = out.read_text().splitlines(keepends=True)
    resumed = tmp_path / "flights.csv"
    # Three flights lost, the last line cut half-way (a kill while writing).
    resumed.write_text("".join(full[:-3]) + full[-3][: len(full[-3]) // 2])
    assert arena.main(SHORT + ["--out", str(resumed)]) == 0
    again = _read(resumed)
    assert len(again) == len(full) - 1
    # A flight is a function of its key: same outcome, times, distance and clearance in another process.
    assert _stable(again) == _stable(_read(out))
    # Rows already there are not flown again: they keep their dates.
    dates = {tuple(r[k] for k in arena.KEY_COLUMNS): r["date"] for r in _read(out)}
    kept = [r for r in again[: len(full) - 4]]
    assert all(r["date"] == dates[tuple(r[k] for k in arena.KEY_COLUMNS)] for r in kept)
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
    out2.write_text("".join(out.read_text().splitlines(keepends=True)[:5]))
    assert arena.main(FULL + ["--out", str(out2), "--no-plot"]) == 0
    assert _stable(_read(out2)) == _stable(rows)


# -- the summary --------------------------------------------------------------------------
def _row(planner: str, seed: int, outcome: str = "arrived", t: float = 10.0, d: float = 50.0, **kw) -> dict:
    r = {c: "" for c in arena.COLUMNS}
    r.update(world="w", world_sha256="abc", planner=planner, planner_params="{}", seed=str(seed), dropout="0.1",
             nominal="False", max_time="None", scenario_drawn="True", outcome=outcome,
             arrived=str(outcome == "arrived"), flight_time=repr(t), distance=repr(d), min_clearance="0.5",
             ambushes="0", backtracks="0", planning_seconds="1.0", wall_seconds="4.0")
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
    assert s["reversals_from"] == "reversals" and s["reversals_max"] == 3 and s["reversals_mean"] == 2.0
    assert s["planning_share"] == pytest.approx(0.25)
    assert s["time_ratio"].n == 0  # no A* in the rows
    # Without the mission's count the arena's backtrack count stands in, marked.
    (s,) = arena.summarize([_row("pdaco", 0, backtracks=2)])
    assert s["reversals_from"] == "backtracks" and s["reversals_max"] == 2
    assert "2 / 2.00*" in arena.summary_markdown([s])


# -- pieces ----------------------------------------------------------------------------------
def test_backtracks_count_turns_of_the_progress_towards_the_goal():
    x = np.concatenate([np.linspace(0, 30, 31), np.linspace(30, 15, 16), np.linspace(15, 50, 36)])
    path = np.column_stack([x, np.zeros_like(x)])
    assert arena.backtracks(path, (0, 0), (50, 0)) == 2
    # Wobbles under the hysteresis and detours sideways are not reversals.
    wobble = np.column_stack([np.linspace(0, 50, 200) + 2 * np.sin(np.arange(200)), 10 * np.sin(np.arange(200) / 9)])
    assert arena.backtracks(wobble, (0, 0), (50, 0)) == 0
    assert arena.backtracks(path[:1], (0, 0), (50, 0)) == 0


def test_full_params_from_config_signature_or_params():
    from planning.api import make_planner

    pd = arena.full_params(make_planner("pdaco", seed=0, c=1.0), {"c": 1.0})
    assert pd["c"] == 1.0 and "n_ants" in pd and pd["diffusion"] is True
    rrt = arena.full_params(make_planner("rrt", seed=0, n_trees=3), {"n_trees": 3})
    assert rrt["n_trees"] == 3 and "goal_bias" in rrt and "seed" not in rrt

    class WithParams:
        params = {"k": np.int64(2), "v": (1.0, 2.0)}

    assert arena.full_params(WithParams()) == {"k": 2, "v": [1.0, 2.0]}
    assert arena.params_json({"b": 1, "a": None}) == '{"a":null,"b":1}'


def test_outcome_and_provenance_helpers(tmp_path):
    class R:
        arrived, reason = False, "collision with lane3_b at t = 18.37 s"

    assert arena.outcome_of(R()) == "collision"
    R.reason = "time limit of 60 s reached"
    assert arena.outcome_of(R()) == "timeout"
    R.outcome = "arrived"
    assert arena.outcome_of(R()) == "arrived"
    assert arena.git_commit(tmp_path) is None and arena.git_dirty(tmp_path) is None
    f = tmp_path / "w.toml"
    f.write_bytes(b"abc")
    assert arena.file_sha256(f) == hashlib.sha256(b"abc").hexdigest()
    p = arena.provenance()
    assert set(p) == {"version", "commit", "dirty", "host", "python", "numpy"}


# -- bad input -----------------------------------------------------------------------------
@pytest.mark.parametrize("args, words", [
    (["--worlds", "atlantis"], "atlantis"),
    (["--planners", "teleport"], "unknown planner"),
    (["--dropout", "1.5"], "--dropout"),
    (["--seeds", "9-3"], "seeds"),
    (["--max-time", "-1"], "--max-time"),
    (["--jobs", "0"], "--jobs"),
    (["--frobnicate"], "unrecognized"),
])
def test_bad_input_is_one_line_and_exit_2_before_any_file(tmp_path, capsys, args, words):
    out = tmp_path / "sub" / "flights.csv"
    assert arena.main(args + ["--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and words in err[0]
    assert not out.exists()


def test_bad_output_paths(tmp_path, capsys):
    assert arena.main(["--out", str(tmp_path), "--worlds", "static", "--seeds", "1"]) == 2
    assert "folder" in capsys.readouterr().err
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    assert arena.main(["--out", str(other), "--worlds", "static", "--seeds", "1"]) == 2
    assert "other columns" in capsys.readouterr().err
    assert other.read_text() == "a,b\n1,2\n"
    assert arena.main(["--summary-only", "--out", str(tmp_path / "none.csv")]) == 2
    assert "run the arena first" in capsys.readouterr().err
