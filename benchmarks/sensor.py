"""Time the ray-cast sensor and draw one scan.

``python -m benchmarks.sensor`` times one range-limited scan (the world's
sensor range, 30 m on the battlefield) from the middle of the map and one
full scan of the whole grid, with k x k sub-cell rays, as the median of
repeats; once with box interiors taken from Bullet's broadphase (the
default) and once with a ray at every sample in a bounding box. It saves a
picture of a scan (sensed cells over the true geometry) to
results/sensor_scan.png.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

import worlds
from worlds.spec import WorldError


def _time(fn, repeats: int) -> tuple[float, float]:
    """(median, min) of ``repeats`` calls of ``fn``, milliseconds."""
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e3), float(np.min(ts) * 1e3)


def plot_scan(sensor, scene, position: Sequence[float], path: Path, title: str) -> Path:
    """Save a picture of the sensor's grid over the world's true outlines.

    Dark cells are raw hits, light ones the inflation; grey shades cells the
    sensor has not observed. Outlines: buildings and movers (black
    rectangles), missiles (red circles), radars (orange; dashed when down),
    the sensor range (blue).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Circle, Rectangle

    from sim.world import threats

    spec = scene.spec
    frame = sensor.frame
    img = np.zeros(frame.shape)
    img[sensor.occupied] = 1
    img[sensor.raw] = 2
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    ax.imshow(img, origin="lower", extent=frame.extent, interpolation="nearest",
              cmap=ListedColormap(["white", "#f4b6b6", "#b22222"]), vmin=0, vmax=2)
    unseen = np.ma.masked_where(sensor.observed, np.ones(frame.shape))
    ax.imshow(unseen, origin="lower", extent=frame.extent, interpolation="nearest",
              cmap=ListedColormap(["#888888"]), alpha=0.35)
    t = scene.time
    for b in spec.boxes:
        x0, y0, x1, y1 = b.bounds
        low = b.height <= spec.altitude[0]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=0.8,
                               ec="0.6" if low else "k", ls=":" if low else "-"))
    for m in spec.movers:
        c = threats.KINDS["mover"].pose(m, spec, t)
        ax.add_patch(Rectangle((c[0] - m.size[0] / 2, c[1] - m.size[1] / 2), *m.size, fill=False, lw=1.0, ec="navy"))
    for m in spec.missiles:
        c = threats.KINDS["missile"].pose(m, spec, t)
        ax.add_patch(Circle(c[:2], m.radius, fill=False, lw=1.2, ec="red"))
        pts = m.path.array
        if m.path.mode == "loop":
            pts = np.vstack([pts, pts[:1]])
        ax.plot(pts[:, 0], pts[:, 1], lw=0.6, ls="--", c="red", alpha=0.5)
    for r in spec.radars:
        up = threats.KINDS["radar"].active(r, t)
        ax.add_patch(Circle(r.position, r.radius, fill=False, lw=1.2 if up else 0.7,
                            ls="-" if up else "--", ec="darkorange", alpha=1.0 if up else 0.6))
    ax.add_patch(Circle(position[:2], sensor.range, fill=False, lw=1.0, ec="tab:blue", ls="-."))
    ax.plot(*position[:2], marker="^", c="tab:blue", ms=9, label="vehicle")
    ax.plot(*spec.start, marker="o", c="green", ms=7, label="start")
    ax.plot(*spec.goal, marker="*", c="green", ms=11, label="goal")
    ax.set_xlim(frame.extent[0], frame.extent[1])
    ax.set_ylim(frame.extent[2], frame.extent[3])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: time scans, print a table, save the picture. Returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sensor", description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="battlefield", help="world name or TOML path (default battlefield)")
    ap.add_argument("--time", type=float, default=20.0, help="world time of the scans, s (default 20)")
    ap.add_argument("--repeats", type=int, default=21, help="timed repeats per figure (default 21)")
    ap.add_argument("--at", type=float, nargs=2, metavar=("X", "Y"), default=None,
                    help="vehicle position of the range-limited scan, m (default: the middle of the "
                         "map; on the battlefield the street crossing at (55, 39))")
    ap.add_argument("--out", default="results/sensor_scan.png", help="picture path")
    ap.add_argument("--no-plot", action="store_true", help="skip the picture")
    args = ap.parse_args(argv)
    try:
        if args.repeats < 1:
            raise ValueError(f"--repeats must be at least 1, got {args.repeats}")
        from sim.world.scene import Scene
        from sim.sensing.sensor import Sensor

        spec = worlds.load(args.world)
        with Scene(spec) as scene:
            scene.update(args.time)
            x0, x1, y0, y1 = (spec.origin[0], spec.origin[0] + spec.extent[0],
                              spec.origin[1], spec.origin[1] + spec.extent[1])
            if args.at:
                at = tuple(args.at)
            elif spec.name == "battlefield":
                at = (55.0, 39.0)  # a street crossing: the full 30 m disk lies on the map
            else:
                at = ((x0 + x1) / 2, (y0 + y1) / 2)
            k = spec.sensor.samples
            print(f"world {spec.name}: {spec.shape[0]} x {spec.shape[1]} cells of {spec.cell_size:g} m, "
                  f"{k} x {k} rays per cell, range {spec.sensor.range:g} m, t = {args.time:g} s, "
                  f"{args.repeats} repeats")
            print(f"{'scan':<44}{'cells':>7}{'rays':>8}{'median ms':>11}{'min ms':>9}")
            for exact, label in ((True, "broadphase box interiors"), (False, "a ray at every sample")):
                sensor = Sensor(scene, exact_boxes=exact)
                for kind, fn in ((f"range {spec.sensor.range:g} m", lambda: sensor.scan(at)),
                                 ("full grid", sensor.scan_full)):
                    fn()  # warm: first-call allocations
                    med, mn = _time(fn, args.repeats)
                    cells = int(sensor.last_observed.sum())
                    print(f"{kind + ', ' + label:<44}{cells:>7}{sensor.rays_cast:>8}{med:>11.2f}{mn:>9.2f}")
            if not args.no_plot:
                sensor = Sensor(scene)
                sensor.scan(at)
                out = plot_scan(sensor, scene, at, Path(args.out),
                                f"{spec.name} at t = {args.time:g} s: one {spec.sensor.range:g} m scan "
                                f"({k}x{k} rays/cell, inflation {sensor.inflation:g} m)\ndark = raw hit, "
                                f"light = inflation, grey = unobserved")
                print(f"picture: {out}")
    except (WorldError, ValueError, OSError) as e:
        print(f"benchmarks.sensor: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
