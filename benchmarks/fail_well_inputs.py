"""How ``python -m sim.run`` fails on bad inputs, bad outputs and signals: one Markdown table.

``python -m benchmarks.fail_well_inputs`` runs every case below as a
subprocess in a temporary folder (edited replay logs, world files with bad
numbers, outputs that name inputs or cannot be written, SIGINT and SIGTERM
at several moments, stdout on /dev/full) and writes
docs/results/fail_well_inputs.md: per case, the command, the exit status,
the last line printed on stderr and what was kept on disk. It writes
nothing else outside the temporary folder; the results page's path is
checked before any case runs. ``--only NAME`` runs the cases whose name
holds NAME; ``--out PATH`` writes the page elsewhere.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from outputs.files import atomic_write_text, check_output_path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "fail_well_inputs.md"
STATIC = ROOT / "worlds" / "static.toml"
#: Wall seconds one case may take before it is killed (a hang is a finding, not a wait).
CASE_TIMEOUT = 240
#: A flight short enough to be cheap, long enough to be signalled.
FLY = ["--world", "static", "--seed", "3", "--size", "160x128"]


@dataclass
class Case:
    """One run of sim.run: ``argv`` (``{tmp}`` is the case's folder), a ``prepare(tmp)`` that writes its
    inputs, and optionally a signal sent to its process group once ``after`` appears on stderr."""

    name: str
    argv: list[str]
    prepare: Callable[[Path], None] = lambda tmp: None
    sig: int | None = None
    after: str = ""
    times: int = 1
    stdout: str = ""  # a path for stdout ("" : a pipe)
    expect: tuple[int, ...] = (2,)


@dataclass
class Outcome:
    case: Case
    status: int | str
    line: str
    kept: str
    ok: bool = False


# -- inputs the cases prepare ------------------------------------------------------------------
def _log(tmp: Path) -> Path:
    """A log of one second of the static world, written by sim.run itself (cached per run)."""
    base = tmp.parent / "base.json"
    if not base.exists():
        subprocess.run([sys.executable, "-m", "sim.run", "--world", "static", "--seed", "3", "--no-video", "--quiet",
                        "--log", str(base), "--max-time", "1"], cwd=ROOT, capture_output=True, timeout=CASE_TIMEOUT,
                       check=False)
    return base


def _edit_log(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def prepare(tmp: Path) -> None:
        data = json.loads(_log(tmp).read_text())
        edit(data)
        (tmp / "log.json").write_text(json.dumps(data))
    return prepare


def _set(path: str, value: object) -> Callable[[dict], None]:
    def edit(data: dict) -> None:
        *head, last = path.split(".")
        for k in head:
            data = data[k]
        data[last] = value
    return edit


def _drop(path: str) -> Callable[[dict], None]:
    def edit(data: dict) -> None:
        *head, last = path.split(".")
        for k in head:
            data = data[k]
        del data[last]
    return edit


def _world_text(edit: Callable[[str], str]) -> Callable[[dict], None]:
    def change(data: dict) -> None:
        data["world_text"] = edit(data["world_text"])
    return change


def _rehashed(edit: Callable[[str], str]) -> Callable[[dict], None]:
    """Edit the world text and log its new hash, as a forger would."""
    def change(data: dict) -> None:
        data["world_text"] = edit(data["world_text"])
        data["world_sha256"] = hashlib.sha256(data["world_text"].encode()).hexdigest()
    return change


def _world(extra: str = "", replace: tuple[str, str] = ("", ""), prefix: bytes = b"") -> Callable[[Path], None]:
    def prepare(tmp: Path) -> None:
        text = STATIC.read_text(encoding="utf-8")
        if replace[0]:
            text = text.replace(*replace)
        (tmp / "w.toml").write_bytes(prefix + (text + extra).encode())
    return prepare


def _both(*steps: Callable[[Path], None]) -> Callable[[Path], None]:
    def prepare(tmp: Path) -> None:
        for step in steps:
            step(tmp)
    return prepare


def _old_video(tmp: Path) -> None:
    (tmp / "v.mp4").write_bytes(b"an earlier video")
    (tmp / "v.json").write_text("an earlier log")


def _symlink_to_world(tmp: Path) -> None:
    _world()(tmp)
    (tmp / "link.json").symlink_to(tmp / "w.toml")


def _plain_file(name: str) -> Callable[[Path], None]:
    def prepare(tmp: Path) -> None:
        (tmp / name).write_text("not a folder")
    return prepare


def _missile(speed: str) -> str:
    return f"\n[[missile]]\nname = \"m\"\nradius = 1.0\nspeed = {speed}\npath = [[5.0, 8.0], [15.0, 8.0]]\n"


def _file(name: str, text: str) -> Callable[[Path], None]:
    def prepare(tmp: Path) -> None:
        (tmp / name).write_text(text)
    return prepare


#: How the log cases run sim.run.
REPLAY = ["--replay", "{tmp}/log.json", "--log", "{tmp}/again.json"]
#: How the world-file cases run it.
WORLD = ["--world", "{tmp}/w.toml", "--no-video", "--log", "{tmp}/out.json", "--max-time", "1"]


def cases() -> list[Case]:
    """Every case, in the table's order."""
    return _log_cases() + _more_log_cases() + _world_cases() + _output_cases() + _signal_cases()


def _log_cases() -> list[Case]:
    """Edited replay logs: the issue's findings."""
    replay = REPLAY
    return [
        Case("log: inputs.iterations = 10**9", replay, _edit_log(_set("inputs.iterations", 10**9))),
        Case("log: max_time = 1e9", replay, _edit_log(_set("max_time", 1e9))),
        Case("log: max_time = \"5\"", replay, _edit_log(_set("max_time", "5"))),
        Case("log: max_time = NaN", replay, _edit_log(_set("max_time", float("nan")))),
        Case("log: inputs.planner missing", replay, _edit_log(_drop("inputs.planner"))),
        Case("log: result.flight_time missing", replay, _edit_log(_drop("result.flight_time"))),
        Case("log: inputs is a list", replay, _edit_log(_set("inputs", [1, 2]))),
        Case("log: world_text is an int", replay, _edit_log(_set("world_text", 5))),
        Case("log: planner \"this:X\" (no --allow-import)", replay, _edit_log(_set("inputs.planner", "this:X"))),
        Case("log: planner \"this:X\" with --allow-import", replay + ["--allow-import", "--no-video"],
             _edit_log(_set("inputs.planner", "this:X"))),
        Case("log: world_text edited", replay, _edit_log(_world_text(lambda t: t.replace("seed = 1", "seed = 2")))),
        Case("log: seed edited", replay, _edit_log(_set("inputs.seed", 4))),
    ]


def _more_log_cases() -> list[Case]:
    """Edited replay logs: more of the same kind."""
    replay = REPLAY
    return [
        Case("log: result is a string", replay, _edit_log(_set("result", "arrived"))),
        Case("log: scenario missing", replay, _edit_log(_drop("scenario"))),
        Case("log: negative dropout", replay, _edit_log(_set("inputs.dropout", -0.1))),
        Case("log: seed as float", replay, _edit_log(_set("inputs.seed", 3.0))),
        Case("log: seed 2**70", replay, _edit_log(_set("inputs.seed", 2**70))),
        Case("log: huge world_text (5 MB, hash updated)", replay,
             _edit_log(_rehashed(lambda t: t + "#" + "x" * 5_000_000))),
        Case("log: not JSON", replay, _file("log.json", "{ not json")),
        Case("log: a directory", ["--replay", "{tmp}", "--log", "{tmp}/again.json"]),
        Case("log: of a different world name", replay, _edit_log(_set("result.world", "battlefield"))),
        Case("log: old, no hash, world edited", replay,
             _edit_log(lambda d: (_drop("world_sha256")(d),
                                  _world_text(lambda t: t.replace("start = [0.5, 0.5]", "start = [0.5, 1.5]"))(d)))),
        Case("log: old, no hash, unchanged", replay + ["--quiet"], _edit_log(_drop("world_sha256")), expect=(1,)),
        Case("log: replan_budget 1e6", replay, _edit_log(_set("inputs.replan_budget", 1e6))),
        Case("log: outcome \"won\"", replay, _edit_log(_set("result.outcome", "won"))),
        Case("log: nested 100000 deep", replay, _file("log.json", "[" * 100000 + "]" * 100000)),
        Case("log: unchanged (control)", replay + ["--quiet"], _edit_log(lambda d: None), expect=(1,)),
    ]


def _world_cases() -> list[Case]:
    """World files with bad numbers and shapes."""
    world = WORLD
    nested = "\n[planner.params]\nx = " + "[" * 500 + "]" * 500 + "\n"
    return [
        Case("world: missile at 1e300 m/s", world, _world(_missile("1e300"))),
        Case("world: missile 300 m/s x speed_scale 2", world,
             _world(_missile("300.0"), ("start_jitter = 1.0", "start_jitter = 1.0\nspeed_scale = [1.0, 2.0]"))),
        Case("world: max_accel 1e6", world, _world(replace=("max_accel = 3.0", "max_accel = 1e6"))),
        Case("world: cruise_speed nan", world, _world(replace=("cruise_speed = 2.0", "cruise_speed = nan"))),
        Case("world: time_limit 1e9", world, _world(replace=("time_limit = 60.0", "time_limit = 1e9"))),
        Case("world: seed -1", world, _world(replace=("seed = 1", "seed = -1"))),
        Case("world: 500-deep nested array", world, _world(nested)),
        Case("world: 500-deep dotted key", world, _world("\n[planner.params]\n" + "a." * 500 + "a = 1\n")),
        Case("world: UTF-8 BOM (accepted)", world, _world(prefix=b"\xef\xbb\xbf"), expect=(1,)),
        Case("world: goal_tolerance beyond the goal", world,
             _world(replace=("seed = 1", "seed = 1\ngoal_tolerance = 40.0"))),
    ]


def _output_cases() -> list[Case]:
    """Outputs that name an input or cannot be written."""
    return [
        Case("--log equal to --world", ["--world", "{tmp}/w.toml", "--no-video", "--log", "{tmp}/w.toml"], _world()),
        Case("--log a symlink to --world", ["--world", "{tmp}/w.toml", "--no-video", "--log", "{tmp}/link.json"],
             _symlink_to_world),
        Case("--record equal to --world", ["--world", "{tmp}/w.toml", "--record", "{tmp}/w.toml"], _world()),
        Case("--log equal to --replay", ["--replay", "{tmp}/log.json", "--log", "{tmp}/log.json"],
             _edit_log(lambda d: None)),
        Case("--record equal to --log", FLY + ["--record", "{tmp}/v.mp4", "--log", "{tmp}/v.mp4"]),
        Case("--log in a folder that does not exist (made)", FLY + ["--no-video", "--quiet", "--max-time", "1",
                                                                    "--log", "{tmp}/new/dir/v.json"], expect=(1,)),
        Case("--log under a plain file", FLY + ["--no-video", "--log", "{tmp}/file/v.json"], _plain_file("file")),
        Case("--log a device (/dev/null)", FLY + ["--no-video", "--log", "/dev/null"]),
        Case("--log a folder", FLY + ["--no-video", "--log", "{tmp}"]),
    ]


def _signal_cases() -> list[Case]:
    """Signals at several moments, and stdout on /dev/full."""
    return [
        Case("SIGINT during the set-up", FLY + ["--no-video", "--log", "{tmp}/v.json"], sig=signal.SIGINT,
             after="preparing", expect=(130,)),
        Case("SIGINT once the render processes report in", FLY + ["--record", "{tmp}/v.mp4"], _old_video,
             sig=signal.SIGINT, after="EGL device", expect=(130,)),
        Case("SIGINT during the flight, over an old video", FLY + ["--record", "{tmp}/v.mp4", "--max-time", "30"],
             _old_video, sig=signal.SIGINT, after="s sim", expect=(130,)),
        Case("SIGINT twice in a row", FLY + ["--record", "{tmp}/v.mp4", "--max-time", "30"], _old_video,
             sig=signal.SIGINT, after="s sim", times=2, expect=(130,)),
        Case("SIGTERM during the flight", FLY + ["--record", "{tmp}/v.mp4", "--max-time", "30"], _old_video,
             sig=signal.SIGTERM, after="s sim", expect=(143,)),
        Case("SIGINT during a replay (no --log)", ["--replay", "{tmp}/log.json"], _edit_log(_set("max_time", 30.0)),
             sig=signal.SIGINT, after="s sim", expect=(130,)),
        # -- stdout
        Case("stdout on /dev/full", FLY + ["--no-video", "--quiet", "--max-time", "1", "--log", "{tmp}/v.json"],
             stdout="/dev/full", expect=(74,)),
        Case("stdout on /dev/full, --help-planner", ["--help-planner"], stdout="/dev/full", expect=(74,)),
    ]


# -- running one case --------------------------------------------------------------------------
def _argv(case: Case, tmp: Path) -> list[str]:
    return [a.replace("{tmp}", str(tmp)) for a in case.argv]


def run_case(case: Case, tmp: Path) -> Outcome:
    """Run ``case`` in its folder ``tmp``; what it returned, printed and left."""
    tmp.mkdir(parents=True, exist_ok=True)
    case.prepare(tmp)
    before = _listing(tmp)
    argv = [sys.executable, "-m", "sim.run"] + _argv(case, tmp)
    stdout = open(case.stdout, "w") if case.stdout else subprocess.DEVNULL  # noqa: SIM115 - closed below
    try:
        p = subprocess.Popen(argv, cwd=tmp, stdout=stdout, stderr=subprocess.PIPE, start_new_session=True,
                             env=os.environ | {"PYTHONPATH": str(ROOT)})
        err = _wait(p, case)
    finally:
        if case.stdout:
            stdout.close()
    lines = [x for x in err.replace("\r", "\n").splitlines() if x.strip() and not x.startswith(
        ("pybullet build time", "EGL device", "argv[0]", "ven = ", "Destroy EGL"))]
    # The page names no machine's folders: the temporary one and the checkout.
    line = (lines[-1] if lines else "").replace(str(tmp), "{tmp}").replace(str(ROOT), "{project}")
    if "Traceback" in err:  # the table says so: the traceback's last line
        tail = [x for x in err[err.rfind("Traceback"):].splitlines() if x.strip() and not x.startswith(" ")]
        line += f" [TRACEBACK: {tail[-1] if tail else '?'}]"
    status: int | str = p.returncode if p.returncode is not None else "killed (hang)"
    return Outcome(case, status, line, _kept(tmp, before), ok=status in case.expect and "Traceback" not in err)


def _wait(p: subprocess.Popen, case: Case) -> str:
    seen = b""
    deadline = time.monotonic() + CASE_TIMEOUT
    try:
        if case.sig is not None:
            while case.after.encode() not in seen and time.monotonic() < deadline:
                chunk = os.read(p.stderr.fileno(), 4096)
                if not chunk:
                    break
                seen += chunk
            if p.poll() is None:
                for _ in range(case.times):
                    os.killpg(p.pid, case.sig)
                    time.sleep(0.05)
        rest = p.communicate(timeout=max(1.0, deadline - time.monotonic()))[1]
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        rest = p.communicate()[1]
    return (seen + rest).decode(errors="replace")


def _listing(tmp: Path) -> dict[str, bytes]:
    out = {}
    for path in sorted(tmp.rglob("*")):
        if path.is_file() and not path.is_symlink():
            out[str(path.relative_to(tmp))] = path.read_bytes()[:64] + str(path.stat().st_size).encode()
    return out


def _kept(tmp: Path, before: dict[str, bytes]) -> str:
    """What is on disk after the case, against before: unchanged, new, changed, gone."""
    after = _listing(tmp)
    parts = []
    for name in sorted(set(before) | set(after)):
        if name not in after:
            parts.append(f"{name} gone")
        elif name not in before:
            parts.append(f"{name} new ({_describe(tmp / name)})")
        elif before[name] != after[name]:
            parts.append(f"{name} CHANGED")
        else:
            parts.append(f"{name} kept")
    return "; ".join(parts) or "nothing"


def _describe(path: Path) -> str:
    if path.suffix == ".json":
        try:
            return "outcome " + json.loads(path.read_text())["result"]["outcome"]
        except (ValueError, KeyError, TypeError):
            return f"{path.stat().st_size} bytes"
    return f"{path.stat().st_size:,} bytes"


# -- the page ----------------------------------------------------------------------------------
def _cell(text: str) -> str:
    text = text.replace("|", "\\|").replace("\n", " ")
    return text if len(text) <= 300 else text[:240] + " ... " + text[-50:]


def page(outcomes: list[Outcome]) -> str:
    rows = ["| case | command | exit status | the line printed | what was kept on disk |", "|---|---|---|---|---|"]
    for o in outcomes:
        cmd = "python -m sim.run " + " ".join(shlex.quote(a) for a in o.case.argv)
        if o.case.sig is not None:
            cmd += f" (then {signal.Signals(o.case.sig).name} x{o.case.times} after \"{o.case.after}\")"
        if o.case.stdout:
            cmd += f" > {o.case.stdout}"
        mark = "" if o.ok else " (UNEXPECTED)"
        rows.append(f"| {_cell(o.case.name)} | `{_cell(cmd)}` | {o.status}{mark} | {_cell(o.line)} | {_cell(o.kept)} |")
    ok = sum(o.ok for o in outcomes)
    return "\n".join([
        "# How sim.run fails: bad inputs, bad outputs, signals",
        "",
        "Written by `python -m benchmarks.fail_well_inputs` (issue 28, \"a flight that fails well\"). Each case ran",
        "`python -m sim.run` in a fresh temporary folder (`{tmp}`; `{project}` is the checkout); the log cases edit a log that sim.run wrote for",
        "one second of the static world (seed 3). Exit statuses (sim/run.py, docs/flight.md): 0 arrived, 1 collision",
        "or timeout, 2 bad input or a refused output, 3 planner error, 74 stdout unwritable, 130 SIGINT, 143 SIGTERM.",
        "\"The line printed\" is the last line on stderr (the progress bar and PyBullet's banners left out);",
        "\"kept\" compares the folder after the run with before it.",
        "",
        f"{ok} of {len(outcomes)} cases ended as expected, without a traceback.",
        "",
        *rows,
        "",
    ])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.fail_well_inputs", description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT, help="the results page (default docs/results/fail_well_inputs.md)")
    ap.add_argument("--only", default="", help="run only the cases whose name holds this text")
    a = ap.parse_args(argv)
    try:
        out = check_output_path(a.out, "--out")
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    chosen = [c for c in cases() if a.only in c.name]
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="fail_well_") as tmp:
        for i, case in enumerate(chosen):
            o = run_case(case, Path(tmp) / f"case{i:02d}")
            print(f"{'ok ' if o.ok else 'BAD'} {o.status!s:>4} {case.name}: {o.line[:120]}", flush=True)
            outcomes.append(o)
    atomic_write_text(out, page(outcomes), what="--out")
    print(f"wrote {out}")
    return 0 if all(o.ok for o in outcomes) else 1


if __name__ == "__main__":
    raise SystemExit(main())
