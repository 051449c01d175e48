"""The paper's experiments from one command: Table 1, Figs. 7, 8 and 9 and a summary.

::

    python -m benchmarks.paper [--seeds N] [--out results/] [--quick] [--jobs J]

Writes ``table1.md`` (ms per iteration beside the paper's), ``fig7.png``
(static convergence at 20 x 20), ``fig9.png`` (change periods), ``fig8.png`` and
``fig8.json`` (each planner's path on four changing stages; benchmarks/fig8.py) and
``summary.md`` (gap to the A* optimum per period with 95 % intervals over
seeds, a paired PDACO-versus-ACO comparison with a Wilcoxon test, and the
static paths pruned by line of sight against the Theta* any-angle length).

The static experiment runs PDACO twice: with eq. 5's T = 30 (the change
period of the dynamic experiment; past t = T sigma is held), and with T =
the run's length ("PDACO (T = run)"), the reading of the paper's "the
dynamic diffusion factor will increase with the increase of iteration
time" over the whole static run.

Maps: obstacles independently at 25 % density, start (0, 0) and goal
(n-1, n-1) kept free, resampled until solvable; seed s gives the same map
to every method. Changes: :func:`planning.changes.dynamic_sequence`
(translation and random toggling alternate). Every planner is handed each
new grid with ``iterate(new_grid)`` at the first iteration of its period
and so keeps its learnt state.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from benchmarks import fig8 as fig8_
from benchmarks.progress import Progress
from benchmarks.runner.cli import Parser
from benchmarks.runner.errors import RunnerError
from benchmarks.common import PAPER_SIZES, PAPER_TABLE1, gap_pct, mean_interval, run_tasks, seeded_changes, seeded_map
from benchmarks.timing import ms_per_iteration
from planning.api import colour_of, label_of, make_planner, planner_class
from planning.grid import Grid
from planning.search import astar

#: Static-experiment pseudo-method: PDACO with eq. 5's T equal to the run's length.
T_RUN = "pdaco-trun"


def label(method: str) -> str:
    """A method's label in tables and plots: the planner's declared one (``T_RUN`` has its own)."""
    return "PDACO (T = run)" if method == T_RUN else label_of(method)


def colour(method: str) -> str:
    """A method's colour: the planner's declared one (grey when it declares none)."""
    return "tab:brown" if method == T_RUN else colour_of(method) or "tab:grey"


def period_params(method: str, period: int) -> dict[str, int]:
    """``{T's parameter: period}`` for a planner whose eq. 5 takes the change period, else ``{}``."""
    name = planner_class(method).period_param
    return {name: period} if name else {}


@dataclass(frozen=True)
class Config:
    """What one run does. Sizes in cells, times per iteration in ms."""

    seeds: int = 10
    density: float = 0.25
    table_sizes: tuple[int, ...] = PAPER_SIZES
    table_methods: tuple[str, ...] = ("pdaco", "aco", "pso", "qlearning", "rrt", "astar", "pdaco-plus", "theta-star")
    table_iterations: int = 80
    static_size: int = 20
    static_iterations: int = 80
    static_methods: tuple[str, ...] = ("pdaco", T_RUN, "aco", "pso", "qlearning", "rrt", "pdaco-plus")
    dynamic_sizes: tuple[int, ...] = (20, 50)
    dynamic_periods: int = 8
    period: int = 30
    dynamic_methods: tuple[str, ...] = ("pdaco", "aco", "pso", "rrt", "qlearning", "pdaco-plus")
    early: int = 5
    jobs: int = 2


def quick_config(seeds: int, jobs: int) -> Config:
    """A run of well under a minute that still writes every file."""
    return Config(
        seeds=min(seeds, 2), table_iterations=3, static_iterations=15,
        dynamic_sizes=(12, 20), dynamic_periods=3, period=8, early=3, jobs=jobs,
    )


# -- problems -------------------------------------------------------------------
def paper_map(n: int, seed: int, density: float = 0.25) -> Grid:
    """The seed's n x n map with (0, 0) and (n-1, n-1) free and joined (benchmarks.common.seeded_map)."""
    return seeded_map(n, seed, density)


def _planner(method: str, seed: int, period: int, run_length: int | None = None):
    """The method's planner; ``T_RUN`` is PDACO with T = ``run_length`` (the static run's iterations)."""
    if method == T_RUN:
        if run_length is None:
            raise ValueError(f"{T_RUN} is a static-experiment variant: it needs the run's length")
        return make_planner("pdaco", seed=seed, period=run_length)
    return make_planner(method, seed=seed, **period_params(method, period))


# -- tasks (top level so worker processes can run them) ------------------------------
def run_static(method: str, seed: int, n: int, iterations: int, density: float, period: int) -> dict:
    """Fig. 7 run: best length so far after each iteration (cells), the optimum, and
    the final path pruned by line of sight against Theta*'s any-angle length."""
    from planning.smoothing import prune
    from planning.theta_star import theta_star

    grid = paper_map(n, seed, density)
    goal = (n - 1, n - 1)
    opt = astar(grid, (0, 0), goal)[1]
    p = _planner(method, seed, period, iterations)
    p.reset(grid, (0, 0), goal)
    best = np.empty(iterations)
    for i in range(iterations):
        p.iterate()
        best[i] = p.best_length
    pruned = float("inf")
    if p.best is not None:
        w = prune(grid, p.best)
        pruned = float(np.sum(np.hypot(*np.diff(w, axis=0).T)))
    theta = theta_star(grid, (0, 0), goal)["any_angle_length"]
    return {"method": method, "seed": seed, "opt": opt, "best": best, "pruned": pruned, "theta": theta}


def run_dynamic(method: str, seed: int, n: int, periods: int, period: int, density: float) -> dict:
    """Fig. 9 run: per-iteration and best-in-period lengths (cells) over all periods."""
    g0 = paper_map(n, seed, density)
    goal = (n - 1, n - 1)
    seq = seeded_changes(g0, seed, periods)
    opts = np.array([astar(g, (0, 0), goal)[1] for g, _ in seq])
    p = _planner(method, seed, period)
    p.reset(g0, (0, 0), goal)
    per = np.empty(periods * period)
    best = np.empty(periods * period)
    for k, (g, _) in enumerate(seq):
        for t in range(period):
            i = k * period + t
            per[i] = p.iterate(g if t == 0 else None)
            best[i] = p.best_length
    return {"method": method, "seed": seed, "n": n, "opts": opts, "per": per, "best": best, "what": [w for _, w in seq]}


# -- Table 1 -----------------------------------------------------------------------
def table1(cfg: Config) -> tuple[dict[str, dict[int, float]], str]:
    """Mean ms per iteration over a fresh run of ``table_iterations`` (after a JIT
    warm-up; see benchmarks/timing.py), one map (seed 0) per size."""
    ms: dict[str, dict[int, float]] = {m: {} for m in cfg.table_methods}
    cells = [(m, n) for n in cfg.table_sizes for m in cfg.table_methods]
    with Progress(len(cells), "table1") as bar:
        for m, n in cells:
            grid = paper_map(n, 0, cfg.density)
            ms[m][n] = ms_per_iteration(m, grid, (0, 0), (n - 1, n - 1), cfg.table_iterations, 0,
                                        **period_params(m, cfg.period))[0]
            bar.update()
    head = "| Method | " + " | ".join(f"{n}x{n} ours | {n}x{n} paper" for n in cfg.table_sizes) + " |"
    rule = "|---|" + "---:|---:|" * len(cfg.table_sizes)
    rows = []
    for m in cfg.table_methods:
        cols = []
        for n in cfg.table_sizes:
            paper = PAPER_TABLE1.get(m)
            pv = str(paper[PAPER_SIZES.index(n)]) if paper and n in PAPER_SIZES else "-"
            cols.append(f"{ms[m][n]:.2f} | {pv}")
        rows.append(f"| {label(m)} | " + " | ".join(cols) + " |")
    text = (
        "# Table 1: time per iteration (ms)\n\n"
        f"Mean over the first {cfg.table_iterations} iterations of a fresh planner (the JIT warmed up beforehand "
        "on another instance; benchmarks/timing.py), "
        f"one {int(cfg.density * 100)} % obstacle map per size (seed 0), start (0, 0), goal (n-1, n-1). "
        "One iteration: a colony pass (ACO/PDACO), a swarm update (PSO), an episode (Q-learning), "
        "a batch of trees (RRT), a full search (A*). "
        f"Ours: numba on a {os.cpu_count()}-core machine, every method single-threaded (the colonies walk their "
        "ants one after the other; parallel=True threads them). Paper: its Table 1 (MATLAB, hardware not stated); "
        "A* is not in the paper.\n\n" + head + "\n" + rule + "\n" + "\n".join(rows) + "\n"
    )
    return ms, text


# -- statistics ----------------------------------------------------------------------
def mean_ci(x: np.ndarray) -> tuple[float, float, float, int]:
    """Mean and 95 % percentile bootstrap interval of the finite values; (mean, lo, hi, n).

    The bounds lie within the values' range, so a gap (never negative) never
    gets a negative bound (benchmarks.common.bootstrap_interval).
    """
    x = np.asarray(x, float)
    m, lo, hi = mean_interval(x[np.isfinite(x)])
    return m, lo, hi, int(np.isfinite(x).sum())


def paired(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> dict:
    """Paired comparison of a (PDACO) against b (ACO); lower is better.

    Returns wins (a lower), losses, ties (within ``tol``), seeds dropped
    (either not finite), median difference a - b and the two-sided
    Wilcoxon signed-rank p-value (1.0 when every pair ties).
    """
    from scipy import stats

    a, b = np.asarray(a, float), np.asarray(b, float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    wins, losses = int((d < -tol).sum()), int((d > tol).sum())
    ties = int(len(d) - wins - losses)
    nz = d[np.abs(d) > tol]
    if len(nz) == 0:
        p = 1.0
    else:
        p = float(stats.wilcoxon(nz, zero_method="wilcox", alternative="two-sided").pvalue)
    med = float(np.median(d)) if len(d) else float("nan")
    return {"wins": wins, "losses": losses, "ties": ties, "dropped": int((~ok).sum()), "median": med, "p": p}


def _q(x: np.ndarray, q: float) -> np.ndarray:
    # "inverted_cdf" picks order statistics, so an inf (no path) never turns into nan.
    return np.quantile(x, q, axis=0, method="inverted_cdf")


# -- figures ---------------------------------------------------------------------------
def fig7(static: list[dict], cfg: Config, path: Path) -> None:
    """Two panels: gap (%) median and IQR over seeds; seed 0's lengths with its A* line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(13, 5))
    it = np.arange(1, cfg.static_iterations + 1)
    for m in cfg.static_methods:
        runs = [r for r in static if r["method"] == m]
        g = np.array([gap_pct(r["best"], r["opt"]) for r in runs])
        med, lo, hi = _q(g, 0.5), _q(g, 0.25), _q(g, 0.75)
        fin = np.isfinite(med)
        ax0.plot(it[fin], med[fin], color=colour(m), label=label(m), lw=2)
        band = np.isfinite(lo) & np.isfinite(hi)
        ax0.fill_between(it[band], lo[band], hi[band], color=colour(m), alpha=0.15, lw=0)
        r0 = next(r for r in runs if r["seed"] == 0)
        f0 = np.isfinite(r0["best"])
        ax1.plot(it[f0], r0["best"][f0], color=colour(m), label=label(m), lw=2)
    opt0 = next(r["opt"] for r in static if r["seed"] == 0)
    # Behind the methods (zorder 1): PSO often sits exactly on the optimum.
    ax1.axhline(opt0, color="grey", ls="--", lw=1.5, label=f"A* optimum {opt0:.2f}", zorder=1)
    ax0.axhline(0.0, color="grey", ls="--", lw=1.5, label="A* optimum", zorder=1)
    ax0.set(xlabel="iteration", ylabel="gap of best length to A* optimum (%)",
            title=f"median and IQR over {cfg.seeds} seeds (one map per seed)")
    ax1.set(xlabel="iteration", ylabel="best path length (cells)", title="seed 0")
    top = np.nanmax([ax0.get_ylim()[1], 1.0])
    ax0.set_ylim(-0.5, min(top, 60.0))
    for ax in (ax0, ax1):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    n = cfg.static_size
    fig.suptitle(f"Fig. 7 reproduced: static convergence, {n}x{n}, {int(cfg.density * 100)} % obstacles, "
                 f"start (0, 0), goal ({n - 1}, {n - 1}); curves start once a path exists")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig9(dynamic: list[dict], cfg: Config, path: Path) -> None:
    """Per size: seed 0 per-iteration and best-in-period lengths with A* per period; gap median/IQR."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = cfg.dynamic_sizes
    fig, axes = plt.subplots(len(sizes), 2, figsize=(15, 4.8 * len(sizes)), squeeze=False)
    T, P = cfg.period, cfg.dynamic_periods
    it = np.arange(1, T * P + 1)
    for row, n in zip(axes, sizes):
        ax0, ax1 = row
        for m in cfg.dynamic_methods:
            runs = [r for r in dynamic if r["method"] == m and r["n"] == n]
            r0 = next(r for r in runs if r["seed"] == 0)
            f = np.isfinite(r0["per"])
            ax0.plot(it[f], r0["per"][f], ".", ms=3, color=colour(m), alpha=0.5)
            b = np.where(np.isfinite(r0["best"]), r0["best"], np.nan)
            ax0.plot(it, b, color=colour(m), lw=1.8, label=label(m))
            g = np.array([gap_pct(r["best"], np.repeat(r["opts"], T)) for r in runs])
            med, lo, hi = _q(g, 0.5), _q(g, 0.25), _q(g, 0.75)
            ax1.plot(it, np.where(np.isfinite(med), med, np.nan), color=colour(m), lw=1.8, label=label(m))
            band = np.isfinite(lo) & np.isfinite(hi)
            ax1.fill_between(it, np.where(band, lo, np.nan), np.where(band, hi, np.nan),
                             color=colour(m), alpha=0.12, lw=0)
        opts0 = next(r["opts"] for r in dynamic if r["n"] == n and r["seed"] == 0)
        ax0.step(np.r_[it[::T], it[-1] + 1], np.r_[opts0, opts0[-1]], where="post", color="grey",
                 ls="--", lw=1.5, label="A* optimum of the period")
        ax1.axhline(0.0, color="grey", ls="--", lw=1.5, label="A* optimum", zorder=1)
        for k in range(1, P):
            for ax in row:
                ax.axvline(k * T + 0.5, color="grey", lw=0.6, alpha=0.6)
        ymax = np.nanmax(np.where(np.isfinite(opts0), opts0, np.nan))
        ax0.set_ylim(0.95 * np.nanmin(opts0), 1.6 * ymax)
        ax1.set_ylim(-1.0, 60.0)
        ax0.set(xlabel="iteration (grid changes at the thin lines)", ylabel="path length (cells)",
                title=f"{n}x{n}, seed 0: dots each iteration's path, lines best in period")
        ax1.set(xlabel="iteration", ylabel="gap of best-in-period to A* (%)",
                title=f"{n}x{n}: median and IQR over {cfg.seeds} seeds")
        for ax in row:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=2)
    fig.suptitle(f"Fig. 9 reproduced: {P} change periods of {T} iterations, translation and random toggling "
                 f"alternate, {int(cfg.density * 100)} % obstacles, start (0, 0), goal (n-1, n-1)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# -- summary -----------------------------------------------------------------------------
def _fmt(m: float, lo: float, hi: float, n: int, total: int) -> str:
    if n == 0:
        return "no path"
    s = f"{m:.2f}" + (f" [{lo:.2f}, {hi:.2f}]" if np.isfinite(lo) else "")
    return s + (f" ({total - n} no path)" if n < total else "")


def _static_extras(static: list[dict], cfg: Config) -> list[str]:
    """The T = run length against T = 30 comparison, and pruned paths against Theta*."""
    out: list[str] = []
    by = {m: sorted((r for r in static if r["method"] == m), key=lambda r: r["seed"]) for m in cfg.static_methods}
    K = cfg.static_iterations
    if "pdaco" in by and T_RUN in by:
        a = np.array([gap_pct(r["best"][-1], r["opt"]) for r in by[T_RUN]])
        b = np.array([gap_pct(r["best"][-1], r["opt"]) for r in by["pdaco"]])
        s = paired(a, b)
        out += ["", f"PDACO with T = the run's length ({K}) against T = {cfg.period} (held past T), gap after "
                f"{K} iterations, paired over seeds (a win is a lower gap for T = {K}): "
                f"{s['wins']} wins, {s['losses']} losses, {s['ties']} ties, median difference {s['median']:+.2f} "
                f"points, Wilcoxon p = {s['p']:.3g}."]
    out += ["", f"### Final static paths pruned by line of sight, against the Theta* any-angle length "
            f"(gap %, median [IQR] over seeds; Theta* itself is {_theta_vs_astar(static)} below A*)", "",
            "| Method | pruned gap to Theta* |", "|---|---:|"]
    for m, runs in by.items():
        g = np.array([gap_pct(r["pruned"], r["theta"]) for r in runs])
        q = _q(g, 0.5), _q(g, 0.25), _q(g, 0.75)
        cell = "no path" if not np.isfinite(q[0]) else f"{q[0]:.2f} [{q[1]:.2f}, {q[2]:.2f}]"
        out.append(f"| {label(m)} | {cell} |")
    return out


def _theta_vs_astar(static: list[dict]) -> str:
    seen = {r["seed"]: (r["theta"], r["opt"]) for r in static}
    g = np.array([100.0 * (1.0 - t / o) for t, o in seen.values()])
    return f"a median {np.median(g):.2f} %"


def summary(static: list[dict], dynamic: list[dict], cfg: Config) -> str:
    """Markdown: static gaps, per-period gaps with 95 % intervals, paired PDACO vs ACO."""
    T, P, E = cfg.period, cfg.dynamic_periods, cfg.early
    out = [
        "# Summary: gap to the A* optimum (%)",
        "",
        f"{cfg.seeds} seeds (one random map and one change sequence per seed and size, shared by all methods); "
        f"{int(cfg.density * 100)} % obstacles; start (0, 0), goal (n-1, n-1). Gap = 100 (L - L*) / L* "
        "with L the best length found in the period so far and L* the A* optimum of that period's grid. "
        "Cells show mean [95 % percentile bootstrap interval] over seeds that have a path.",
        "",
        f"## Static (Fig. 7), {cfg.static_size}x{cfg.static_size}",
        "",
    ]
    checkpoints = sorted({min(cfg.static_iterations, k) for k in (1, 5, 10, 30, cfg.static_iterations)})
    out.append("| Method | " + " | ".join(f"iter {k}" for k in checkpoints) + " |")
    out.append("|---|" + "---:|" * len(checkpoints))
    for m in cfg.static_methods:
        runs = [r for r in static if r["method"] == m]
        cells = []
        for k in checkpoints:
            g = np.array([gap_pct(r["best"][k - 1], r["opt"]) for r in runs])
            cells.append(_fmt(*mean_ci(g), len(runs)))
        out.append(f"| {label(m)} | " + " | ".join(cells) + " |")
    out += _static_extras(static, cfg)
    out += ["", f"## Dynamic (Fig. 9): {P} periods of {T} iterations", ""]
    for n in cfg.dynamic_sizes:
        out += [f"### {n}x{n}: gap at the end of each period", ""]
        out.append("| Method | " + " | ".join(f"P{k + 1}" for k in range(P)) + f" | after {E} it., mean of P2..P{P} |")
        out.append("|---|" + "---:|" * (P + 1))
        per_seed: dict[str, dict[str, np.ndarray]] = {}
        for m in cfg.dynamic_methods:
            runs = sorted((r for r in dynamic if r["method"] == m and r["n"] == n), key=lambda r: r["seed"])
            end = np.array([gap_pct(r["best"][T - 1 :: T], r["opts"]) for r in runs])  # (seeds, P)
            early = np.array([gap_pct(r["best"][E - 1 :: T], r["opts"]) for r in runs])
            cells = [_fmt(*mean_ci(end[:, k]), len(runs)) for k in range(P)]
            # Mean over the periods after a change (2..P) of the gap E iterations in.
            ea = early[:, 1:].mean(axis=1) if P > 1 else early[:, 0]
            cells.append(_fmt(*mean_ci(ea), len(runs)))
            out.append(f"| {label(m)} | " + " | ".join(cells) + " |")
            per_seed[m] = {"end": end[:, 1:].mean(axis=1) if P > 1 else end[:, 0], "early": ea, "after1": early[:, 1:]}
        if "pdaco" in per_seed and "aco" in per_seed:
            out += ["", f"Paired PDACO vs ACO over seeds at {n}x{n} (difference PDACO - ACO in gap points; "
                    "a win is a lower gap for PDACO):", "",
                    "| Measure | wins | losses | ties | dropped | median diff | Wilcoxon p |", "|---|---:|---:|---:|---:|---:|---:|"]
            for key, what in (("early", f"gap {E} it. into each period after a change (mean of P2..P{P})"),
                              ("end", f"gap at period end (mean of P2..P{P})")):
                s = paired(per_seed["pdaco"][key], per_seed["aco"][key])
                out.append(f"| {what} | {s['wins']} | {s['losses']} | {s['ties']} | {s['dropped']} | "
                           f"{s['median']:+.2f} | {s['p']:.3g} |")
            out.append("")
    out += [
        "The paper claims PDACO finds shorter paths than ACO after changes; the rows above are what we "
        "measure with our settings (PDACO C and ACO parameters as the colony defaults), whichever way it falls.",
        "",
    ]
    return "\n".join(out)


# -- CLI ----------------------------------------------------------------------------------
def _parser() -> argparse.ArgumentParser:
    ap = Parser(prog="python -m benchmarks.paper", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10, help="maps (and change sequences) per experiment (default 10)")
    ap.add_argument("--out", default="results", help="output folder (default results/)")
    ap.add_argument("--quick", action="store_true", help="a run of under a minute (few seeds, small sizes)")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="worker processes (default 2)")
    return ap


def run(cfg: Config, out: Path) -> dict[str, Path]:
    """Run every experiment of ``cfg`` and write the four files into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    # Table 1 first, in this process alone, so timings do not share the CPU.
    _, t1 = table1(cfg)
    print(t1)
    files = {"table1": out / "table1.md", "fig7": out / "fig7.png", "fig9": out / "fig9.png", "summary": out / "summary.md"}
    files["table1"].write_text(t1)
    seeds = range(cfg.seeds)
    st = [(run_static, (m, s, cfg.static_size, cfg.static_iterations, cfg.density, cfg.period))
          for s in seeds for m in cfg.static_methods]
    static = run_tasks(st, cfg.jobs, "fig7  ")
    dy = [(run_dynamic, (m, s, n, cfg.dynamic_periods, cfg.period, cfg.density))
          for n in cfg.dynamic_sizes for s in seeds for m in cfg.dynamic_methods]
    dynamic = run_tasks(dy, cfg.jobs, "fig9  ")
    fig7(static, cfg, files["fig7"])
    fig9(dynamic, cfg, files["fig9"])
    f8, f8_text = fig8_.write(out, n=cfg.static_size, iterations=cfg.period, density=cfg.density)
    files.update(f8)
    text = summary(static, dynamic, cfg) + f8_text
    files["summary"].write_text(text)
    print(text)
    return files


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; returns the exit code (2 on bad input)."""
    ap = _parser()
    try:
        args = ap.parse_args(argv)
    except RunnerError as err:
        print(f"paper: {err} (see --help)", file=sys.stderr)
        return 2
    if args.seeds < 1:
        print(f"paper: --seeds must be at least 1, got {args.seeds}", file=sys.stderr)
        return 2
    if args.jobs < 1:
        print(f"paper: --jobs must be at least 1, got {args.jobs}", file=sys.stderr)
        return 2
    cfg = quick_config(args.seeds, args.jobs) if args.quick else Config(seeds=args.seeds, jobs=args.jobs)
    try:
        run(cfg, Path(args.out))
    except (ValueError, OSError, RuntimeError) as err:
        print(f"paper: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
