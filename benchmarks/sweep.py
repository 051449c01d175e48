"""Monte Carlo sweeps: scenarios x planners x seeds, locally or on a Dask cluster.

::

    python -m benchmarks.sweep --scenarios grid:20x20:0.25 --planners pdaco aco --seeds 100
    python -m benchmarks.sweep --file benchmarks/sweeps/paper20.toml
    python -m benchmarks.sweep --file benchmarks/sweeps/flights.toml --scheduler tcp://host:8786

Every run is a pure function of a :class:`~benchmarks.sweep_runs.RunSpec`
(``benchmarks/sweep_runs.py``: scenario forms, row columns), a run kind of
the one runner (``benchmarks/runner``), whose executors serve

- ``local`` (default): a process pool, ``spawn`` context, numba on one
  thread per worker, ``--jobs`` workers (default: all cores);
- ``dask``: a ``dask.distributed`` cluster through ``Client.get_executor()``;
  ``--scheduler ADDRESS`` joins a running one, without it a LocalCluster of
  ``--jobs`` single-threaded workers is started;
- ``inline``: in this process, one run after another (debugging, tests).

Each finished run is written to the results database (SQLite in OMPL's
benchmark schema: ``benchmarks/runner/database.py``) at once, so an
interrupted sweep loses no finished run; started again it skips every run
already there. ``--out NAME.csv`` (default ``results/sweep.csv``) keeps
its meaning: the database is ``NAME.db`` beside it and the CSV its flat
export; ``--out NAME.db`` writes the database alone. A run is known by its
``run_id``, a hash of everything that determines its row: the scenario's
definition (and for flights the world file's SHA-256), the planner's
registry name and full parameters (defaults included), the seed, the
iterations, the project version and the flight version. A row under the
same scenario, planner label, seed and iterations but another definition
(parameters or a world file changed since) is refused: choose another
``--out``. A run that raises is a row with its error and the sweep goes on;
such failed rows count as done unless ``--retry-failed`` is given. A
results file that is not a sweep's is refused and never modified. At the
end a summary per scenario and planner (``benchmarks/sweep_summary.py``) is
printed and written beside the database as ``<stem>_summary.md``, and box
plots as ``<stem>.png``.

Sweep file (TOML; every key optional, the command line overrides it)::

    scenarios = ["grid:20x20:0.25", "dynamic:20x20:0.25:8"]
    planners = ["pdaco", "aco"]        # or "package.module:Class", or a table of variants:
    # [planners.pdaco-c1]
    # name = "pdaco"
    # params = { c = 1.0 }
    seeds = 100                        # 0..99; or "10-19", or [1, 5, 7]
    iterations = 100
    out = "results/sweep.csv"
    executor = "local"                 # local | dask | inline
    jobs = 2
    scheduler = "tcp://host:8786"
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from benchmarks.runner import run as runner
from benchmarks.runner.cli import Parser, add_run_options, command_line, parse_seeds, report, short, split
from benchmarks.runner.database import ResultsDB
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.executors import EXECUTORS, MAX_JOBS
from benchmarks.runner.kinds import SWEEP
from benchmarks.runner.paths import Outputs, outputs_for
from benchmarks.sweep_runs import RunSpec, parse_scenario, world_iterations
from benchmarks.sweep_summary import plot, summarize, write_summary
from planning.api import MAX_ITERATIONS, canonical_name, known_names, make_planner

__all__ = ["SweepError", "PlannerChoice", "SweepConfig", "COLUMNS", "parse_seeds", "parse_planner", "load_file",
           "expand", "check_stale", "run_sweep", "config_from_args", "output_paths", "summarize", "main"]

FILE_KEYS = ("scenarios", "planners", "seeds", "iterations", "out", "executor", "jobs", "scheduler")
DEFAULT_OUT = "results/sweep.csv"
#: The CSV export's columns.
COLUMNS = SWEEP.columns
#: Most runs in one sweep.
MAX_RUNS = 1_000_000


class SweepError(RunnerError):
    """Bad sweep input (scenario, planner, seeds, sweep file, results file)."""


# -- what to run -------------------------------------------------------------
# -- what to run -------------------------------------------------------------
@dataclass(frozen=True)
class PlannerChoice:
    """A planner of the sweep: its label in the results, registry name and parameters."""

    label: str
    name: str
    params: tuple[tuple[str, Any], ...] = ()


@dataclass
class SweepConfig:
    """A sweep before it is expanded into runs (see the module docstring)."""

    scenarios: list[str] = field(default_factory=list)
    planners: list[PlannerChoice] = field(default_factory=list)
    seeds: tuple[int, ...] = ()
    iterations: int = 100
    out: str = DEFAULT_OUT
    executor: str = "local"
    jobs: int | None = None
    scheduler: str | None = None
    #: Where ``out`` came from, for messages: ``--out`` or ``out in sweep file PATH``.
    out_source: str = "--out"


def _check_label(label: Any, where: str) -> str:
    if not isinstance(label, str) or not label.strip():
        raise SweepError(f"{where}: a planner label must be a non-empty string, got {short(label)}")
    if len(label) > 100 or any(not ch.isprintable() for ch in label):
        raise SweepError(f"{where}: planner label {short(label)} must be at most 100 printable characters")
    return label


def parse_planner(label: str, name: str | None = None, params: dict | None = None,
                  where: str = "") -> PlannerChoice:
    """Check a planner (a registered name, an alias or ``package.module:Class``) and its parameters.

    Parameters must be numbers, strings or booleans (no tables or arrays);
    the planner is built once with them, so an unknown name or a bad value
    is refused here, before any run, with the planner's own message.
    """
    at = f"{where}: " if where else ""
    _check_label(label, where or "planners")
    if name is not None and not isinstance(name, str):
        raise SweepError(f"{at}planners.{label}: name must be a string, got {short(name)}")
    try:
        key = canonical_name(name or label)
    except ValueError as err:
        raise SweepError(f"{at}{err}") from None
    params = dict(params or {})
    for k, v in params.items():
        if isinstance(v, dict):
            raise SweepError(f"{at}planners.{label}.params.{k}: a nested table is not a planner parameter; "
                             "give a number, string or boolean")
        if not isinstance(v, (bool, int, float, str)):
            raise SweepError(f"{at}planners.{label}.params.{k} must be a number, string or boolean, "
                             f"got {short(v)} ({type(v).__name__})")
    try:
        make_planner(key, seed=0, **params)
    except (ValueError, TypeError) as err:
        raise SweepError(f"{at}planners.{label}: {err}") from None
    return PlannerChoice(label=label, name=key, params=tuple(sorted(params.items())))




def _read_toml(path: Path) -> dict[str, Any]:
    """The TOML table of a sweep file, or SweepError saying why it cannot be read."""
    try:
        if path.exists() and not path.is_file():
            raise SweepError(f"sweep file {path} is not a regular file")
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise SweepError(f"cannot read sweep file {path}: {err.strerror}") from None
    except UnicodeDecodeError:
        raise SweepError(f"sweep file {path} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as err:
        raise SweepError(f"sweep file {path} is not valid TOML: {err}") from None


def _file_planners(v: Any, where: str) -> list:
    """A sweep file's ``planners``: a list of names, or a table of labelled variants (name and/or params)."""
    if isinstance(v, list):
        if not (v and all(isinstance(s, str) for s in v)):
            raise SweepError(f"{where}: planners must be a non-empty list of names, got {v!r}")
        return [parse_planner(s, where=where) for s in v]
    if not (isinstance(v, dict) and v):
        raise SweepError(f"{where}: planners must be a list of names or a table of variants, got {v!r}")
    choices = []
    for label, body in v.items():
        if not isinstance(body, dict):
            raise SweepError(f"{where}: planners.{label} must be a table with name and/or params")
        bad = sorted(set(body) - {"name", "params"})
        if bad:
            raise SweepError(f"{where}: planners.{label}: unknown key {bad[0]!r}; known keys: name, params")
        if not isinstance(body.get("name", label), str) or not isinstance(body.get("params", {}), dict):
            raise SweepError(f"{where}: planners.{label}: name must be a string and params a table")
        choices.append(parse_planner(label, body.get("name"), body.get("params"), where=where))
    return choices


