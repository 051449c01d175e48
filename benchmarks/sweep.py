"""Monte Carlo sweeps: scenarios x planners x seeds, locally or on a Dask cluster.

::

    python -m benchmarks.sweep --scenarios grid:20x20:0.25 --planners pdaco aco --seeds 100
    python -m benchmarks.sweep --file benchmarks/sweeps/paper20.toml
    python -m benchmarks.sweep --file benchmarks/sweeps/flights.toml --scheduler tcp://host:8786

Every run is a pure function of a :class:`~benchmarks.sweep_runs.RunSpec`
(``benchmarks/sweep_runs.py``: scenario forms, row columns). Runs go to an
executor through the ``concurrent.futures`` interface -- ``submit`` and
``as_completed`` -- so one code path serves

- ``local`` (default): a process pool, ``spawn`` context, numba on one
  thread per worker, ``--jobs`` workers (default: all cores);
- ``dask``: a ``dask.distributed`` cluster through ``Client.get_executor()``;
  ``--scheduler ADDRESS`` joins a running one, without it a LocalCluster of
  ``--jobs`` single-threaded workers is started;
- ``inline``: in this process, one run after another (debugging, tests).

Each finished row is appended to ``--out`` (CSV, default
``results/sweep.csv``) and flushed to disk at once, so an interrupted sweep
loses no finished run; started again it skips every run already there. A
run is known by its ``run_id``, a hash of everything that determines its row:
the scenario's definition (and for flights the world file's SHA-256), the
planner's registry name and full parameters (defaults included), the seed,
the iterations and the project version. A row under the same scenario,
planner label, seed and iterations but another definition (parameters or a
world file changed since) is refused: choose another ``--out``. A run that
raises is a row with its error and the sweep goes on; such failed rows count
as done unless ``--retry-failed`` is given. A results file that is not a
sweep's (other columns, binary, malformed lines) is refused and never
modified. At the end a summary per scenario and planner
(success rate, mean and 95 % bootstrap interval of the gap to the A* optimum and of
the planning time) is printed and written beside the CSV as
``<stem>_summary.md``, and box plots as ``<stem>.png``.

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
import csv
import io
import json
import math
import multiprocessing
import os
import re
import signal
import stat
import sys
import time
import tomllib
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from benchmarks import common
from benchmarks._progress import Progress
from benchmarks.sweep_runs import (
    COLUMNS,
    DEFINITION_COLUMNS,
    KEY_COLUMNS,
    RunSpec,
    parse_scenario,
    run,
    run_single_threaded,
    world_iterations,
)
from planning.api import MAX_ITERATIONS, canonical_name, colour_of, known_names, label_of, make_planner
from outputs.files import atomic_write_bytes, atomic_write_text, check_output_path

EXECUTORS = ("local", "dask", "inline")
FILE_KEYS = ("scenarios", "planners", "seeds", "iterations", "out", "executor", "jobs", "scheduler")
DEFAULT_OUT = "results/sweep.csv"
#: Level of the summary's intervals (percentile bootstrap over seeds, resampling seed 0: a function of the rows).
CONFIDENCE = 0.95
#: Bounds of a sweep: seeds, runs in all, worker processes, the largest seed.
MAX_SEEDS = 100_000
MAX_RUNS = 1_000_000
MAX_JOBS = 256
MAX_SEED = 2**63 - 1
_TRUE = frozenset({"true", "t", "yes", "y", "1", "on"})


class SweepError(ValueError):
    """Bad sweep input (scenario, planner, seeds, sweep file, results file)."""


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


def parse_seeds(value: int | str | Sequence[int]) -> tuple[int, ...]:
    """Seeds from ``N`` (0..N-1), ``"A-B"`` (A..B inclusive), ``"a,b,c"`` or a list.

    Raises
    ------
    SweepError
        For anything else, no seed, a negative one, one above 2**63 - 1, or
        more than :data:`MAX_SEEDS` seeds (checked before any list is made).
    """
    what = f"seeds {_short(value)}: use N (0..N-1), A-B (inclusive) or a list of integers"

    def count_ok(n: int) -> None:
        if n > MAX_SEEDS:
            raise SweepError(f"seeds {_short(value)}: {n} seeds is more than a sweep runs; at most {MAX_SEEDS}")

    def integer(x: str) -> int:
        x = x.strip()
        if not (x.isascii() and x.isdigit()) or len(x) > 30:
            raise ValueError(x)
        return int(x)

    if isinstance(value, bool):
        raise SweepError(what)
    if isinstance(value, int):
        count_ok(value)
        seeds: list[int] = list(range(value))
    elif isinstance(value, str):
        text = value.strip()
        try:
            if text.isascii() and text.isdigit():
                count_ok(integer(text))
                seeds = list(range(integer(text)))
            elif "-" in text and "," not in text:
                a, b = (integer(x) for x in text.split("-"))
                if b < a:
                    raise SweepError(f"seeds {_short(value)}: the range A-B needs A <= B")
                count_ok(b - a + 1)
                seeds = list(range(a, b + 1))
            else:
                parts = text.split(",")
                count_ok(len(parts))
                seeds = [integer(x) for x in parts]
        except SweepError:
            raise
        except ValueError:
            raise SweepError(what) from None
    elif isinstance(value, (list, tuple)) and all(isinstance(x, int) and not isinstance(x, bool) for x in value):
        count_ok(len(value))
        seeds = list(value)
    else:
        raise SweepError(what)
    if not seeds:
        raise SweepError(f"seeds {_short(value)}: no seed to run")
    if min(seeds) < 0:
        raise SweepError(f"seeds {_short(value)}: seeds must not be negative")
    if max(seeds) > MAX_SEED:
        raise SweepError(f"seeds {_short(value)}: seeds must be at most 2**63 - 1")
    return tuple(dict.fromkeys(seeds))  # drop repeats, keep order


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:40] + "..." + text[-12:]


def _check_label(label: Any, where: str) -> str:
    if not isinstance(label, str) or not label.strip():
        raise SweepError(f"{where}: a planner label must be a non-empty string, got {_short(label)}")
    if len(label) > 100 or any(not ch.isprintable() for ch in label):
        raise SweepError(f"{where}: planner label {_short(label)} must be at most 100 printable characters")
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
        raise SweepError(f"{at}planners.{label}: name must be a string, got {_short(name)}")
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
                             f"got {_short(v)} ({type(v).__name__})")
    try:
        make_planner(key, seed=0, **params)
    except (ValueError, TypeError) as err:
        raise SweepError(f"{at}planners.{label}: {err}") from None
    return PlannerChoice(label=label, name=key, params=tuple(sorted(params.items())))


def _split(values: Iterable[str]) -> list[str]:
    """Both ``a b`` and ``a,b`` on the command line."""
    return [v.strip() for s in values for v in s.split(",") if v.strip()]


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
        except SweepError as err:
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
            raise SweepError(f"scenario {_short(text)}: a scenario is a line of printable text")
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


# -- the results file -----------------------------------------------------------
def _cell(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)  # round-trips: reruns and executors compare equal
    return str(v).replace("\r", " ").replace("\n", " ")  # one line per row: see ResultsFile


def read_bool(text: str) -> bool:
    """A boolean column read back tolerantly: True, true, TRUE, yes, 1, on are true; anything else false."""
    return str(text).strip().lower() in _TRUE


def _failed(row: dict[str, str]) -> bool:
    return bool(str(row.get("error", "")).strip())


_RUN_ID = re.compile(r"^[0-9a-f]{16}$")


def _params_change(old: str, new: str) -> str:
    """``"n_ants 50 there, 1 now; beta ..."`` for two JSON parameter sets ("" if unreadable)."""
    try:
        a, b = json.loads(old), json.loads(new)
    except ValueError:
        return ""
    if not (isinstance(a, dict) and isinstance(b, dict)):
        return ""
    missing = object()
    parts = [f"{k} {_short(a.get(k, missing)) if k in a else 'unset'} there, "
             f"{_short(b.get(k)) if k in b else 'unset'} now"
             for k in sorted(set(a) | set(b)) if a.get(k, missing) != b.get(k, missing)]
    return "; ".join(parts[:4]) + (f"; and {len(parts) - 4} more" if len(parts) > 4 else "")


class ResultsFile:
    """An append-only CSV of rows, one line each, fsynced row by row.

    Opening it reads and checks the file without changing it: it must be
    UTF-8 text whose first line is the header a sweep writes and whose
    other lines are rows of as many fields; otherwise a SweepError says
    what is wrong and the file is left as it is. The first append then
    drops a last line cut by a kill (it lacks its newline and its run_id),
    or ends a whole last line that lacks only its newline (a hand edit).

    Attributes
    ----------
    rows : list of dict
        The rows on disk, as strings, in file order.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file: Any = None
        self._writer: Any = None
        self._cut: int | None = None  # byte offset of a cut last line
        self._needs_newline = False
        self.rows = self._load()

    def _load(self) -> list[dict[str, str]]:
        where = f"results file {self.path}"
        try:
            st = os.stat(self.path)
        except FileNotFoundError:
            return []
        except OSError as err:
            raise SweepError(f"{where}: cannot be read ({err.strerror})") from None
        if not stat.S_ISREG(st.st_mode):
            raise SweepError(f"{where} is not a regular file; choose another --out")
        try:
            data = self.path.read_bytes()
        except OSError as err:
            raise SweepError(f"{where}: cannot be read ({err.strerror})") from None
        if not data:
            return []
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise SweepError(f"{where} is not a sweep's results (not UTF-8 text); it was left as it is: "
                             "choose another --out or move it away") from None
        lines = text.split("\n")
        complete, last = lines[:-1], lines[-1]  # last is "" when the file ends with a newline
        header = (complete[0] if complete else last).rstrip("\r")
        names = next(csv.reader([header]), [])
        if tuple(names) != COLUMNS:
            if tuple(names) == COLUMNS[: len(COLUMNS) - len(DEFINITION_COLUMNS)]:
                raise SweepError(f"{where} was written by an older sweep whose rows do not record their "
                                 "parameters, world file and version, so they cannot be resumed safely; "
                                 "it was left as it is: choose another --out or move it away")
            raise SweepError(f"{where} has other columns than a sweep writes; it was left as it is: "
                             "choose another --out or move it away")
        if not complete:  # the header alone, without its newline
            self._needs_newline = True
            return []
        rows = []
        for i, line in enumerate(complete[1:], start=2):
            line = line.rstrip("\r")
            if not line.strip():
                continue
            fields = next(csv.reader([line]))
            if len(fields) != len(COLUMNS):
                raise SweepError(f"{where}: line {i} has {len(fields)} fields, not the {len(COLUMNS)} a sweep "
                                 "writes; it was left as it is: mend that line or choose another --out")
            rows.append(dict(zip(COLUMNS, fields)))
        if last:
            fields = next(csv.reader([last.rstrip("\r")]), [])
            if len(fields) == len(COLUMNS) and _RUN_ID.match(fields[-1]):
                rows.append(dict(zip(COLUMNS, fields)))  # whole; only its newline is missing
                self._needs_newline = True
            else:
                self._cut = len(data) - len(last.encode("utf-8"))  # cut by a kill: run again
        return rows

    def read(self) -> list[dict[str, str]]:
        """The last row of every run in the file, in first-seen order."""
        return list(self.latest().values())

    def latest(self) -> dict[str, dict[str, str]]:
        """run_id -> its last row (a rerun of a failed run comes after it)."""
        out: dict[str, dict[str, str]] = {}
        for r in self.rows:
            out[r["run_id"]] = r
        return out

    def done(self, retry_failed: bool = False) -> set[str]:
        """run_ids not to run again: every row's, or with ``retry_failed`` those whose last row has no error."""
        return {k for k, r in self.latest().items() if not (retry_failed and _failed(r))}

    def check(self, specs: Sequence[RunSpec]) -> None:
        """Refuse specs whose scenario, label, seed and iterations are in the
        file with another definition: their rows would be stale."""
        where = f"results file {self.path}"
        ids: dict[tuple[str, ...], dict[str, str]] = {}
        for r in self.rows:
            ids[tuple(r[k] for k in KEY_COLUMNS)] = r
        for s in specs:
            old = ids.get(s.key)
            if old is None or old["run_id"] == s.run_id:
                continue
            new = s.definition_columns()
            what = [c for c in ("name", "params", "world_sha256", "version") if old[c] != new[c]] or ["run_id"]
            c = what[0]
            label = {"name": "another planner", "params": "other parameters",
                     "world_sha256": "another world file (SHA-256)", "version": "another project version",
                     "run_id": "another definition"}[c]
            change = f"{_short(old[c])} there, {_short(new[c])} now"
            if c == "params":
                change = _params_change(old[c], new[c]) or change
            raise SweepError(
                f"{where} already has planner {s.planner!r} on {s.scenario!r} (seed {s.seed}, {s.iterations} "
                f"iterations) computed with {label}: {change}; "
                "its rows would be stale: choose another --out, or move the file away to start afresh")

    def open(self) -> None:
        """Ready the file for appending (repairing a cut last line, writing the header if new)."""
        if self._file is not None:
            return
        if self._cut is not None:
            with open(self.path, "rb+") as f:
                f.truncate(self._cut)
            self._cut = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "a", newline="", encoding="utf-8")
        self._writer = csv.DictWriter(self._file, fieldnames=COLUMNS, restval="", extrasaction="ignore",
                                      lineterminator="\n")
        if self._needs_newline:
            self._file.write("\n")
            self._needs_newline = False
        if self.path.stat().st_size == 0:
            self._writer.writeheader()
        self._sync()

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict[str, Any], spec: RunSpec | None = None) -> None:
        """Write one row (with ``spec``'s definition columns) and put it on disk before returning."""
        self.open()
        if spec is not None:
            row = {**row, **spec.definition_columns()}
        line = {k: _cell(row.get(k, "")) for k in COLUMNS}
        self._writer.writerow(line)
        self._sync()
        self.rows.append(line)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> "ResultsFile":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- executors ----------------------------------------------------------------
