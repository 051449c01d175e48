"""Planners from outside the project and the registry's one spelling rule (issue 13).

The planner of tests/data/ext_planners/mymod.py (the worked example of
docs/adding_a_planner.md) flies a world and runs in a sweep of spawned
workers that resolve ``mymod:MyPlanner`` themselves; an installed package's
entry point is found; a Planner instance is accepted by ``solve`` and
``Mission``; every spelling of a name selects the same planner.
"""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks import paper, sweep
from benchmarks.sweep_runs import TIMING_COLUMNS, effective_params, parse_scenario, world_iterations
from planning import api
from planning.api import canonical_name, make_planner, planner_class, solve
from planning.changes import random_grid
from planning.search import astar

ROOT = Path(__file__).resolve().parents[1]
EXT = ROOT / "tests" / "data" / "ext_planners"
SWEEP_FILE = ROOT / "tests" / "data" / "sweeps" / "ext_planner.toml"
DOC = ROOT / "docs" / "adding_a_planner.md"


@pytest.fixture(autouse=True)
def _mymod_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(EXT))


def _env() -> dict[str, str]:
    # The planner's folder, then this checkout (so a worktree tests its own copy).
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(EXT), str(ROOT)])}


def _deterministic(rows: list[dict]) -> list[dict]:
    """Rows without their timing columns, in key order (values as the CSV spells them)."""
    out = [{k: str(v) for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]
    return sorted(out, key=lambda r: (r["scenario"], r["planner"], r["seed"]))


def test_the_doc_shows_the_example_file_verbatim():
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)
    assert (EXT / "mymod.py").read_text(encoding="utf-8") in blocks


