"""The flight arena: worlds x planners x scenario seeds, flown closed-loop.

::

    python -m benchmarks.arena                                   # 4 worlds x pdaco, astar x seeds 1000-1099
    python -m benchmarks.arena --worlds convoy static --planners pdaco astar aco --seeds 1000-1019
    python -m benchmarks.arena --quick                           # 2 seeds, results/arena/quick/
    python -m benchmarks.arena --summary-only                    # re-summarise results/arena/flights.csv

A flight is a sweep run of a ``world:NAME`` scenario (``benchmarks.sweep``)
with the arena's own row: the flight's outcome, and where it comes from.
Each seed draws one scenario from the world file's ranges (threat speeds
and phases, radar timings, start and goal jitter: ``sim.flight.builder.Mission``
with ``nominal=False``); the planner and sensor streams derive from the same
seed, so a row is reproducible from its key. ``--nominal`` flies the values
written in the file instead.

Rows (one per flight; :data:`COLUMNS`) go to ``--out`` (CSV, default
``results/arena/flights.csv``) as each flight lands, flushed and fsynced,
so an interrupted arena loses no finished flight and a rerun skips what is
there. The key (:data:`KEY_COLUMNS`) holds everything a flight depends on:
the world and the sha256 of its file's bytes, the planner and its full
parameters (JSON), the scenario seed, dropout, nominal, the time limit and
whether the mission draws scenarios. A changed world file or planner default
therefore flies again instead of being mistaken for done. Provenance per
row: project version, git commit (None outside a checkout) and whether the
tree had uncommitted edits, date, host, Python and numpy versions.

The summary per world and planner (``summary.md`` beside the CSV, printed
too): arrival, collisions, ambushes and time-outs as counts with Wilson 95 %
intervals; flight time and distance over the A* flight of the same world
and scenario seed (paired, both arrived: median, IQR, percentile bootstrap
95 % interval of the median); least clearance (min and median); share of
wall time planning; route reversals (max and mean; and the max of those on the plan,
outside evasions). ``arena.png`` beside it
plots the arrival rate with its Wilson interval and the paired flight-time
ratios per planner per world. Statistics: ``benchmarks/arena_stats.py``.

Flights run in a process pool (``spawn``, numba on one thread per worker,
``--jobs`` workers, default all cores) through the sweep's executors.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import datetime
import functools
import hashlib
import importlib.metadata
import inspect
import json
import math
import os
import platform
import subprocess
import sys
import time
import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from benchmarks._progress import Progress
from benchmarks.arena_stats import bootstrap_interval, describe_ratios, paired_ratios, wilson
from benchmarks import sweep
from benchmarks.sweep import EXECUTORS, SweepError, _cell, _split, open_executor, parse_planner, parse_seeds

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_WORLDS = ("battlefield", "convoy", "popup", "static")
DEFAULT_PLANNERS = ("pdaco", "astar")
#: Scenario seeds no test flies (the tests use small seeds).
DEFAULT_SEEDS = "1000-1099"
QUICK_SEEDS = "1000-1001"
DEFAULT_DROPOUT = 0.1
DEFAULT_OUT = "results/arena/flights.csv"
QUICK_OUT = "results/arena/quick/flights.csv"
SUMMARY_NAME, PLOT_NAME = "summary.md", "arena.png"
#: The planner every other is paired with (flight time and distance ratios).
REFERENCE = "astar"
#: Metres the progress along the start-goal line must turn back by to count as a backtrack.
BACKTRACK_M = 5.0
#: Seed of the bootstrap resampling (the summary is a function of the CSV).
BOOTSTRAP_SEED = 0

#: The columns that name a flight: a rerun skips rows with these already written.
KEY_COLUMNS: tuple[str, ...] = (
    "world", "world_sha256", "planner", "planner_params", "seed", "dropout", "nominal", "max_time",
    "scenario_drawn",
)
#: Outcome of the flight.
OUTCOME_COLUMNS: tuple[str, ...] = (
    "outcome", "arrived", "reason", "flight_time", "distance", "min_clearance", "min_clearance_to",
    "ambushes", "replans", "reversals", "plan_reversals", "backtracks", "evades", "kept", "switched", "blocked",
    "iterations", "planning_seconds", "wall_seconds", "planning_share", "max_period_planning",
)
#: Where the row comes from.
PROVENANCE_COLUMNS: tuple[str, ...] = ("world_file", "version", "commit", "dirty", "date", "host", "python", "numpy")
COLUMNS: tuple[str, ...] = KEY_COLUMNS + OUTCOME_COLUMNS + PROVENANCE_COLUMNS + ("error",)
#: Columns that depend on the machine or the moment, not on the key.
VOLATILE_COLUMNS: frozenset[str] = frozenset(
    {"planning_seconds", "wall_seconds", "planning_share", "max_period_planning", "date", "host"})
OUTCOMES = ("arrived", "collision", "timeout", "error")


class ArenaError(SweepError):
    """Bad arena input (world, planner, seeds, dropout, results file)."""


# -- provenance -------------------------------------------------------------------
def file_sha256(path: str | Path) -> str:
    """sha256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            h.update(block)
    return h.hexdigest()