def _worker_init() -> None:
    # Ctrl-C is the parent's to handle: it cancels what has not started and
    # waits for the running runs, so their rows are still written.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Runs report through their rows; what C libraries print on stdout
    # (pybullet's banners) would only break up the parent's table. stderr stays.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)
    # The workers already fill the cores; nested numba threads would only contend.
    os.environ["NUMBA_NUM_THREADS"] = "1"
    import numba

    # numba may have been imported (with the machine's thread count) before
    # the environment was set: read it again, or its first compile fails.
    numba.config.reload_config()
    numba.set_num_threads(1)


def open_executor(stack: ExitStack, kind: str, jobs: int | None, scheduler: str | None = None,
                  client: Any = None) -> tuple[Executor | None, Callable[[RunSpec], dict]]:
    """An executor (None for inline) and the function to submit to it.

    ``client`` (a ``dask.distributed.Client``) is used as given and not
    closed; otherwise a client of ``scheduler`` or of a new LocalCluster is
    opened and closed with ``stack``.
    """
    if kind == "inline":
        return None, run
    if kind == "local":
        n = jobs or os.cpu_count() or 1
        # spawn, not fork: the parent's numba OpenMP runtime must not be forked.
        pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_worker_init)
        stack.callback(pool.shutdown, wait=True, cancel_futures=True)
        return pool, run
    if kind == "dask":
        if client is None:
            try:
                from dask.distributed import Client, LocalCluster
            except ImportError:
                raise SweepError("the dask executor needs dask.distributed: pip install -e '.[dask]'") from None
            if scheduler:
                try:
                    client = stack.enter_context(Client(scheduler, timeout="20s"))
                except (OSError, TimeoutError) as err:
                    raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from None
            else:
                cluster = stack.enter_context(LocalCluster(
                    n_workers=jobs or os.cpu_count() or 1, threads_per_worker=1, dashboard_address=None))
                client = stack.enter_context(Client(cluster))
        # pure=False: a rerun must run again, not return a cached result.
        ex = client.get_executor(pure=False)
        stack.callback(ex.shutdown, wait=False)
        return ex, run_single_threaded
    raise SweepError(f"unknown executor {kind!r}; choose one of {', '.join(EXECUTORS)}")


