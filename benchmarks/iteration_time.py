"""Time per iteration of ACO, PDACO and A*: ``python -m benchmarks.iteration_time``.

Square random maps at 25 % obstacles, start (0, 0), goal at the far corner,
50 ants. Prints (and writes results/iteration_time.md):

1. milliseconds per iteration (mean and median over the first 100
   iterations of a fresh run, after the numba warm-up), with the paper's
   Table 1 beside ours (their machine and MATLAB);
2. a D* Lite repair after 5 changed cells on 100 x 100;
3. PDACO's and ACO's gap to the A* optimum after 100 iterations, median
   over seeds;
4. the dynamic regime at 100 x 100 (the paper benchmark's change sequence,
   8 periods of 30 iterations): mean ms per iteration over the whole run,
   with the machine otherwise idle and with one core kept busy by a
   process this benchmark starts and stops itself (``while True: pass``),
   for the single-threaded colony (the default) and the threaded walk
   (``parallel=True``, numba's default thread count).
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from planning.api import make_planner
from planning.grid import Grid
from planning.search import DStarLite, astar

from benchmarks.colony_ablation import dynamic_problem, dynamic_run, warm_up
from benchmarks.common import PAPER_SIZES, PAPER_TABLE1, seeded_map, seeds_for
from benchmarks.timing import ms_per_iteration

SIZES = PAPER_SIZES
#: Dynamic-regime rows: label -> (planner, parameters).
DYNAMIC_ROWS = {
    "pdaco (single-threaded, default)": ("pdaco", {}),
    "pdaco, parallel=True (numba threads)": ("pdaco", {"parallel": True}),
    "pdaco-plus": ("pdaco-plus", {}),
}


@contextlib.contextmanager
def busy_core():
    """Keep one core busy with a spinning Python process for the duration of the block."""
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.5)  # let it reach the spin
        yield proc.pid
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def dynamic_ms(name: str, params: dict, seeds: list[int], size: int = 100, periods: int = 8) -> tuple[list[dict], list[dict]]:
    """Mean wall and CPU ms per iteration of a whole dynamic run, per seed: (idle, one core busy).

    Idle and busy alternate seed by seed (the same map and changes, the
    spinning process started before and stopped after each busy run), so a
    drift of the machine's other load falls on both alike.
    """
    idle, busy = [], []
    for seed in seeds:
        prob = dynamic_problem(size, seed, periods)
        idle.append(dynamic_run(name, params, size, seed, periods, problem=prob))
        with busy_core():
            busy.append(dynamic_run(name, params, size, seed, periods, problem=prob))
    return idle, busy


def _load() -> str:
    try:
        import os

        return ", ".join(f"{v:.1f}" for v in os.getloadavg()) + f" on {os.cpu_count()} cores"
    except OSError:
        return "unknown"


def _med_iqr(x: list[float]) -> str:
    q = np.quantile(np.asarray(x), [0.5, 0.25, 0.75])
    return f"{q[0]:.2f} [{q[1]:.2f}, {q[2]:.2f}]"


def problem(size: int, seed: int) -> tuple[Grid, tuple[int, int], tuple[int, int]]:
    """The seed's map (benchmarks.common.seeded_map, 25 % obstacles), start and goal."""
    return seeded_map(size, seed), (0, 0), (size - 1, size - 1)


def dstar_repair_ms(near_start: bool, size: int = 100, changed: int = 5, repeats: int = 30, seed: int = 0) -> tuple[float, float, float]:
    """Median ms of a D* Lite repair after ``changed`` path cells flip, of a full A*, and median expansions.

    ``near_start``: the cells lie on the first 20 cells of the path, where a
    vehicle's sensor finds changes (D* Lite searches from the goal, so these
    repairs are small); otherwise anywhere on the path (a change near the
    goal invalidates much of the search).
    """
    grid, start, goal = problem(size, seed)
    rng = np.random.default_rng(seed + 1)
    repair, full, expanded = np.empty(repeats), np.empty(repeats), np.empty(repeats)
    for i in range(repeats):
        d = DStarLite(grid, start, goal)
        path, _ = d.plan()
        occ = grid.occupied.copy()
        hi = 20 if near_start else len(path) - 2
        blocked = 0
        for j in rng.permutation(np.arange(2, hi)):
            # Block path cells one by one, skipping any that would cut every path.
            occ[tuple(path[j])] = True
            if astar(Grid(occ), start, goal)[0] is None:
                occ[tuple(path[j])] = False
                continue
            blocked += 1
            if blocked == changed:
                break
        new = Grid(occ)
        t0 = time.perf_counter()
        d.update(new)
        d.plan()
        repair[i] = time.perf_counter() - t0
        expanded[i] = d.expanded
        t0 = time.perf_counter()
        astar(new, start, goal)
        full[i] = time.perf_counter() - t0
    return 1e3 * float(np.median(repair)), 1e3 * float(np.median(full)), float(np.median(expanded))


