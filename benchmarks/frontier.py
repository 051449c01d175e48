"""Where planners break: generated towns along difficulty axes, flown by every planner.

    python -m benchmarks.frontier --axis threat-speed --levels 1.0,1.5 --seeds 50 --out results/frontier/frontier.db
    python -m benchmarks.frontier --all --seeds 50 --out results/frontier/frontier.db      # every axis
    python -m benchmarks.frontier --axis threat-speed --axis2 latency --levels 1.0 --levels2 1000 --seeds 20 ...
    python -m benchmarks.frontier --summary-only --out results/frontier/frontier.db --page docs/results/frontier.md

For each level of an axis (benchmarks/frontier_axes.py: threat speed over
cruise, building density, latency, ray dropout, wind) the town of each seed
is generated (worlds/town.py, checked solvable at every time) into a world
file beside the database (``NAME_worlds/``), its difficulty metrics measured
(worlds/difficulty.py), and flown by every planner with that seed. The base
town (every axis's first level) is flown once, as axis ``base``. Flights are
the arena's (benchmarks/runner/flight_task.py), in seed-major order so that
a run cut short holds every level at fewer seeds; one database row per
flight, its experiment carrying the axis, the level (and a second axis's, for
a grid) and the world's metrics; resumable (a flight already there is not
flown again); on Dask with ``--executor dask``. The summary
(benchmarks/frontier_summary.py): arrival and contact rates with Wilson
intervals, flight time against A* with bootstrap intervals, each planner's
breaking point, the curves with their bands.

Exit status: 0 done, 2 bad input, 130 interrupted (the finished flights are kept).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from benchmarks.frontier_axes import AXES, axis, parse_levels, settings_for
from benchmarks.runner import run as runner
from benchmarks.runner.cli import Parser, add_run_options, command_line, parse_seeds, report, split
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.executors import check_jobs
from benchmarks.runner.flight_task import FlightRun
from benchmarks.runner.frontier_kind import FRONTIER, METRICS, FrontierRun
from benchmarks.runner.identity import run_hash
from benchmarks.runner.paths import outputs_for
from outputs.files import atomic_write_text
from planning.api import benchmark_names, canonical_name
from sim.decide.planner_guard import check_limit

DEFAULT_OUT = "results/frontier/frontier.db"


def world_file(folder: Path, point: Mapping[str, float], seed: int) -> tuple[Path, dict[str, float], float]:
    """The generated town of ``point`` and ``seed`` in ``folder`` (written when absent or stale), its metrics
    and its dropout (the town sets it; the flight's own would override it)."""
    from worlds.difficulty import measure
    from worlds.spec import loads
    from worlds.town import TownSettings, generate

    settings = TownSettings.from_mapping(settings_for(point), "the frontier's settings")
    text = generate(settings, seed)
    tag = "base" if not point else "_".join(f"{k}={v:g}" for k, v in point.items())
    path = folder / tag / f"town_{seed}.toml"
    if not (path.is_file() and path.read_text(encoding="utf-8") == text):
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, text, what="a frontier world")
    metrics = {k: float(v) for k, v in measure(loads(text, source=str(path))).items() if k in METRICS}
    return path, metrics, float(settings.dropout)


def points(axes: Sequence[tuple[str, Sequence[float]]], with_base: bool = True) -> list[dict[str, float]]:
    """The frontier's points: the base town, then each axis's levels (one axis), or the grid of two."""
    out: list[dict[str, float]] = [{}] if with_base else []
    if len(axes) == 1:
        name, levels = axes[0]
        out += [{name: v} for v in levels]
    elif len(axes) == 2:
        (a, la), (b, lb) = axes
        out += [{a: u, b: v} for u in la for v in lb]
    return out


def expand(pts: Sequence[Mapping[str, float]], planners: Sequence[str], seeds: Sequence[int], folder: Path,
           flight_limit: float | None = 600.0) -> list[FrontierRun]:
    """The flights of every point x planner x seed, seed-major (a run cut short covers every level)."""
    names = [canonical_name(p) for p in dict.fromkeys(planners)]
    flights = []
    for seed in seeds:
        for pt in pts:
            path, metrics, dropout = world_file(folder, pt, seed)
            (a, la), (b, lb) = (list(pt.items()) + [("", None)] * 2)[:2]
            for name in names:
                first = FlightRun.make(str(path), name, seed, dropout=dropout, flight_limit=flight_limit)
                flights.append(FrontierRun(**first.__dict__, axis=a or "base", level=float(la or 0.0),
                                           axis2=b, level2=lb, metrics=json.dumps(metrics, sort_keys=True)))
    return flights


