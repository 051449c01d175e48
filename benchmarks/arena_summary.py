"""The arena's summary and plot, from its rows (the cells of the CSV export).

The summary per world and planner: arrival, collisions, ambushes and
time-outs as counts with Wilson 95 % intervals; flight time and distance
over the A* flight of the same world and scenario seed (paired, both
arrived: median, IQR, percentile bootstrap 95 % interval of the median);
least clearance (min and median); share of wall time planning; route
reversals (max and mean; and the max of those on the plan, outside
evasions); the shield's intervention share (the safety layer's overridden
share of the flight time, over all flights and the largest of one) and the
plans not flown because they were invalid. Flights with and without the
safety layer (``--no-safety``) are grouped, and paired, apart. The plot: the arrival rate with its Wilson interval and the
paired flight-time ratios per planner per world. Statistics:
``benchmarks/arena_stats.py``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from benchmarks.arena_stats import bootstrap_interval, describe_ratios, paired_ratios, wilson
from benchmarks.runner.paths import write_figure, write_summary_page
from benchmarks.runner.flight_task import OUTCOMES

__all__ = ["REFERENCE", "BOOTSTRAP_SEED", "summarize", "summary_markdown", "summary_notes", "write_summary", "plot"]

#: The planner every other is paired with (flight time and distance ratios).
REFERENCE = "astar"
#: Seed of the bootstrap resampling (the summary is a function of the rows).
BOOTSTRAP_SEED = 0


def _num(s: str) -> float:
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def _safety(r: Mapping[str, str]) -> str:
    """The flight's safety setting ("True" for a row written before it was recorded)."""
    return r.get("safety") or "True"


def _pair_key(r: Mapping[str, str]) -> tuple[str, ...]:
    """What a flight shares with its A* flight: the world, its file, the scenario, the safety setting."""
    return tuple(r[c] for c in ("world", "world_sha256", "seed", "dropout", "nominal", "max_time")) + (_safety(r),)


def _group_key(r: Mapping[str, str]) -> tuple[str, ...]:
    return (r["world"], r["planner"], r["dropout"], r["max_time"], r["nominal"], _safety(r))


def _shield(flown: Sequence[Mapping[str, str]]) -> tuple[float, float]:
    """The safety layer's share of the flight time over ``flown`` (weighted by flight time) and its
    largest for one flight; NaN where no flight recorded it."""
    known = [(s, t) for s, t in ((_num(r.get("intervention_share", "")), _num(r["flight_time"])) for r in flown)
             if math.isfinite(s) and math.isfinite(t)]
    total = sum(t for _, t in known)
    if not known:
        return math.nan, math.nan
    return (sum(s * t for s, t in known) / total if total > 0 else 0.0), max(s for s, _ in known)