def load_file(path: str | Path) -> dict[str, Any]:
    """Read and check a sweep file; returns the keys it sets, parsed.

    Raises
    ------
    SweepError
        For a missing or malformed file, an unknown key or a value of the wrong type.
    """
    path = Path(path)
    data = _read_toml(path)
    where = f"sweep file {path}"
    unknown = sorted(set(data) - set(FILE_KEYS))
    if unknown:
        raise SweepError(f"{where}: unknown key {unknown[0]!r}; known keys: {', '.join(FILE_KEYS)}")
    out: dict[str, Any] = {}

    def need(key: str, ok: bool, kind: str) -> None:
        if not ok:
            raise SweepError(f"{where}: {key} must be {kind}, got {data[key]!r}")

    if "scenarios" in data:
        v = data["scenarios"]
        need("scenarios", isinstance(v, list) and bool(v) and all(isinstance(s, str) for s in v),
             "a non-empty list of scenario strings")
        out["scenarios"] = list(v)
    if "planners" in data:
        out["planners"] = _file_planners(data["planners"], where)
    if "seeds" in data:
        try:
            out["seeds"] = parse_seeds(data["seeds"])
        except RunnerError as err:
            raise SweepError(f"{where}: {err}") from None
    if "iterations" in data:
        v = data["iterations"]
        need("iterations", isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_ITERATIONS,
             f"an integer in [1, {MAX_ITERATIONS}]")
        out["iterations"] = v
    if "jobs" in data:
        v = data["jobs"]
        need("jobs", isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_JOBS,
             f"an integer in [1, {MAX_JOBS}]")
        out["jobs"] = v
    for key in ("out", "scheduler"):
        if key in data:
            need(key, isinstance(data[key], str) and bool(data[key].strip()) and "\0" not in data[key],
                 "a non-empty string")
            out[key] = data[key]
    if "out" in out:
        out["out_source"] = f"out in {where}"
    if "executor" in data:
        need("executor", isinstance(data["executor"], str) and data["executor"] in EXECUTORS,
             " or ".join(EXECUTORS))
        out["executor"] = data["executor"]
    return out


