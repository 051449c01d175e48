"""The paper's Fig. 8: each planner's path on four stages of a changing map.

::

    python -m benchmarks.fig8 [--seed S] [--size N] [--iterations K] [--out results/]

The paper (section 5.3): "From 'a' to 'b', the entire environment moves up,
resulting in a new obstacle (blue rectangle); From 'b' to 'c', the entire
environment moves right, and an obstacle disappears (transparent
rectangle); From 'c' to 'd', the entire environment moves up, resulting in
a new obstacle (blue rectangle). The PDACO (red, solid) is shown on the
left; the ACO (green, solid), PSO (blue, dash) and RRT (black, dots) are
shown on the right."

Here, from the seed (the same seed gives the same figure):

- stage (a) is the seed's map of :func:`benchmarks.common.seeded_map`
  (25 % obstacles, start (0, 0), goal (n-1, n-1));
- each later stage first shifts the whole obstacle field one cell with the
  paper's translational obstacle method (:func:`planning.changes.translate`,
  the entering row or column drawn at the map's density, the path kept
  open), then makes the stage's one change of the random obstacle method:
  a new obstacle is a rectangle of 1 to 3 by 1 to 3 cells laid across the
  shifted map's A* path (the paper does not say where; its Fig. 5 has the new
  obstacle block the planned path), and the obstacle that disappears is one
  of the obstacles (4-connected, at most :data:`MAX_GONE` cells) next to
  that path, the one whose removal shortens the optimum most;
- every planner is reset on stage (a) and handed each new stage's grid with
  ``iterate(new_grid)``, keeping what it learnt (as in ``benchmarks.paper``'s
  Fig. 9), and runs ``iterations`` iterations per stage (the paper's change
  period, 30); its best path of the stage is drawn.

Writes ``fig8.png`` and ``fig8.json`` (each stage's grid, changed cells, A*
optimum and every planner's drawn path), from which the tests check that
every drawn path is valid on its stage's grid.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from benchmarks.common import map_rng, seeded_map
from planning.api import label_of, make_planner, planner_class
from planning.changes import UnsolvableError, translate
from planning.grid import Cell, Grid, is_valid_path
from planning.search import astar

#: Salt of the figure's stream of changes (the map is the seed's usual one).
FIG8_SALT = 8
#: The stages after (a): (label, shift direction, what happens to one obstacle).
CHANGES = (("b", "up", "appears"), ("c", "right", "disappears"), ("d", "up", "appears"))
#: The two panels of a stage, as in the paper: PDACO left, the others right.
PANELS = (("pdaco",), ("aco", "pso", "rrt"))
#: The paper's line styles: (colour, line style, marker).
STYLES = {"pdaco": ("red", "-", ""), "aco": ("green", "-", ""), "pso": ("blue", "--", ""), "rrt": ("black", ":", ".")}
#: Largest obstacle (cells) that may disappear.
MAX_GONE = 6


@dataclass
class Stage:
    """One panel pair of the figure: the grid, what changed on it, and the paths drawn on it."""

    label: str
    change: str
    grid: Grid
    added: list[Cell] = field(default_factory=list)
    removed: list[Cell] = field(default_factory=list)
    optimum: float = float("inf")
    paths: dict[str, np.ndarray | None] = field(default_factory=dict)

    def length(self, method: str) -> float:
        """Length in cells of ``method``'s drawn path (inf when it has none)."""
        p = self.paths.get(method)
        if p is None:
            return float("inf")
        return float(np.sum(np.hypot(*np.diff(np.asarray(p, float), axis=0).T)))


# -- the stages ------------------------------------------------------------------------
def _solvable(occ: np.ndarray, grid: Grid, goal: Cell) -> bool:
    return astar(Grid(occ, corner_cutting=grid.corner_cutting), (0, 0), goal)[0] is not None