def test_an_outside_planner_flies_the_static_world(tmp_path):
    log = tmp_path / "ext.json"
    proc = subprocess.run([sys.executable, "-m", "sim.run", "--world", "static", "--planner", "mymod:MyPlanner",
                           "--no-video", "--quiet", "--log", str(log)],
                          cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "ARRIVED (static, mymod:MyPlanner" in proc.stdout
    data = json.loads(log.read_text())
    assert data["inputs"]["planner"] == "mymod:MyPlanner"
    assert data["inputs"]["iterations"] == 1  # it declares itself one-shot
    assert data["result"]["arrived"] and data["result"]["replans"] > 0


def test_help_planner_prints_the_outside_planners_declaration():
    proc = subprocess.run([sys.executable, "-m", "sim.run", "--planner", "mymod:MyPlanner", "--help-planner"],
                          env=_env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Weighted A*" in proc.stdout and "one-shot" in proc.stdout
    assert "weight: real in [1, 10], default 1.5" in proc.stdout


def test_a_sweep_in_two_spawned_workers_resolves_the_outside_planner_itself(tmp_path):
    out = tmp_path / "ext.csv"
    proc = subprocess.run([sys.executable, "-m", "benchmarks.sweep", "--file", str(SWEEP_FILE), "--out", str(out),
                           "--no-plot", "--quiet"], cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "(local)" in proc.stdout  # the file asks for 2 local worker processes
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 * 3 * 4 and not any(r["error"] for r in rows)
    mine = [r for r in rows if r["planner"].startswith("mine")]
    assert mine and all(r["name"] == "mymod:MyPlanner" and r["success"] == "True" for r in mine)
    assert {json.loads(r["params"])["weight"] for r in mine} == {1.5, 3.0}
    # The same rows in this process: the workers built the same planner.
    cfg = sweep.SweepConfig(**{k: v for k, v in sweep.load_file(SWEEP_FILE).items() if k not in ("executor", "jobs")})
    inline = sweep.run_sweep(sweep.expand(cfg), tmp_path / "inline.csv", executor="inline", progress=False)
    assert _deterministic(rows) == _deterministic(inline)


def test_a_dask_sweep_resolves_the_outside_planner_in_its_worker_processes(tmp_path):
    pytest.importorskip("dask.distributed")
    out = tmp_path / "dask.csv"
    # A LocalCluster of 2 worker processes: each imports mymod from its own PYTHONPATH.
    proc = subprocess.run([sys.executable, "-m", "benchmarks.sweep", "--file", str(SWEEP_FILE), "--executor", "dask",
                           "--out", str(out), "--no-plot", "--quiet"],
                          cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 24 and not any(r["error"] for r in rows)
    assert sum(r["name"] == "mymod:MyPlanner" for r in rows) == 16


def test_an_installed_package_is_found_through_its_entry_point(tmp_path, monkeypatch):
    dist = tmp_path / "my_planners-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: my-planners\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[{api.ENTRY_POINT_GROUP}]\nWeighted_Astar = mymod:MyPlanner\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    api.refresh()
    try:
        assert "weighted-astar" in api.known_names()
        p = make_planner("weighted_astar", seed=0, weight=2.0)
        assert type(p).__name__ == "MyPlanner" and p.params == {"weight": 2.0}
        assert sweep.parse_planner("weighted-astar").name == "weighted-astar"
    finally:
        monkeypatch.undo()
        api.refresh()
    assert "weighted-astar" not in api.known_names()


def test_solve_and_make_planner_take_an_instance_or_a_class():
    mymod = pytest.importorskip("mymod")
    grid = random_grid(12, 12, 0.25, np.random.default_rng(5_310_447), protected=[(0, 0), (11, 11)], solvable=True)
    res = solve(mymod.MyPlanner(seed=0, weight=1.0), grid, (0, 0), (11, 11), iterations=2)
    assert res.success and res.length == pytest.approx(astar(grid, (0, 0), (11, 11))[1])  # weight 1 is A*
    assert make_planner(mymod.MyPlanner, weight=2.0).params["weight"] == 2.0
    with pytest.raises(ValueError, match="instance comes with its parameters"):
        solve(mymod.MyPlanner(seed=0), grid, (0, 0), (11, 11), weight=2.0)


def test_mission_flies_a_planner_instance():
    from sim.flight import Mission
    from worlds import load

    mymod = pytest.importorskip("mymod")
    with Mission(load("static"), planner=mymod.MyPlanner(seed=0, weight=1.0), seed=4_411) as m:
        assert m.planner_name == "my-planner" and m.iterations == 1
        res, _ = m.run(max_time=3.0)
    assert res.replans >= 1


@pytest.mark.parametrize("spelling", ["dstar_lite", "DStar-Lite", " dstar-lite ", "D*-Lite"])
def test_every_spelling_selects_one_planner_and_its_facts(spelling):
    assert canonical_name(spelling) == "dstar-lite"
    assert planner_class(spelling).one_shot
    assert sweep.parse_planner(spelling).name == "dstar-lite"
    assert world_iterations("static", spelling) == 1  # not the world's 30


def test_a_mission_of_dstar_lite_runs_one_iteration_and_is_named_right():
    from sim.flight import Mission
    from worlds import load

    with Mission(load("static"), planner="dstar_lite", seed=3) as m:
        assert m.planner_name == "dstar-lite" and m.iterations == 1


def test_the_worlds_own_planner_keeps_its_params_whatever_its_spelling():
    from sim.flight import Mission
    from worlds import loads

    text = (ROOT / "worlds" / "static.toml").read_text().replace('name = "pdaco"', 'name = "PDACO"')
    text += "\n[planner.params]\nn_ants = 7\n"
    spec = loads(text, source="static-variant.toml")
    for planner in (None, "pdaco"):
        with Mission(spec, planner=planner, seed=3) as m:
            assert m.planner.params["n_ants"] == 7


def test_a_world_file_names_an_outside_planner_and_its_params_are_checked():
    from sim.flight import Mission
    from worlds import WorldError, loads

    base = (ROOT / "worlds" / "static.toml").read_text().replace('name = "pdaco"', 'name = "mymod:MyPlanner"')
    with Mission(loads(base + "\n[planner.params]\nweight = 2.0\n", source="ext.toml"), seed=3) as m:
        assert m.planner.params == {"weight": 2.0} and m.iterations == 1
    with pytest.raises(WorldError, match=r"ext.toml: \[planner.params\]: my-planner: weight must be .* \[1, 10\]"):
        Mission(loads(base + "\n[planner.params]\nweight = 20.0\n", source="ext.toml"), seed=3)


def test_the_arena_takes_an_outside_planner_with_its_full_params():
    from benchmarks import arena

    flights = arena.expand(["static"], ["mymod:MyPlanner", "astar"], [7_001], 0.1)
    assert [f.planner for f in flights] == ["mymod:MyPlanner", "astar"]
    assert json.loads(flights[0].planner_params) == {"weight": 1.5}


def test_eq5_T_follows_the_declared_period_parameter():
    dyn = parse_scenario("dynamic:12x12:0.2:2")
    assert effective_params(dyn, "pdaco-plus", {}, 17)["period"] == 17
    assert effective_params(dyn, "aco", {}, 17)["period"] == 30  # ACO has no eq. 5: its default stays
    assert paper.period_params("pdaco", 12) == {"period": 12} and paper.period_params("rrt", 12) == {}


def test_plots_read_labels_and_colours_from_the_planner():
    assert paper.label("theta-star") == "Theta*" and paper.label("mymod:MyPlanner") == "Weighted A*"
    assert paper.colour("mymod:MyPlanner") == "tab:olive"
    assert paper.label("a-variant-label") == "a-variant-label"  # no KeyError for what is not a planner
    assert paper.colour("a-variant-label") == "tab:grey"


@pytest.mark.parametrize("bad, words", [
    ("mymod:NoSuch", "has no 'NoSuch'"), ("no_such_module:X", "cannot import"), ("numpy:ndarray", "not a planning"),
    (":X", "package.module:Class"), ("teleport", "unknown planner"),
])
def test_a_bad_reference_is_one_line_naming_it(bad, words):
    with pytest.raises(ValueError) as err:
        make_planner(bad)
    assert words in str(err.value) and "\n" not in str(err.value)
