"""Where a time-aware planner's flights meet the shield: the moment of every evasion, against its forecast.

Flies ``--planner`` (one that reads the forecast: ``sipp``) on ``--world`` for
``--seeds`` and, at the first step of each evasion (the shield overriding the
follower, sim/decide/safety.py), records how far the vehicle is outside the
planner's own forecast discs at that moment (cells; negative: inside one),
its speed and the follower's commanded speed, whether the timed plan holds a
wait, the tracked body's speed, and whether the command held straight for the
shield's horizon at cruise (1.5 s) would enter a disc, and whether the shield's
nearest threat point is a tracked front (the forecast holds only the bodies). An evasion well outside every disc is
one the planner did not plan for: the shield's model (the commanded velocity
held over its horizon, sim/decide/safety.py) disagreeing with a plan that
turns or stops, not a forecast that missed the mover. Prints the table, and
writes it with its command to ``--out``::

    python -m benchmarks.evasion_probe --world convoy --seeds 1-20 --out docs/results/sipp_evasions.md

Exit status: 0 done, 2 bad input.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

import worlds
from benchmarks.common import bootstrap_interval, wilson
from benchmarks.runner.cli import Parser, command_line, parse_seeds, report
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.paths import write_text
from benchmarks.runner.provenance import git_commit, git_dirty
from sim.flight.version import FLIGHT_VERSION
from outputs import check_output_path
from planning.api import planner_class
from sim.flight import Flight, Mission
from sim.sensing.tracks import ThreatSet

__all__ = ["main", "probe"]

#: Gaps (cells outside the nearest disc) that the page's bins count.
BINS = ((-math.inf, 0.0, "inside a disc"), (0.0, 1.0, "within 1 cell of one"), (1.0, math.inf, "1 cell or more outside"),
        (math.inf, math.inf, "no mover forecast"))


#: Seconds the follower's command is held straight for the run-out column (the shield's horizon at cruise).
RUN_OUT = 1.5


def _gap(m: Mission, position: np.ndarray, command: np.ndarray, t: float) -> tuple[float, float, bool]:
    """(cells outside the nearest of the planner's forecast discs carried to ``t``, that body's speed m/s,
    whether the command (m/s) held straight for :data:`RUN_OUT` s enters a disc)."""
    fc, frame = m.planner.forecast, m.grid_frame
    if fc is None or not len(fc):
        return math.inf, math.nan, False
    rc = np.array([(position[1] - frame.origin[1]) / frame.cell - 0.5, (position[0] - frame.origin[0]) / frame.cell - 0.5])
    vc = np.array([command[1], command[0]]) / frame.cell
    tau = np.linspace(0.0, RUN_OUT, 13)[:, None, None]
    centres = fc.centres[None] + fc.velocities[None] * (t - fc.t + tau)
    gaps = np.hypot(*np.moveaxis(centres - (rc + vc * tau[..., 0:1]), -1, 0)) - fc.radii[None]
    i = int(np.argmin(gaps[0]))
    return float(gaps[0, i]), float(np.hypot(*fc.velocities[i]) * frame.cell), bool((gaps[1:] < 0).any())


def _nearest_is_front(m: Mission, position: np.ndarray, t: float) -> bool:
    """Whether the shield's nearest threat point now is a tracked front (sim/sensing/tracker.py), not a
    tracked body's cell: the planner's forecast holds only the bodies."""
    shield, fronts = m.perception.shield, len(m.perception.tracker.points)
    if not len(shield.times):
        return False
    now = shield.points + shield.velocities * (t - shield.times)[:, None]
    return int(np.argmin(np.hypot(*(now - position[:2]).T))) < fronts


def probe(world: str, planner: str, seed: int, dropout: float = 0.1) -> tuple[list[dict], str]:
    """One flight's evasion starts (dicts of t, gap, speed, command, waiting, body_speed, runs_in, front,
    static) and its outcome: the arena's flight of the same seed and ``dropout``."""
    m = Mission(worlds.load(world), planner=planner, seed=seed, dropout=dropout)
    events = []
    try:
        flight = Flight(m)
        was = False
        none = ThreatSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
        while True:
            t0 = flight.k * flight.dt
            before = m.vehicle.read_state()
            asked = None if flight.setpoint is None else flight.setpoint.velocity.copy()
            if flight.step():
                break
            if flight.evading and not was:
                pos, vel = m.vehicle.read_state()
                command = flight.setpoint.velocity
                gap, body, runs_in = _gap(m, pos, command, flight.k * flight.dt)
                # The same check with no threat at all: a brake short of the static map, not a threat.
                static = asked is not None and m.safety.check(t0, *before, asked, none) is not None
                events.append(dict(t=flight.k * flight.dt, gap=gap, speed=float(np.hypot(*vel[:2])),
                                   command=float(np.hypot(*command[:2])), waiting=m.policy.hold is not None,
                                   body_speed=body, runs_in=runs_in, front=_nearest_is_front(m, pos, flight.k * flight.dt),
                                   static=static))
            was = flight.evading
        return events, flight.outcome
    finally:
        m.close()


