"""Ablation of the colony's options: ``python -m benchmarks.colony_ablation``.

Each option of planning/colony.py is switched on alone on top of the paper's
PDACO, and off alone from ``pdaco-plus``, at 20, 50 and 100 cells square,
static and dynamic, on the paper benchmark's maps (benchmarks/paper.py: 25 %
obstacles, start (0, 0), goal (n-1, n-1), the seed's map and change
sequence shared by every variant):

- static: the gap of the best path to the A* optimum after ``--iterations``
  (100) iterations, and the mean ms per iteration over the run;
- dynamic: ``--periods`` (8) change periods of 30 iterations (translation
  and random toggling alternate, the grid handed over with
  ``iterate(new_grid)``); per seed the mean over periods 2..P (those after a
  change) of the gap at the end of the period, and the mean ms per
  iteration over the whole run (change handling included: a cost-to-go is
  one Dijkstra per change).

Cells give the median and the interquartile range over seeds. Timings come
from one process (``--jobs 1``, the default) on whatever else the machine
runs; the JIT is warmed up first. Writes ``results/colony_ablation.md`` and
``results/colony_ablation.csv`` (one row per run).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from benchmarks import common
from benchmarks.common import gap_pct, run_tasks, seeded_changes, seeded_map, seeds_for
from planning.api import make_planner, planner_class
from planning.colony import PLUS_DEFAULTS
from planning.search import astar

SIZES = (20, 50, 100)
PERIOD = 30

#: label -> (planner, parameters). "+ x": the paper's PDACO with option x;
#: "plus - x": pdaco-plus without it. ``period="run"``: eq. 5's T is the
#: static run's length (static regime only).
VARIANTS: dict[str, tuple[str, dict]] = {
    "aco (paper)": ("aco", {}),
    "pdaco (paper)": ("pdaco", {}),
    "pdaco (paper), T = run length": ("pdaco", {"period": "run"}),
    "pdaco + heuristic=cost-to-go": ("pdaco", {"heuristic": "cost-to-go"}),
    "pdaco + heuristic=detour": ("pdaco", {"heuristic": "detour"}),
    "pdaco + bounds=mmas": ("pdaco", {"bounds": "mmas"}),
    "pdaco + deposit=best": ("pdaco", {"deposit": "best"}),
    "pdaco + elitist=1": ("pdaco", {"elitist": 1.0}),
    "pdaco + local_reset=2": ("pdaco", {"local_reset": 2}),
    "pdaco + seed_path": ("pdaco", {"seed_path": True}),
    "pdaco-plus": ("pdaco-plus", {}),
    "plus, heuristic=euclid": ("pdaco-plus", {"heuristic": "euclid"}),
    "plus, heuristic=cost-to-go": ("pdaco-plus", {"heuristic": "cost-to-go"}),
    "plus - bounds": ("pdaco-plus", {"bounds": "none"}),
    "plus, deposit=all": ("pdaco-plus", {"deposit": "all"}),
    "plus - MAX-MIN (bounds, deposit)": ("pdaco-plus", {"bounds": "none", "deposit": "all"}),
    "plus + elitist=1": ("pdaco-plus", {"elitist": 1.0}),
    "plus + local_reset=2": ("pdaco-plus", {"local_reset": 2}),
    "plus + seed_path": ("pdaco-plus", {"seed_path": True}),
    "plus - diffusion": ("pdaco-plus", {"diffusion": False}),
    "plus, 20 ants": ("pdaco-plus", {"n_ants": 20}),
}


def _planner(name: str, seed: int, params: dict):
    t_param = planner_class(name).period_param  # eq. 5's T is the change period, where a planner has a T
    p = {**({t_param: PERIOD} if t_param else {}), **params}
    return make_planner(name, seed=seed, **p)


def static_run(name: str, params: dict, n: int, seed: int, iterations: int) -> dict:
    """Gap (%) after ``iterations`` on the seed's static map and mean ms per iteration."""
    grid = seeded_map(n, seed)
    goal = (n - 1, n - 1)
    opt = astar(grid, (0, 0), goal)[1]
    p = _planner(name, seed, params)
    p.reset(grid, (0, 0), goal)
    t = np.empty(iterations)
    for i in range(iterations):
        t0 = time.perf_counter()
        p.iterate()
        t[i] = time.perf_counter() - t0
    return {"gap": float(gap_pct(p.best_length, opt)), "ms": 1e3 * float(t.mean())}


def dynamic_problem(n: int, seed: int, periods: int):
    """The paper benchmark's change sequence for the seed: (grids, optima)."""
    g0 = seeded_map(n, seed)
    goal = (n - 1, n - 1)
    seq = [g for g, _ in seeded_changes(g0, seed, periods)]
    return seq, np.array([astar(g, (0, 0), goal)[1] for g in seq])


def dynamic_run(name: str, params: dict, n: int, seed: int, periods: int, period: int = PERIOD,
                problem=None) -> dict:
    """End-of-period gaps (%) per period, their mean over periods 2..P, and mean ms per iteration
    (``ms`` wall clock, ``cpu_ms`` CPU time of the process, all its threads).

    Parameters
    ----------
    problem : (grids, optima) or None
        From :func:`dynamic_problem` (built here when None).
    """
    seq, opts = problem if problem is not None else dynamic_problem(n, seed, periods)
    goal = (n - 1, n - 1)
    p = _planner(name, seed, params)
    p.reset(seq[0], (0, 0), goal)
    t = np.empty(periods * period)
    end = np.empty(periods)
    cpu0 = time.process_time()
    for k, g in enumerate(seq):
        for i in range(period):
            t0 = time.perf_counter()
            p.iterate(g if i == 0 else None)
            t[k * period + i] = time.perf_counter() - t0
        end[k] = gap_pct(p.best_length, opts[k])
    cpu = time.process_time() - cpu0
    after = end[1:] if periods > 1 else end
    return {"gap": float(after.mean()), "ms": 1e3 * float(t.mean()), "cpu_ms": 1e3 * cpu / len(t), "ends": end}