def add_obstacle(grid: Grid, rng: np.random.Generator, goal: Cell) -> tuple[Grid, list[Cell]]:
    """A new rectangular obstacle across the grid's A* path, the path from (0, 0) to ``goal`` kept open.

    Tries the path's cells (not the two ends and their neighbours) in the
    stream's order, each with a drawn size and offset; returns the new grid
    and the cells that became obstacles.
    """
    path, _ = astar(grid, (0, 0), goal)
    if path is None:
        raise UnsolvableError("add_obstacle: the grid has no path to lay the obstacle across")
    rows, cols = grid.shape
    keep = {(0, 0), tuple(goal)}
    inner = [tuple(int(v) for v in c) for c in path[2:-2]]
    for k in rng.permutation(len(inner)):
        r, c = inner[int(k)]
        h, w = (int(v) for v in rng.integers(1, 4, size=2))
        r0 = int(np.clip(r - rng.integers(0, h), 0, rows - h))
        c0 = int(np.clip(c - rng.integers(0, w), 0, cols - w))
        cells = [(i, j) for i in range(r0, r0 + h) for j in range(c0, c0 + w)]
        new = [x for x in cells if not grid.occupied[x] and x not in keep]
        if not new or any(x in keep for x in cells):
            continue
        occ = grid.occupied.copy()
        for x in new:
            occ[x] = True
        if _solvable(occ, grid, goal):
            return grid.with_occupied(occ), new
    raise UnsolvableError("add_obstacle: every rectangle across the path cuts the goal off; try another seed")


def remove_obstacle(grid: Grid, rng: np.random.Generator, goal: Cell) -> tuple[Grid, list[Cell]]:
    """The obstacle next to the A* path whose removal shortens the optimum most disappears.

    An obstacle is a 4-connected group of at most :data:`MAX_GONE` occupied
    cells touching (8-neighbourhood) a cell of the path; ties are broken in
    the stream's order. Returns the new grid and the cells that became free.
    """
    from scipy import ndimage

    path, length = astar(grid, (0, 0), goal)
    if path is None:
        raise UnsolvableError("remove_obstacle: the grid has no path")
    labels, count = ndimage.label(grid.occupied)
    near = np.zeros(grid.shape, dtype=bool)
    near[path[:, 0], path[:, 1]] = True
    near = ndimage.binary_dilation(near, structure=np.ones((3, 3), dtype=bool))
    ids = [int(i) for i in np.unique(labels[near & grid.occupied]) if (labels == i).sum() <= MAX_GONE]
    if not ids:
        raise UnsolvableError("remove_obstacle: no small obstacle beside the path; try another seed")
    best, best_gain = None, -1.0
    for k in rng.permutation(len(ids)):
        i = ids[int(k)]
        occ = grid.occupied & (labels != i)
        gain = length - astar(grid.with_occupied(occ), (0, 0), goal)[1]
        if gain > best_gain + 1e-9:
            best, best_gain = i, gain
    cells = [(int(r), int(c)) for r, c in np.argwhere(labels == best)]
    return grid.with_occupied(grid.occupied & (labels != best)), cells


def stages(seed: int = 0, n: int = 20, density: float = 0.25, attempts: int = 50) -> list[Stage]:
    """The four stages (a) to (d) of the seed's map, without paths (see the module docstring).

    A draw whose later shift would cut the goal off whatever enters (the
    shifted field can wall it in) is drawn again from the same stream, at
    most ``attempts`` times, so the seed still fixes the stages.
    """
    goal = (n - 1, n - 1)
    g0 = seeded_map(n, seed, density)
    rng = map_rng(seed, n, n, FIG8_SALT)
    for _ in range(attempts):
        try:
            out = _draw(g0, rng, density, goal)
            break
        except UnsolvableError:
            continue
    else:
        raise UnsolvableError(f"fig8: no sequence of the paper's changes keeps a path in {attempts} draws; "
                              "try another seed")
    for s in out:
        s.optimum = astar(s.grid, (0, 0), goal)[1]
    return out


def _draw(g: Grid, rng: np.random.Generator, density: float, goal: Cell) -> list[Stage]:
    out = [Stage("a", "the seed's map", g)]
    for label, direction, event in CHANGES:
        g = translate(g, direction, rng, density, protected=[(0, 0), goal], solvable=True, max_tries=200)
        if event == "appears":
            g, added = add_obstacle(g, rng, goal)
            out.append(Stage(label, f"moved {direction}, a new obstacle", g, added=added))
        else:
            g, removed = remove_obstacle(g, rng, goal)
            out.append(Stage(label, f"moved {direction}, an obstacle gone", g, removed=removed))
    return out