def expand(cfg: SweepConfig) -> list[RunSpec]:
    """The sweep's runs, scenario-major, in a fixed order.

    World scenarios run the world's iterations per sensing period (one for
    the deterministic searches), whatever ``cfg.iterations`` says, so that
    the key records what ran.
    """
    if not cfg.scenarios:
        raise SweepError("no scenario: give --scenarios or scenarios in the sweep file")
    if not cfg.planners:
        raise SweepError("no planner: give --planners or planners in the sweep file")
    if not cfg.seeds:
        raise SweepError("no seed: give --seeds or seeds in the sweep file")
    if isinstance(cfg.iterations, bool) or not isinstance(cfg.iterations, int) \
            or not 1 <= cfg.iterations <= MAX_ITERATIONS:
        raise SweepError(f"iterations must be an integer in [1, {MAX_ITERATIONS}], got {cfg.iterations!r}")
    labels = [p.label for p in cfg.planners]
    if len(set(labels)) != len(labels):
        raise SweepError(f"planner labels must be unique, got {labels}")
    scenarios = list(dict.fromkeys(cfg.scenarios))
    n = len(scenarios) * len(cfg.planners) * len(cfg.seeds)
    if n > MAX_RUNS:
        raise SweepError(f"{len(scenarios)} scenarios x {len(cfg.planners)} planners x {len(cfg.seeds)} seeds "
                         f"= {n} runs; at most {MAX_RUNS} in one sweep")
    specs = []
    for text in scenarios:
        if not isinstance(text, str) or any(not ch.isprintable() for ch in text) or len(text) > 1000:
            raise SweepError(f"scenario {short(text)}: a scenario is a line of printable text")
        try:
            sc = parse_scenario(text)
        except ValueError as err:
            raise SweepError(str(err)) from None
        for p in cfg.planners:
            if sc.kind == "world":
                if p.params:
                    raise SweepError(f"scenario {text!r}: planner {p.label!r} has parameters, but a flight's "
                                     "come from its world file; make a world file variant instead")
                try:
                    its = world_iterations(sc.world, p.name)
                except (OSError, ValueError) as err:  # WorldError is a ValueError
                    raise SweepError(f"scenario {text!r}: {err}") from None
            else:
                its = cfg.iterations
            first = None
            for s in cfg.seeds:
                spec = RunSpec(sc.text, p.label, int(s), its, name=p.name, params=p.params)
                if first is None:
                    # The definition loads the world and builds the planner once per pair:
                    # a world that does not load is refused here, before any run.
                    try:
                        first = spec.definition
                    except (OSError, ValueError, TypeError) as err:
                        raise SweepError(f"scenario {text!r}, planner {p.label!r}: {err}") from None
                else:
                    spec.__dict__["definition"] = first  # the same for every seed
                specs.append(spec)
    return specs




