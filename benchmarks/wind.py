"""Tracking and arrival against wind speed: ``python -m benchmarks.wind``.

Flies one world (default the battlefield, planner A*) over a range of seeds
at each mean wind speed of ``--speeds`` (``[faults] wind_speed``, blowing
towards ``--direction``), with gusts of ``--gust-ratio`` times the mean
(``[faults] gust``; the schema's light turbulence is 0.1, severe 0.3), and
tabulates per speed the arrivals, collisions and timeouts and the follower's
tracking error: the distance (m) from the vehicle's position at the end of
each control period to the follower's setpoint at the start of the next
(the log's flown track against its setpoints, time-aligned), outside the
safety layer's evasions (where the setpoint is not what is flown). The
vehicle's PD loop is not told the wind (sim/world/wind.py). Writes a
markdown table (``--out``) and a plot (``--plot``), with the command and
the provenance at the foot.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from benchmarks.runner.provenance import provenance
from outputs.files import atomic_write_text, check_output_path

#: The columns of the table.
HEADER = ("| wind m/s | gust m/s | flights | arrived | collision | timeout | tracking mean m | tracking p95 m "
          "| flight time s (arrived) |")


@dataclass
class Row:
    """The flights at one wind speed: outcomes, tracking errors (m) pooled over the flights, flight times (s)."""

    speed: float
    gust: float
    outcomes: list[str] = field(default_factory=list)
    errors: list[np.ndarray] = field(default_factory=list)
    times: list[float] = field(default_factory=list)

    def cells(self) -> str:
        """The row of the table."""
        e = np.concatenate(self.errors) if self.errors else np.zeros(1)
        n = {o: self.outcomes.count(o) for o in ("arrived", "collision", "timeout")}
        t = f"{np.mean(self.times):.1f}" if self.times else "-"
        return (f"| {self.speed:g} | {self.gust:.2f} | {len(self.outcomes)} | {n['arrived']} | {n['collision']} | "
                f"{n['timeout']} | {e.mean():.3f} | {np.percentile(e, 95):.3f} | {t} |")


def tracking_error(log) -> np.ndarray:
    """(k - 1,) m: the distance from the flown position at the end of each period to the setpoint
    the follower gives at the start of the next, outside the logged evasions."""
    t = np.asarray(log.t)
    pos, sp = np.asarray(log.position), np.asarray(log.setpoint)
    err = np.linalg.norm(pos[:-1] - sp[1:], axis=1)
    keep = np.ones(len(err), dtype=bool)
    for start, end in log.evades:
        keep &= ~((t[:-1] >= start) & (t[:-1] <= (t[-1] if end is None else end)))
    return err[keep]


def fly(world: str, planner: str, seed: int, speed: float, gust: float, direction: float):
    """One flight: (outcome, tracking errors (m), flight time (s))."""
    from sim.flight import Mission
    from worlds import load
    from worlds.faults import with_faults

    spec = with_faults(load(world), {"wind_speed": speed, "gust": gust, "wind_direction": direction})
    with Mission(spec, planner=planner, seed=seed) as m:
        result, log = m.run()
    return result.outcome, tracking_error(log), result.flight_time


def plot(rows: Sequence[Row], path: Path, title: str) -> None:
    """Tracking error (mean, 95th percentile) and the arrival rate against the wind speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = [r.speed for r in rows]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(v, [np.concatenate(r.errors).mean() for r in rows], "o-", label="tracking error, mean")
    ax.plot(v, [np.percentile(np.concatenate(r.errors), 95) for r in rows], "s--", label="tracking error, p95")
    ax.set_xlabel("mean wind speed (m/s)")
    ax.set_ylabel("distance to the setpoint (m)")
    ax2 = ax.twinx()
    ax2.plot(v, [r.outcomes.count("arrived") / len(r.outcomes) for r in rows], "k^:", label="arrival rate")
    ax2.set_ylim(-0.05, 1.05)
    ax2.set_ylabel("arrival rate")
    lines = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
    ax.legend(lines, [ln.get_label() for ln in lines], loc="lower right", fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.wind", description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="battlefield", help="world name or TOML path (default battlefield)")
    ap.add_argument("--planner", default="astar", help="planner (default astar)")
    ap.add_argument("--seeds", default="0-4", help="seed range LO-HI, inclusive (default 0-4)")
    ap.add_argument("--speeds", default="0,2,4,6,8,10", help="mean wind speeds, m/s, comma separated")
    ap.add_argument("--gust-ratio", type=float, default=0.2, help="gust std as a fraction of the mean (default 0.2)")
    ap.add_argument("--direction", type=float, default=0.0, help="direction the wind blows towards, deg CCW from +x")
    ap.add_argument("--out", type=Path, default=Path("results/wind.md"), help="markdown table path")
    ap.add_argument("--plot", type=Path, default=Path("results/wind.png"), help="PNG path")
    return ap.parse_args(argv)


def _parse(a: argparse.Namespace) -> tuple[list[int], list[float]]:
    """(seeds, speeds m/s) of the flags; ValueError naming the flag."""
    try:
        lo, hi = (int(s) for s in a.seeds.split("-"))
        speeds = [float(s) for s in a.speeds.split(",")]
    except ValueError:
        raise ValueError(f"--seeds must be LO-HI and --speeds numbers, got {a.seeds!r} and {a.speeds!r}") from None
    if lo < 0 or hi < lo:
        raise ValueError(f"--seeds must be LO-HI with 0 <= LO <= HI, got {a.seeds!r}")
    if not 0 <= a.gust_ratio <= 1.5 or any(not 0 <= s <= 30 for s in speeds):
        raise ValueError("--speeds must lie in [0, 30] m/s and --gust-ratio in [0, 1.5]")
    return list(range(lo, hi + 1)), speeds


def main(argv: Sequence[str] | None = None) -> int:
    """Fly the table, print it, write it and its plot; the exit status (2: bad input)."""
    a = _args(argv)
    try:
        seeds, speeds = _parse(a)
        out, png = check_output_path(a.out, "--out"), check_output_path(a.plot, "--plot")
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    rows, wall = [], time.perf_counter()
    print(HEADER)
    print("|---" * 9 + "|")
    for v in speeds:
        row = Row(v, a.gust_ratio * v)
        for seed in seeds:
            outcome, err, t = fly(a.world, a.planner, seed, v, row.gust, a.direction)
            row.outcomes.append(outcome)
            row.errors.append(err)
            if outcome == "arrived":
                row.times.append(t)
        rows.append(row)
        print(row.cells(), flush=True)
    cmd = "python -m benchmarks.wind " + " ".join(sys.argv[1:] if argv is None else argv)
    p = provenance()
    foot = (f"\n`{cmd.strip()}` ({a.world}, {a.planner}, seeds {a.seeds}, wind towards {a.direction:g} deg, "
            f"gusts {a.gust_ratio:g} x the mean; {time.perf_counter() - wall:.0f} s wall)  \n"
            f"commit {p['commit']}{' (dirty)' if p['dirty'] else ''}, flight version {p['flight_version']}, "
            f"{p['host']}, Python {p['python']}, numpy {p['numpy']}\n")
    table = "\n".join([HEADER, "|---" * 9 + "|"] + [r.cells() for r in rows]) + "\n" + foot
    atomic_write_text(out, table, what="--out")
    plot(rows, png, f"{a.world}, {a.planner}, seeds {a.seeds}: tracking and arrival in wind")
    print(foot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