def plan(seq: list[Stage], iterations: int = 30, seed: int = 0,
         methods: Sequence[str] = tuple(m for p in PANELS for m in p)) -> list[Stage]:
    """Fly every method through the stages: ``iterations`` per stage, warm across changes.

    Each stage's ``paths[method]`` is the method's best path of that stage
    (None if it found none). Returns ``seq``.
    """
    if iterations < 1:
        raise ValueError(f"iterations must be at least 1, got {iterations}")
    n = seq[0].grid.shape[0]
    goal = (n - 1, seq[0].grid.shape[1] - 1)
    for m in methods:
        t = planner_class(m).period_param
        p = make_planner(m, seed=seed, **({t: iterations} if t else {}))
        p.reset(seq[0].grid, (0, 0), goal)
        for k, s in enumerate(seq):
            for i in range(iterations):
                p.iterate(s.grid if (i == 0 and k > 0) else None)
            s.paths[m] = None if p.best is None else np.asarray(p.best, dtype=np.int64).copy()
    return seq


def check(seq: list[Stage]) -> list[str]:
    """What is wrong with the drawn paths: one line per path not valid on its stage's grid."""
    bad = []
    for s in seq:
        goal = (s.grid.shape[0] - 1, s.grid.shape[1] - 1)
        for m, p in s.paths.items():
            if p is not None and not is_valid_path(s.grid, p, (0, 0), goal):
                bad.append(f"stage ({s.label}): {m}'s path is not valid on its grid")
    return bad


# -- outputs ------------------------------------------------------------------------------
def draw(seq: list[Stage], path: Path, seed: int, iterations: int) -> None:
    """The figure: one row per stage, PDACO on the left, ACO, PSO and RRT on the right."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    rows, cols = seq[0].grid.shape
    fig, axes = plt.subplots(len(seq), 2, figsize=(11, 5.4 * len(seq)), squeeze=False)
    for row, s in zip(axes, seq):
        for ax, methods in zip(row, PANELS):
            img = np.where(s.grid.occupied, 0.15, 1.0)
            ax.imshow(img, cmap="gray", vmin=0, vmax=1, origin="upper", interpolation="nearest")
            for r, c in s.added:
                ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, color="tab:blue", alpha=0.85, lw=0))
            for r, c in s.removed:
                ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, ec="tab:blue", ls="--", lw=2.0,
                                       hatch="//"))
            ax.set_xticks(np.arange(-0.5, cols, 1), minor=True)
            ax.set_yticks(np.arange(-0.5, rows, 1), minor=True)
            ax.grid(which="minor", color="lightgrey", lw=0.4)
            ax.tick_params(which="minor", length=0)
            ax.set_xticks(range(0, cols, 5))
            ax.set_yticks(range(0, rows, 5))
            for j, m in enumerate(methods):
                p = s.paths.get(m)
                if p is None:
                    continue
                colour, ls, marker = STYLES.get(m, ("tab:grey", "-", ""))
                # Side by side on a shared cell, the lines of the right panel are nudged apart.
                off = 0.12 * (j - (len(methods) - 1) / 2)
                ax.plot(p[:, 1] + off, p[:, 0] + off, color=colour, ls=ls, marker=marker, ms=4, lw=2.4,
                        label=f"{label_of(m)} {s.length(m):.2f}")
            ax.plot(0, 0, "o", color="tab:orange", ms=9, mec="k")
            ax.plot(cols - 1, rows - 1, "*", color="gold", ms=15, mec="k")
            lengths = ", ".join(f"{label_of(m)} {s.length(m):.2f}" if s.paths.get(m) is not None
                                else f"{label_of(m)} no path" for m in methods)
            ax.set_title(f"({s.label}) {s.change}\n{lengths} (A* {s.optimum:.2f})", fontsize=10)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=STYLES[m][0], ls=STYLES[m][1], marker=STYLES[m][2], lw=2.4, label=label_of(m))
               for p in PANELS for m in p if m in STYLES]
    handles += [Line2D([], [], ls="", marker="o", color="tab:orange", mec="k", ms=9, label="start (0, 0)"),
                Line2D([], [], ls="", marker="*", color="gold", mec="k", ms=15, label=f"goal ({rows - 1}, {cols - 1})"),
                Patch(color="tab:blue", alpha=0.85, label="new obstacle"),
                Patch(fill=False, ec="tab:blue", ls="--", hatch="//", label="obstacle gone")]
    fig.legend(handles=handles, loc="upper center", ncol=len(handles), fontsize=9, bbox_to_anchor=(0.5, 0.968),
               frameon=False)
    fig.suptitle(f"Fig. 8 reproduced: paths on a changing {rows}x{cols} map (seed {seed}), \n{iterations} "
                 "iterations per stage, each planner warm across the changes; lengths in cells", fontsize=12, y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 0.955))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def to_json(seq: list[Stage], seed: int, iterations: int) -> dict:
    """The figure's data: per stage its grid (rows of ``.`` and ``#``), changes, optimum and paths."""
    return {
        "seed": seed, "iterations": iterations,
        "stages": [{
            "label": s.label, "change": s.change,
            "occupied": ["".join("#" if v else "." for v in row) for row in s.grid.occupied],
            "corner_cutting": bool(s.grid.corner_cutting),
            "added": [list(c) for c in s.added], "removed": [list(c) for c in s.removed],
            "optimum": s.optimum,
            "paths": {m: (None if p is None else p.tolist()) for m, p in s.paths.items()},
        } for s in seq],
    }