def run_sweep(specs: Sequence[RunSpec], out: str | Path, executor: str = "local", jobs: int | None = None,
              scheduler: str | None = None, client: Any = None, progress: bool = True,
              retry_failed: bool = False, what: str = "--out") -> list[dict[str, str]]:
    """Run the specs not yet in ``out`` and return every row of the sweep from ``out``.

    Parameters
    ----------
    specs : sequence of RunSpec
    out : path
        The results CSV, appended to as runs finish. Checked before any run
        (see :func:`outputs.files.check_output_path` and :class:`ResultsFile`).
    executor : {"local", "dask", "inline"}
    jobs : int, optional
        Worker processes (local) or LocalCluster workers (dask without a scheduler); default all cores.
    scheduler : str, optional
        Address of a Dask scheduler (dask).
    client : dask.distributed.Client, optional
        Use this client (dask); it is left open.
    progress : bool
        Show a bar on stderr with done, failed and remaining runs.
    retry_failed : bool
        Run again the specs whose row in ``out`` has an error.
    what : str
        Where ``out`` came from, for messages.

    Returns
    -------
    list of dict
        The rows of ``specs`` as written (strings; the last one of a rerun), in the order of ``specs``.

    Raises
    ------
    SweepError
        For an ``out`` that cannot be written or is not a sweep's results
        file, or that holds rows of these runs under another definition.
    """
    try:
        check_output_path(out, what)
    except ValueError as err:
        raise SweepError(str(err)) from None
    with ResultsFile(out) as results:
        results.check(specs)
        done = results.done(retry_failed)
        todo = [s for s in specs if s.run_id not in done]
        failed = 0
        bar = Progress(len(todo), "sweep", stream=sys.stderr if progress else open(os.devnull, "w"))

        def finished(row: dict, spec: RunSpec) -> None:
            nonlocal failed
            results.append(row, spec)
            failed += bool(row["error"])
            # Fixed widths: the bar redraws in place over the last line.
            bar.label = f"sweep {failed:>4} failed {bar.total - bar.done - 1:>5} left"
            bar.update()

        try:
            if todo:
                with ExitStack() as stack:
                    ex, fn = open_executor(stack, executor, min(jobs or os.cpu_count() or 1, len(todo)),
                                           scheduler, client)
                    if ex is None:
                        for s in todo:
                            finished(fn(s), s)
                    else:
                        futures: dict[Future, RunSpec] = {ex.submit(fn, s): s for s in todo}
                        seen: set[Future] = set()
                        try:
                            for fut in as_completed(futures):
                                seen.add(fut)
                                finished(fut.result(), futures[fut])
                        except KeyboardInterrupt:
                            # Drop what has not started; keep the rows of the runs under
                            # way (a second Ctrl-C stops waiting for them).
                            for f in futures:
                                f.cancel()
                            running = [f for f in futures if f not in seen and not f.cancelled()]
                            for fut in as_completed(running):
                                if fut.exception() is None:
                                    finished(fut.result(), futures[fut])
                            raise
        finally:
            bar.close()
            if not progress:
                bar.stream.close()
        by_id = results.latest()
    return [by_id[s.run_id] for s in specs if s.run_id in by_id]