# -- running --------------------------------------------------------------------
def _params_change(old: str, new: str) -> str:
    """``"n_ants 50 there, 1 now; beta ..."`` for two JSON parameter sets ("" if unreadable)."""
    try:
        a, b = json.loads(old), json.loads(new)
    except ValueError:
        return ""
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return ""
    missing = object()
    parts = [f"{k} {short(a.get(k, missing)) if k in a else 'unset'} there, "
             f"{short(b.get(k)) if k in b else 'unset'} now"
             for k in sorted(set(a) | set(b)) if a.get(k, missing) != b.get(k, missing)]
    return "; ".join(parts[:4]) + (f"; and {len(parts) - 4} more" if len(parts) > 4 else "")




def check_stale(db: ResultsDB, specs: Sequence[RunSpec]) -> None:
    """Refuse specs whose scenario, label, seed and iterations are in the
    database with another definition: their rows would be stale."""
    where = f"results database {db.path}"
    old_rows: dict[tuple[str, ...], dict[str, Any]] = {}
    for r in db.rows():
        old_rows[(r["name"], r["planner"], str(r["seed"]), str(r["iterations"]))] = r
    for s in specs:
        old = old_rows.get(s.key)
        if old is None or old["run_id"] == s.run_id:
            continue
        d = s.definition
        new = {"name": d["name"], "params": json.dumps(d["params"], sort_keys=True, separators=(",", ":")),
               "world_sha256": d["world_sha256"] or None, "version": d["version"]}
        there = {"name": old["planner_name"], "params": old["settings"], "world_sha256": old["world_sha256"],
                 "version": old["version"]}
        what = [c for c in ("name", "params", "world_sha256", "version") if there[c] != new[c]] or ["run_id"]
        c = what[0]
        label = {"name": "another planner", "params": "other parameters",
                 "world_sha256": "another world file (SHA-256)", "version": "another project version",
                 "run_id": "another definition"}[c]
        change = f"{short(there.get(c, old['run_id']))} there, {short(new.get(c, s.run_id))} now"
        if c == "params":
            change = _params_change(there[c], new[c]) or change
        raise SweepError(
            f"{where} already has planner {s.planner!r} on {s.scenario!r} (seed {s.seed}, {s.iterations} "
            f"iterations) computed with {label}: {change}; "
            "its rows would be stale: choose another --out, or move the file away to start afresh")


def run_sweep(specs: Sequence[RunSpec], out: str | Path | Outputs, executor: str = "local", jobs: int | None = None,
              scheduler: str | None = None, client: Any = None, progress: bool = True,
              retry_failed: bool = False, what: str = "--out", command: str = "") -> list[dict[str, str]]:
    """Run the specs not yet in ``out`` and return every row of the sweep (cells, in the order of ``specs``).

    ``out`` is a database path, a ``.csv`` path (the database beside it and
    the CSV export there) or :class:`~benchmarks.runner.paths.Outputs`; the
    rest is :func:`benchmarks.runner.run.run`'s.

    Raises
    ------
    SweepError
        For an ``out`` that cannot be written or is not a sweep's, or that
        holds rows of these runs under another definition.
    """
    try:
        paths = out if isinstance(out, Outputs) else outputs_for(out, what)
        return runner.run(SWEEP, specs, paths, executor, jobs, scheduler, client, retry_failed, progress,
                          command, what, check=check_stale)
    except RunnerError as err:
        if isinstance(err, SweepError):
            raise
        raise SweepError(str(err)) from None


