"""How fast the closed loop runs: ``python -m benchmarks.flight``.

Flies one world (default the battlefield, at its default seed) in five
ways, the runs interleaved, ``--repeats`` times each, and prints the median
(and range) real-time factor, simulated seconds per wall second:

- **headless loop**: the flight loop (sense, plan, safety check, fly), from
  the first control step to the last, in this process;
- **whole process**: ``python -m sim.run --no-video`` from the command to
  its exit (interpreter, imports, world, kernels' cache, flight, log);
- **one core busy**: the headless loop while a process this benchmark
  starts (and stops) spins on one core;
- **recording**: the loop writing the MP4 at ``--size`` (the recorder's own
  time included);
- **bare vehicle**: the same physics and control rates (240 Hz, 48 Hz)
  with no sensing, no planning and no threats: the PID and the follower
  flying laps of a square in an empty world, the reference the loop is
  compared with.

Also the median and longest single replan (ms) of the headless and busy
runs: planning that keeps its time on a busy machine shows there. Writes
the table to ``--out`` (default results/flight.md).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from outputs.files import atomic_write_text, check_output_path
from sim.flight import Mission
from worlds import WorldError, load

#: Simulated seconds of the bare-vehicle reference run.
BARE_SECONDS = 60.0


def loop_run(world: str, seed: int | None, record: Path | None = None, size: tuple[int, int] = (640, 480)) -> dict:
    """One flight in this process: real-time factor of its loop and its replan times (ms)."""
    with Mission(load(world), seed=seed, record=record, size=size) as m:
        result, log = m.run()
    ms = np.array([1e3 * r.seconds for r in log.replans]) if log.replans else np.zeros(1)
    return {"x": result.flight_time / result.wall_seconds, "flown": result.flight_time,
            "replan_med": float(np.median(ms)), "replan_max": float(ms.max()), "outcome": result.outcome}


def process_run(world: str, seed: int | None) -> dict:
    """``python -m sim.run --no-video`` as a user types it: simulated s / wall s from spawn to exit."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "flight.json"
        cmd = [sys.executable, "-m", "sim.run", "--world", world, "--no-video", "--quiet", "--log", str(log)]
        if seed is not None:
            cmd += ["--seed", str(seed)]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"sim.run failed ({done.returncode}): {done.stderr.strip()[-400:]}")
        import json

        flown = json.loads(log.read_text())["result"]["flight_time"]
    return {"x": flown / wall, "flown": flown}


def busy_run(world: str, seed: int | None) -> dict:
    """The headless loop while one spinning process this function starts keeps a core busy."""
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.2)  # let it take its core
        return loop_run(world, seed)
    finally:
        spinner.kill()
        spinner.wait()


def bare_run() -> dict:
    """The vehicle alone: the same physics and control rates, the PID and the follower, no world."""
    from benchmarks.vehicle import make_controller, run_waypoints, square_waypoints
    from controllers.follower import WaypointFollower
    from sim.world.vehicle import make_world

    client, vehicle = make_world((0.0, 0.0, 2.0))
    try:
        _, pid = make_controller(vehicle)
        pos, _ = vehicle.read_state()
        pid.reset(pos)
        follower = WaypointFollower(vehicle.dt, speed=5.0)
        laps = np.tile(square_waypoints(), (8, 1))
        follower.set_path(laps, pos)
        steps = int(round(BARE_SECONDS / vehicle.dt))
        t0 = time.perf_counter()
        run_waypoints(vehicle, follower, pid, steps, log=False)
        wall = time.perf_counter() - t0
    finally:
        client.disconnect()
    return {"x": steps * vehicle.dt / wall, "flown": steps * vehicle.dt}


def _median_range(values: list[float], digits: int = 1) -> str:
    v = np.asarray(values)
    if len(v) == 1:
        return f"{v[0]:.{digits}f}"
    return f"{np.median(v):.{digits}f} ({v.min():.{digits}f}-{v.max():.{digits}f})"


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.flight", description=__doc__.split("\n\n")[0])
    ap.add_argument("--world", default="battlefield", help="a shipped world or a TOML path (default battlefield)")
    ap.add_argument("--seed", default=None, help="scenario seed (default: the world's)")
    ap.add_argument("--repeats", default="3", help="runs of each kind, interleaved (1-20, default 3)")
    ap.add_argument("--size", default="640x480", help="3-D view WxH of the recorded run")
    ap.add_argument("--no-recording", action="store_true", help="leave out the recorded runs")
    ap.add_argument("--out", default="results/flight.md", help="Markdown table written here")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    a = parse(argv)
    try:
        load(a.world)
        repeats = int(a.repeats) if a.repeats.strip().isdigit() else -1
        if not 1 <= repeats <= 20:
            raise ValueError(f"--repeats must be an integer in [1, 20], got {a.repeats!r}")
        seed = None
        if a.seed is not None:
            seed = int(a.seed) if a.seed.strip().isdigit() else -1
            if seed < 0:
                raise ValueError(f"--seed must be a non-negative integer, got {a.seed!r}")
        w, _, h = a.size.lower().partition("x")
        size = (int(w), int(h)) if w.isdigit() and h.isdigit() else (0, 0)
        if not (16 <= size[0] <= 4096 and 16 <= size[1] <= 4096):
            raise ValueError(f"--size must be WxH with sides in [16, 4096] pixels, got {a.size!r}")
        out = check_output_path(a.out, "--out")
    except (WorldError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    kinds: dict[str, Callable[[], dict]] = {
        "headless loop": lambda: loop_run(a.world, seed),
        "whole process": lambda: process_run(a.world, seed),
        "one core busy, loop": lambda: busy_run(a.world, seed),
        "bare vehicle, loop": bare_run,
    }
    if not a.no_recording:
        def recorded() -> dict:
            with tempfile.TemporaryDirectory() as tmp:
                return loop_run(a.world, seed, Path(tmp) / "flight.mp4", size)
        kinds[f"recording {size[0]}x{size[1]}, loop"] = recorded
    loop_run(a.world, seed)  # the kernels' cache loaded and the files read once before any timing
    runs: dict[str, list[dict]] = {k: [] for k in kinds}
    for r in range(repeats):
        for name, fly in kinds.items():
            print(f"[{r + 1}/{repeats}] {name}...", file=sys.stderr, flush=True)
            runs[name].append(fly())
    head = runs["headless loop"][0]
    lines = [
        f"## Closed-loop speed: {a.world}, seed {seed if seed is not None else 'the world default'}, "
        f"{head['flown']:.1f} s flown ({head['outcome']})",
        "",
        f"{os.cpu_count()} cores; median (range) of {repeats} interleaved runs.",
        "",
        "| run | x real time | replan ms, median / longest |",
        "|---|---:|---:|",
    ]
    for name, rs in runs.items():
        replan = ""
        if "replan_med" in rs[0]:
            replan = f"{np.median([x['replan_med'] for x in rs]):.1f} / {max(x['replan_max'] for x in rs):.0f}"
        lines.append(f"| {name} | {_median_range([x['x'] for x in rs])} | {replan} |")
    text = "\n".join(lines) + "\n"
    print(text)
    atomic_write_text(out, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