# -- summary --------------------------------------------------------------------
def _num(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        return float("nan")


def mean_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """Mean and percentile bootstrap interval of the finite values (nan where
    undefined); within the values' range, so a time never gets a negative bound."""
    return common.mean_interval(values, confidence)


def summarize(rows: Sequence[dict[str, str]]) -> list[dict[str, Any]]:
    """Per (scenario, planner), in first-seen order: runs, failed, success rate,
    gap to the optimum (%) and planning time (s) as (mean, low, high), ms per
    iteration, least clearance (m, flights)."""
    groups: dict[tuple[str, str], list[dict[str, str]]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["planner"]), []).append(r)
    out = []
    for (sc, pl), rs in groups.items():
        clear = [_num(r["min_clearance"]) for r in rs]
        clear = [c for c in clear if math.isfinite(c)]
        out.append({
            "scenario": sc, "planner": pl, "runs": len(rs),
            "failed": sum(_failed(r) for r in rs),
            "success": sum(read_bool(r["success"]) for r in rs) / len(rs),
            "gap": mean_interval([_num(r["gap_pct"]) for r in rs]),
            "seconds": mean_interval([_num(r["plan_seconds"]) for r in rs]),
            "iteration_ms": mean_interval([_num(r["iteration_ms"]) for r in rs])[0],
            "min_clearance": min(clear) if clear else float("nan"),
        })
    return out


