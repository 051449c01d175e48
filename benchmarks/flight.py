"""How fast the closed loop runs: ``python -m benchmarks.flight``.

Flies a world (default the battlefield) headless, then again recording the
video, and prints simulated seconds per wall second for both, the longest
single replan against half the sensing period, and the mission summary.
Writes results/flight.md.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from sim.mission import Mission
from worlds import WorldError, load


def fly(world: str, planner: str | None, record: Path | None, max_time: float | None, size: tuple[int, int]):
    """One flight; returns (MissionResult, wall seconds including set-up)."""
    t0 = time.perf_counter()
    with Mission(load(world), planner=planner, record=record, size=size) as m:
        result, _ = m.run(max_time)
    return result, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Closed-loop speed, headless and recording.")
    ap.add_argument("--world", default="battlefield")
    ap.add_argument("--planner", default=None)
    ap.add_argument("--video-seconds", type=float, default=30.0, help="simulated seconds of the recorded run")
    ap.add_argument("--size", default="640x480", help="3-D view WxH of the recorded run")
    ap.add_argument("--out", type=Path, default=Path("results"))
    a = ap.parse_args(argv)
    try:
        spec = load(a.world)
        w, h = (int(v) for v in a.size.lower().split("x"))
        if not a.video_seconds > 0:
            raise ValueError(f"--video-seconds must be positive, got {a.video_seconds}")
    except (WorldError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    lines = []

    def emit(s: str = "") -> None:
        lines.append(s)
        print(s, flush=True)

    head, wall = fly(a.world, a.planner, None, None, (w, h))
    half = spec.sensor.period / 2
    emit(f"## Closed loop on {spec.name} ({head.planner})")
    emit()
    emit("```")
    emit(head.summary())
    emit("```")
    emit()
    emit("| run | simulated s | wall s | x real time | longest replan ms | half sensing period ms |")
    emit("|---|---|---|---|---|---|")
    emit(f"| headless | {head.flight_time:.1f} | {head.wall_seconds:.2f} | {head.flight_time / head.wall_seconds:.1f} "
         f"| {1e3 * head.max_period_planning:.0f} | {1e3 * half:.0f} |")
    with tempfile.TemporaryDirectory() as tmp:
        rec, _ = fly(a.world, a.planner, Path(tmp) / "flight.mp4", a.video_seconds, (w, h))
    emit(f"| recording {w}x{h} view ({rec.frames} frames) | {rec.flight_time:.1f} | {rec.wall_seconds:.2f} | "
         f"{rec.flight_time / rec.wall_seconds:.2f} | {1e3 * rec.max_period_planning:.0f} | {1e3 * half:.0f} |")
    emit()
    emit(f"Headless wall time including world set-up and JIT warm-up: {wall:.2f} s.")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "flight.md").write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
