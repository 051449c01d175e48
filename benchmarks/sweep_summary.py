"""The sweep's summary and plot, from its rows (the cells of the CSV export).

- :func:`summarize`: per scenario and planner, success rate, the gap to the A*
  optimum over the runs with a valid path (a planner returning invalid paths
  gets no gap, not one better than optimal), planning time with percentile
  bootstrap 95 % intervals, ms per iteration, least clearance;
- :func:`write_summary`: the Markdown table with how to read it;
- :func:`plot`: box plots of the gap and of ms per iteration.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from benchmarks import common
from benchmarks.runner.paths import write_figure, write_summary_page
from planning.api import colour_of, label_of

__all__ = ["CONFIDENCE", "summarize", "summary_markdown", "summary_notes", "write_summary", "plot", "mean_interval"]

#: Level of the summary's intervals (percentile bootstrap over seeds, resampling seed 0: a function of the rows).
CONFIDENCE = 0.95


def _num(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        return float("nan")


def mean_interval(values: Sequence[float], confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """Mean and percentile bootstrap interval of the finite values (nan where
    undefined); within the values' range, so a time never gets a negative bound."""
    return common.mean_interval(values, confidence)


def summarize(rows: Sequence[dict[str, str]]) -> list[dict[str, Any]]:
    """Per (scenario, planner), in first-seen order: runs, failed, success rate,
    gap to the optimum (%, over the successful runs only) and planning time (s)
    as (mean, low, high), ms per iteration, least clearance (m, flights)."""
    groups: dict[tuple[str, str], list[dict[str, str]]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["planner"]), []).append(r)
    out = []
    for (sc, pl), rs in groups.items():
        clear = [_num(r["min_clearance"]) for r in rs]
        clear = [c for c in clear if math.isfinite(c)]
        valid = [r for r in rs if r["success"] == "True" and not r["error"]]
        out.append({
            "scenario": sc, "planner": pl, "runs": len(rs),
            "failed": sum(bool(r["error"]) for r in rs),
            "success": len(valid) / len(rs),
            # Only valid runs have a gap: an invalid path can be shorter than the optimum.
            "gap": mean_interval([_num(r["gap_pct"]) for r in valid]),
            "seconds": mean_interval([_num(r["plan_seconds"]) for r in rs]),
            "iteration_ms": mean_interval([_num(r["iteration_ms"]) for r in rs])[0],
            "min_clearance": min(clear) if clear else float("nan"),
        })
    return out


def _fmt(v: float, digits: int) -> str:
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def _fmt_ci(t: tuple[float, float, float], digits: int) -> str:
    m, lo, hi = t
    if not math.isfinite(m):
        return "-"
    if not math.isfinite(lo):
        return _fmt(m, digits)
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def summary_markdown(stats: Sequence[dict[str, Any]]) -> str:
    """The summary as a Markdown table."""
    head = ("| scenario | planner | runs | failed | success % | gap to A* % (mean [95 % CI]) "
            "| planning s (mean [95 % CI]) | ms / iteration | least clearance m |")
    rule = "|---|---|---:|---:|---:|---:|---:|---:|---:|"
    lines = [head, rule]
    for s in stats:
        lines.append(
            f"| {s['scenario']} | {s['planner']} | {s['runs']} | {s['failed']} | {100 * s['success']:.0f} "
            f"| {_fmt_ci(s['gap'], 2)} | {_fmt_ci(s['seconds'], 4)} | {_fmt(s['iteration_ms'], 3)} "
            f"| {_fmt(s['min_clearance'], 2)} |"
        )
    return "\n".join(lines) + "\n"


def summary_notes(rows: Sequence[dict[str, str]]) -> str:
    """How to read the summary table (a paragraph of Markdown)."""
    return ("Gap: path (grid) or flown (world) length over the A* optimum, in percent, over the runs "
            "that found a valid path (dynamic: summed over change periods; world: A* on the fully observed map "
            "at t = 0, a reference a pruned flight can beat). Planning time: wall seconds of the "
            "planner per run. Intervals: 95 % percentile bootstrap of the mean over seeds. Success: a valid path "
            "(grid), one in every period (dynamic), arrival (world). Failed: runs that raised.")


def write_summary(rows: Sequence[dict[str, str]], path: str | Path, command: str = "") -> str:
    """Write the summary Markdown (with how it was read) and return the table."""
    return write_summary_page(path, "Sweep summary", command, summary_notes(rows), summary_markdown(summarize(rows)))


def plot(rows: Sequence[dict[str, str]], path: str | Path) -> Path:
    """Box plots per scenario and planner: gap to the optimum (%) and ms per iteration."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    stats = summarize(rows)
    groups = [(s["scenario"], s["planner"]) for s in stats]
    data = {g: [r for r in rows if (r["scenario"], r["planner"]) == g] for g in groups}
    scenarios = list(dict.fromkeys(g[0] for g in groups))
    planners = list(dict.fromkeys(g[1] for g in groups))
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {p: colour_of(p) or palette[i % len(palette)] for i, p in enumerate(planners)}
    width = 0.8 / len(planners)
    fig, axes = plt.subplots(1, 2, figsize=(max(8.0, 2.2 * len(scenarios) * 2), 4.2), constrained_layout=True)
    panels = [("gap_pct", "gap to the A* optimum (%)", False), ("iteration_ms", "planning time per iteration (ms)", True)]
    for ax, (col, ylabel, log) in zip(axes, panels):
        for i, sc in enumerate(scenarios):
            for j, pl in enumerate(planners):
                if (sc, pl) not in data:
                    continue
                vals = [v for v in (_num(r[col]) for r in data[(sc, pl)]) if math.isfinite(v) and (v > 0 or not log)]
                if not vals:
                    continue
                x = i + (j - (len(planners) - 1) / 2) * width
                bp = ax.boxplot([vals], positions=[x], widths=width * 0.8, patch_artist=True, showfliers=True,
                                flierprops={"markersize": 3, "markeredgecolor": colour[pl]},
                                medianprops={"color": "black"})
                bp["boxes"][0].set(facecolor=colour[pl], alpha=0.6)
        ax.set_xticks(range(len(scenarios)), scenarios, rotation=15 if len(scenarios) > 2 else 0)
        ax.set_xlim(-0.5, len(scenarios) - 0.5)
        ax.set_ylabel(ylabel)
        if log:
            ax.set_yscale("log")
            # Plain numbers (0.2, not 2 x 10^-1); minor ticks labelled at 2 and 5
            # only, so that the labels do not run into each other.
            def minor(v: float, _: object) -> str:
                lead = round(v / 10 ** math.floor(math.log10(v))) if v > 0 else 0
                return f"{v:g}" if lead in (2, 5) else ""

            ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            lo, hi = ax.get_ylim()
            # Within one decade every minor tick is needed to read the axis.
            sparse = hi / lo > 10 if lo > 0 else True
            ax.yaxis.set_minor_formatter(matplotlib.ticker.FuncFormatter(minor if sparse else
                                                                         (lambda v, _: f"{v:g}")))
        ax.grid(axis="y", alpha=0.3)
    handles = [plt.Rectangle((0, 0), 1, 1, facecolor=colour[p], alpha=0.6) for p in planners]
    axes[0].legend(handles, [label_of(p) for p in planners], loc="upper left", fontsize=8)
    n = max((s["runs"] for s in stats), default=0)
    fig.suptitle(f"Sweep: {len(rows)} runs (up to {n} seeds per box; failed runs and runs without a path left out)",
                 fontsize=10)
    return write_figure(fig, path)
