"""The shield's results page: contacts with and without it, under adversaries, and in lanes of fast trucks.

Reads arena databases (benchmarks/arena.py) and the straight-at-the-goal
agent's episodes (benchmarks/straight_agent.py) and writes one Markdown page
with their provenance::

    python -m benchmarks.shield_report --shielded results/shield/matrix.db --raw results/shield/matrix_raw.db \\
        --adversaries results/shield/adv.db --agent results/shield/agent.jsonl \\
        --fast results/shield/fast.db --before results/shield/ship_before.db --out docs/results/shield.md

Every input is optional; a table is written for each one given. Contacts
are collisions (outcome ``collision``); a rate comes with its Wilson 95 %
interval (the upper bound is what "no contact in n flights" supports), a
mean of a positive count with its percentile bootstrap interval. Exit
status: 0 written, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from benchmarks.common import bootstrap_interval, wilson
from benchmarks.results import provenance_header
from benchmarks.runner import run as runner
from benchmarks.runner.cli import Parser, command_line, report
from benchmarks.runner.database import ResultsDB, kind_of
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.kinds import ARENA
from benchmarks.runner.paths import write_text
from outputs import check_output_path

__all__ = ["main", "arena_rows"]

Row = Mapping[str, str]


def arena_rows(db: str | Path) -> tuple[list[Row], list[str]]:
    """The runs (as the export's cells) and the commands of the arena database at ``db``."""
    db = Path(db)
    if kind_of(db) != "arena":
        raise RunnerError(f"{db} is not an arena database")
    with ResultsDB(db, ARENA.layout, write=False, what="arena database") as d:
        rows = runner.as_cells(ARENA, d.rows())
        commands = d.commands()
    if not rows:
        raise RunnerError(f"{db} holds no run yet")
    return rows, commands


def _rate(k: int, n: int) -> str:
    p, lo, hi = wilson(k, n)
    return f"{k} ({100 * p:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}])" if n else "-"


def _upper(k: int, n: int) -> str:
    return f"{100 * wilson(k, n)[2]:.2f} %" if n else "-"


def _planner(name: str) -> str:
    return name.split(":")[-1]


def _group(rows: Iterable[Row], *keys: str) -> dict[tuple[str, ...], list[Row]]:
    out: dict[tuple[str, ...], list[Row]] = defaultdict(list)
    for r in rows:
        out[tuple(r[k] for k in keys)].append(r)
    return dict(sorted(out.items()))


def _share(rows: Sequence[Row]) -> float:
    """The shield's share of the flight time over ``rows``, weighted by flight time (%)."""
    time = sum(float(r["flight_time"]) for r in rows)
    over = sum(float(r["flight_time"]) * float(r["intervention_share"] or 0.0) for r in rows)
    return 100 * over / time if time > 0 else 0.0


def _contacts(rows: Sequence[Row]) -> int:
    return sum(r["outcome"] == "collision" for r in rows)


def _arrived(rows: Sequence[Row]) -> int:
    return sum(r["outcome"] == "arrived" for r in rows)


def _flown(rows: Sequence[Row]) -> list[Row]:
    return [r for r in rows if r["outcome"] != "error"]


def matrix_table(shielded: Sequence[Row], raw: Sequence[Row] | None) -> str:
    """Per planner (all worlds) and per planner and world: contacts, arrival, the shield's share."""
    raw_by = _group(raw or (), "planner", "world")
    raw_all = _group(raw or (), "planner")
    head = ("| planner | world | flights | contacts (Wilson 95 % upper) | arrived | shield % of flight time "
            "| over the speed bound | without the shield: contacts (upper) | arrived |")
    lines = [head, "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for (planner,), rows in _group(shielded, "planner").items():
        groups = [("all", rows)] + [(w, g) for (p, w), g in _group(rows, "planner", "world").items()]
        for world, g in groups:
            g = _flown(g)
            bare = _flown(raw_all.get((planner,), []) if world == "all" else raw_by.get((planner, world), []))
            n, k = len(g), _contacts(g)
            cells = [f"**{_planner(planner)}**" if world == "all" else "", world, str(n),
                     f"{k} ({_upper(k, n)})", _rate(_arrived(g), n), f"{_share(g):.1f}",
                     str(sum(int(r.get("over_bound") or 0) > 0 for r in g))]
            cells += [f"{_contacts(bare)} ({_upper(_contacts(bare), len(bare))})", _rate(_arrived(bare), len(bare))] \
                if bare else ["-", "-"]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def adversary_table(adversaries: Sequence[Row], agent: Sequence[Mapping]) -> str:
    """Per world: each adversary's flights and contacts, and all of them together."""
    lines = ["| world | adversary | flights | contacts (Wilson 95 % upper) | arrived | shield % of flight time |",
             "|---|---|---:|---:|---:|---:|"]
    worlds = sorted({r["world"] for r in adversaries} | {a["world"] for a in agent})
    total_n = total_k = 0
    for world in worlds:
        n_w = k_w = 0
        for (planner,), g in _group([r for r in adversaries if r["world"] == world], "planner").items():
            g = _flown(g)
            n, k = len(g), _contacts(g)
            n_w, k_w = n_w + n, k_w + k
            lines.append(f"| {world} | {_planner(planner)} | {n} | {k} ({_upper(k, n)}) | {_rate(_arrived(g), n)} "
                         f"| {_share(g):.1f} |")
        eps = [a for a in agent if a["world"] == world]
        if eps:
            n, k = len(eps), sum(a["outcome"] == "collision" for a in eps)
            n_w, k_w = n_w + n, k_w + k
            share = 100 * sum(a["share"] * a["t"] for a in eps) / max(sum(a["t"] for a in eps), 1e-9)
            lines.append(f"| {world} | Gymnasium agent, straight at the goal | {n} | {k} ({_upper(k, n)}) "
                         f"| {_rate(sum(a['outcome'] == 'arrived' for a in eps), n)} | {share:.1f} |")
        lines.append(f"| **{world}** | **all** | **{n_w}** | **{k_w} ({_upper(k_w, n_w)})** | | |")
        total_n, total_k = total_n + n_w, total_k + k_w
    lines.append(f"| **all** | **all** | **{total_n}** | **{total_k} ({_upper(total_k, total_n)})** | | |")
    return "\n".join(lines)


def fast_table(rows: Sequence[Row]) -> str:
    """Per planner: arrival, contacts, evasions per flight and flights turning back more than twice."""
    lines = ["| world | planner | flights | arrived | contacts (Wilson 95 % upper) | evasions per flight (mean [95 % CI]) "
             "| turning back more than twice | on the plan more than twice | time-outs |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for (world, planner), g in _group(rows, "world", "planner").items():
        g = _flown(g)
        n, k = len(g), _contacts(g)
        mean, lo, hi = bootstrap_interval([float(r["evades"]) for r in g], statistic="mean")
        back = sum(int(r["reversals"]) > 2 for r in g)
        plan_back = sum(int(r["plan_reversals"]) > 2 for r in g)
        lines.append(f"| {Path(world).stem} | {_planner(planner)} | {n} | {_rate(_arrived(g), n)} | {k} ({_upper(k, n)}) "
                     f"| {mean:.2f} [{lo:.2f}, {hi:.2f}] | {_rate(back, n)} | {_rate(plan_back, n)} "
                     f"| {_rate(sum(r['outcome'] == 'timeout' for r in g), n)} |")
    return "\n".join(lines)


def before_table(before: Sequence[Row], after: Sequence[Row]) -> str:
    """Per world and planner of ``before`` (an earlier flight version's flights): the same scenario
    seeds in ``after``, arrival and contacts of each, and the paired flight time after / before
    (flights both arrived) with its median's bootstrap interval."""
    now = {(r["world"], r["planner"], r["seed"]): r for r in _flown(after)}
    lines = ["| world | planner | pairs | arrived before | arrived now | contacts before | contacts now "
             "| flight time now / before, median [95 % CI] |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for (world, planner), g in _group(_flown(before), "world", "planner").items():
        pairs = [(r, now[(world, planner, r["seed"])]) for r in g if (world, planner, r["seed"]) in now]
        if not pairs:
            continue
        old_rows, new_rows = [a for a, _ in pairs], [b for _, b in pairs]
        ratios = [float(b["flight_time"]) / float(a["flight_time"]) for a, b in pairs
                  if a["outcome"] == "arrived" and b["outcome"] == "arrived"]
        med, lo, hi = bootstrap_interval(ratios) if ratios else (float("nan"),) * 3
        lines.append(f"| {Path(world).stem} | {_planner(planner)} | {len(pairs)} | {_rate(_arrived(old_rows), len(pairs))} "
                     f"| {_rate(_arrived(new_rows), len(pairs))} | {_contacts(old_rows)} | {_contacts(new_rows)} "
                     f"| {med:.3f} [{lo:.3f}, {hi:.3f}] |")
    return "\n".join(lines)


def _agent_episodes(path: Path) -> list[dict]:
    eps = []
    with path.open() as f:
        for number, line in enumerate(f, 1):
            line = line.strip()
            if not line:
                continue
            try:
                d = json.loads(line)
                eps.append(dict(world=str(d["world"]), seed=int(d["seed"]), outcome=str(d["outcome"]),
                                t=float(d["t"]), share=float(d["share"])))
            except (ValueError, KeyError, TypeError):
                raise RunnerError(f"{path}:{number} is not an episode of benchmarks.straight_agent") from None
    return eps


def main(argv: Sequence[str] | None = None) -> int:
    """CLI (see the module docstring)."""
    ap = Parser(prog="python -m benchmarks.shield_report", description=__doc__.split("\n")[0])
    ap.add_argument("--shielded", help="arena database of the planners with the shield")
    ap.add_argument("--raw", help="arena database of the same flights with --no-safety")
    ap.add_argument("--adversaries", help="arena database of the adversary planners")
    ap.add_argument("--agent", help="JSON lines of benchmarks.straight_agent")
    ap.add_argument("--fast", help="arena database of the fast-truck convoy")
    ap.add_argument("--before", help="arena database of an earlier flight version's flights on the same seeds "
                                     "(compared with --shielded)")
    ap.add_argument("--out", required=True, help="the page to write (Markdown)")
    try:
        a = ap.parse_args(argv)
        out = check_output_path(a.out, "--out")
        if a.before and not a.shielded:
            raise RunnerError("--before is compared with --shielded: give both")
        inputs = [Path(p) for p in (a.shielded, a.raw, a.adversaries, a.fast, a.before) if p] + ([Path(a.agent)] if a.agent else [])
        if any(out.resolve() == p.resolve() for p in inputs):
            raise RunnerError(f"--out {a.out} is one of the inputs")
        parts = ["# The shield: contacts under every planner, adversaries and fast trucks", ""]
        sections = _sections(a)
        for title, rows, commands, table in sections:
            parts += [f"## {title}", ""]
            if rows:
                parts += [provenance_header(rows, commands, Path("(see commands)")), ""]
            else:
                parts += ["- Commands:" + "".join(f"\n  - `{c}`" for c in commands), ""]
            parts += [table, ""]
        parts.append(f"_Written by `{command_line('python -m benchmarks.shield_report', argv)}`._")
        write_text(out, "\n".join(parts) + "\n", "shield page")
        print(f"shield page {out}")
    except ValueError as err:  # RunnerError is one
        return report(err)
    return 0


def _sections(a: argparse.Namespace) -> list[tuple[str, list[Row], list[str], str]]:
    """(title, rows, commands, table) of each section the parsed arguments ``a`` ask for."""
    sections = []
    if a.shielded:
        rows, commands = arena_rows(a.shielded)
        raw = None
        if a.raw:
            raw, raw_commands = arena_rows(a.raw)
            commands = commands + raw_commands
            rows_all = list(rows) + list(raw)
        else:
            rows_all = list(rows)
        sections.append(("Every registered planner, with and without the shield", rows_all, commands,
                         matrix_table(rows, raw)))
        if a.before:
            before, before_commands = arena_rows(a.before)
            sections.append(("The shipped arena against the previous flights", list(before), before_commands,
                             before_table(before, rows)))
    adv_rows: list[Row] = []
    adv_commands: list[str] = []
    if a.adversaries:
        adv_rows, adv_commands = arena_rows(a.adversaries)
    agent = _agent_episodes(Path(a.agent)) if a.agent else []
    if adv_rows or agent:
        if agent:
            adv_commands = adv_commands + [f"python -m benchmarks.straight_agent --out {a.agent} (episodes: "
                                           f"{len(agent)}, seeds {min(e['seed'] for e in agent)}-"
                                           f"{max(e['seed'] for e in agent)})"]
        sections.append(("Adversaries above the shield", adv_rows, adv_commands,
                         adversary_table(adv_rows, agent)))
    if a.fast:
        rows, commands = arena_rows(a.fast)
        sections.append(("Lanes of fast trucks", rows, commands, fast_table(rows)))
    if not sections:
        raise RunnerError("give at least one of --shielded, --adversaries, --agent, --fast")
    return sections


if __name__ == "__main__":
    raise SystemExit(main())