def git_commit(root: str | Path = ROOT) -> str | None:
    """HEAD of the git checkout at ``root``; None when ``root`` is not the top
    of a checkout or git is missing (see :func:`git_dirty` for uncommitted edits)."""
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel", "HEAD"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    lines = top.stdout.split()
    if top.returncode != 0 or len(lines) != 2:
        return None
    if Path(lines[0]).resolve() != Path(root).resolve():
        return None  # a checkout above an installed copy is not this code's
    return lines[1]


def git_dirty(root: str | Path = ROOT) -> bool | None:
    """Whether tracked files of the checkout at ``root`` differ from HEAD (a
    row's commit then does not name the code that flew it); None without a checkout."""
    if git_commit(root) is None:
        return None
    try:
        st = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return bool(st.stdout.strip()) if st.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def provenance() -> dict[str, str | None]:
    """Project version, git commit (and whether the tree has uncommitted edits), host,
    Python and numpy versions of this process."""
    try:
        version: str | None = importlib.metadata.version("pdaco-testbed")
    except importlib.metadata.PackageNotFoundError:
        version = None
    return {"version": version, "commit": git_commit(), "dirty": git_dirty(), "host": platform.node() or None,
            "python": platform.python_version(), "numpy": np.__version__}


# -- planner parameters -------------------------------------------------------------
def _jsonable(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.integer, np.floating, np.bool_)):
        return v.item()
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return repr(v)


