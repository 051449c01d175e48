"""The front door: ``python -m sim.run --world battlefield``.

Flies a world closed-loop (sense -> plan -> follow), writes the video
``videos/<world>.mp4`` and the flight log ``videos/<world>.json``, and ends
with a short summary. ``--seed`` draws one scenario from the world's
``[scenario]`` ranges (and seeds the planner and the sensor); ``--nominal``
flies the file's values. ``--replay LOG.json`` flies a logged flight again;
the log is untrusted data: every field is checked as a world file's key is
(sim/flight/replay_log.py), its world text against its SHA-256, and a
planner it names as ``package.module:Class`` is imported only with
``--allow-import``. ``--planner`` takes a registered name or
``package.module:Class`` from ``PYTHONPATH``; ``--planner NAME
--help-planner`` prints what the planner declares (kind, parameters with
types, ranges and defaults) and exits.

No output overwrites an input: ``--log`` and ``--record`` (and the video's
partial file) may not name the world file, the replayed log or each other.
The video is written to ``NAME.partial.mp4`` and replaces ``NAME.mp4`` only
when the flight finished; an interrupted or failed flight leaves it partial,
beside the old video. Ctrl-C (SIGINT) or SIGTERM during the flight ends it
after the current control period: the log of the flight so far is written
beside the log path as ``NAME.partial.json`` (outcome ``interrupted``; an
earlier ``NAME.json`` is kept), one line on stderr says what was kept.
``--replan-limit`` abandons a replan still running after that many wall
seconds (the plan flown, or a hover, holds meanwhile). ``--wind``,
``--wind-direction``, ``--gust``, ``--sensor-noise``, ``--state-noise`` and
``--velocity-noise`` set the world's ``[faults]`` (each drawn from its own
stream of the seed); the log records the faults flown, and ``--replay``
flies them again.

Exit status:

- 0: arrived;
- 1: the mission failed (collision or timeout);
- 2: bad input or a refused output (one line on stderr, nothing flown), or
  the log or the video could not be written after the flight;
- 3: the planner failed (outcome ``error``: it raised, SystemExit and
  KeyboardInterrupt included, or answered with a path outside the protocol;
  the vehicle braked to a hover and the log is written), or its constructor
  failed (one line on stderr, nothing flown, no log);
- 74: standard output could not be written (one line on stderr; the log was
  written before);
- 130 (SIGINT) or 143 (SIGTERM), 128 + the signal: interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from planning.api import known_names, planner_class
from outputs.files import atomic_write_text, check_output_path
from sim.decide.planner_guard import PlannerFault
from sim.flight import Mission, MissionResult
from sim.flight.log import MissionLog
from sim.flight.replay_log import MAX_REPLAN_BUDGET, ReplayLog, read_replay_log, world_hash
from sim.flight.stop import Interrupted, StopRequest, exit_status
from sim.video.process import VideoProcessError, partial_path
from sim.world.vehicle import CONTROL_HZ
from worlds import WorldError, available, load, loads
from worlds.spec import MAX_TIME

from worlds.faults import with_faults
from worlds.keys import keys_of
from worlds.schema import LATENCY_MODES, MAX_LATENCY_SCALE, FaultSpec, MissionSpec

#: The longest ``--replan-limit`` (s): the world schema's bound of ``[mission] replan_limit``.
MAX_REPLAN_LIMIT: float = dict(keys_of(MissionSpec))["replan_limit"].maximum

#: The fault flags: (flag, its argparse destination, the [faults] keys it sets, what it is).
FAULT_FLAGS: tuple[tuple[str, str, tuple[str, ...], str], ...] = (
    ("--wind", "wind", ("wind_speed",), "mean wind speed, m/s"),
    ("--wind-direction", "wind_direction", ("wind_direction",), "direction the wind blows towards, degrees "
                                                                  "counter-clockwise from +x"),
    ("--gust", "gust", ("gust",), "standard deviation of the gusts about the mean wind, m/s each horizontal axis"),
    ("--sensor-noise", "sensor_noise", ("false_occupied", "false_free"), "chance per scan that an observed cell "
                                                                         "is reported the wrong way (both ways)"),
    ("--state-noise", "state_noise", ("position_noise", "velocity_noise"), "standard deviation of the noise on the "
                                                                           "state the planner and the follower read: "
                                                                           "m on the position, m/s on the velocity"),
    ("--velocity-noise", "velocity_noise", ("velocity_noise",), "the velocity's alone, m/s (after --state-noise)"),
)

if TYPE_CHECKING:
    from tqdm import tqdm

#: The exit status when standard output cannot be written (sysexits.h's EX_IOERR).
STDOUT_LOST = 74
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
    ap.add_argument("--replay", type=Path, default=None, help="fly the flight of this JSON log again (every field "
                                                              "checked first, like a world file)")
    ap.add_argument("--allow-import", action="store_true",
                    help="with --replay: allow a logged planner named package.module:Class (imports that module)")
    ap.add_argument("--record", type=Path, default=None, help="MP4 path (default videos/<world>.mp4)")
    ap.add_argument("--log", type=Path, default=None, help="JSON log path (default: beside the video)")
    ap.add_argument("--no-video", action="store_true", help="fly headless, write only the log")
    ap.add_argument("--max-time", default=None, help=f"time limit, simulated seconds in (0, {MAX_TIME:g}] "
                                                     "(default: the world's)")
    ap.add_argument("--dropout", default=None, help="fraction of sensor rays lost per scan, in [0, 1)")
    ap.add_argument("--replan-budget", default=None,
                    help=f"wall seconds a replan may iterate, in (0, {MAX_REPLAN_BUDGET:g}]; the rest of its iterations are skipped "
                         "and the replan is logged cut (default: none, every iteration runs)")
    ap.add_argument("--replan-limit", default=None,
                    help=f"wall seconds after which a replan still running is abandoned, in (0, {MAX_REPLAN_LIMIT:g}]; the plan "
                         "flown (or a hover) holds and the planner is not called again until it returns "
                         "(default: the world's [mission] replan_limit, 30 s)")
    ap.add_argument("--latency", default=None, choices=LATENCY_MODES,
                    help="when a replan's result is flown: none (simulated time waits for the planner), model "
                         "(after its modelled cost: the same on every machine), wall (after its measured time); "
                         "default: the world's [mission] latency")
    ap.add_argument("--latency-scale", default=None, help="factor on a replan's cost with --latency model or wall, "
                                                          f"in [0, {MAX_LATENCY_SCALE:g}] (default: the world's, 1)")
    for flag, dest, names, what in FAULT_FLAGS:
        k = dict(keys_of(FaultSpec))[names[0]]
        ap.add_argument(flag, dest=dest, default=None, help=f"{what}, in [{k.minimum or 0:g}, {k.maximum:g}] "
                                                            f"(default: the world's [faults] {', '.join(names)})")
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


def _missions_args(a: argparse.Namespace) -> tuple[Any, dict[str, Any], float | None, str, str, ReplayLog | None]:
    """(spec, Mission keyword arguments, max_time, world text, world source, replayed log) from the flags."""
    if a.replay is not None:
        given = [f for f, v in (("--world", a.world), ("--planner", a.planner), ("--seed", a.seed),
                                ("--dropout", a.dropout), ("--max-time", a.max_time),
                                ("--replan-budget", a.replan_budget), ("--replan-limit", a.replan_limit),
                                ("--latency", a.latency), ("--latency-scale", a.latency_scale),
                                *((f[0], getattr(a, f[1])) for f in FAULT_FLAGS))
                 if v is not None]
        if a.nominal:
            given.append("--nominal")
        if given:
            raise ValueError(f"--replay takes the world, planner, seed and settings from the log; drop {', '.join(given)}")
        old = read_replay_log(a.replay, allow_import=a.allow_import)
        for note in old.notes:
            print(f"note: --replay {a.replay}: {note}", file=sys.stderr)
        return old.spec, old.mission_kwargs(), old.max_time, old.world_text, old.world_source, old
    if a.allow_import:
        raise ValueError("--allow-import is for --replay (a planner named package.module:Class in a log); "
                         "--planner takes such a name without it")
    spec = load(a.world or "battlefield")
    text = Path(spec.source).read_text(encoding="utf-8")
    spec = _with_fault_flags(a, spec)
    if a.planner is not None:
        planner_class(a.planner)  # an unknown name or a reference that does not import: one line, exit 2
    kw = dict(planner=a.planner, seed=_integer("--seed", a.seed, 0, 2**63 - 1),
              dropout=_real("--dropout", a.dropout, 0.0, 1.0, hi_open=True), nominal=a.nominal,
              replan_budget=_real("--replan-budget", a.replan_budget, 0.0, MAX_REPLAN_BUDGET, lo_open=True),
              replan_limit=_real("--replan-limit", a.replan_limit, 0.0, MAX_REPLAN_LIMIT, lo_open=True),
              latency=a.latency, latency_scale=_real("--latency-scale", a.latency_scale, 0.0, MAX_LATENCY_SCALE))
    return spec, kw, _real("--max-time", a.max_time, 0.0, MAX_TIME, lo_open=True), text, spec.source, None


def _with_fault_flags(a: argparse.Namespace, spec: Any) -> Any:
    """``spec`` with the ``[faults]`` keys the fault flags set (each checked against its key's range)."""
    keys, values = dict(keys_of(FaultSpec)), {}
    for flag, dest, names, _ in FAULT_FLAGS:
        k = keys[names[0]]
        v = _real(flag, getattr(a, dest), k.minimum or 0.0, k.maximum)
        if v is not None:
            values.update(dict.fromkeys(names, v))
    return with_faults(spec, values, "the command line") if values else spec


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


class _StdoutLost(Exception):
    """Standard output cannot be written (a full disk, /dev/full, a closed pipe)."""


def _say(text: str) -> None:
    """Print ``text`` on stdout now (flushed), or raise :class:`_StdoutLost`."""
    try:
        print(text)
        sys.stdout.flush()
    except (OSError, ValueError) as err:
        raise _StdoutLost(getattr(err, "strerror", None) or str(err)) from None


def main(argv: list[str] | None = None, exiting: bool = False) -> int:
    """The command line; the exit status (the module docstring). ``exiting``: the process ends
    after it (``python -m sim.run``), so a signal repeated after the flight stopped is ignored."""
    a = parse(argv)
    try:
        if a.help_planner:
            try:
                text = help_planner(a.planner)
            except ValueError as err:
                print(f"error: {err}", file=sys.stderr)
                return 2
            _say(text)
            return 0
        request = StopRequest()
        with request.installed(exiting):
            return _run(a, request)
    except _StdoutLost as err:
        print(f"error: standard output cannot be written ({err}); the log, if any, was written first",
              file=sys.stderr)
        _silence_stdout()
        return STDOUT_LOST


def _silence_stdout() -> None:
    """Point file descriptor 1 at /dev/null, so that what is left in stdout's buffer goes nowhere at exit
    (instead of an "Exception ignored" traceback)."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError, AttributeError):
        pass


def _run(a: argparse.Namespace, request: StopRequest) -> int:
    """Set up, fly, write the log, report; SIGINT and SIGTERM go to ``request``."""
    mission = None
    try:
        spec, kw, max_time, text, source, old = _missions_args(a)
        fps = _integer("--fps", a.fps, 1, CONTROL_HZ)
        size = _size(a.size)
        inputs = [("--replay", a.replay)] if old is not None else [("--world", Path(spec.source))]
        video, log_path = _outputs(a, spec.name, old is not None, inputs)
        if not a.quiet:
            # Building the world and loading the planner's numba kernels takes
            # seconds (and a first run compiles them): say so instead of sitting silent.
            sys.stderr.write(f"preparing {spec.name} (scene, sensor, planner kernels)...\n")  # one write: a
            sys.stderr.flush()  # signal lands before or after the line, never inside it
        mission = Mission(spec, record=video, fps=fps, size=size, camera=a.camera, **kw)
        request.raising = False  # from here a signal stops the flight between two control periods
    except Interrupted as stop:
        if mission is not None:  # the signal came just after the set-up
            with contextlib.suppress(Exception):
                mission.close(finished=False)
        print(f"interrupted ({request.name}) during the set-up: nothing was flown and nothing written",
              file=sys.stderr)
        return exit_status(stop.signum)
    except PlannerFault as fault:  # its import or constructor failed: nothing flown
        print(f"error: {fault}", file=sys.stderr)
        return 3
    except (WorldError, ValueError, OSError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    bar = None if a.quiet else Progress(f"{mission.spec.name}/{mission.planner_name}")
    try:
        result, log, video_error = _fly(mission, max_time, bar, request)
    except VideoProcessError as err:  # the video died during the flight: the flight stopped with it
        print(f"error: {err}", file=sys.stderr)
        return 2
    meta = mission.meta | {"world_source": source, "world_text": text, "world_sha256": world_hash(text),
                           "max_time": max_time if max_time is not None else mission.spec.mission.time_limit}
    if log_path is not None:
        if result.outcome == "interrupted":  # the flight so far: never over a finished flight's log
            log_path = partial_path(log_path)
        try:
            atomic_write_text(log_path, json.dumps(log.to_json(result, meta)), what="--log")
        except (ValueError, OSError) as err:
            # The flight is done: say so, and where the log could not go.
            if result.outcome != "interrupted":
                _say(result.summary())
            print(f"error: the log could not be written: {err}", file=sys.stderr)
            return 2
    if result.outcome == "interrupted":
        print(_interrupted_line(request, result, log_path, video, mission), file=sys.stderr)
        return exit_status(request.signum or signal.SIGINT)
    _say(result.summary())
    where = [f"video {video} ({result.frames} frames)"] if video is not None and video_error is None else []
    where += [f"log {log_path}"] if log_path is not None else []
    if where:
        _say("  " + ", ".join(where))
    if old is not None:
        _say(_replay_verdict(old, result))
    if video_error is not None:
        print(f"error: {video_error}", file=sys.stderr)
        return 2
    return _status(result)


def _status(result: MissionResult) -> int:
    """0 arrived, 3 the planner failed (outcome "error"), 1 any other failed mission."""
    return 0 if result.arrived else 3 if result.outcome == "error" else 1


def _fly(mission: Mission, max_time: float | None, bar: Progress | None,
         request: StopRequest) -> tuple[MissionResult, MissionLog, str | None]:
    """Fly ``mission`` and close it: (result, log, the video's error or None). An interrupted flight's
    video stays in its partial file; an exception leaves it there too, and propagates."""
    try:
        result, log = mission.run(max_time, progress=bar, stop=request)
    except BaseException:
        with contextlib.suppress(Exception):
            mission.close(finished=False)
        raise
    finally:
        if bar is not None:
            bar.done()
    try:
        mission.close(finished=result.outcome != "interrupted")
    except VideoProcessError as err:
        return result, log, str(err)
    return result, log, None


def _interrupted_line(request: StopRequest, result: MissionResult, log_path: Path | None, video: Path | None,
                      mission: Mission) -> str:
    """The one line of an interrupted flight: when, and what was kept on disk."""
    kept = [f"log {log_path} (outcome interrupted)"] if log_path is not None else ["no log (--replay without --log)"]
    if video is not None:
        partial = mission.recorder.kept if mission.recorder is not None else None
        kept.append(f"the video so far in {partial}, {video} left as it was" if partial is not None
                    else f"no video frame, {video} left as it was")
    return f"interrupted ({request.name}) at t = {result.flight_time:.2f} s of the flight: " + "; ".join(kept)


def _size(text: str) -> tuple[int, int]:
    """(width, height) pixels from ``--size`` text like "640x480"."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size must look like 640x480, got {text!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ValueError(f"--size must be between 16x16 and 4096x4096 pixels, got {text!r}")
    return w, h


def _same_file(p: Path, q: Path) -> bool:
    """Whether two paths name one file: equal once resolved, or the same file on disk (a hard link)."""
    try:
        if p.resolve() == q.resolve():
            return True
        return p.exists() and q.exists() and os.path.samefile(p, q)
    except (OSError, RuntimeError):  # a symlink loop: the output check refuses it
        return False


def _outputs(a: argparse.Namespace, world: str, replaying: bool,
             inputs: list[tuple[str, Path]]) -> tuple[Path | None, Path | None]:
    """(video path or None, log path or None), checked before anything is flown: each is writable,
    and neither is an input (``inputs``: (flag, path)), the other output or the video's partial file."""
    if a.no_video and a.record is not None:
        raise ValueError("--record and --no-video contradict each other; give one")
    video = None
    if not a.no_video and not (replaying and a.record is None):
        video = a.record or Path("videos") / f"{world}.mp4"
    log_path = a.log
    if log_path is None and not replaying:
        log_path = video.with_suffix(".json") if video else Path("videos") / f"{world}.json"
    outputs = [(f, p) for f, p in (("--record", video), ("--log", log_path)) if p is not None]
    if video is not None:
        outputs.append(("the partial video of --record", partial_path(Path(video))))
    if log_path is not None:
        outputs.append(("the partial log of --log", partial_path(Path(log_path))))
    for i, (flag, p) in enumerate(outputs):
        for other, q in inputs + outputs[:i]:
            if _same_file(Path(p), Path(q)):
                raise ValueError(f"{flag} {p} is the file of {other} {q}; writing it would destroy it: "
                                 "give another path")
    if video is not None:
        video = check_output_path(video, "--record")
        check_output_path(partial_path(video), "--record's partial video")
    if log_path is not None:
        log_path = check_output_path(log_path, "--log")
        check_output_path(partial_path(log_path), "--log's partial log")
    return video, log_path


def _replay_verdict(was: ReplayLog, result: MissionResult) -> str:
    """One line: does the flight flown again match the logged one?"""
    same = (was.outcome == result.outcome and abs(was.flight_time - result.flight_time) < 1e-9
            and abs(was.distance - result.distance) < 1e-6)
    return (f"  replay {'matches' if same else 'DIFFERS FROM'} the log: {was.outcome}, "
            f"{was.flight_time:.3f} s, {was.distance:.3f} m logged; {result.outcome}, "
            f"{result.flight_time:.3f} s, {result.distance:.3f} m now")


def cli() -> int:
    """``python -m sim.run`` and the ``pdaco-fly`` script: :func:`main` in a process that ends after it."""
    return main(exiting=True)


if __name__ == "__main__":
    raise SystemExit(cli())
