"""A short grid demo: ``python -m benchmarks.demo``.

PDACO plans on the paper's 20 x 20 map (25 % obstacles, start (0, 0), goal
(19, 19)); the map then changes by the translational and then the random
obstacle method, and PDACO replans each time keeping its pheromone. Saves
results/demo.png: the map, pheromone and path of each period, with the A*
optimum for comparison.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planning.api import make_planner  # noqa: E402
from planning.changes import dynamic_sequence, random_grid  # noqa: E402
from planning.search import astar  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="PDACO on a changing 20x20 grid; writes results/demo.png")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--iterations", type=int, default=30, help="iterations per change period")
    ap.add_argument("--out", type=Path, default=Path("results"))
    a = ap.parse_args(argv)
    if a.iterations < 1:
        print("error: --iterations must be at least 1", file=sys.stderr)
        return 2
    rng = np.random.default_rng(a.seed)
    start, goal = (0, 0), (19, 19)
    grid = random_grid(20, 20, 0.25, rng, protected=[start, goal], solvable=True)
    planner = make_planner("pdaco", seed=a.seed)
    planner.reset(grid, start, goal)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6))
    for ax, (g, what) in zip(axes, dynamic_sequence(grid, 3, rng, protected=[start, goal])):
        for _ in range(a.iterations):
            planner.iterate(g)
        opt_path, opt = astar(g, start, goal)
        heat = planner.pheromone.sum(axis=2)
        heat = np.where(g.occupied, np.nan, np.log10(heat + 1e-6))
        ax.imshow(heat, cmap="YlOrRd", origin="upper")
        ax.imshow(np.where(g.occupied, 1.0, np.nan), cmap="gray_r", vmin=0, vmax=1, origin="upper")
        ax.plot(opt_path[:, 1], opt_path[:, 0], "--", color="tab:cyan", lw=2, label=f"A* optimum {opt:.2f}")
        p = planner.best
        ax.plot(p[:, 1], p[:, 0], "-o", color="tab:green", ms=3, lw=2, label=f"PDACO {planner.best_length:.2f}")
        ax.set_title(f"{what}: {a.iterations} iterations")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.legend(loc="lower left", fontsize=8)
        print(f"{what:>16}: PDACO {planner.best_length:7.3f} cells, A* {opt:7.3f} cells")
    fig.suptitle("PDACO replanning on the paper's 20x20 map (obstacles black; log pheromone yellow to red, kept across changes)")
    fig.tight_layout()
    a.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out / "demo.png", dpi=110)
    print(f"wrote {a.out / 'demo.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
