"""SIPP against space-time A* on 100 x 100 grids with 5, 20 and 50 moving discs: states and time per plan.

    python -m benchmarks.time_search [--tracks 5,20,50] [--seeds 5] [--size 100] [--out FILE.md]

Each instance: a grid of random static cells (15 %), discs of radius 1-2.5 cells
on straight tracks at up to 0.4 cells a tick (a move is 2 ticks straight, 3
diagonal: planning/time_search.py) over a horizon of 4 x the size in ticks,
from one corner to the other. Both searches give the same arrival (checked
here on every instance); the table gives their medians. Exit status 0, 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

import numpy as np

from outputs.files import atomic_write_text, check_output_path
from planning.grid import Grid
from planning.time_search import sipp, space_time_astar, unsafe_from_discs


def instance(size: int, tracks: int, seed: int) -> tuple[Grid, np.ndarray]:
    """A static grid and its unsafe mask over 4 x ``size`` ticks."""
    rng = np.random.default_rng(seed)
    occ = rng.random((size, size)) < 0.15
    occ[:3, :3] = occ[-3:, -3:] = False
    grid = Grid(occ)
    horizon = 4 * size
    p0 = rng.uniform(0, size - 1, (tracks, 2))
    vel = rng.uniform(-0.4, 0.4, (tracks, 2))
    centers = p0[None] + vel[None] * np.arange(horizon + 1)[:, None, None]
    radii = np.broadcast_to(rng.uniform(1.0, 2.5, tracks), (horizon + 1, tracks))
    unsafe = unsafe_from_discs(grid, centers, radii)
    unsafe[:8, :3, :3] = False  # the start is free at first
    return grid, unsafe


def measure(size: int, tracks: int, seeds: Sequence[int]) -> dict[str, float]:
    """Median states expanded and milliseconds per plan of each search over the seeds' instances."""
    rows = {"sipp": ([], []), "space-time-astar": ([], [])}
    goal = (size - 1, size - 1)
    for s in seeds:
        grid, unsafe = instance(size, tracks, s)
        arrivals = []
        for name, f in (("sipp", sipp), ("space-time-astar", space_time_astar)):
            t0 = time.perf_counter()
            plan = f(grid, unsafe, (0, 0), goal)
            rows[name][1].append(1e3 * (time.perf_counter() - t0))
            rows[name][0].append(plan.expanded)
            arrivals.append(plan.arrival)
        if arrivals[0] != arrivals[1]:
            raise RuntimeError(f"seed {s}: SIPP arrives at {arrivals[0]}, space-time A* at {arrivals[1]}")
    return {f"{n} {k}": float(np.median(v)) for n, (e, ms) in rows.items() for k, v in (("states", e), ("ms", ms))}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.time_search", description=__doc__.split("\n\n")[0])
    ap.add_argument("--tracks", default="5,20,50", help="numbers of moving discs, comma-separated")
    ap.add_argument("--seeds", type=int, default=5, help="instances per row (seeds 0..N-1)")
    ap.add_argument("--size", type=int, default=100, help="grid side, cells")
    ap.add_argument("--out", help="also write the table (markdown) here")
    a = ap.parse_args(argv)
    try:
        tracks = [int(x) for x in a.tracks.split(",")]
        if not (tracks and all(0 <= t <= 500 for t in tracks) and 1 <= a.seeds <= 1000 and 8 <= a.size <= 300):
            raise ValueError("--tracks in [0, 500], --seeds in [1, 1000], --size in [8, 300]")
        out = None if a.out is None else check_output_path(a.out)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    sipp(*instance(8, 1, 0)[:2], (0, 0), (7, 7))  # compile both before timing
    space_time_astar(*instance(8, 1, 0)[:2], (0, 0), (7, 7))
    lines = [f"| tracks | SIPP states | SIPP ms | space-time A* states | space-time A* ms |", "|---:|---:|---:|---:|---:|"]
    for n in tracks:
        m = measure(a.size, n, range(a.seeds))
        lines.append(f"| {n} | {m['sipp states']:.0f} | {m['sipp ms']:.2f} | {m['space-time-astar states']:.0f} | "
                     f"{m['space-time-astar ms']:.1f} |")
    text = (f"{a.size} x {a.size} cells, median of {a.seeds} instances a row; the same arrival on each.\n\n"
            + "\n".join(lines) + "\n")
    print(text, end="")
    if out is not None:
        atomic_write_text(out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
