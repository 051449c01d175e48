"""Each way a planner can misbehave, flown by ``python -m sim.run`` (and one arena), in a table.

::

    python -m benchmarks.fail_well_planners                      # writes docs/results/fail_well_planners.md
    python -m benchmarks.fail_well_planners --out /tmp/page.md --only NanPath Hangs

Every case is one planner of benchmarks/faulty_planners.py flown in the
static world by a ``python -m sim.run`` subprocess (the arena case: one
``python -m benchmarks.arena`` with a well-behaved planner beside two
failing ones). The page lists, per case, the command, its exit status, the
line it printed (the summary's first line, or stderr's last) and what it
left on disk (the flight log and its outcome; the arena's rows). Logs and
databases go to a temporary folder, removed at the end: the page is the
only file written, and its path is checked before anything runs.

Prints one line (the page and the cases run) and exits 0; 2 for bad input.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from benchmarks.runner.cli import Parser
from benchmarks.runner.errors import RunnerError
from outputs.files import atomic_write_text, check_output_path

__all__ = ["CASES", "Case", "main"]

DEFAULT_OUT = Path("docs/results/fail_well_planners.md")
#: Wall seconds a case may take before it is killed (its status is then "killed").
CASE_TIMEOUT = 240
ROOT = Path(__file__).resolve().parents[1]
PREFIX = "benchmarks.faulty_planners:"
#: Flags of every flight: the static world, no video, the case's limits.
FLIGHT = ("--world", "static", "--no-video", "--quiet", "--seed", "1")
#: Simulated seconds of a flight unless its case says (a well-behaved one arrives in about 25).
MAX_TIME = ("--max-time", "40")
LIMIT = ("--replan-limit", "0.5")
#: What pybullet prints on loading, not the flight's.
NOISE = ("pybullet build", "argv[")


@dataclass(frozen=True)
class Case:
    """One misbehaviour: the planner class flown and the extra flags."""

    planner: str
    note: str
    extra: tuple[str, ...] = ()


CASES: tuple[Case, ...] = (
    Case("RaiseInIterate", "ValueError in iterate"),
    Case("RaiseInReset", "KeyError in reset"),
    Case("ExitInIterate", "SystemExit(0) in iterate"),
    Case("InterruptInIterate", "KeyboardInterrupt raised by the planner"),
    Case("NanPath", "a float path holding NaN"),
    Case("NegativeCells", "a path through (-1, -1)"),
    Case("ThreeColumns", "a (k, 3) path"),
    Case("FloatPath", "the right cells as floats + 0.4"),
    Case("EmptyPath", "a (0, 2) path instead of None"),
    Case("SleepsInIterate", "sleeps 3 s per iteration, limit 0.5 s", LIMIT),
    Case("SleepsInIterate", "sleeps 3 s per iteration, budget 1 s and no limit flag (the world's 30 s): "
         "the budget cannot cut a one-iteration replan", ("--replan-budget", "1", "--max-time", "3")),
    Case("ListPath", "a list of (row, col) tuples"),
    Case("NeverFinds", "best stays None (no path)", ("--max-time", "5")),
    Case("OutOfMemory", "MemoryError"),
    Case("Recurses", "RecursionError"),
    Case("WrongGridCells", "cells of a grid 4 times as large"),
    Case("HugeCells", "a cell at (2**40, 2**40)"),
    Case("HugePath", "more cells than the grid holds"),
    Case("MutatesGrid", "writes into the grid it was given"),
    Case("SleepsInReset", "sleeps 3 s in reset, limit 0.5 s", LIMIT),
    Case("SleepsInWarmUp", "sleeps 3 s in its warm-up, limit 0.5 s", LIMIT),
    Case("RaiseOnThirdReplan", "RuntimeError on the 3rd replan, mid-flight"),
    Case("GeneratorExitInIterate", "GeneratorExit"),
    Case("BoolPath", "a path of booleans"),
    Case("FlatPath", "the path flattened to (2k,)"),
    Case("ObjectPath", "an object array with None in it"),
    Case("Uint8Path", "uint8 cells"),
    Case("BadLength", "best_length NaN"),
    Case("NegativeLength", "best_length -1"),
    Case("BestIsText", "best set to a string"),
    Case("RaiseInWarmUp", "RuntimeError in its warm-up"),
    Case("ExitOneInWarmUp", "SystemExit(1) in its warm-up"),
    Case("ExitsInConstructor", "SystemExit(5) in its constructor"),
    Case("InterruptsInConstructor", "KeyboardInterrupt in its constructor"),
    Case("OwnBaseException", "a BaseException subclass of its own"),
    Case("DividesByZero", "ZeroDivisionError"),
    Case("StopsIteration", "StopIteration"),
    Case("AssertsFalse", "AssertionError"),
    Case("SleepsThenRaises", "sleeps past the limit, then raises", LIMIT),
    Case("Hangs", "never returns (sleeps in a loop), limit 0.5 s", LIMIT),
    Case("Spins", "never returns (a pure-Python busy loop), limit 0.5 s", LIMIT),
    Case("ExitsProcess", "os._exit(7): the process ends at once"),
    # Well-formed answers that are not plans (sim/decide/plan_check.py): logged invalid, never flown.
    Case("StraightLine", "the straight line to the goal, through the buildings"),
    Case("EveryFourthCell", "A*'s path with every fourth cell: it jumps"),
    Case("OffStart", "A*'s path from two cells on: not from the vehicle's cell"),
    Case("Halfway", "the first half of A*'s path: it ends short of the goal"),
    Case("GoalOnly", "only the goal cell"),
    Case("StraightEveryOther", "A*'s path and the straight line through the buildings, in turn"),
)


def _key_line(out: str, err: str) -> str:
    """The summary's first line, or the last line of stderr (an error), or of stdout."""
    lines = [x for x in out.splitlines() if x.startswith(("ARRIVED", "FAILED", "ERROR"))]
    if lines:
        return lines[0]
    for text in (err, out):
        said = [x for x in text.splitlines() if x.strip() and not x.startswith(NOISE)]
        if said:
            return said[-1]
    return "(nothing)"