def gap_after(name: str, size: int, seeds: int, iterations: int) -> float:
    """Median over seeds of the gap (%) to the A* optimum after ``iterations``."""
    gaps = []
    for seed in seeds_for(seeds):
        grid, start, goal = problem(size, seed)
        p = make_planner(name, seed=seed)
        p.reset(grid, start, goal)
        for _ in range(iterations):
            p.iterate()
        gaps.append(100.0 * (p.best_length / astar(grid, start, goal)[1] - 1.0))
    return round(float(np.median(gaps)), 2) + 0.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Milliseconds per iteration of ACO, PDACO and A* (Table 1 sizes).")
    ap.add_argument("--repeats", type=int, default=100, help="timed iterations of a fresh run per cell of the table")
    ap.add_argument("--seeds", type=int, default=20, help="seeds for the gap table")
    ap.add_argument("--iterations", type=int, default=100, help="iterations before the gap is read")
    ap.add_argument("--dynamic-seeds", type=int, default=5, help="seeds for the dynamic idle/busy table")
    ap.add_argument("--out", type=Path, default=Path("results"))
    a = ap.parse_args(argv)
    if a.repeats < 1 or a.seeds < 1 or a.iterations < 1 or a.dynamic_seeds < 1:
        print("error: --repeats, --seeds, --iterations and --dynamic-seeds must be at least 1", file=sys.stderr)
        return 2
    out = []

    def emit(line: str = "") -> None:
        out.append(line)
        print(line, flush=True)

    _time_table(emit, a.repeats)
    _gap_table(emit, a.seeds, a.iterations)
    _dynamic_table(emit, a.dynamic_seeds)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "iteration_time.md").write_text("\n".join(out) + "\n")
    return 0


def _time_table(emit: Callable[..., None], repeats: int) -> None:
    """Table 1's sizes: ms per iteration of a fresh run, ours beside the paper's; D* Lite repairs."""
    emit(f"## Milliseconds per iteration: mean / median over the first {repeats} iterations of a fresh run")
    emit()
    emit("25 % obstacles, 50 ants, one map per size (seed 0); the JIT warmed up beforehand (benchmarks/timing.py).")
    emit()
    emit("| method | " + " | ".join(f"{s}x{s} ours | {s}x{s} paper" for s in SIZES) + " |")
    emit("|---|" + "---|---|" * len(SIZES))
    for name in ("pdaco", "aco", "astar", "pdaco-plus", "theta-star"):
        cells = []
        for size, paper in zip(SIZES, PAPER_TABLE1.get(name, (None,) * len(SIZES))):
            grid, start, goal = problem(size, 0)
            mean, median = ms_per_iteration(name, grid, start, goal, repeats)
            cells += [f"{mean:.3f} / {median:.3f}", "-" if paper is None else f"{paper:g}"]
        emit(f"| {name} | " + " | ".join(cells) + " |")
    emit()
    emit("| D* Lite, 100x100, 5 path cells blocked | repair ms | full A* ms | expansions |")
    emit("|---|---|---|---|")
    for near, label in ((True, "within 20 path cells of the vehicle"), (False, "anywhere on the path")):
        rep, full, exp = dstar_repair_ms(near)
        emit(f"| {label} | {rep:.3f} | {full:.3f} | {exp:.0f} |")
    emit()


def _gap_table(emit: Callable[..., None], seeds: int, iterations: int) -> None:
    """Gap (%) to the A* optimum after ``iterations``, median over ``seeds`` maps."""
    emit(f"## Gap to the A* optimum after {iterations} iterations (%, median over {seeds} seeds)")
    emit()
    emit("| method | " + " | ".join(f"{s}x{s}" for s in SIZES) + " |")
    emit("|---|" + "---|" * len(SIZES))
    for name in ("pdaco", "aco", "pdaco-plus"):
        emit(f"| {name} | " + " | ".join(f"{gap_after(name, s, seeds, iterations):.2f}" for s in SIZES) + " |")
    emit()


def _dynamic_table(emit: Callable[..., None], dynamic_seeds: int) -> None:
    """The dynamic regime's ms per iteration, idle and with one core busy."""
    emit("## Dynamic regime, 100x100: mean ms per iteration over a whole run (8 periods of 30 iterations)")
    emit()
    emit(f"Median [IQR] over {dynamic_seeds} seeds (maps and change sequences of benchmarks.paper); "
         "busy: one other process spinning on one core, started and stopped by this benchmark around each "
         "busy run (idle and busy alternate seed by seed). Idle means no spinner: whatever else the machine "
         f"runs still runs (load average at the start: {_load()}).")
    emit()
    emit("Wall ms per iteration, and the CPU ms the process spent per iteration (all its threads: spinning "
         "threads show there even when the wall time hides them).")
    emit()
    emit("| colony | idle wall ms | busy wall ms | busy / idle wall (median) | idle CPU ms | busy CPU ms |")
    emit("|---|---:|---:|---:|---:|---:|")
    dseeds = seeds_for(dynamic_seeds, base=4_127_913)
    warm_up(DYNAMIC_ROWS)
    for label, (name, params) in DYNAMIC_ROWS.items():
        idle, busy = dynamic_ms(name, params, dseeds)
        iw, bw = [r["ms"] for r in idle], [r["ms"] for r in busy]
        ratio = float(np.median(np.asarray(bw) / np.asarray(iw)))
        emit(f"| {label} | {_med_iqr(iw)} | {_med_iqr(bw)} | {ratio:.2f} | "
             f"{_med_iqr([r['cpu_ms'] for r in idle])} | {_med_iqr([r['cpu_ms'] for r in busy])} |")


if __name__ == "__main__":
    raise SystemExit(main())
