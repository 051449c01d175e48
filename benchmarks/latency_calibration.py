"""Calibrate the latency model: each planner's seconds per work unit, measured in real flights.

``[mission] latency = "model"`` charges a replan ``work units x Planner.work_seconds x
latency_scale`` of simulated time (sim/decide/latency.py). This measures
``work_seconds``: it flies every registered planner (or ``--planners``) on the shipped
worlds with no latency, adds up the wall seconds of its replans and the work units
they did (``Planner.work_done``), and prints the ratio next to the constant the
planner declares. The declared constants come from a run of this on the calibration
machine; a user whose flight computer is slower sets ``latency_scale``.

    python -m benchmarks.latency_calibration [--planners astar,pdaco] [--seeds 1-2] [--out FILE.md]

Exit status: 0, or 2 for bad input.
"""

from __future__ import annotations

import argparse
import platform
import sys
from typing import Sequence

import numpy as np

from benchmarks.runner.cli import parse_seeds
from outputs.files import atomic_write_text, check_output_path
from planning.api import benchmark_names, planner_class
from sim.flight import Mission
from worlds import load

WORLDS = ("battlefield", "convoy", "popup", "static")


def measure(planner: str, seeds: Sequence[int], worlds: Sequence[str] = WORLDS) -> dict[str, float]:
    """Wall seconds, work units and replans of ``planner``'s turns over the flights; seconds per unit."""
    seconds = work = replans = 0.0
    for w in worlds:
        for s in seeds:
            with Mission(load(w), planner=planner, seed=int(s), dropout=0.1) as m:
                _, log = m.run()
                work += m.planner.work_done
            seconds += sum(r.seconds for r in log.replans)
            replans += len(log.replans)
    return {"seconds": seconds, "work": work, "replans": replans, "per_unit": seconds / max(work, 1.0)}


def table(rows: dict[str, dict[str, float]]) -> str:
    """A markdown table of the measurements against each planner's declared constant."""
    out = ["| planner | unit | replans | units per replan | ms per replan | s per unit (measured) | declared |",
           "|---|---|---:|---:|---:|---:|---:|"]
    for name, r in rows.items():
        cls = planner_class(name)
        n = max(r["replans"], 1.0)
        out.append(f"| {name} | {cls.work_unit} | {r['replans']:.0f} | {r['work'] / n:.0f} | "
                   f"{1e3 * r['seconds'] / n:.2f} | {r['per_unit']:.2e} | {cls.work_seconds:.2e} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.latency_calibration", description=__doc__.split("\n\n")[0])
    ap.add_argument("--planners", default=",".join(benchmark_names()),
                    help="comma-separated registered planners (default: all but the reference-only)")
    ap.add_argument("--seeds", default="1-2", help="scenario seeds, e.g. 1-2 or 1,5")
    ap.add_argument("--out", default=None, help="also write the table to this markdown file")
    a = ap.parse_args(argv)
    try:
        names = [planner_class(p.strip()).name for p in a.planners.split(",") if p.strip()]
        seeds = parse_seeds(a.seeds)
        out = None if a.out is None else check_output_path(a.out)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    rows = {}
    for name in names:
        rows[name] = measure(name, seeds)
        print(f"{name}: {rows[name]['per_unit']:.3e} s per {planner_class(name).work_unit}", flush=True)
    text = (f"# Latency model calibration\n\nMachine: {platform.processor() or platform.machine()}, "
            f"{platform.python_version()}; worlds {', '.join(WORLDS)}, seeds {a.seeds}, dropout 0.1.\n\n"
            f"{table(rows)}\n\n    python -m benchmarks.latency_calibration --seeds {a.seeds}\n")
    print(text)
    if out is not None:
        atomic_write_text(out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
