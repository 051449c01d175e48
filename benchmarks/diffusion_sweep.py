"""Sweep of PDACO's diffusion constant C (eq. 5): ``python -m benchmarks.diffusion_sweep``.

For each C, the median gap (%) to the A* optimum over seeds:

- static: after ``--iterations`` iterations on a random map;
- dynamic: at the end of every change period (30 iterations) of a sequence
  alternating the translational and random obstacle methods, averaged over
  the periods after the first.

C = 0 is plain ACO. Writes results/diffusion_sweep.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from benchmarks.common import gap_pct, seeded_changes, seeded_map
from planning.api import make_planner
from planning.search import astar


def static_gap(size: int, c: float, seed: int, iterations: int) -> float:
    """Gap (%) to the A* optimum after ``iterations`` on the seed's map."""
    start, goal = (0, 0), (size - 1, size - 1)
    grid = seeded_map(size, seed)
    opt = astar(grid, start, goal)[1]
    p = make_planner("pdaco", seed=seed, c=c)
    p.reset(grid, start, goal)
    for _ in range(iterations):
        p.iterate()
    return float(gap_pct(p.best_length, opt))


def dynamic_gap(size: int, c: float, seed: int, periods: int, period: int = 30) -> float:
    """Mean over periods 2..P of the gap (%) at each period's end, on the seed's changes."""
    start, goal = (0, 0), (size - 1, size - 1)
    grid = seeded_map(size, seed)
    p = make_planner("pdaco", seed=seed, c=c, period=period)
    p.reset(grid, start, goal)
    gaps = []
    for i, (g, _) in enumerate(seeded_changes(grid, seed, periods)):
        opt = astar(g, start, goal)[1]
        for t in range(period):
            p.iterate(g if t == 0 else None)
        if i > 0:
            gaps.append(float(gap_pct(p.best_length, opt)))
    return float(np.mean(gaps))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--iterations", type=int, default=100)
    ap.add_argument("--periods", type=int, default=6)
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 50])
    ap.add_argument("--c", type=float, nargs="+", default=[0.0, 0.01, 0.03, 0.1, 0.3, 0.5, 1.0])
    ap.add_argument("--out", type=Path, default=Path("results"))
    a = ap.parse_args(argv)
    if a.seeds < 1 or a.iterations < 1 or a.periods < 2 or min(a.sizes) < 2 or min(a.c) < 0:
        print("error: need seeds >= 1, iterations >= 1, periods >= 2, sizes >= 2, c >= 0", file=sys.stderr)
        return 2
    header = "| C | " + " | ".join(f"static {s}x{s} | dynamic {s}x{s}" for s in a.sizes) + " |"
    lines = [
        f"Median gap to the A* optimum (%) over {a.seeds} seeds; static after {a.iterations} iterations, "
        f"dynamic: mean over periods 2..{a.periods} of the gap at each period's end.",
        "",
        header,
        "|" + "---|" * (1 + 2 * len(a.sizes)),
    ]
    print("\n".join(lines), flush=True)
    for c in a.c:
        cells = []
        for s in a.sizes:
            st = np.median([static_gap(s, c, seed, a.iterations) for seed in range(a.seeds)])
            dy = np.median([dynamic_gap(s, c, seed, a.periods) for seed in range(a.seeds)])
            cells += [f"{round(st, 2) + 0.0:.2f}", f"{round(dy, 2) + 0.0:.2f}"]
        line = f"| {c:g} | " + " | ".join(cells) + " |"
        lines.append(line)
        print(line, flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "diffusion_sweep.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
