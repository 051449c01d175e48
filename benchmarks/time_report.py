"""The page of planners that plan in time: SIPP's flights against the snapshot planners'.

Reads an arena database (benchmarks/arena.py: the same worlds and scenario
seeds flown by ``sipp`` and snapshot planners) and, optionally, the
frontier's database (benchmarks/frontier.py), and writes one Markdown page
with their provenance and a figure beside it::

    python -m benchmarks.time_report --arena results/sipp/arena.db --frontier results/frontier/frontier.db \\
        --out docs/results/sipp.md

Per world and planner: arrival, contacts (Wilson 95 % upper bound), evasions
per flight (mean, percentile bootstrap interval), flights turning back more
than twice; per world, the paired flight time of each planner over A*'s on
the seeds both arrived; from the frontier, arrival at every level of the
``threat-speed`` and ``density`` axes and each planner's breaking point.
Exit status: 0 written, 2 bad input.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from benchmarks.common import bootstrap_interval, wilson
from benchmarks.frontier_summary import breaking_points, curves
from benchmarks.results import provenance_header
from benchmarks.runner import run as runner
from benchmarks.runner.cli import Parser, command_line, report
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.frontier_kind import FRONTIER
from benchmarks.runner.paths import write_text
from benchmarks.shield_report import arena_rows, fast_table
from outputs import check_output_path
from planning.api import label_of

__all__ = ["main", "paired_table", "frontier_table"]

Row = Mapping[str, str]
#: What the page compares, in words (the numbers are the tables').
INTRO = ("`sipp` (planning/time_planners.py) plans in time over the tracks' forecast and is flown without "
         "the crossing rules (sim/decide/timed_policy.py: its plan to the first wait, held there); the snapshot "
         "planners plan on the grid grown by the motion prediction and fly the plan policy's rules. Both fly "
         "above the same shield. Accelerations are not planned: where the shield takes over from sipp, and "
         "what it reacted to, is [sipp_evasions.md](sipp_evasions.md) (the convoy) and "
         "[sipp_evasions_fast.md](sipp_evasions_fast.md) (the fast convoy).")
#: The frontier's axes this page reads (issue 30: where a time-aware planner should differ).
AXES = ("threat-speed", "density")


def paired_table(rows: Sequence[Row], reference: str = "astar") -> str:
    """Per world and planner: scenario seeds flown by both it and ``reference``, the flight time
    over the reference's (both arrived; median and its bootstrap interval), and the evasions and
    route reversals of each per flight (means)."""
    by = {(r["world"], r["planner"], r["seed"]): r for r in rows if r["outcome"] != "error"}
    lines = [f"| world | planner | pairs | flight time / {label_of(reference)}'s, median [95 % CI] "
             f"| evasions per flight: planner | {label_of(reference)} | reversals per flight: planner "
             f"| {label_of(reference)} |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for world in sorted({w for w, _, _ in by}):
        for planner in sorted({p for w, p, _ in by if w == world and p != reference}):
            pairs = [(r, by[(world, reference, s)]) for (w, p, s), r in by.items()
                     if w == world and p == planner and (world, reference, s) in by]
            if not pairs:
                continue
            ratios = [float(a["flight_time"]) / float(b["flight_time"]) for a, b in pairs
                      if a["outcome"] == b["outcome"] == "arrived"]
            med, lo, hi = bootstrap_interval(ratios) if ratios else (float("nan"),) * 3
            ev_a, ev_b = (np.mean([float(x[i]["evades"]) for x in pairs]) for i in (0, 1))
            rv_a, rv_b = (np.mean([float(x[i]["reversals"]) for x in pairs]) for i in (0, 1))
            lines.append(f"| {Path(world).stem} | {label_of(planner)} | {len(pairs)} | {med:.3f} [{lo:.3f}, {hi:.3f}] "
                         f"| {ev_a:.2f} | {ev_b:.2f} | {rv_a:.2f} | {rv_b:.2f} |")
    return "\n".join(lines)


def frontier_table(rows: Sequence[Row]) -> str:
    """Arrival (Wilson 95 %) per planner at each level of :data:`AXES`, and the breaking point."""
    cs = curves(rows)
    breaks = breaking_points(cs)
    out = []
    for axis in AXES:
        mine = {p: pts for (a, p), pts in cs.items() if a == axis}
        if not mine:
            continue
        levels = sorted({pt["level"] for pts in mine.values() for pt in pts})
        out += [f"**{axis}**", "", "| planner | " + " | ".join(f"{lv:g}" for lv in levels) + " | breaks at |",
                "|---|" + "---:|" * (len(levels) + 1)]
        for p, pts in sorted(mine.items(), key=lambda kv: label_of(kv[0])):
            at = {pt["level"]: pt for pt in pts}
            cells = [f"{100 * at[lv]['arrival'][0]:.0f} % [{100 * at[lv]['arrival'][1]:.0f}, "
                     f"{100 * at[lv]['arrival'][2]:.0f}]" if lv in at else "-" for lv in levels]
            b = breaks.get((axis, p))
            out.append(f"| {label_of(p)} | " + " | ".join(cells) + f" | {'>' if b is None else ''}"
                       f"{levels[-1] if b is None else b:g} |")
        out.append("")
    return "\n".join(out)


def plot(rows: Sequence[Row], path: Path) -> Path:
    """Evasions per flight (mean, bootstrap 95 %) per world and planner, as grouped bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from planning.api import colour_of

    flown = [r for r in rows if r["outcome"] != "error"]
    worlds = sorted({Path(r["world"]).stem for r in flown})
    planners = sorted({r["planner"] for r in flown})
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    width = 0.8 / max(len(planners), 1)
    for j, p in enumerate(planners):
        ev, arr = [], []
        for w in worlds:
            g = [r for r in flown if Path(r["world"]).stem == w and r["planner"] == p]
            ev.append(bootstrap_interval([float(r["evades"]) for r in g], statistic="mean") if g else (np.nan,) * 3)
            arr.append(wilson(sum(r["outcome"] == "arrived" for r in g), len(g)) if g else (np.nan,) * 3)
        x = np.arange(len(worlds)) + (j - (len(planners) - 1) / 2) * width
        for ax, vals, scale in ((axes[0], ev, 1.0), (axes[1], arr, 100.0)):
            m = np.array([v[0] for v in vals]) * scale
            err = np.abs(np.array([[v[1], v[2]] for v in vals]).T * scale - m)
            ax.bar(x, m, width, yerr=err, capsize=2, label=label_of(p), color=colour_of(p))
    for ax, title in ((axes[0], "evasions per flight (mean, 95 % CI)"), (axes[1], "arrived, % (Wilson 95 %)")):
        ax.set_xticks(np.arange(len(worlds)), worlds, rotation=15)
        ax.set_title(title, fontsize=10)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """CLI (see the module docstring)."""
    ap = Parser(prog="python -m benchmarks.time_report", description=__doc__.split("\n")[0])
    ap.add_argument("--arena", required=True, help="arena database of sipp and the snapshot planners")
    ap.add_argument("--frontier", help="the frontier's database (its threat-speed and density axes)")
    ap.add_argument("--out", required=True, help="the Markdown page (its figure NAME.png goes beside it)")
    a = ap.parse_args(argv)
    try:
        if not a.out.endswith(".md"):
            raise ValueError(f"--out must be a Markdown page (.md), got {a.out!r}")
        out = check_output_path(a.out, "--out")
        figure = check_output_path(out.with_suffix(".png"), "the figure beside --out")
        rows, commands = arena_rows(a.arena)
        frontier = runner.read(FRONTIER, Path(a.frontier), "--frontier") if a.frontier else []
        if a.frontier and not frontier:
            raise RunnerError(f"{a.frontier} holds no frontier run")
        parts = ["# Planners that plan in time: SIPP against the snapshot planners", "",
                 f"Generated by `python -m {command_line('benchmarks.time_report', argv)}`.", "", INTRO, "",
                 "## Arena", "", provenance_header(rows, commands, Path(a.arena)), "",
                 f"![evasions and arrival]({figure.name})", "", fast_table(rows), "",
                 "Paired on the same scenario seeds:", "", paired_table(rows), ""]
        if frontier:
            parts += ["## Frontier", "", "Arrival (Wilson 95 %) at each level; the breaking point is the lowest level "
                      "whose upper bound is below 90 % (`>`: none flown is).", "", frontier_table(frontier)]
        plot(rows, figure)
        write_text(out, "\n".join(parts), "--out")
    except (RunnerError, ValueError, OSError) as err:
        return report(err)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