def _fmt(v: float, digits: int) -> str:
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def _fmt_ci(t: tuple[float, float, float], digits: int) -> str:
    m, lo, hi = t
    if not math.isfinite(m):
        return "-"
    if not math.isfinite(lo):
        return _fmt(m, digits)
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def summary_markdown(stats: Sequence[dict[str, Any]]) -> str:
    """The summary as a Markdown table."""
    head = ("| scenario | planner | runs | failed | success % | gap to A* % (mean [95 % CI]) "
            "| planning s (mean [95 % CI]) | ms / iteration | least clearance m |")
    rule = "|---|---|---:|---:|---:|---:|---:|---:|---:|"
    lines = [head, rule]
    for s in stats:
        lines.append(
            f"| {s['scenario']} | {s['planner']} | {s['runs']} | {s['failed']} | {100 * s['success']:.0f} "
            f"| {_fmt_ci(s['gap'], 2)} | {_fmt_ci(s['seconds'], 4)} | {_fmt(s['iteration_ms'], 3)} "
            f"| {_fmt(s['min_clearance'], 2)} |"
        )
    return "\n".join(lines) + "\n"


def write_summary(rows: Sequence[dict[str, str]], path: str | Path, command: str = "") -> str:
    """Write the summary Markdown (with how it was read) and return the table."""
    table = summary_markdown(summarize(rows))
    text = (
        "# Sweep summary\n\n"
        + (f"`{command}`\n\n" if command else "")
        + "Gap: path (grid) or flown (world) length over the A* optimum, in percent, over the runs "
        "that found a path (dynamic: summed over change periods; world: A* on the fully observed map "
        "at t = 0, a reference a pruned flight can beat). Planning time: wall seconds of the "
        "planner per run. Intervals: 95 % percentile bootstrap of the mean over seeds. Success: a valid path "
        "(grid), one in every period (dynamic), arrival (world). Failed: runs that raised.\n\n"
        + table
    )
    atomic_write_text(path, text, what="summary")
    return table