def _run(cmd: list[str], env: dict[str, str]) -> tuple[str, str, str]:
    """(exit status, stdout, stderr) of ``cmd`` run from the project's root."""
    try:
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=CASE_TIMEOUT)
    except subprocess.TimeoutExpired as err:
        return f"killed after {CASE_TIMEOUT} s", str(err.stdout or ""), str(err.stderr or "")
    return str(done.returncode), done.stdout, done.stderr


def _flight(case: Case, tmp: Path, env: dict[str, str]) -> list[str]:
    log = tmp / f"{case.planner}-{len(case.extra)}.json"
    limit = () if "--max-time" in case.extra else MAX_TIME
    args = ["--planner", PREFIX + case.planner, *FLIGHT, *limit, *case.extra, "--log", str(log)]
    t0 = time.perf_counter()
    status, out, err = _run([sys.executable, "-m", "sim.run", *args], env)
    kept = "no log"
    if log.is_file():
        res = json.loads(log.read_text())["result"]
        kept = (f"log, outcome {res['outcome']}" + (f", {res['abandoned']} abandoned" if res.get("abandoned") else "")
                + (f", {res['invalid']} invalid plans" if res.get("invalid") else ""))
    shown = " ".join(a if a != str(log) else "LOG.json" for a in args)
    return [case.note, f"`python -m sim.run {shown}`", status, _key_line(out, err), kept,
            f"{time.perf_counter() - t0:.1f}"]


def _arena(tmp: Path, env: dict[str, str]) -> list[str]:
    db = tmp / "arena.csv"
    planners = ["astar", PREFIX + "ExitInIterate", PREFIX + "NanPath"]
    args = ["--worlds", "static", "--planners", *planners, "--seeds", "1,2", "--max-time", "40", "--executor",
            "inline", "--quiet", "--no-plot", "--out", str(db)]
    t0 = time.perf_counter()
    status, out, err = _run([sys.executable, "-m", "benchmarks.arena", *args], env)
    kept = "no rows"
    if db.is_file():
        rows = list(csv.DictReader(db.open()))
        kept = "; ".join(f"{r['planner'].removeprefix(PREFIX)} seed {r['seed']}: {r['outcome']}"
                         + (f" ({r['error']})" if r["error"] else "") for r in rows)
    line = (out.strip().splitlines() or err.strip().splitlines() or ["(nothing)"])[-1]
    shown = " ".join(a if a != str(db) else "OUT.csv" for a in args)
    return ["the arena: A* beside SystemExit(0) and a NaN path", f"`python -m benchmarks.arena {shown}`", status,
            line.replace(str(tmp), "TMP"), kept, f"{time.perf_counter() - t0:.1f}"]


def page(rows: Sequence[Sequence[str]]) -> str:
    """The Markdown page of the cases' rows."""
    head = ("# A flight that fails well: misbehaving planners\n\n"
            "Written by `python -m benchmarks.fail_well_planners` (issue 28). Each row flies one planner of "
            "`benchmarks/faulty_planners.py` with `python -m sim.run` in a subprocess (the last but one: the "
            "arena). Exit status: 0 arrived, 1 collision or timeout, 2 bad input, 3 the planner failed "
            "(outcome `error`, the log written). LOG.json and OUT.csv stood in a temporary folder.\n\n")
    cols = ("case", "command", "exit status", "the line printed", "kept on disk", "wall s")
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |")
    return head + "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the cases and write the page; 0 when written, 2 for bad input (one line on stderr)."""
    ap = Parser(prog="python -m benchmarks.fail_well_planners", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"the results page (default {DEFAULT_OUT})")
    ap.add_argument("--only", nargs="*", default=None, help="these planner classes only (and no arena)")
    try:
        a = ap.parse_args(argv)
        out = check_output_path(a.out, "--out")
        known = {c.planner for c in CASES}
        unknown = sorted(set(a.only or ()) - known)
        if unknown:
            raise ValueError(f"--only: no case {', '.join(unknown)}; the cases: {', '.join(sorted(known))}")
    except (RunnerError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    cases = [c for c in CASES if a.only is None or c.planner in a.only]
    with tempfile.TemporaryDirectory(prefix="fail_well_") as folder:
        tmp = Path(folder)
        rows = [[c.planner] + _flight(c, tmp, env) for c in cases]
        if a.only is None:
            rows.append(["arena"] + _arena(tmp, env))
    rows = [[f"`{r[0]}`: {r[1]}", *r[2:]] for r in rows]
    atomic_write_text(out, page(rows), what="--out")
    print(f"{len(rows)} cases in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