def table(events: Sequence[dict], flights: int) -> str:
    """The evasions binned by the vehicle's gap to the forecast discs, with Wilson shares."""
    n = len(events)
    lines = [f"{n} evasions in {flights} flights.", "",
             "| where the vehicle was | evasions | share (Wilson 95 %) | speed, m/s (mean) | commanded, m/s (mean) "
             f"| holding a wait | the command held {RUN_OUT:g} s enters a disc | the shield's nearest threat a front "
             "| a brake short of the static map |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for lo, hi, name in BINS:
        g = [e for e in events if lo <= e["gap"] < hi or (name == "no mover forecast" and e["gap"] == math.inf)]
        p, a, b = wilson(len(g), n) if n else (math.nan,) * 3
        sp = np.mean([e["speed"] for e in g]) if g else math.nan
        cm = np.mean([e["command"] for e in g]) if g else math.nan
        lines.append(f"| {name} | {len(g)} | {100 * p:.0f} % [{100 * a:.0f}, {100 * b:.0f}] | {sp:.1f} | {cm:.1f} "
                     f"| {sum(e['waiting'] for e in g)} | {sum(e['runs_in'] for e in g)} | {sum(e['front'] for e in g)} "
                     f"| {sum(e['static'] for e in g)} |")
    if n:
        mean, lo, hi = bootstrap_interval([max(e["gap"], 0.0) + 1.0 for e in events if math.isfinite(e["gap"])],
                                          statistic="mean")
        lines += ["", f"Gap + 1 cell (a positive quantity; inside counts as 0): mean {mean:.2f} [{lo:.2f}, {hi:.2f}]."]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI (see the module docstring)."""
    ap = Parser(prog="python -m benchmarks.evasion_probe", description=__doc__.split("\n")[0])
    ap.add_argument("--world", default="convoy", help="world name or TOML path (default convoy)")
    ap.add_argument("--planner", default="sipp", help="a planner that reads the forecast (default sipp)")
    ap.add_argument("--seeds", default="1-20", help="scenario seeds: N, A-B or a,b,c (default 1-20)")
    ap.add_argument("--dropout", type=float, default=0.1, help="share of rays lost per scan (default 0.1, the arena's)")
    ap.add_argument("--out", help="also write the table with its command to this Markdown page")
    a = ap.parse_args(argv)
    try:
        out = check_output_path(a.out, "--out") if a.out else None
        if not planner_class(a.planner).reads_forecast:
            raise ValueError(f"--planner {a.planner!r} reads no forecast: nothing to probe against")
        seeds = parse_seeds(a.seeds)
        if not 0.0 <= a.dropout < 1.0:
            raise ValueError(f"--dropout must be a fraction in [0, 1), got {a.dropout!r}")
        worlds.load(a.world)  # a bad world fails here, before any flight
        events, outcomes = [], []
        for s in seeds:
            ev, outcome = probe(a.world, a.planner, s, a.dropout)
            events += ev
            outcomes.append(outcome)
        text = table(events, len(seeds))
        print(text)
        if out is not None:
            arrived = sum(o == "arrived" for o in outcomes)
            write_text(out, "\n".join([f"# Evasions of {a.planner} on {Path(a.world).stem}, against its forecast", "",
                                       f"Generated by `python -m {command_line('benchmarks.evasion_probe', argv)}`; "
                                       f"{arrived} of {len(seeds)} flights arrived (dropout {a.dropout:g}); commit "
                                       f"`{git_commit()}`{' (with uncommitted edits)' if git_dirty() else ''}, "
                                       f"flight version {FLIGHT_VERSION}.", "", __doc__.split("\n\n")[1].split(" Prints the table")[0], "",
                                       text, ""]), "--out")
    except (RunnerError, ValueError, OSError) as err:
        return report(err)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