def warm_up(variants: dict[str, tuple[str, dict]]) -> None:
    """Compile (or load) every kernel the variants use, outside the timings
    (``period="run"`` variants use the same kernels as their planner)."""
    for name, params in variants.values():
        if params.get("period") != "run":
            common.warm_up(name, tuple(sorted(params.items())))


_WARM: set[str] = set()


def _task(args: tuple) -> dict:
    regime, label, name, params, n, seed, iterations, periods = args
    if label not in _WARM:  # once per process: compile outside the timings
        warm_up({label: VARIANTS[label]})
        _WARM.add(label)
    if regime == "static":
        r = static_run(name, params, n, seed, iterations)
    else:
        r = dynamic_run(name, params, n, seed, periods)
    return {"regime": regime, "variant": label, "n": n, "seed": seed, "gap": r["gap"], "ms": r["ms"]}


def _params_for(params: dict, regime: str, iterations: int) -> dict:
    """``period="run"`` becomes the static run's length."""
    if params.get("period") == "run":
        return {**params, "period": iterations}
    return params


def median_iqr(x: Sequence[float]) -> tuple[float, float, float]:
    """(median, q25, q75); inf rows (no path) are kept and order statistics used."""
    a = np.asarray(x, float)
    q = np.quantile(a, [0.5, 0.25, 0.75], method="inverted_cdf")
    return float(q[0]), float(q[1]), float(q[2])


def _cell(x: Sequence[float], digits: int) -> str:
    m, lo, hi = median_iqr(x)
    if not np.isfinite(m):
        return "no path"
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def table(rows: list[dict], regime: str, sizes: Sequence[int], labels: Sequence[str]) -> list[str]:
    head = "| variant | " + " | ".join(f"{n}x{n} gap % | {n}x{n} ms/it" for n in sizes) + " |"
    out = [head, "|---|" + "---:|---:|" * len(sizes)]
    for label in labels:
        cells = []
        for n in sizes:
            sel = [r for r in rows if r["regime"] == regime and r["variant"] == label and r["n"] == n]
            if not sel:
                cells += ["-", "-"]
                continue
            cells += [_cell([r["gap"] for r in sel], 2), _cell([r["ms"] for r in sel], 3)]
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.colony_ablation", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20, help="maps per size and regime (default 20)")
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="square sizes in cells")
    ap.add_argument("--iterations", type=int, default=100, help="static iterations (default 100)")
    ap.add_argument("--periods", type=int, default=8, help="dynamic change periods of 30 iterations (default 8)")
    ap.add_argument("--variants", nargs="+", default=None, help="labels to run (default all); see VARIANTS")
    ap.add_argument("--regimes", nargs="+", default=["static", "dynamic"], choices=["static", "dynamic"])
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1: timings alone on a core)")
    ap.add_argument("--out", type=Path, default=Path("results"))
    a = ap.parse_args(argv)
    if a.seeds < 1 or a.iterations < 1 or a.periods < 1 or a.jobs < 1 or min(a.sizes) < 4:
        print("colony_ablation: --seeds, --iterations, --periods, --jobs must be at least 1, sizes at least 4",
              file=sys.stderr)
        return 2
    labels = a.variants or list(VARIANTS)
    bad = [v for v in labels if v not in VARIANTS]
    if bad:
        print(f"colony_ablation: unknown variant(s) {bad}; known: {list(VARIANTS)}", file=sys.stderr)
        return 2
    seeds = seeds_for(a.seeds)
    tasks = [(regime, v, VARIANTS[v][0], _params_for(VARIANTS[v][1], regime, a.iterations), n, s, a.iterations,
              a.periods)
             for regime in a.regimes for n in a.sizes for s in seeds for v in labels
             if regime == "static" or VARIANTS[v][1].get("period") != "run"]
    if a.jobs == 1:
        warm_up({v: VARIANTS[v] for v in labels})
    rows: list[dict] = run_tasks([(_task, (t,)) for t in tasks], a.jobs, "ablation")
    a.out.mkdir(parents=True, exist_ok=True)
    with open(a.out / "colony_ablation.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["regime", "variant", "n", "seed", "gap", "ms"])
        w.writeheader()
        w.writerows(rows)
    plus = ", ".join(f"{k}={v}" for k, v in PLUS_DEFAULTS.items())
    text = [
        "# Colony ablation",
        "",
        f"{a.seeds} seeds per size (wide-range seeds, benchmarks.common.seeds_for), 25 % obstacles, "
        "50 ants unless stated, start (0, 0), goal (n-1, n-1). Cells: median [IQR] over seeds. "
        f"pdaco-plus = pdaco with {plus}. Timings: {a.jobs} process(es), single-threaded colony.",
        "",
    ]
    if "static" in a.regimes:
        text += [f"## Static: gap to A* after {a.iterations} iterations, mean ms per iteration", ""]
        text += table(rows, "static", a.sizes, labels) + [""]
    if "dynamic" in a.regimes:
        text += [f"## Dynamic: {a.periods} periods of {PERIOD} iterations; gap at the end of each period after a "
                 "change (mean of P2..P per seed), mean ms per iteration over the whole run", ""]
        text += table(rows, "dynamic", a.sizes, labels) + [""]
    (a.out / "colony_ablation.md").write_text("\n".join(text))
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