def summary(seq: list[Stage], seed: int, iterations: int) -> str:
    """Markdown: per stage its change, the A* optimum and each drawn path's length (cells)."""
    methods = [m for p in PANELS for m in p]
    n = seq[0].grid.shape[0]
    out = ["", f"## Fig. 8: paths on four stages, {n}x{n}, seed {seed}, {iterations} iterations per stage", "",
           "| stage | change | A* | " + " | ".join(label_of(m) for m in methods) + " |",
           "|---|---|---:|" + "---:|" * len(methods)]
    for s in seq:
        cells = [f"{s.length(m):.2f}" if s.paths.get(m) is not None else "no path" for m in methods]
        out.append(f"| ({s.label}) | {s.change} | {s.optimum:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def write(out: Path, seed: int = 0, n: int = 20, iterations: int = 30, density: float = 0.25) -> tuple[dict[str, Path], str]:
    """Compute the figure and write ``fig8.png`` and ``fig8.json`` into ``out``.

    Returns
    -------
    files : dict
        ``{"fig8": png, "fig8_data": json}``.
    text : str
        The Markdown summary (:func:`summary`).

    Raises
    ------
    RuntimeError
        If a drawn path is not valid on its stage's grid.
    """
    seq = plan(stages(seed, n, density), iterations, seed)
    bad = check(seq)
    if bad:
        raise RuntimeError("; ".join(bad))
    out.mkdir(parents=True, exist_ok=True)
    files = {"fig8": out / "fig8.png", "fig8_data": out / "fig8.json"}
    draw(seq, files["fig8"], seed, iterations)
    files["fig8_data"].write_text(json.dumps(to_json(seq, seed, iterations)) + "\n")
    return files, summary(seq, seed, iterations)


# -- CLI ------------------------------------------------------------------------------------
class _BadArgs(Exception):
    """A command-line error, reported as one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse would print usage and exit
        raise _BadArgs(message)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; returns the exit code (2 on bad input)."""
    ap = _Parser(prog="python -m benchmarks.fig8", description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0, help="the map's and the changes' seed (default 0)")
    ap.add_argument("--size", type=int, default=20, help="cells per side (default 20)")
    ap.add_argument("--iterations", type=int, default=30, help="iterations per stage (default 30)")
    ap.add_argument("--out", default="results", help="output folder (default results/)")
    try:
        args = ap.parse_args(argv)
    except _BadArgs as err:
        print(f"fig8: {err} (see --help)", file=sys.stderr)
        return 2
    if args.size < 6 or args.iterations < 1 or args.seed < 0:
        print("fig8: --size must be at least 6, --iterations at least 1, --seed at least 0", file=sys.stderr)
        return 2
    try:
        files, text = write(Path(args.out), args.seed, args.size, args.iterations)
    except (ValueError, OSError, RuntimeError) as err:
        print(f"fig8: {err}", file=sys.stderr)
        return 2
    print(text)
    print(f"wrote {files['fig8']} and {files['fig8_data']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