def summarize(rows: Sequence[Mapping[str, str]], reference: str = REFERENCE) -> list[dict[str, Any]]:
    """One record per (world, planner, dropout, time limit, nominal), in first-seen order."""
    groups: dict[tuple[str, ...], list[Mapping[str, str]]] = {}
    for r in rows:
        groups.setdefault(_group_key(r), []).append(r)
    ref: dict[str, dict[tuple[str, ...], float]] = {"flight_time": {}, "distance": {}}
    for r in rows:
        if r["planner"] == reference and r["outcome"] == "arrived":
            for c in ref:
                ref[c][_pair_key(r)] = _num(r[c])
    out = []
    for (world, planner, dropout, max_time, nominal, safety), rs in groups.items():
        flown = [r for r in rs if r["outcome"] != "error"]
        n = len(flown)
        count = {o: sum(r["outcome"] == o for r in flown) for o in OUTCOMES[:3]}
        ambushed = sum(_num(r["ambushes"]) > 0 for r in flown)
        arrived = [r for r in flown if r["outcome"] == "arrived"]
        ratios = {}
        for c in ref:
            rr = paired_ratios({_pair_key(r): _num(r[c]) for r in arrived}, ref[c])
            ratios[c] = describe_ratios(list(rr.values()), seed=BOOTSTRAP_SEED)
        clear = np.array([v for v in (_num(r["min_clearance"]) for r in flown) if math.isfinite(v)])
        rev = np.array([v for v in (_num(r["reversals"]) for r in flown) if math.isfinite(v)])
        plan_rev = np.array([v for v in (_num(r.get("plan_reversals", "")) for r in flown) if math.isfinite(v)])
        plan = sum(_num(r["planning_seconds"]) for r in flown if math.isfinite(_num(r["planning_seconds"])))
        wall = np.array([_num(r["wall_seconds"]) for r in flown if math.isfinite(_num(r["wall_seconds"]))])
        shield, shield_max = _shield(flown)
        invalid = [v for v in (_num(r.get("invalid", "")) for r in flown) if math.isfinite(v)]
        out.append({
            "world": world, "planner": planner, "dropout": dropout, "max_time": max_time, "nominal": nominal,
            "safety": safety, "shield": shield, "shield_max": shield_max,
            "invalid": int(sum(invalid)) if invalid else math.nan,
            "flights": len(rs), "flown": n, "errors": len(rs) - n,
            "arrived": (count["arrived"], wilson(count["arrived"], n)),
            "collision": (count["collision"], wilson(count["collision"], n)),
            "timeout": (count["timeout"], wilson(count["timeout"], n)),
            "ambushed": (ambushed, wilson(ambushed, n)),
            "ambushes": int(sum(_num(r["ambushes"]) for r in flown if math.isfinite(_num(r["ambushes"])))),
            "time_ratio": ratios["flight_time"], "distance_ratio": ratios["distance"],
            "reference": planner == reference,
            "clearance_min": float(clear.min()) if len(clear) else math.nan,
            "clearance_median": float(np.median(clear)) if len(clear) else math.nan,
            "planning_share": plan / wall.sum() if len(wall) and wall.sum() > 0 else math.nan,
            "wall_median": float(np.median(wall)) if len(wall) else math.nan,
            "reversals_max": int(rev.max()) if len(rev) else math.nan,
            "reversals_mean": float(rev.mean()) if len(rev) else math.nan,
            "plan_reversals_max": int(plan_rev.max()) if len(plan_rev) else math.nan,
        })
    return out


def _pct(count_ci: tuple[int, tuple[float, float, float]]) -> str:
    k, (p, lo, hi) = count_ci
    if not math.isfinite(p):
        return f"{k}"
    return f"{k} ({100 * p:.0f} % [{100 * lo:.1f}, {100 * hi:.1f}])"


def _ratio(s: Any, reference: bool) -> str:
    if reference:
        return "1 (reference)"
    if s.n == 0:
        return "-"
    ci = f" [{s.median_low:.3f}, {s.median_high:.3f}]" if math.isfinite(s.median_low) else ""
    return f"{s.median:.3f}{ci} (IQR {s.q1:.3f}-{s.q3:.3f}, n {s.n})"


def _f(v: float, fmt: str) -> str:
    return "-" if not (isinstance(v, (int, float)) and math.isfinite(v)) else format(v, fmt)