# -- command line ---------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    ap = Parser(
        prog="python -m benchmarks.sweep",
        description="Monte Carlo sweep of planners over scenarios and seeds (local processes or Dask).",
    )
    ap.add_argument("--file", help="sweep file (TOML); the options below override it")
    ap.add_argument("--scenarios", nargs="+", metavar="S",
                    help="grid:RxC:DENSITY, dynamic:RxC:DENSITY[:PERIODS], world:NAME (space or comma separated)")
    ap.add_argument("--planners", nargs="+", metavar="P",
                    help=f"planner names: {', '.join(known_names())}, or package.module:Class from PYTHONPATH")
    ap.add_argument("--seeds", help="N (0..N-1), A-B (inclusive) or a,b,c")
    ap.add_argument("--iterations", type=int,
                    help="iterations per run (grid) or per change period (dynamic); default 100; "
                         "flights use their world's")
    add_run_options(ap, f"results database, or a .csv path: the database NAME.db beside it and the CSV its export "
                        f"(default {DEFAULT_OUT}); summary and plot go beside it", executor_default=None,
                    scheduler_help="Dask scheduler address, e.g. tcp://10.0.0.1:8786 (implies --executor dask)")
    return ap


def config_from_args(a: argparse.Namespace) -> SweepConfig:
    """Merge the sweep file and the command line (the command line wins)."""
    cfg = SweepConfig()
    if a.file:
        for k, v in load_file(a.file).items():
            setattr(cfg, k, v)
    if a.scenarios:
        cfg.scenarios = split(a.scenarios)
    if a.planners:
        cfg.planners = [parse_planner(p) for p in split(a.planners)]
    if a.seeds is not None:
        cfg.seeds = parse_seeds(a.seeds)
    if a.iterations is not None:
        cfg.iterations = a.iterations
    for k in ("out", "jobs", "scheduler", "executor"):
        if getattr(a, k) is not None:
            setattr(cfg, k, getattr(a, k))
    if a.out is not None:
        cfg.out_source = "--out"
    if cfg.scheduler and a.executor is None:
        cfg.executor = "dask"
    if cfg.scheduler and cfg.executor != "dask":
        raise SweepError(f"--scheduler needs the dask executor, not {cfg.executor!r}")
    if cfg.jobs is not None and not 1 <= cfg.jobs <= MAX_JOBS:
        raise SweepError(f"--jobs must be an integer in [1, {MAX_JOBS}], got {cfg.jobs}")
    if not 1 <= cfg.iterations <= MAX_ITERATIONS:
        raise SweepError(f"--iterations must be an integer in [1, {MAX_ITERATIONS}], got {cfg.iterations}")
    if cfg.scheduler is not None and (not cfg.scheduler.strip() or any(not c.isprintable() for c in cfg.scheduler)):
        raise SweepError(f"--scheduler {short(cfg.scheduler)}: give an address such as tcp://10.0.0.1:8786")
    return cfg


def output_paths(out: str | Path, what: str = "--out") -> Outputs:
    """The database, CSV export, summary and plot of a sweep, checked before any run
    (:func:`benchmarks.runner.paths.outputs_for`)."""
    try:
        return outputs_for(out, what)
    except RunnerError as err:
        raise SweepError(str(err)) from None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the sweep CLI; returns the exit code (2 for bad input, 130 when interrupted).

    Everything is checked before the first run: the options and the sweep
    file, every scenario, world and planner parameter, and the output paths.
    """
    ap = _parser()
    out_name = DEFAULT_OUT
    try:
        a = ap.parse_args(argv)
        cfg = config_from_args(a)
        specs = expand(cfg)
        out_name = cfg.out
        out = output_paths(cfg.out, cfg.out_source)
        t0 = time.perf_counter()
        command = command_line("python -m benchmarks.sweep", argv)
        rows = run_sweep(specs, out, cfg.executor, cfg.jobs, cfg.scheduler, progress=not a.quiet,
                         retry_failed=a.retry_failed, what=cfg.out_source, command=command)
        wall = time.perf_counter() - t0
        table = write_summary(rows, out.summary, command)
    except ValueError as err:  # SweepError and RunnerError are ValueErrors
        return report(err)
    except KeyboardInterrupt:
        print(f"interrupted: finished runs are in {out_name}; run the same command to resume", file=sys.stderr)
        return 130
    print(table, end="")
    failed = sum(bool(r["error"]) for r in rows)
    retry = "; --retry-failed runs them again" if failed and not a.retry_failed else ""
    print(f"{len(rows)} runs ({failed} failed{retry}) in {out.db}; this call took {wall:.1f} s "
          f"({cfg.executor}); summary {out.summary}", end="")
    if not a.no_plot and rows:
        try:
            print(f", plot {plot(rows, out.plot)}")
        except ValueError as err:
            print()
            return report(err)
    else:
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