def plot(rows: Sequence[dict[str, str]], path: str | Path) -> Path:
    """Box plots per scenario and planner: gap to the optimum (%) and ms per iteration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    stats = summarize(rows)
    groups = [(s["scenario"], s["planner"]) for s in stats]
    data = {g: [r for r in rows if (r["scenario"], r["planner"]) == g] for g in groups}
    scenarios = list(dict.fromkeys(g[0] for g in groups))
    planners = list(dict.fromkeys(g[1] for g in groups))
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {p: colour_of(p) or palette[i % len(palette)] for i, p in enumerate(planners)}
    width = 0.8 / len(planners)
    fig, axes = plt.subplots(1, 2, figsize=(max(8.0, 2.2 * len(scenarios) * 2), 4.2), constrained_layout=True)
    panels = [("gap_pct", "gap to the A* optimum (%)", False), ("iteration_ms", "planning time per iteration (ms)", True)]
    for ax, (col, ylabel, log) in zip(axes, panels):
        for i, sc in enumerate(scenarios):
            for j, pl in enumerate(planners):
                if (sc, pl) not in data:
                    continue
                vals = [v for v in (_num(r[col]) for r in data[(sc, pl)]) if math.isfinite(v) and (v > 0 or not log)]
                if not vals:
                    continue
                x = i + (j - (len(planners) - 1) / 2) * width
                bp = ax.boxplot([vals], positions=[x], widths=width * 0.8, patch_artist=True, showfliers=True,
                                flierprops={"markersize": 3, "markeredgecolor": colour[pl]},
                                medianprops={"color": "black"})
                bp["boxes"][0].set(facecolor=colour[pl], alpha=0.6)
        ax.set_xticks(range(len(scenarios)), scenarios, rotation=15 if len(scenarios) > 2 else 0)
        ax.set_xlim(-0.5, len(scenarios) - 0.5)
        ax.set_ylabel(ylabel)
        if log:
            ax.set_yscale("log")
            # Plain numbers (0.2, not 2 x 10^-1); minor ticks labelled at 2 and 5
            # only, so that the labels do not run into each other.
            def minor(v: float, _: object) -> str:
                lead = round(v / 10 ** math.floor(math.log10(v))) if v > 0 else 0
                return f"{v:g}" if lead in (2, 5) else ""

            ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            lo, hi = ax.get_ylim()
            # Within one decade every minor tick is needed to read the axis.
            sparse = hi / lo > 10 if lo > 0 else True
            ax.yaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(minor if sparse else
                                                                         (lambda v, _: f"{v:g}")))
        ax.grid(axis="y", alpha=0.3)
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor=colour[p], alpha=0.6) for p in planners]
    axes[0].legend(handles, [label_of(p) for p in planners], loc="upper left", fontsize=8)
    n = max((s["runs"] for s in stats), default=0)
    fig.suptitle(f"Sweep: {len(rows)} runs (up to {n} seeds per box; failed runs and runs without a path left out)",
                 fontsize=10)
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, dpi=120, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue(), what="plot")
    return path


# -- command line ---------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit 2 (the house rule)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise SweepError(message)


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="python -m benchmarks.sweep",
        description="Monte Carlo sweep of planners over scenarios and seeds (local processes or Dask).",
    )
    ap.add_argument("--file", help="sweep file (TOML); the options below override it")
    ap.add_argument("--scenarios", nargs="+", metavar="S",
                    help="grid:RxC:DENSITY, dynamic:RxC:DENSITY[:PERIODS], world:NAME (space or comma separated)")
    ap.add_argument("--planners", nargs="+", metavar="P", help=f"planner names: {', '.join(known_names())}, or package.module:Class from PYTHONPATH")
    ap.add_argument("--seeds", help="N (0..N-1), A-B (inclusive) or a,b,c")
    ap.add_argument("--iterations", type=int,
                    help="iterations per run (grid) or per change period (dynamic); default 100; "
                         "flights use their world's")
    ap.add_argument("--out", help=f"results CSV (default {DEFAULT_OUT}); summary and plot go beside it")
    ap.add_argument("--executor", choices=EXECUTORS, help="default local, or dask with --scheduler")
    ap.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    ap.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.1:8786 (implies --executor dask)")
    ap.add_argument("--retry-failed", action="store_true",
                    help="run again the runs whose row in --out has an error (otherwise they count as done)")
    ap.add_argument("--no-plot", action="store_true", help="skip the plot")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def config_from_args(a: argparse.Namespace) -> SweepConfig:
    """Merge the sweep file and the command line (the command line wins)."""
    cfg = SweepConfig()
    if a.file:
        for k, v in load_file(a.file).items():
            setattr(cfg, k, v)
    if a.scenarios:
        cfg.scenarios = _split(a.scenarios)
    if a.planners:
        cfg.planners = [parse_planner(p) for p in _split(a.planners)]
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
        raise SweepError(f"--scheduler {_short(cfg.scheduler)}: give an address such as tcp://10.0.0.1:8786")
    return cfg


def output_paths(out: str | Path, what: str = "--out") -> tuple[Path, Path, Path]:
    """The results CSV, the summary and the plot of a sweep, checked (see
    :func:`outputs.files.check_output_path`) before any run; they must differ."""
    try:
        csv_path = check_output_path(out, what)
        stem = csv_path.with_suffix("") if csv_path.suffix else csv_path
        summary = check_output_path(f"{stem}_summary.md", f"{what} (its summary)")
        picture = check_output_path(f"{stem}.png", f"{what} (its plot)")
    except ValueError as err:
        raise SweepError(str(err)) from None
    if csv_path.resolve() in (summary.resolve(), picture.resolve()):
        raise SweepError(f"{what} {out}: the plot would overwrite the results; give a .csv file name")
    return csv_path, summary, picture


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
        out, summary_path, plot_path = output_paths(cfg.out, cfg.out_source)
        t0 = time.perf_counter()
        rows = run_sweep(specs, out, cfg.executor, cfg.jobs, cfg.scheduler, progress=not a.quiet,
                         retry_failed=a.retry_failed, what=cfg.out_source)
        wall = time.perf_counter() - t0
        command = "python -m benchmarks.sweep " + " ".join(sys.argv[1:] if argv is None else argv)
        table = write_summary(rows, summary_path, command)
    except (SweepError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: finished runs are in {out_name}; run the same command to resume", file=sys.stderr)
        return 130
    print(table, end="")
    failed = sum(_failed(r) for r in rows)
    retry = "; --retry-failed runs them again" if failed and not a.retry_failed else ""
    print(f"{len(rows)} runs ({failed} failed{retry}) in {out}; this call took {wall:.1f} s "
          f"({cfg.executor}); summary {summary_path}", end="")
    if not a.no_plot and rows:
        try:
            print(f", plot {plot(rows, plot_path)}")
        except ValueError as err:
            print()
            print(f"error: {err}", file=sys.stderr)
            return 2
    else:
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