def full_params(planner: Any, given: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Every parameter of a planner object, defaults included.

    In order of preference: its ``params`` mapping, its ``config`` dataclass
    (the colony's ``ColonyConfig``), or the defaults of its class's
    ``__init__`` (all but ``seed``) overridden by ``given``.
    """
    p = getattr(planner, "params", None)
    if isinstance(p, Mapping):
        return _jsonable(dict(p))
    cfg = getattr(planner, "config", None)
    if cfg is not None and dataclasses.is_dataclass(cfg) and not isinstance(cfg, type):
        return _jsonable(dataclasses.asdict(cfg))
    out: dict[str, Any] = {}
    for name, par in inspect.signature(type(planner).__init__).parameters.items():
        if name in ("self", "seed") or par.kind in (par.VAR_POSITIONAL, par.VAR_KEYWORD):
            continue
        if par.default is not par.empty:
            out[name] = par.default
    out.update(given or {})
    return _jsonable(out)


def params_json(params: Mapping[str, Any]) -> str:
    """One line of JSON, keys sorted: the same parameters always read the same."""
    return json.dumps(params, sort_keys=True, separators=(",", ":"))


def world_planner_kwargs(spec: Any, name: str) -> dict[str, Any]:
    """The keyword arguments a mission hands ``make_planner``: the world's
    ``[planner.params]`` apply to the world's own planner only (whatever its spelling)."""
    from planning.api import canonical_name

    return dict(spec.planner.params) if canonical_name(name) == canonical_name(spec.planner.name) else {}


def _mission_draws_scenarios() -> bool:
    """Whether ``Mission`` takes ``nominal`` (draws a scenario from the seed)."""
    from sim.flight import Mission

    return "nominal" in inspect.signature(Mission.__init__).parameters


# -- what to fly ---------------------------------------------------------------------
@dataclass(frozen=True)
class Flight:
    """Everything one arena flight depends on (its key) and where its world is."""

    world: str
    world_file: str
    world_sha256: str
    planner: str
    planner_params: str
    seed: int
    dropout: float
    nominal: bool = False
    max_time: float | None = None
    scenario_drawn: bool = False

    @property
    def key(self) -> tuple[str, ...]:
        """The flight's identity as the CSV spells it."""
        return tuple(_cell(getattr(self, c)) for c in KEY_COLUMNS)


def expand(worlds_: Sequence[str], planners: Sequence[str], seeds: Sequence[int], dropout: float,
           nominal: bool = False, max_time: float | None = None) -> list[Flight]:
    """The arena's flights, world-major, in a fixed order.

    Raises
    ------
    ArenaError
        For an unknown world or planner, a world file that does not load, or
        planner parameters the planner refuses.
    """
    import worlds
    from planning.api import make_planner

    if not worlds_:
        raise ArenaError("no world: give --worlds")
    if not planners:
        raise ArenaError("no planner: give --planners")
    if not seeds:
        raise ArenaError("no seed: give --seeds")
    if isinstance(dropout, bool) or not (isinstance(dropout, (int, float)) and 0.0 <= dropout < 1.0):
        raise ArenaError(f"--dropout must be a fraction in [0, 1), got {dropout!r}")
    if max_time is not None and not (math.isfinite(max_time) and max_time > 0):
        raise ArenaError(f"--max-time must be positive seconds, got {max_time!r}")
    names = [parse_planner(p).name for p in planners]  # SweepError for an unknown one
    drawn = _mission_draws_scenarios()
    flights = []
    for w in dict.fromkeys(worlds_):
        try:
            spec = worlds.load(w)
        except (OSError, ValueError) as err:  # WorldError is a ValueError
            raise ArenaError(str(err)) from None
        path = Path(spec.source)
        if not path.is_file():
            raise ArenaError(f"world {w!r}: its file {spec.source} is not a file")
        sha = file_sha256(path)
        for name in dict.fromkeys(names):
            try:
                kwargs = world_planner_kwargs(spec, name)
                params = params_json(full_params(make_planner(name, seed=0, **kwargs), kwargs))
            except (TypeError, ValueError) as err:
                raise ArenaError(f"world {w!r}, planner {name!r}: {err}") from None
            for s in seeds:
                flights.append(Flight(w, str(path.resolve()), sha, name, params, int(s), float(dropout),
                                      bool(nominal), None if max_time is None else float(max_time), drawn))
    return flights


# -- one flight ------------------------------------------------------------------------
def backtracks(xy: np.ndarray, start: Sequence[float], goal: Sequence[float], hysteresis: float = BACKTRACK_M) -> int:
    """Times the progress along the start-goal line turns around by at least
    ``hysteresis`` metres (east, back west, east again: 2)."""
    xy = np.asarray(xy, dtype=float)[:, :2]
    axis = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
    norm = float(np.hypot(*axis))
    if len(xy) < 2 or norm == 0:
        return 0
    s = (xy - np.asarray(start, dtype=float)) @ (axis / norm)
    turns, forward, extreme = 0, True, s[0]
    for v in s[1:]:
        if forward:
            if v > extreme:
                extreme = v
            elif v < extreme - hysteresis:
                turns, forward, extreme = turns + 1, False, v
        else:
            if v < extreme:
                extreme = v
            elif v > extreme + hysteresis:
                turns, forward, extreme = turns + 1, True, v
    return turns


def outcome_of(result: Any) -> str:
    """"arrived", "collision" or "timeout": the result's ``outcome`` where the
    mission gives one, else read from ``arrived`` and ``reason``."""
    out = getattr(result, "outcome", None)
    if out:
        return str(out)
    if result.arrived:
        return "arrived"
    return "collision" if "collision" in str(result.reason) else "timeout"


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def fly(flight: Flight) -> dict[str, Any]:
    """Fly one flight and return its row (keys :data:`COLUMNS`).

    Never raises for a failing flight: the error's type and message go to
    the ``error`` column and ``outcome`` is "error".
    """
    wall0 = time.perf_counter()
    row: dict[str, Any] = {c: "" for c in COLUMNS}
    row.update({c: getattr(flight, c) for c in KEY_COLUMNS}, world_file=flight.world_file, **provenance())
    try:
        import worlds
        from sim.flight import Mission

        if file_sha256(flight.world_file) != flight.world_sha256:
            raise RuntimeError(f"{flight.world_file} changed since the arena started; run it again")
        spec = worlds.load(flight.world_file)
        kwargs: dict[str, Any] = dict(planner=flight.planner, seed=flight.seed, dropout=flight.dropout)
        if flight.scenario_drawn:
            kwargs["nominal"] = flight.nominal
        with Mission(spec, **kwargs) as mission:
            flown = params_json(full_params(mission.planner, world_planner_kwargs(spec, flight.planner)))
            if flown != flight.planner_params:
                raise RuntimeError(f"the mission's planner has parameters {flown}, not the "
                                   f"{flight.planner_params} the arena recorded")
            res, log = mission.run(max_time=flight.max_time)
            # Where this flight started and was going (a drawn scenario may jitter both).
            start = log.position[0, :2] if len(log.position) else spec.start
            goal = getattr(mission, "goal_xy", getattr(mission.spec, "goal", spec.goal))
            iterations = mission.iterations
        row.update(
            outcome=outcome_of(res), arrived=bool(res.arrived), reason=res.reason,
            flight_time=float(res.flight_time), distance=float(res.distance),
            min_clearance=float(res.min_clearance), min_clearance_to=res.min_clearance_to,
            ambushes=int(res.ambushes), replans=int(res.replans),
            backtracks=backtracks(log.position[:, :2], start, goal), iterations=int(iterations),
            planning_seconds=float(res.planning_seconds), wall_seconds=float(res.wall_seconds),
            planning_share=float(res.planning_share), max_period_planning=float(res.max_period_planning),
        )
        for c in ("reversals", "plan_reversals", "evades", "kept", "switched", "blocked"):
            v = getattr(res, c, None)
            row[c] = "" if v is None else int(v)
        if getattr(res, "nominal", None) not in (None, flight.nominal):
            raise RuntimeError(f"the mission flew nominal={res.nominal}, not the nominal={flight.nominal} asked for")
    # Any exception of one flight must become a row, not end the others.
    except Exception as err:  # noqa: BLE001
        row.update(outcome="error", arrived=False, error=f"{type(err).__name__}: {err}")
        if row["wall_seconds"] == "":
            row["wall_seconds"] = time.perf_counter() - wall0
    row["date"] = _now()
    return row


def fly_single_threaded(flight: Flight) -> dict[str, Any]:
    """:func:`fly` with numba on one thread (cluster workers that already fill the cores)."""
    import numba

    numba.set_num_threads(1)
    return fly(flight)


def _worker_init() -> None:
    """The sweep's worker set-up (Ctrl-C to the parent, quiet stdout, one numba
    thread), with numba's configuration brought in line first.

    Unpickling the initializer imports numba (through ``planning``) before the
    environment says one thread; without ``reload_config`` numba keeps the
    default thread count and its first JIT compile in the worker (a kernel
    edited since the cache was written) raises "Cannot set NUMBA_NUM_THREADS
    to a different value once the threads have been launched".
    """
    os.environ["NUMBA_NUM_THREADS"] = "1"
    import numba

    numba.config.reload_config()
    sweep._worker_init()


def _open_executor(stack: ExitStack, kind: str, jobs: int | None, scheduler: str | None):
    """The sweep's executors, with the arena's worker set-up for local processes."""
    if kind == "local":
        pool = ProcessPoolExecutor(max_workers=jobs or os.cpu_count() or 1,
                                   mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init)
        stack.callback(pool.shutdown, wait=True, cancel_futures=True)
        return pool
    ex, _ = open_executor(stack, kind, jobs, scheduler)
    return ex


# -- the results file ----------------------------------------------------------------------
class FlightsFile:
    """The arena's CSV: append-only, one line per row, fsynced row by row.

    Opening it repairs a last line cut by a kill and checks the header; a
    key written twice (``--retry-failed``) reads as its last row.
    """

    def __init__(self, path: str | Path, retry_failed: bool = False):
        self.path = Path(path)
        check_csv(self.path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size:
            with open(self.path, "rb+") as f:
                data = f.read()
                if not data.endswith(b"\n"):
                    f.truncate(data.rfind(b"\n") + 1)
        rows = self.read()
        self._file = open(self.path, "a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=COLUMNS, restval="", extrasaction="ignore")
        if self.path.stat().st_size == 0:
            self._writer.writeheader()
            self._sync()
        self.done = {_key(r) for r in rows if not (retry_failed and r["error"])}

    def read(self) -> list[dict[str, str]]:
        """Rows on disk, the last of any repeated key, as strings."""
        return read_rows(self.path)

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: Mapping[str, Any]) -> None:
        """Write one row and put it on disk before returning."""
        cells = {k: _cell(row.get(k, "")) for k in COLUMNS}
        self._writer.writerow(cells)
        self._sync()
        self.done.add(tuple(cells[k] for k in KEY_COLUMNS))

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> "FlightsFile":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _key(row: Mapping[str, str]) -> tuple[str, ...]:
    return tuple(row[k] for k in KEY_COLUMNS)


def check_csv(path: Path) -> None:
    """Raise :class:`ArenaError` unless ``path`` can be an arena CSV: not a
    folder, its folder creatable and writable, and if it exists, an arena CSV.

    Uses ``outputs.files.check_output_path`` where the project has it (it makes
    the folder, and probes it by writing).
    """
    try:
        from outputs.files import check_output_path
    except ImportError:
        check_output_path = None
    if check_output_path is not None:
        try:
            check_output_path(path, "--out")
        except ValueError as err:
            raise ArenaError(str(err)) from None
    if path.is_dir():
        raise ArenaError(f"--out {path} is a folder; give a CSV file")
    parent = path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise ArenaError(f"cannot write {path}: {parent} is not a writable folder")
    if path.exists():
        if not os.access(path, os.R_OK | os.W_OK):
            raise ArenaError(f"cannot read and append to {path}; choose another --out")
        if path.stat().st_size:
            with open(path, newline="") as f:
                head = next(csv.reader(f), [])
            if tuple(head) != COLUMNS:
                raise ArenaError(f"{path} has other columns than the arena writes; choose another --out "
                                 "or move it away")


def read_rows(path: str | Path) -> list[dict[str, str]]:
    """An arena CSV's rows, the last of any repeated key, in first-seen order."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise ArenaError(f"{path} has other columns than the arena writes")
        rows: dict[tuple[str, ...], dict[str, str]] = {}
        for r in reader:
            if None in r or any(v is None for v in r.values()):
                continue  # a ragged line (cut by hand): not a row
            rows[_key(r)] = r
    return list(rows.values())


def run_arena(flights: Sequence[Flight], out: str | Path, jobs: int | None = None, executor: str = "local",
              scheduler: str | None = None, retry_failed: bool = False,
              progress: bool = True) -> list[dict[str, str]]:
    """Fly the flights not yet in ``out`` and return the rows of ``flights`` from ``out``."""
    with FlightsFile(out, retry_failed=retry_failed) as results:
        todo = [f for f in flights if f.key not in results.done]
        counts = dict.fromkeys(OUTCOMES, 0)
        stream = sys.stderr if progress else open(os.devnull, "w")
        bar = Progress(len(todo), "arena", stream=stream)

        def finished(row: dict[str, Any]) -> None:
            results.append(row)
            counts[row["outcome"] if row["outcome"] in counts else "error"] += 1
            bar.label = (f"arena {counts['arrived']:>4} arrived {counts['collision']:>3} collided "
                         f"{counts['timeout']:>3} timed out {counts['error']:>3} errors")
            bar.update()

        try:
            if todo:
                with ExitStack() as stack:
                    ex = _open_executor(stack, executor, jobs, scheduler)
                    fn = fly_single_threaded if executor == "dask" else fly
                    if ex is None:
                        for f in todo:
                            finished(fn(f))
                    else:
                        futures: list[Future] = [ex.submit(fn, f) for f in todo]
                        seen: set[Future] = set()
                        try:
                            for fut in as_completed(futures):
                                seen.add(fut)
                                finished(fut.result())
                        except KeyboardInterrupt:
                            # Drop what has not started; keep the flights under way.
                            for f in futures:
                                f.cancel()
                            for fut in as_completed([f for f in futures if f not in seen and not f.cancelled()]):
                                if fut.exception() is None:
                                    finished(fut.result())
                            raise
        finally:
            bar.close()
            if not progress:
                stream.close()
        by_key = {_key(r): r for r in results.read()}
    return [by_key[f.key] for f in flights if f.key in by_key]


# -- summary ----------------------------------------------------------------------------
def _num(s: str) -> float:
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def _pair_key(r: Mapping[str, str]) -> tuple[str, ...]:
    """What a flight shares with its A* flight: the world, its file, the scenario."""
    return tuple(r[c] for c in ("world", "world_sha256", "seed", "dropout", "nominal", "max_time",
                                "scenario_drawn"))


def _group_key(r: Mapping[str, str]) -> tuple[str, ...]:
    return (r["world"], r["planner"], r["dropout"], r["max_time"], r["nominal"])


def summarize(rows: Sequence[Mapping[str, str]], reference: str = REFERENCE) -> list[dict[str, Any]]:
    """One record per (world, planner, dropout, time limit, nominal), in first-seen order."""
    groups: dict[tuple[str, ...], list[Mapping[str, str]]] = {}
    for r in rows:
        groups.setdefault(_group_key(r), []).append(r)
    ref: dict[str, dict[tuple[str, ...], float]] = {"flight_time": {}, "distance": {}}
    for r in rows:
        if r["planner"] == reference and r["outcome"] == "arrived":
            for c in ref:
                ref[c][_pair_key(r)] = _num(r[c])
    out = []
    for (world, planner, dropout, max_time, nominal), rs in groups.items():
        flown = [r for r in rs if r["outcome"] != "error"]
        n = len(flown)
        count = {o: sum(r["outcome"] == o for r in flown) for o in OUTCOMES[:3]}
        ambushed = sum(_num(r["ambushes"]) > 0 for r in flown)
        arrived = [r for r in flown if r["outcome"] == "arrived"]
        ratios = {}
        for c in ref:
            rr = paired_ratios({_pair_key(r): _num(r[c]) for r in arrived}, ref[c])
            ratios[c] = describe_ratios(list(rr.values()), seed=BOOTSTRAP_SEED)
        clear = np.array([v for v in (_num(r["min_clearance"]) for r in flown) if math.isfinite(v)])
        rev_col = "reversals" if flown and all(r["reversals"] != "" for r in flown) else "backtracks"
        rev = np.array([_num(r[rev_col]) for r in flown if math.isfinite(_num(r[rev_col]))])
        plan_rev = np.array([v for v in (_num(r.get("plan_reversals", "")) for r in flown) if math.isfinite(v)])
        plan = sum(_num(r["planning_seconds"]) for r in flown if math.isfinite(_num(r["planning_seconds"])))
        wall = np.array([_num(r["wall_seconds"]) for r in flown if math.isfinite(_num(r["wall_seconds"]))])
        out.append({
            "world": world, "planner": planner, "dropout": dropout, "max_time": max_time, "nominal": nominal,
            "flights": len(rs), "flown": n, "errors": len(rs) - n,
            "arrived": (count["arrived"], wilson(count["arrived"], n)),
            "collision": (count["collision"], wilson(count["collision"], n)),
            "timeout": (count["timeout"], wilson(count["timeout"], n)),
            "ambushed": (ambushed, wilson(ambushed, n)),
            "ambushes": int(sum(_num(r["ambushes"]) for r in flown if math.isfinite(_num(r["ambushes"])))),
            "time_ratio": ratios["flight_time"], "distance_ratio": ratios["distance"],
            "reference": planner == reference,
            "clearance_min": float(clear.min()) if len(clear) else math.nan,
            "clearance_median": float(np.median(clear)) if len(clear) else math.nan,
            "planning_share": plan / wall.sum() if len(wall) and wall.sum() > 0 else math.nan,
            "wall_median": float(np.median(wall)) if len(wall) else math.nan,
            "reversals_from": rev_col,
            "reversals_max": int(rev.max()) if len(rev) else math.nan,
            "reversals_mean": float(rev.mean()) if len(rev) else math.nan,
            "plan_reversals_max": int(plan_rev.max()) if len(plan_rev) else math.nan,
        })
    return out


def _pct(count_ci: tuple[int, tuple[float, float, float]]) -> str:
    k, (p, lo, hi) = count_ci
    if not math.isfinite(p):
        return f"{k}"
    return f"{k} ({100 * p:.0f} % [{100 * lo:.1f}, {100 * hi:.1f}])"


def _ratio(s: Any, reference: bool) -> str:
    if reference:
        return "1 (reference)"
    if s.n == 0:
        return "-"
    ci = f" [{s.median_low:.3f}, {s.median_high:.3f}]" if math.isfinite(s.median_low) else ""
    return f"{s.median:.3f}{ci} (IQR {s.q1:.3f}-{s.q3:.3f}, n {s.n})"


def _f(v: float, fmt: str) -> str:
    return "-" if not (isinstance(v, (int, float)) and math.isfinite(v)) else format(v, fmt)


def summary_markdown(stats: Sequence[Mapping[str, Any]]) -> str:
    """The summary as a Markdown table."""
    varying = {c: len({s[c] for s in stats}) > 1 for c in ("dropout", "max_time", "nominal")}
    extra = [c for c in ("dropout", "max_time", "nominal") if varying[c]]
    head = (["world", "planner"] + extra
            + ["flights", "arrived (% [95 % CI])", "collisions", "ambushed", "time-outs", "errors",
               "flight time / A* (median [95 % CI])", "distance / A* (median [95 % CI])",
               "least clearance m (min / median)", "planning % of wall", "route reversals (max / mean)",
               "on the plan (max)",
               "wall s per flight (median)"])
    lines = ["| " + " | ".join(head) + " |",
             "|" + "|".join(["---"] * (2 + len(extra)) + ["---:"] * (len(head) - 2 - len(extra))) + "|"]
    for s in stats:
        cells = [s["world"], s["planner"]] + [s[c] for c in extra] + [
            str(s["flights"]), _pct(s["arrived"]), _pct(s["collision"]), _pct(s["ambushed"]), _pct(s["timeout"]),
            str(s["errors"]), _ratio(s["time_ratio"], s["reference"]), _ratio(s["distance_ratio"], s["reference"]),
            f"{_f(s['clearance_min'], '.2f')} / {_f(s['clearance_median'], '.2f')}",
            _f(100 * s["planning_share"], ".0f"),
            f"{_f(s['reversals_max'], 'd')} / {_f(s['reversals_mean'], '.2f')}"
            + ("*" if s["reversals_from"] == "backtracks" else ""),
            _f(s["plan_reversals_max"], "d"),
            _f(s["wall_median"], ".1f"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _span(rows: Sequence[Mapping[str, str]], col: str) -> str:
    vals = sorted({r[col] for r in rows if r[col] not in ("", "None")})
    if not vals:
        return "none"
    return vals[0] if len(vals) == 1 else f"{len(vals)} values ({vals[0]} ... {vals[-1]})"


def write_summary(rows: Sequence[Mapping[str, str]], path: str | Path, command: str = "") -> str:
    """Write ``summary.md`` (how it was made and how to read it) and return the table."""
    stats = summarize(rows)
    table = summary_markdown(stats)
    seeds = sorted({int(r["seed"]) for r in rows})
    seed_text = (f"{len(seeds)} scenario seeds ({seeds[0]}-{seeds[-1]})" if seeds else "no seeds")
    drawn = {r["scenario_drawn"] for r in rows}
    notes = [
        f"{len(rows)} flights, {seed_text}; project version {_span(rows, 'version')}, commit "
        f"{_span(rows, 'commit')}{' (with uncommitted edits)' if any(r['dirty'] == 'True' for r in rows) else ''}, "
        f"{_span(rows, 'date')}, host {_span(rows, 'host')}, Python "
        f"{_span(rows, 'python')}, numpy {_span(rows, 'numpy')}.",
        "Scenarios drawn from each seed (world file ranges)." if drawn == {"True"} else
        "Scenarios: the world files' nominal values (this mission does not draw scenarios from the seed; "
        "the seed moves only the planner and the sensor)." if drawn == {"False"} else
        "Scenarios: some rows drawn from the seed, some nominal (different mission versions).",
        "Counts with the share of the flights flown (errors left out) and its Wilson 95 % interval. "
        "Ambushed: flights where a radar switched on closer than the vehicle can react (its contact counts "
        "as a collision only once the vehicle has been clear of it after the reaction time: sim/flight/monitor.py).",
        f"Ratios: the flight's time (distance) over the {REFERENCE} flight of the same world, world file "
        "and scenario seed, over the pairs where both arrived; median, percentile bootstrap 95 % interval of "
        f"the median (9999 resamples, seed {BOOTSTRAP_SEED}), interquartile range and number of pairs.",
        "Least clearance: the smallest signed distance to a box or active threat volume per flight "
        "(negative: contact), min and median over flights. Planning: wall seconds planning over wall seconds "
        "flying, summed over flights.",
        "Route reversals: the flown path turning back on itself (sim/flight/metrics.py), evasive "
        "retreats included; on the plan: those with no evasion in their windows (the plan turning back). "
        "The mission's count per flight"
        + ("; * marks groups where the mission gives none and the arena's backtrack count stands in "
           f"(the progress along the start-goal line turning around by at least {BACKTRACK_M:g} m)."
           if any(s["reversals_from"] == "backtracks" for s in stats) else "."),
    ]
    text = ("# Flight arena\n\n" + (f"`{command}`\n\n" if command else "")
            + "\n".join(f"- {n}" for n in notes) + "\n\n" + table)
    try:
        from outputs.files import atomic_write_text
    except ImportError:
        Path(path).write_text(text)
    else:
        try:
            atomic_write_text(path, text, "summary")
        except ValueError as err:
            raise ArenaError(str(err)) from None
    return table


def plot(rows: Sequence[Mapping[str, str]], path: str | Path) -> Path:
    """Arrival rate (Wilson interval) and paired flight-time ratios per planner per world."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from planning.api import colour_of

    stats = summarize(rows)
    worlds_ = list(dict.fromkeys(s["world"] for s in stats))
    planners = list(dict.fromkeys(s["planner"] for s in stats))
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {p: colour_of(p) or palette[i % len(palette)] for i, p in enumerate(planners)}
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(max(9.0, 2.4 * len(worlds_) * 2), 4.2), constrained_layout=True)
    _plot_arrival(ax1, stats, worlds_, planners, colour)
    _plot_ratios(ax2, rows, worlds_, [p for p in planners if p != REFERENCE], colour)
    for ax in (ax1, ax2):
        ax.set_xticks(range(len(worlds_)), worlds_)
        ax.set_xlim(-0.5, len(worlds_) - 0.5)
        ax.grid(axis="y", alpha=0.3)
    seeds = {}
    for r in rows:
        seeds.setdefault(r["planner"], set()).add(r["seed"])
    counts = sorted({len(v) for v in seeds.values()})
    per = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    fig.suptitle(f"Flight arena: {len(rows)} flights, {per} scenario seeds per world and planner", fontsize=10)
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _plot_arrival(ax, stats: list[dict], worlds_: list[str], planners: list[str], colour: dict[str, str]) -> None:
    """Bars of the arrival rate (%) per world, one per planner, with Wilson 95 % intervals."""
    from planning.api import label_of

    by = {(s["world"], s["planner"]): s for s in stats}  # the first group of each (one dropout in the usual case)
    width = 0.8 / max(1, len(planners))
    for j, pl in enumerate(planners):
        xs, ps, err = [], [], [[], []]
        for i, w in enumerate(worlds_):
            s = by.get((w, pl))
            if s is None or not s["flown"]:
                continue
            p, lo, hi = s["arrived"][1]
            xs.append(i + (j - (len(planners) - 1) / 2) * width)
            ps.append(100 * p)
            err[0].append(100 * (p - lo))
            err[1].append(100 * (hi - p))
        ax.bar(xs, ps, width * 0.9, color=colour[pl], alpha=0.7, label=label_of(pl),
               yerr=err, capsize=3, error_kw={"elinewidth": 1})
    ax.set_ylabel("arrived (%), Wilson 95 % interval")
    ax.set_ylim(0, 105)
    ax.legend(loc="lower left", fontsize=8)


def _plot_ratios(ax, rows: Sequence[Mapping[str, str]], worlds_: list[str], others: list[str],
                 colour: dict[str, str]) -> None:
    """Box plots of flight time / the reference's on the same scenario, notched at the bootstrap 95 % CI."""
    import matplotlib.pyplot as plt

    from planning.api import label_of

    ref = {_pair_key(r): _num(r["flight_time"]) for r in rows
           if r["planner"] == REFERENCE and r["outcome"] == "arrived"}
    width = 0.8 / max(1, len(others))
    for j, pl in enumerate(others):
        for i, w in enumerate(worlds_):
            vals = list(paired_ratios({_pair_key(r): _num(r["flight_time"]) for r in rows
                                       if r["world"] == w and r["planner"] == pl and r["outcome"] == "arrived"},
                                      ref).values())
            if not vals:
                continue
            x = i + (j - (len(others) - 1) / 2) * width
            _, lo, hi = bootstrap_interval(vals, seed=BOOTSTRAP_SEED)
            ci = [(lo, hi)] if math.isfinite(lo) else None
            bp = ax.boxplot([vals], positions=[x], widths=width * 0.8, patch_artist=True, notch=ci is not None,
                            conf_intervals=ci, flierprops={"markersize": 3, "markeredgecolor": colour[pl]},
                            medianprops={"color": "black"})
            bp["boxes"][0].set(facecolor=colour[pl], alpha=0.6)
    ax.axhline(1.0, color="grey", lw=1, ls="--")
    ax.set_ylabel(f"flight time / {label_of(REFERENCE)} (same scenario; notch: 95 % CI)")
    if others:
        handles = [plt.Rectangle((0, 0), 1, 1, facecolor=colour[p], alpha=0.6) for p in others]
        ax.legend(handles, [label_of(p) for p in others], loc="upper left", fontsize=8)


# -- command line ---------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line and exit 2 (the house rule)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise ArenaError(message)


def _parser() -> argparse.ArgumentParser:
    from planning.api import known_names

    ap = _Parser(prog="python -m benchmarks.arena",
                 description="Fly worlds x planners x scenario seeds closed-loop; one CSV row per flight, "
                             "a summary table and a plot beside it.")
    ap.add_argument("--worlds", nargs="+", metavar="W",
                    help=f"world names or TOML paths (default {' '.join(DEFAULT_WORLDS)})")
    ap.add_argument("--planners", nargs="+", metavar="P",
                    help=f"default {' '.join(DEFAULT_PLANNERS)}; any of {', '.join(known_names())}, "
                         "or package.module:Class from PYTHONPATH")
    ap.add_argument("--seeds", help=f"scenario seeds: N (0..N-1), A-B (inclusive) or a,b,c (default {DEFAULT_SEEDS}; "
                                    f"--quick: {QUICK_SEEDS})")
    ap.add_argument("--dropout", type=float, default=DEFAULT_DROPOUT,
                    help=f"fraction of sensor rays lost per scan (default {DEFAULT_DROPOUT})")
    ap.add_argument("--nominal", action="store_true", help="fly the world files' values, no scenario draw")
    ap.add_argument("--max-time", type=float, help="flight time limit, s (default: the world's)")
    ap.add_argument("--out", help=f"flights CSV (default {DEFAULT_OUT}; --quick: {QUICK_OUT}); "
                                  f"{SUMMARY_NAME} and {PLOT_NAME} go beside it")
    ap.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    ap.add_argument("--executor", choices=EXECUTORS, default="local",
                    help="local processes (default), inline (this process) or dask")
    ap.add_argument("--scheduler", help="Dask scheduler address (with --executor dask)")
    ap.add_argument("--quick", action="store_true", help=f"seeds {QUICK_SEEDS} only, into {QUICK_OUT}")
    ap.add_argument("--retry-failed", action="store_true", help="fly again the flights whose rows have an error")
    ap.add_argument("--summary-only", action="store_true", help="fly nothing; summarise the rows of --out")
    ap.add_argument("--no-plot", action="store_true", help=f"skip {PLOT_NAME}")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def _check_writable(path: Path, what: str) -> None:
    if path.is_dir():
        raise ArenaError(f"the {what} {path} is a folder; move it away")
    if path.exists() and not os.access(path, os.W_OK):
        raise ArenaError(f"cannot write the {what} {path}")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the arena CLI; returns the exit code (2 for bad input, 130 when interrupted)."""
    out_name = DEFAULT_OUT
    try:
        a = _parser().parse_args(argv)
        out = Path(a.out or (QUICK_OUT if a.quick else DEFAULT_OUT))
        out_name = str(out)
        check_csv(out)
        summary_path, plot_path = out.parent / SUMMARY_NAME, out.parent / PLOT_NAME
        _check_writable(summary_path, "summary")
        if not a.no_plot:
            _check_writable(plot_path, "plot")
        if a.jobs is not None and a.jobs < 1:
            raise ArenaError(f"--jobs must be at least 1, got {a.jobs}")
        if a.scheduler and a.executor != "dask":
            raise ArenaError("--scheduler needs --executor dask")
        t0 = time.perf_counter()
        if a.summary_only:
            if not out.is_file():
                raise ArenaError(f"--summary-only: no flights file {out}; run the arena first")
            rows = read_rows(out)
            if not rows:
                raise ArenaError(f"--summary-only: {out} has no flight yet")
        else:
            seeds = parse_seeds(a.seeds if a.seeds is not None else (QUICK_SEEDS if a.quick else DEFAULT_SEEDS))
            flights = expand(_split(a.worlds or DEFAULT_WORLDS), _split(a.planners or DEFAULT_PLANNERS), seeds,
                             a.dropout, nominal=a.nominal, max_time=a.max_time)
            rows = run_arena(flights, out, a.jobs, a.executor, a.scheduler, retry_failed=a.retry_failed,
                             progress=not a.quiet)
    except SweepError as err:  # ArenaError is one
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: finished flights are in {out_name}; run the same command to resume", file=sys.stderr)
        return 130
    command = "python -m benchmarks.arena " + " ".join(sys.argv[1:] if argv is None else argv)
    try:
        table = write_summary(rows, summary_path, command.strip())
    except SweepError as err:
        print(f"error: {err} (the flights are in {out})", file=sys.stderr)
        return 2
    print(table, end="")
    errors = sum(r["outcome"] == "error" for r in rows)
    msg = (f"{len(rows)} flights ({errors} errors) in {out}; this call took {time.perf_counter() - t0:.1f} s; "
           f"summary {summary_path}")
    if not a.no_plot and rows:
        msg += f", plot {plot(rows, plot_path)}"
    print(msg)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
