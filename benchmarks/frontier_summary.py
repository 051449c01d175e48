"""The frontier's numbers: rates with Wilson intervals, time against A*, breaking points, curves, the page.

Reads the rows of ``benchmarks.frontier`` (cells, as the runner exports them).
An axis's curve starts at the base town (axis ``base``, at the axis's base
level) and goes through its levels. A planner's breaking point on an axis is
the lowest level where the Wilson upper bound of its arrival rate falls below
:data:`BREAK_ARRIVAL`; flight time is each flight's over A*'s on the same
world and seed, both arrived, its mean with a bootstrap interval.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any, Mapping, Sequence

from benchmarks.common import mean_interval, wilson
from benchmarks.frontier_axes import AXES
from outputs.files import atomic_write_text, check_output_path

#: Arrival below this (its interval's upper bound) is broken.
BREAK_ARRIVAL = 0.9
Row = Mapping[str, str]


def _f(x: str | None) -> float:
    try:
        return float(x) if x not in (None, "") else math.nan
    except ValueError:
        return math.nan


def curves(rows: Sequence[Row]) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """(axis, planner) -> one point per level, base first: level, n, arrival and contact rates with
    their Wilson intervals, mean time over A*'s with its bootstrap interval, mean least clearance."""
    single = [r for r in rows if not r.get("axis2")]
    at: dict[tuple[str, float], list[Row]] = defaultdict(list)
    for r in single:
        at[(r["axis"], _f(r["level"]))].append(r)
    astar = {(r["axis"], r["level"], r["seed"]): _f(r["flight_time"]) for r in single
             if r["planner"] == "astar" and r["outcome"] == "arrived"}
    out: dict[tuple[str, str], list[dict[str, Any]]] = {}
    planners = sorted({r["planner"] for r in single})
    for name, ax in AXES.items():
        levels = sorted({lv for (a, lv) in at if a == name})
        for p in planners:
            pts = []
            for axis_name, lv, shown in [("base", 0.0, ax.base)] + [(name, lv, lv) for lv in levels]:
                mine = [r for r in at.get((axis_name, lv), []) if r["planner"] == p]
                if mine:
                    pts.append(_point(mine, shown, astar))
            if len(pts) > 1:
                out[(name, p)] = pts
    return out


def _point(rows: Sequence[Row], level: float, astar: Mapping[tuple[str, str, str], float]) -> dict[str, Any]:
    n = len(rows)
    arrived = sum(r["outcome"] == "arrived" for r in rows)
    contact = sum(r["outcome"] == "collision" for r in rows)
    ratios = [_f(r["flight_time"]) / astar[k] for r in rows if r["outcome"] == "arrived"
              and (k := (r["axis"], r["level"], r["seed"])) in astar and astar[k] > 0]
    clear = [_f(r["min_clearance"]) for r in rows]
    return {"level": level, "n": n, "arrival": wilson(arrived, n), "contact": wilson(contact, n),
            "time_ratio": mean_interval(ratios), "errors": sum(r["outcome"] == "error" for r in rows),
            "timeouts": sum(r["outcome"] == "timeout" for r in rows),
            "least_clearance": min((c for c in clear if math.isfinite(c)), default=math.nan)}


def breaking_points(cs: Mapping[tuple[str, str], list[dict[str, Any]]]) -> dict[tuple[str, str], float | None]:
    """(axis, planner) -> the lowest level whose arrival upper bound is below :data:`BREAK_ARRIVAL` (None: none)."""
    return {k: next((p["level"] for p in pts if p["arrival"][2] < BREAK_ARRIVAL), None) for k, pts in cs.items()}


