"""The front door: ``python -m sim.run --world battlefield``.

Flies a world closed-loop (sense -> plan -> follow), writes the video
``videos/<world>.mp4`` and the flight log ``videos/<world>.json``, and ends
with a short summary. Exit code 0 on arrival, 1 on a failed mission, 2 on
bad input.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from planning.api import PLANNERS
from sim.mission import Mission, save_log
from worlds import WorldError, available, load


class Progress:
    """A one-line progress bar on stderr (simulated seconds of the limit)."""

    def __init__(self, label: str, stream=sys.stderr, width: int = 30):
        self.label, self.stream, self.width = label, stream, width
        self.t0 = time.perf_counter()
        self.tty = stream.isatty()

    def __call__(self, t: float, limit: float) -> None:
        frac = min(t / limit, 1.0)
        bar = "#" * int(frac * self.width)
        wall = time.perf_counter() - self.t0
        line = f"{self.label} [{bar:<{self.width}}] {t:5.1f}/{limit:g} s sim, {wall:5.1f} s wall"
        if self.tty:
            self.stream.write("\r" + line)
        elif int(t) % 10 == 0:
            self.stream.write(line + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m sim.run", description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="battlefield", help=f"a shipped world ({', '.join(available())}) or a TOML path")
    ap.add_argument("--planner", default=None, help=f"planner name (default: the world's): {', '.join(sorted(PLANNERS))}")
    ap.add_argument("--seed", type=int, default=None, help="seed of the planner and sensor (default: the world's)")
    ap.add_argument("--record", type=Path, default=None, help="MP4 path (default videos/<world>.mp4)")
    ap.add_argument("--log", type=Path, default=None, help="JSON log path (default: beside the video)")
    ap.add_argument("--no-video", action="store_true", help="fly headless, write only the log")
    ap.add_argument("--max-time", type=float, default=None, help="time limit, simulated seconds (default: the world's)")
    ap.add_argument("--dropout", type=float, default=None, help="fraction of sensor rays lost per scan")
    ap.add_argument("--camera", default="chase", choices=("chase", "overview"), help="3-D view of the video")
    ap.add_argument("--fps", type=int, default=24, help="video frames per simulated second")
    ap.add_argument("--size", default="640x480", help="3-D view size WxH in pixels (the map panel is HxH beside it)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    try:
        spec = load(a.world)
        if a.planner is not None and a.planner.lower().replace("_", "-") not in PLANNERS:
            raise ValueError(f"unknown planner {a.planner!r}; choose one of {', '.join(sorted(PLANNERS))}")
        if a.max_time is not None and not a.max_time > 0:
            raise ValueError(f"--max-time must be positive seconds, got {a.max_time}")
        if a.fps < 1:
            raise ValueError(f"--fps must be at least 1, got {a.fps}")
        try:
            w, h = (int(v) for v in a.size.lower().split("x"))
        except ValueError:
            raise ValueError(f"--size must look like 640x480, got {a.size!r}") from None
        video = None if a.no_video else (a.record or Path("videos") / f"{spec.name}.mp4")
        log_path = a.log or (video.with_suffix(".json") if video else Path("videos") / f"{spec.name}.json")
        if video is not None:
            video.parent.mkdir(parents=True, exist_ok=True)
        mission = Mission(spec, planner=a.planner, seed=a.seed, dropout=a.dropout, record=video, fps=a.fps,
                          size=(w, h), camera=a.camera)
    except (WorldError, ValueError, OSError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    bar = None if a.quiet else Progress(f"{spec.name}/{mission.planner_name}")
    with mission:
        result, log = mission.run(a.max_time, progress=bar)
    if bar is not None:
        bar.done()
    save_log(log_path, result, log)
    print(result.summary())
    if video is not None:
        print(f"  video {video} ({result.frames} frames), log {log_path}")
    else:
        print(f"  log {log_path}")
    return 0 if result.arrived else 1


if __name__ == "__main__":
    raise SystemExit(main())