def summary_markdown(stats: Sequence[Mapping[str, Any]]) -> str:
    """The summary as a Markdown table."""
    varying = {c: len({s[c] for s in stats}) > 1 for c in ("dropout", "max_time", "nominal", "safety")}
    extra = [c for c in ("dropout", "max_time", "nominal", "safety") if varying[c]]
    head = (["world", "planner"] + extra
            + ["flights", "arrived (% [95 % CI])", "collisions", "ambushed", "time-outs", "errors",
               "flight time / A* (median [95 % CI])", "distance / A* (median [95 % CI])",
               "least clearance m (min / median)", "planning % of wall", "route reversals (max / mean)",
               "on the plan (max)", "shield % of flight time (all / max)", "invalid plans",
               "wall s per flight (median)"])
    lines = ["| " + " | ".join(head) + " |",
             "|" + "|".join(["---"] * (2 + len(extra)) + ["---:"] * (len(head) - 2 - len(extra))) + "|"]
    for s in stats:
        cells = [s["world"], s["planner"]] + [s[c] for c in extra] + [
            str(s["flights"]), _pct(s["arrived"]), _pct(s["collision"]), _pct(s["ambushed"]), _pct(s["timeout"]),
            str(s["errors"]), _ratio(s["time_ratio"], s["reference"]), _ratio(s["distance_ratio"], s["reference"]),
            f"{_f(s['clearance_min'], '.2f')} / {_f(s['clearance_median'], '.2f')}",
            _f(100 * s["planning_share"], ".0f"),
            f"{_f(s['reversals_max'], 'd')} / {_f(s['reversals_mean'], '.2f')}",
            _f(s["plan_reversals_max"], "d"),
            f"{_f(100 * s['shield'], '.1f')} / {_f(100 * s['shield_max'], '.1f')}",
            _f(s["invalid"], "d"),
            _f(s["wall_median"], ".1f"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _span(rows: Sequence[Mapping[str, str]], col: str) -> str:
    vals = sorted({r[col] for r in rows if r[col] not in ("", "None")})
    if not vals:
        return "none"
    return vals[0] if len(vals) == 1 else f"{len(vals)} values ({vals[0]} ... {vals[-1]})"


def summary_notes(rows: Sequence[Mapping[str, str]]) -> str:
    """How the rows were made and how to read the table (a Markdown list)."""
    seeds = sorted({int(r["seed"]) for r in rows})
    seed_text = (f"{len(seeds)} scenario seeds ({seeds[0]}-{seeds[-1]})" if seeds else "no seeds")
    notes = [
        f"{len(rows)} flights, {seed_text}; project version {_span(rows, 'version')}, flight version "
        f"{_span(rows, 'flight_version')}, commit "
        f"{_span(rows, 'commit')}{' (with uncommitted edits)' if any(r['dirty'] == 'True' for r in rows) else ''}, "
        f"{_span(rows, 'date')}, host {_span(rows, 'host')}, Python "
        f"{_span(rows, 'python')}, numpy {_span(rows, 'numpy')}.",
        "Scenarios: the world files' nominal values (the seed moves only the planner and the sensor)."
        if rows and all(r["nominal"] == "True" for r in rows) else
        "Scenarios drawn from each seed (world file ranges)"
        + ("; some rows fly the nominal values (--nominal)." if any(r["nominal"] == "True" for r in rows) else "."),
        "Counts with the share of the flights flown (errors left out) and its Wilson 95 % interval. "
        "Ambushed: flights where a radar switched on closer than the vehicle can react (its contact counts "
        "as a collision only once the vehicle has been clear of it after the reaction time: sim/flight/monitor.py).",
        f"Ratios: the flight's time (distance) over the {REFERENCE} flight of the same world, world file "
        "and scenario seed, over the pairs where both arrived; median, percentile bootstrap 95 % interval of "
        f"the median (9999 resamples, seed {BOOTSTRAP_SEED}), interquartile range and number of pairs.",
        "Least clearance: the smallest signed distance to a box or active threat volume per flight "
        "(negative: contact), min and median over flights. Planning: wall seconds planning over wall seconds "
        "flying, summed over flights.",
        "Route reversals: the flown path turning back on itself (sim/flight/metrics.py), evasive "
        "retreats included; on the plan: those with no evasion in their windows (the plan turning back). "
        "The mission's count per flight.",
        _safety_note(rows),
        "Shield: the share of the flight time in which the reactive safety layer overrode the follower's "
        "command (control periods overridden over all; over all flights, weighted by flight time, and the "
        "largest of one flight; 0 without the layer). Invalid plans: the planner's paths that were no way "
        "to fly (sim/decide/plan_check.py) and were not flown, summed over flights.",
    ]
    return "\n".join(f"- {n}" for n in notes)


def _safety_note(rows: Sequence[Mapping[str, str]]) -> str:
    """Whether the flights flew with the reactive safety layer."""
    off = sum(_safety(r) == "False" for r in rows)
    if not off:
        return "Safety layer: on in every flight (the reactive layer under the planner, sim/decide/safety.py)."
    if off == len(rows):
        return ("Safety layer: off in every flight (--no-safety): each planner's own safety, nothing below "
                "the plan keeping the vehicle clear.")
    return (f"Safety layer: off in {off} of the {len(rows)} flights (--no-safety; column safety); "
            "flights are paired only with A* flights of the same setting.")


def write_summary(rows: Sequence[Mapping[str, str]], path: str | Path, command: str = "") -> str:
    """Write the summary (how it was made and how to read it) to ``path`` and return the table."""
    return write_summary_page(path, "Flight arena", command, summary_notes(rows), summary_markdown(summarize(rows)))


def plot(rows: Sequence[Mapping[str, str]], path: str | Path) -> Path:
    """Arrival rate (Wilson interval) and paired flight-time ratios per planner per world."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from planning.api import colour_of

    stats = summarize(rows)
    worlds_ = list(dict.fromkeys(s["world"] for s in stats))
    planners = list(dict.fromkeys(s["planner"] for s in stats))
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colour = {p: colour_of(p) or palette[i % len(palette)] for i, p in enumerate(planners)}
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(max(9.0, 2.4 * len(worlds_) * 2), 4.2), constrained_layout=True)
    _plot_arrival(ax1, stats, worlds_, planners, colour)
    _plot_ratios(ax2, rows, worlds_, [p for p in planners if p != REFERENCE], colour)
    for ax in (ax1, ax2):
        ax.set_xticks(range(len(worlds_)), worlds_)
        ax.set_xlim(-0.5, len(worlds_) - 0.5)
        ax.grid(axis="y", alpha=0.3)
    seeds = {}
    for r in rows:
        seeds.setdefault(r["planner"], set()).add(r["seed"])
    counts = sorted({len(v) for v in seeds.values()})
    per = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
    fig.suptitle(f"Flight arena: {len(rows)} flights, {per} scenario seeds per world and planner", fontsize=10)
    return write_figure(fig, path)


def _plot_arrival(ax, stats: list[dict], worlds_: list[str], planners: list[str], colour: dict[str, str]) -> None:
    """Bars of the arrival rate (%) per world, one per planner, with Wilson 95 % intervals."""
    from planning.api import label_of

    by = {(s["world"], s["planner"]): s for s in stats}  # the first group of each (one dropout in the usual case)
    width = 0.8 / max(1, len(planners))
    for j, pl in enumerate(planners):
        xs, ps, err = [], [], [[], []]
        for i, w in enumerate(worlds_):
            s = by.get((w, pl))
            if s is None or not s["flown"]:
                continue
            p, lo, hi = s["arrived"][1]
            xs.append(i + (j - (len(planners) - 1) / 2) * width)
            ps.append(100 * p)
            err[0].append(100 * (p - lo))
            err[1].append(100 * (hi - p))
        ax.bar(xs, ps, width * 0.9, color=colour[pl], alpha=0.7, label=label_of(pl),
               yerr=err, capsize=3, error_kw={"elinewidth": 1})
    ax.set_ylabel("arrived (%), Wilson 95 % interval")
    ax.set_ylim(0, 105)
    ax.legend(loc="lower left", fontsize=8)


def _plot_ratios(ax, rows: Sequence[Mapping[str, str]], worlds_: list[str], others: list[str],
                 colour: dict[str, str]) -> None:
    """Box plots of flight time / the reference's on the same scenario, notched at the bootstrap 95 % CI."""
    import matplotlib.pyplot as plt

    from planning.api import label_of

    ref = {_pair_key(r): _num(r["flight_time"]) for r in rows
           if r["planner"] == REFERENCE and r["outcome"] == "arrived"}
    width = 0.8 / max(1, len(others))
    for j, pl in enumerate(others):
        for i, w in enumerate(worlds_):
            vals = list(paired_ratios({_pair_key(r): _num(r["flight_time"]) for r in rows
                                       if r["world"] == w and r["planner"] == pl and r["outcome"] == "arrived"},
                                      ref).values())
            if not vals:
                continue
            x = i + (j - (len(others) - 1) / 2) * width
            _, lo, hi = bootstrap_interval(vals, seed=BOOTSTRAP_SEED)
            ci = [(lo, hi)] if math.isfinite(lo) else None
            bp = ax.boxplot([vals], positions=[x], widths=width * 0.8, patch_artist=True, notch=ci is not None,
                            conf_intervals=ci, flierprops={"markersize": 3, "markeredgecolor": colour[pl]},
                            medianprops={"color": "black"})
            bp["boxes"][0].set(facecolor=colour[pl], alpha=0.6)
    ax.axhline(1.0, color="grey", lw=1, ls="--")
    ax.set_ylabel(f"flight time / {label_of(REFERENCE)} (same scenario; notch: 95 % CI)")
    if others:
        handles = [plt.Rectangle((0, 0), 1, 1, facecolor=colour[p], alpha=0.6) for p in others]
        ax.legend(handles, [label_of(p) for p in others], loc="upper left", fontsize=8)