def plot(cs: Mapping[tuple[str, str], list[dict[str, Any]]], path: Path) -> Path:
    """Arrival against level, one panel per axis, one line per planner with its Wilson band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from planning.api import planner_class

    axes_shown = [a for a in AXES if any(k[0] == a for k in cs)]
    ncols = min(3, max(1, len(axes_shown)))
    nrows = math.ceil(max(1, len(axes_shown)) / ncols)
    fig, grid = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.8 * nrows), sharey=True, squeeze=False)
    panels = grid.ravel()
    for ax_plot, name in zip(panels, axes_shown):
        for (a, p), pts in sorted(cs.items()):
            if a != name:
                continue
            cls = planner_class(p)
            x = [q["level"] for q in pts]
            y, lo, hi = ([q["arrival"][i] for q in pts] for i in range(3))
            line, = ax_plot.plot(x, y, marker="o", ms=3, label=cls.label, color=cls.colour or None)
            ax_plot.fill_between(x, lo, hi, alpha=0.12, color=line.get_color())
        ax_plot.axhline(BREAK_ARRIVAL, color="grey", lw=0.8, ls="--")
        if AXES[name].scale == "symlog":
            ax_plot.set_xscale("symlog", linthresh=100.0)
            ax_plot.set_xlim(left=0.0)
        ax_plot.set_xlabel(f"{name} ({AXES[name].unit})")
        ax_plot.set_ylim(-0.02, 1.02)
        ax_plot.grid(alpha=0.3)
    for row in grid:
        row[0].set_ylabel("arrival rate (95 % Wilson band)")
    handles, labels = panels[0].get_legend_handles_labels()
    spare = panels[len(axes_shown):]
    for extra in spare:
        extra.axis("off")
    (spare[0] if len(spare) else panels[0]).legend(handles, labels, fontsize=8, loc="center" if len(spare) else "lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pct(w: tuple[float, float, float]) -> str:
    return "n/a" if math.isnan(w[0]) else f"{100 * w[0]:.0f} [{100 * w[1]:.0f}, {100 * w[2]:.0f}]"


def _ratio(m: tuple[float, float, float]) -> str:
    if math.isnan(m[0]):
        return "n/a"
    return f"{m[0]:.2f}" if math.isnan(m[1]) else f"{m[0]:.2f} [{m[1]:.2f}, {m[2]:.2f}]"


def tables(cs: Mapping[tuple[str, str], list[dict[str, Any]]]) -> str:
    """The breaking-point table, then one table per axis: arrival, contacts, time over A*."""
    from planning.api import planner_class

    bp = breaking_points(cs)
    planners = sorted({p for _, p in cs})
    axes_shown = [a for a in AXES if any(k[0] == a for k in cs)]
    lines = ["## Breaking points", "",
             f"The lowest level where a planner's arrival rate (its 95 % Wilson upper bound) falls below "
             f"{100 * BREAK_ARRIVAL:.0f} %; `>` its highest level flown when none does.", "",
             "| planner | " + " | ".join(f"{a} ({AXES[a].unit})" for a in axes_shown) + " |",
             "|---|" + "---:|" * len(axes_shown)]
    for p in planners:
        cells = []
        for a in axes_shown:
            pts = cs.get((a, p))
            b = bp.get((a, p))
            cells.append("" if pts is None else f"> {pts[-1]['level']:g}" if b is None else f"{b:g}")
        lines.append(f"| {planner_class(p).label} | " + " | ".join(cells) + " |")
    for a in axes_shown:
        lines += ["", f"## {a}: {AXES[a].doc} ({AXES[a].unit})", "",
                  "| planner | level | flights | arrival % | contact % | timeouts | errors | time / A* | least clearance m |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for p in planners:
            for q in cs.get((a, p), []):
                lines.append(f"| {planner_class(p).label} | {q['level']:g} | {q['n']} | {_pct(q['arrival'])} | "
                             f"{_pct(q['contact'])} | {q['timeouts']} | {q['errors']} | {_ratio(q['time_ratio'])} | "
                             f"{q['least_clearance']:.3f} |")
    return "\n".join(lines)


def grid_table(rows: Sequence[Row]) -> str:
    """The flights of two axes at once (``--axis2``): arrival and contact per cell of the grid and planner."""
    from planning.api import planner_class

    cells: dict[tuple[str, float, str, float, str], list[Row]] = defaultdict(list)
    for r in rows:
        if r.get("axis2"):
            cells[(r["axis"], _f(r["level"]), r["axis2"], _f(r["level2"]), r["planner"])].append(r)
    if not cells:
        return ""
    lines = ["## Two axes at once", "", "| planner | point | flights | arrival % | contact % |", "|---|---|---:|---:|---:|"]
    for (a, la, b, lb, p), mine in sorted(cells.items(), key=lambda kv: (kv[0][4], kv[0][:4])):
        arrived = sum(r["outcome"] == "arrived" for r in mine)
        contact = sum(r["outcome"] == "collision" for r in mine)
        lines.append(f"| {planner_class(p).label} | {a} = {la:g}, {b} = {lb:g} | {len(mine)} | "
                     f"{_pct(wilson(arrived, len(mine)))} | {_pct(wilson(contact, len(mine)))} |")
    return "\n".join(lines)


def first_failures(rows: Sequence[Row], cs: Mapping[tuple[str, str], list[dict[str, Any]]]) -> list[Row]:
    """Each planner's first failure: at its lowest breaking point over the axes (else its first failed
    flight), the lowest seed."""
    bp = breaking_points(cs)
    out = []
    for p in sorted({r["planner"] for r in rows}):
        order = [(a, b) for a in AXES if (b := bp.get((a, p))) is not None]
        failed = [r for r in rows if r["planner"] == p and r["outcome"] != "arrived" and not r.get("axis2")]
        for a, b in order:
            here = [r for r in failed if (r["axis"], _f(r["level"])) == (a, b)
                    or (r["axis"] == "base" and b == AXES[a].base)]
            if here:
                failed = here
                break
        if failed:
            out.append(min(failed, key=lambda r: (list(AXES).index(r["axis"]) if r["axis"] in AXES else -1,
                                                  _f(r["level"]), int(r["seed"]))))
    return out


def write_page(rows: Sequence[Row], page: Path, command: str, db: Path, frames: int = 0) -> Path:
    """docs/results/frontier.md (or ``page``): provenance, the figure, the tables, the first failures."""
    from benchmarks.frontier_frames import failure_notes
    from benchmarks.results import provenance_header
    from benchmarks.runner.database import ResultsDB
    from benchmarks.runner.frontier_kind import FRONTIER

    page = check_output_path(page, "--page")
    with ResultsDB(db, FRONTIER.layout, write=False, what="--out") as d:
        flown = d.commands()  # the commands that wrote the flights
    cs = curves(rows)
    figure = plot(cs, page.with_suffix(".png"))
    n_seeds = len({r["seed"] for r in rows})
    text = "\n\n".join([
        "# The frontier: where each planner breaks",
        "Generated by `python -m benchmarks.frontier` (benchmarks/frontier_summary.py) from the database below; "
        f"{len(rows)} flights, {n_seeds} seeds. Every level's towns are generated from the seed "
        "(worlds/town.py, solvable at every time); the base town is every axis's first point.",
        provenance_header(rows, sorted(set(flown) | {command}), db),
        f"![arrival against each axis]({figure.name})",
        tables(cs),
        *([g] if (g := grid_table(rows)) else []),
        "## Each planner's first failure, looked at",
        failure_notes(first_failures(rows, cs), page.parent, frames),
        f"Command: `{command}`",
    ]) + "\n"
    atomic_write_text(page, text)
    return page
