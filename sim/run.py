"""The front door: ``python -m sim.run --world battlefield``.

Flies a world closed-loop (sense -> plan -> follow), writes the video
``videos/<world>.mp4`` and the flight log ``videos/<world>.json``, and ends
with a short summary. ``--seed`` draws one scenario from the world's
``[scenario]`` ranges (and seeds the planner and the sensor); ``--nominal``
flies the file's values. ``--replay LOG.json`` flies a logged flight again.
``--planner`` takes a registered name or ``package.module:Class`` from
``PYTHONPATH``; ``--planner NAME --help-planner`` prints what the planner
declares (kind, parameters with types, ranges and defaults) and exits.

A planner that fails mid-flight (it raises, SystemExit and KeyboardInterrupt
included, or answers with a path outside the protocol) ends the flight as
outcome "error": the vehicle brakes to a hover, the log is written as for
any flight, and the summary's first line names the planner and what it
raised. ``--replan-limit`` abandons a replan still running after that many
wall seconds (the plan flown, or a hover, holds meanwhile).

Exit status: 0 arrived; 1 the mission failed (collision or timeout); 2 bad
input (flags, world, planner name; nothing flown) or a log that could not be
written; 3 the planner failed (outcome "error"; or its constructor failed:
one line on stderr, nothing flown, no log).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from planning.api import known_names, planner_class
from outputs.files import atomic_write_text, check_output_path
from sim.decide.planner_guard import PlannerFault
from sim.flight import Mission, MissionResult
from sim.world.vehicle import CONTROL_HZ
from worlds import WorldError, available, load, loads
from worlds.spec import MAX_TIME

if TYPE_CHECKING:
    from tqdm import tqdm

#: Wall seconds between redraws of the bar on a stream that is not a terminal.
PLAIN_INTERVAL = 10.0


class Progress:
    """A tqdm bar on stderr of the simulated seconds flown out of the limit.

    Called as ``progress(t, limit)`` by :meth:`Mission.run`. On a stream that
    is not a terminal (a CI log) it redraws at most every
    :data:`PLAIN_INTERVAL` wall seconds, so a log gets a few lines, not thousands.
    """

    def __init__(self, label: str, stream: TextIO | None = None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.bar: tqdm | None = None

    def __call__(self, t: float, limit: float) -> None:
        if self.bar is None:
            from tqdm import tqdm  # here: a --quiet flight never pays for the import

            tty = _is_tty(self.stream)
            self.bar = tqdm(total=float(limit), desc=self.label, file=self.stream, ascii=not tty,
                            mininterval=0.2 if tty else PLAIN_INTERVAL, dynamic_ncols=True,
                            bar_format="{desc} |{bar}| {n:5.1f}/{total:g} s sim, {elapsed} wall")
        self.bar.update(min(float(t), self.bar.total) - self.bar.n)

    def done(self) -> None:
        """Draw the final state and end the line."""
        if self.bar is not None:
            self.bar.close()


def _is_tty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        # One line and exit 2, like every other bad input.
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = _Parser(prog="python -m sim.run", description=__doc__.splitlines()[0])
    ap.add_argument("--world", default=None, help=f"a shipped world ({', '.join(available())}) or a TOML path "
                                                   "(default battlefield)")
    ap.add_argument("--planner", default=None, help=f"planner (default: the world's): {', '.join(known_names())}, "
                                                     "or package.module:Class from PYTHONPATH")
    ap.add_argument("--help-planner", action="store_true",
                    help="print the planner's facts and parameters (with --planner; alone: list the planners) and exit")
    ap.add_argument("--seed", default=None, help="scenario seed, a non-negative integer: draws the world's random "
                                                 "parts and seeds the planner and sensor (default: the world's)")
    ap.add_argument("--nominal", action="store_true", help="fly the world file's values (no scenario draw)")
    ap.add_argument("--replay", type=Path, default=None, help="fly the flight of this JSON log again")
    ap.add_argument("--record", type=Path, default=None, help="MP4 path (default videos/<world>.mp4)")
    ap.add_argument("--log", type=Path, default=None, help="JSON log path (default: beside the video)")
    ap.add_argument("--no-video", action="store_true", help="fly headless, write only the log")
    ap.add_argument("--max-time", default=None, help=f"time limit, simulated seconds in (0, {MAX_TIME:g}] "
                                                     "(default: the world's)")
    ap.add_argument("--dropout", default=None, help="fraction of sensor rays lost per scan, in [0, 1)")
    ap.add_argument("--replan-budget", default=None,
                    help="wall seconds a replan may iterate, in (0, 60]; the rest of its iterations are skipped "
                         "and the replan is logged cut (default: none, every iteration runs)")
    ap.add_argument("--replan-limit", default=None,
                    help="wall seconds after which a replan still running is abandoned, in (0, 3600]; the plan "
                         "flown (or a hover) holds and the planner is not called again until it returns "
                         "(default: the world's [mission] replan_limit, 30 s)")
    ap.add_argument("--camera", default="chase", choices=("chase", "overview"), help="3-D view of the video")
    ap.add_argument("--fps", default="24", help=f"video frames per simulated second (1-{CONTROL_HZ})")
    ap.add_argument("--size", default="640x480", help="3-D view size WxH in pixels (the map panel is HxH beside it)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


def _integer(flag: str, text: str | None, lo: int, hi: int) -> int | None:
    if text is None:
        return None
    try:
        v = int(text)
    except ValueError:
        raise ValueError(f"{flag} must be an integer in [{lo}, {hi}], got {text!r}") from None
    if not lo <= v <= hi:
        raise ValueError(f"{flag} must be an integer in [{lo}, {hi}], got {v}")
    return v


def _real(flag: str, text: str | None, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> float | None:
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    ok = v == v and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        span = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ValueError(f"{flag} must be a number in {span}, got {text!r}")
    return v


def _read_log(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"--replay {path}: not a readable JSON flight log ({e})") from None
    need = ("world_text", "world_source", "inputs", "scenario", "result", "max_time")
    if not isinstance(data, dict) or any(k not in data for k in need):
        raise ValueError(f"--replay {path}: not a flight log of sim.run with replay data "
                         f"(needs {', '.join(need)}); logs written before replay existed cannot be replayed")
    return data


def _missions_args(a: argparse.Namespace) -> tuple[Any, dict[str, Any], float | None, str, dict | None]:
    """(spec, Mission keyword arguments, max_time, world text, replayed log) from the flags."""
    if a.replay is not None:
        given = [f for f, v in (("--world", a.world), ("--planner", a.planner), ("--seed", a.seed),
                                ("--dropout", a.dropout), ("--max-time", a.max_time),
                                ("--replan-budget", a.replan_budget), ("--replan-limit", a.replan_limit))
                 if v is not None]
        if a.nominal:
            given.append("--nominal")
        if given:
            raise ValueError(f"--replay takes the world, planner, seed and settings from the log; drop {', '.join(given)}")
        old = _read_log(a.replay)
        spec = loads(old["world_text"], source=old["world_source"])
        inp = old["inputs"]
        kw = dict(planner=inp["planner"], seed=inp["seed"], dropout=inp["dropout"],
                  iterations=inp["iterations"], nominal=inp["nominal"], replan_budget=inp.get("replan_budget"),
                  replan_limit=inp.get("replan_limit"))
        return spec, kw, old["max_time"], old["world_text"], old
    spec = load(a.world or "battlefield")
    text = Path(spec.source).read_text(encoding="utf-8")
    if a.planner is not None:
        planner_class(a.planner)  # an unknown name or a reference that does not import: one line, exit 2
    kw = dict(planner=a.planner, seed=_integer("--seed", a.seed, 0, 2**63 - 1),
              dropout=_real("--dropout", a.dropout, 0.0, 1.0, hi_open=True), nominal=a.nominal,
              replan_budget=_real("--replan-budget", a.replan_budget, 0.0, 60.0, lo_open=True),
              replan_limit=_real("--replan-limit", a.replan_limit, 0.0, 3600.0, lo_open=True))
    return spec, kw, _real("--max-time", a.max_time, 0.0, MAX_TIME, lo_open=True), text, None


def help_planner(name: str | None) -> str:
    """What ``--help-planner`` prints: one planner's declaration, or every registered planner in a line."""
    if name is not None:
        return planner_class(name).describe()
    lines = []
    for key in known_names():
        cls = planner_class(key)
        kind = "one-shot" if cls.one_shot else "iterative"
        lines.append(f"{key:<12} {cls.label:<12} {kind:<10} {len(cls.parameters)} parameters")
    return "\n".join(lines + ["details: --planner NAME --help-planner"])


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    if a.help_planner:
        try:
            print(help_planner(a.planner))
        except ValueError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        return 0
    try:
        spec, kw, max_time, text, old = _missions_args(a)
        fps = _integer("--fps", a.fps, 1, CONTROL_HZ)
        size = _size(a.size)
        video, log_path = _outputs(a, spec.name, replaying=old is not None)
        if not a.quiet:
            # Building the world and loading the planner's numba kernels takes
            # seconds (and a first run compiles them): say so instead of sitting silent.
            print(f"preparing {spec.name} (scene, sensor, planner kernels)...", file=sys.stderr, flush=True)
        mission = Mission(spec, record=video, fps=fps, size=size, camera=a.camera, **kw)
    except PlannerFault as fault:  # its import or constructor failed: nothing flown
        print(f"error: {fault}", file=sys.stderr)
        return 3
    except (WorldError, ValueError, OSError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    bar = None if a.quiet else Progress(f"{mission.spec.name}/{mission.planner_name}")
    with mission:
        if old is not None and json.loads(json.dumps(mission.meta["scenario"])) != old["scenario"]:
            print("error: --replay: this version of the project draws a different scenario from the logged "
                  "seed; the log cannot be flown again as it was", file=sys.stderr)
            return 2
        result, log = mission.run(max_time, progress=bar)
    if bar is not None:
        bar.done()
    meta = mission.meta | {"world_source": spec.source, "world_text": text,
                           "max_time": max_time if max_time is not None else mission.spec.mission.time_limit}
    if log_path is not None:
        try:
            atomic_write_text(log_path, json.dumps(log.to_json(result, meta)), what="--log")
        except (ValueError, OSError) as err:
            # The flight is done: say so, and where the log could not go.
            print(result.summary())
            print(f"error: the log could not be written: {err}", file=sys.stderr)
            return 2
    print(result.summary())
    where = [f"video {video} ({result.frames} frames)"] if video is not None else []
    where += [f"log {log_path}"] if log_path is not None else []
    if where:
        print("  " + ", ".join(where))
    if old is not None:
        print(_replay_verdict(old["result"], result))
    return exit_status(result)


def exit_status(result: MissionResult) -> int:
    """0 arrived, 3 the planner failed (outcome "error"), 1 any other failed mission."""
    return 0 if result.arrived else 3 if result.outcome == "error" else 1


def _size(text: str) -> tuple[int, int]:
    """(width, height) pixels from ``--size`` text like "640x480"."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size must look like 640x480, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ValueError(f"--size must be between 16x16 and 4096x4096 pixels, got {text!r}")
    return w, h


def _outputs(a: argparse.Namespace, world: str, replaying: bool) -> tuple[Path | None, Path | None]:
    """(video path or None, log path or None), checked before anything is flown."""
    if a.no_video and a.record is not None:
        raise ValueError("--record and --no-video contradict each other; give one")
    video = None
    if not a.no_video and not (replaying and a.record is None):
        video = check_output_path(a.record or Path("videos") / f"{world}.mp4", "--record")
    log_path = a.log
    if log_path is None and not replaying:
        log_path = video.with_suffix(".json") if video else Path("videos") / f"{world}.json"
    if log_path is not None:
        log_path = check_output_path(log_path, "--log")
        if video is not None and log_path.resolve() == video.resolve():
            raise ValueError(f"--log and --record name the same file {log_path}")
    return video, log_path


def _replay_verdict(was: dict[str, Any], result: MissionResult) -> str:
    """One line: does the flight flown again match the logged one?"""
    same = (was["outcome"] == result.outcome and abs(was["flight_time"] - result.flight_time) < 1e-9
            and abs(was["distance"] - result.distance) < 1e-6)
    return (f"  replay {'matches' if same else 'DIFFERS FROM'} the log: {was['outcome']}, "
            f"{was['flight_time']:.3f} s, {was['distance']:.3f} m logged; {result.outcome}, "
            f"{result.flight_time:.3f} s, {result.distance:.3f} m now")


if __name__ == "__main__":
    raise SystemExit(main())
