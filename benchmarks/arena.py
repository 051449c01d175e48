"""The flight arena: worlds x planners x scenario seeds, flown closed-loop.

::

    python -m benchmarks.arena                                   # 4 worlds x pdaco, astar x seeds 1000-1099
    python -m benchmarks.arena --worlds convoy static --planners pdaco astar aco --seeds 1000-1019
    python -m benchmarks.arena --quick                           # 2 seeds, results/arena/quick/
    python -m benchmarks.arena --no-safety --out results/arena/bare.csv   # each planner's own safety
    python -m benchmarks.arena --summary-only                    # re-summarise results/arena/flights.db
    python -m benchmarks.arena --executor dask --scheduler tcp://host:8786

The arena is a run kind of the one runner (``benchmarks/runner``). Each
seed draws one scenario from the world file's ranges (threat speeds and
phases, radar timings, start and goal jitter: ``sim.flight.Mission`` with
``nominal=False``); the planner and sensor streams derive from the same
seed, so a flight is reproducible from its spec
(:class:`benchmarks.runner.flight_task.FlightRun`). ``--nominal`` flies the
values written in the file instead. ``--no-safety`` flies without the
reactive safety layer (``Mission(safety=False)``): what the planner and the
plan policy achieve on their own. The setting is part of a flight's run id
(when off) and of its experiment (``safety``); every flight records the
shield's intervention share, the fraction of its control periods in which
the safety layer overrode the follower (0 without it).

Each flight is written to the results database as it lands (SQLite in
OMPL's benchmark schema: ``benchmarks/runner/database.py``; one transaction
per flight), so an interrupted or killed arena loses no finished flight and
a rerun skips what is there (a primary-key lookup of the flight's run id,
the hash of the world and its file's bytes, the planner and its full
parameters, the seed, dropout, nominal, the time limit, the safety setting,
the project and flight versions). A changed world file or planner default therefore flies
again instead of being mistaken for done. ``--out NAME.csv`` (default
``results/arena/flights.csv``) keeps its meaning: the database is
``NAME.db`` beside it and the CSV (one row per flight: :data:`COLUMNS`) is
its flat export; ``--out NAME.db`` writes the database alone. Provenance
per flight: project and flight versions, git commit and whether the tree
had uncommitted edits, date, host, Python and numpy versions.

The summary per world and planner (``NAME_summary.md``, printed too) and
the plot (``NAME.png``): ``benchmarks/arena_summary.py``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any, Sequence

from benchmarks.arena_summary import REFERENCE, plot, summarize, summary_markdown, write_summary
from benchmarks.runner import run as runner
from benchmarks.runner.cli import Parser, add_run_options, command_line, parse_seeds, report, split
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.executors import check_jobs
from benchmarks.runner.flight_task import DEFAULT_FLIGHT_LIMIT, FlightRun
from benchmarks.runner.kinds import ARENA
from benchmarks.runner.paths import Outputs, outputs_for
from sim.decide.planner_guard import check_limit
from worlds.schema import LATENCY_MODES, MAX_LATENCY_SCALE

__all__ = ["ArenaError", "COLUMNS", "KEY_COLUMNS", "VOLATILE_COLUMNS", "REFERENCE", "expand", "run_arena",
           "summarize", "summary_markdown", "write_summary", "plot", "main"]

DEFAULT_WORLDS = ("battlefield", "convoy", "popup", "static")
DEFAULT_PLANNERS = ("pdaco", "astar")
#: Scenario seeds no test flies (the tests use small seeds).
DEFAULT_SEEDS = "1000-1099"
QUICK_SEEDS = "1000-1001"
DEFAULT_DROPOUT = 0.1
DEFAULT_OUT = "results/arena/flights.csv"
QUICK_OUT = "results/arena/quick/flights.csv"
#: The CSV export's columns, and those that name a flight.
COLUMNS: tuple[str, ...] = ARENA.columns
KEY_COLUMNS: tuple[str, ...] = ARENA.KEY_COLUMNS
#: Columns that depend on the machine or the moment, not on the flight.
VOLATILE_COLUMNS: frozenset[str] = frozenset(
    {"planning_seconds", "wall_seconds", "planning_share", "max_period_planning", "date", "host"})


class ArenaError(RunnerError):
    """Bad arena input (world, planner, seeds, dropout, results file)."""


def expand(worlds_: Sequence[str], planners: Sequence[str], seeds: Sequence[int], dropout: float,
           nominal: bool = False, max_time: float | None = None,
           flight_limit: float | None = DEFAULT_FLIGHT_LIMIT, safety: bool = True, latency: str | None = None,
           latency_scale: float | None = None) -> list[FlightRun]:
    """The arena's flights, world-major, in a fixed order (``safety`` False: without the safety layer;
    ``latency``, ``latency_scale``: sim/decide/latency.py, the world's unless given).

    Raises
    ------
    ArenaError
        For an unknown world or planner, a world file that does not load, or
        planner parameters the planner refuses.
    """
    from planning.api import canonical_name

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
    try:
        check_limit(flight_limit, "--flight-limit")
    except ValueError as err:
        raise ArenaError(str(err)) from None
    if latency is not None and latency not in LATENCY_MODES:
        raise ArenaError(f"--latency must be one of {', '.join(LATENCY_MODES)}, got {latency!r}")
    if latency_scale is not None and not (math.isfinite(latency_scale) and 0 <= latency_scale <= MAX_LATENCY_SCALE):
        raise ArenaError(f"--latency-scale must be a factor in [0, {MAX_LATENCY_SCALE:g}], got {latency_scale!r}")
    try:
        names = [canonical_name(p) for p in planners]
    except ValueError as err:
        raise ArenaError(str(err)) from None
    flights = []
    for w in dict.fromkeys(worlds_):
        for name in dict.fromkeys(names):
            try:
                first = FlightRun.make(w, name, 0, dropout, nominal, max_time, flight_limit, safety, latency,
                                       latency_scale)
            except (OSError, TypeError, ValueError) as err:  # WorldError is a ValueError
                raise ArenaError(f"world {w!r}, planner {name!r}: {err}") from None
            flights += [FlightRun(**{**first.__dict__, "seed": int(s)}) for s in seeds]
    return flights


def run_arena(flights: Sequence[FlightRun], out: str | Path | Outputs, jobs: int | None = None,
              executor: str = "local", scheduler: str | None = None, retry_failed: bool = False,
              progress: bool = True, client: Any = None, command: str = "") -> list[dict[str, str]]:
    """Fly the flights not yet in ``out`` and return the rows of ``flights`` (cells, in their order).

    ``out`` is a database path, a ``.csv`` path (the database beside it and
    the CSV export there) or :class:`~benchmarks.runner.paths.Outputs`; the
    rest is :func:`benchmarks.runner.run.run`'s.
    """
    paths = out if isinstance(out, Outputs) else outputs_for(out)
    return runner.run(ARENA, flights, paths, executor, jobs, scheduler, client, retry_failed, progress, command)


# -- command line ---------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    from planning.api import known_names

    ap = Parser(prog="python -m benchmarks.arena",
                description="Fly worlds x planners x scenario seeds closed-loop; one database row per flight, "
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
    ap.add_argument("--no-safety", action="store_true",
                    help="fly without the reactive safety layer: each planner's own safety (recorded as the "
                         "flights' safety setting and in their run ids)")
    ap.add_argument("--latency", choices=LATENCY_MODES,
                    help="when a replan's result is flown: none (the world waits), model (its modelled cost), "
                         "wall (its wall time); default the world's [mission] latency")
    ap.add_argument("--latency-scale", type=float, help="factor on a replan's cost (default the world's)")
    ap.add_argument("--flight-limit", type=float, default=DEFAULT_FLIGHT_LIMIT,
                    help=f"wall seconds one flight may take, in (0, 3600]; past them it is an error row "
                         f"(default {DEFAULT_FLIGHT_LIMIT:g}; not part of a flight's run id)")
    add_run_options(ap, f"results database, or a .csv path: the database NAME.db beside it and the CSV its export "
                        f"(default {DEFAULT_OUT}; --quick: {QUICK_OUT}); NAME_summary.md and NAME.png go beside it",
                    scheduler_help="Dask scheduler address (with --executor dask)")
    ap.add_argument("--quick", action="store_true", help=f"seeds {QUICK_SEEDS} only, into {QUICK_OUT}")
    ap.add_argument("--summary-only", action="store_true", help="fly nothing; summarise the flights in --out")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run the arena CLI; returns the exit code (2 for bad input, 130 when interrupted)."""
    out_name = DEFAULT_OUT
    try:
        a = _parser().parse_args(argv)
        out = outputs_for(a.out or (QUICK_OUT if a.quick else DEFAULT_OUT))
        out_name = str(out.db)
        check_jobs(a.jobs)
        if a.scheduler and a.executor != "dask":
            raise ArenaError("--scheduler needs --executor dask")
        command = command_line("python -m benchmarks.arena", argv)
        t0 = time.perf_counter()
        if a.summary_only:
            if not out.db.is_file():
                raise ArenaError(f"--summary-only: no flights database {out.db}; run the arena first")
            rows = runner.read(ARENA, out.db)
            if not rows:
                raise ArenaError(f"--summary-only: {out.db} has no flight yet")
        else:
            seeds = parse_seeds(a.seeds if a.seeds is not None else (QUICK_SEEDS if a.quick else DEFAULT_SEEDS))
            flights = expand(split(a.worlds or DEFAULT_WORLDS), split(a.planners or DEFAULT_PLANNERS), seeds,
                             a.dropout, nominal=a.nominal, max_time=a.max_time, flight_limit=a.flight_limit,
                             safety=not a.no_safety, latency=a.latency, latency_scale=a.latency_scale)
            rows = run_arena(flights, out, a.jobs, a.executor, a.scheduler, retry_failed=a.retry_failed,
                             progress=not a.quiet, command=command)
    except RunnerError as err:  # ArenaError is one
        return report(err)
    except KeyboardInterrupt:
        print(f"interrupted: finished flights are in {out_name}; run the same command to resume", file=sys.stderr)
        return 130
    try:
        table = write_summary(rows, out.summary, command)
    except RunnerError as err:
        return report(f"{err} (the flights are in {out.db})")
    print(table, end="")
    errors = sum(r["outcome"] == "error" for r in rows)
    msg = (f"{len(rows)} flights ({errors} errors) in {out.db}; this call took {time.perf_counter() - t0:.1f} s; "
           f"summary {out.summary}")
    if not a.no_plot and rows:
        msg += f", plot {plot(rows, out.plot)}"
    print(msg)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