def frontier_id(flights: Sequence[FrontierRun]) -> str:
    """A short hash of the run ids: which frontier a page describes."""
    return run_hash({"frontier": sorted(f.run_id for f in flights)})


def _parser() -> Parser:
    ap = Parser(prog="python -m benchmarks.frontier", description=__doc__.split("\n\n")[0])
    ap.add_argument("--axis", choices=tuple(AXES), help="the axis to walk")
    ap.add_argument("--levels", help="its levels beyond the base, increasing, comma-separated (default the axis's)")
    ap.add_argument("--axis2", choices=tuple(AXES), help="a second axis: the grid of both axes' levels")
    ap.add_argument("--levels2", help="the second axis's levels (default its own)")
    ap.add_argument("--all", action="store_true", help="every axis at its default levels, and the base town")
    ap.add_argument("--seeds", default="50", help="N (0..N-1), A-B or a,b,c (default 50)")
    ap.add_argument("--planners", nargs="+", metavar="P",
                    help=f"default every registered but the reference-only: {' '.join(benchmark_names())}")
    ap.add_argument("--flight-limit", type=float, default=600.0, help="wall seconds one flight may take")
    ap.add_argument("--summary-only", action="store_true", help="fly nothing; summarise --out")
    ap.add_argument("--page", help="also write the results page (markdown, its figure beside it)")
    ap.add_argument("--frames", type=int, default=0,
                    help="with --page: fly this many planners' first failures again to show a frame of each")
    add_run_options(ap, f"results database (default {DEFAULT_OUT}); NAME_worlds/ holds the generated towns",
                    scheduler_help="Dask scheduler address (with --executor dask)")
    return ap


def _walks(a: Any) -> list[list[tuple[str, tuple[float, ...]]]]:
    """The axis walks the flags ask for: every axis alone (``--all``), one axis, or a grid of two."""
    if a.all:
        if a.axis or a.axis2:
            raise RunnerError("--all walks every axis: drop --axis/--axis2")
        return [[(n, ax.levels)] for n, ax in AXES.items()]
    if not a.axis:
        raise RunnerError("give --axis NAME (the axes: " + ", ".join(AXES) + ") or --all")
    walk = [(a.axis, parse_levels(axis(a.axis), a.levels))]
    if a.axis2:
        if a.axis2 == a.axis:
            raise RunnerError("--axis2 must be another axis than --axis")
        walk.append((a.axis2, parse_levels(axis(a.axis2), a.levels2)))
    elif a.levels2:
        raise RunnerError("--levels2 needs --axis2")
    return [walk]


def main(argv: Sequence[str] | None = None) -> int:
    """The frontier's command line; returns the exit status."""
    from benchmarks.frontier_summary import write_page

    try:
        a = _parser().parse_args(argv)
        out = outputs_for(a.out or DEFAULT_OUT)
        check_jobs(a.jobs)
        check_limit(a.flight_limit, "--flight-limit")
        if a.frames < 0 or (a.frames and not a.page):
            raise RunnerError(f"--frames {a.frames}: a number of planners' failures to look at, with --page")
        command = command_line("python -m benchmarks.frontier", argv)
        folder = out.db.with_name(out.db.stem + "_worlds")
        t0 = time.perf_counter()
        if a.summary_only:
            if not out.db.is_file():
                raise RunnerError(f"--summary-only: no database {out.db}; run the frontier first")
            rows = runner.read(FRONTIER, out.db)
        else:
            seeds = parse_seeds(a.seeds)
            planners = split(a.planners or benchmark_names())
            pts = [p for i, walk in enumerate(_walks(a)) for p in points(walk, with_base=i == 0)]
            flights = expand(pts, planners, seeds, folder, a.flight_limit)
            rows = runner.run(FRONTIER, flights, out, a.executor, a.jobs, a.scheduler, retry_failed=a.retry_failed,
                              progress=not a.quiet, command=command)
        if a.page:
            print(f"page {write_page(rows, Path(a.page), command, db=out.db, frames=a.frames)}")
    except (RunnerError, ValueError) as err:
        return report(err)
    except KeyboardInterrupt:
        print(f"interrupted: finished flights are in {out.db}; run the same command to resume", file=sys.stderr)
        return 130
    took = time.perf_counter() - t0
    print(f"{len(rows)} flights in {out.db}; {took:.0f} s, {3600 * len(rows) / max(took, 1e-9):.0f} flights/h "
          "(including those found done)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
