"""The draws of a town (:mod:`worlds.town`): its street lattice, buildings, threat paths and radars.

The lattice is ``n_x`` by ``n_y`` square-ish blocks between street centre
lines ``pitch`` metres apart, centred in the extent; start and goal lie at
opposite corner intersections. Every draw takes its numbers from the one
``numpy.random.Generator`` it is given, so a town is a function of its seed.
Items are plain dicts of TOML keys (metres, seconds, m/s), written by
:mod:`worlds.town`. This module imports nothing of the project but
:mod:`worlds.radar_field` (the radars' pop-up rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from worlds.radar_field import pops_up_on_route

#: Cruise speed (m/s) the threat speeds are ratios of (the vehicle's default cruise speed).
CRUISE = 5.0
#: How far (m) every moving threat's footprint keeps from start and goal, at all times.
THREAT_CLEAR = 5.0
#: Radars keep this far (m, disk edge) from start and goal, and pop-ups this far from the route's
#: likely stretch: the [[radar_field]] defaults (worlds/radar_field.py's pops_up_on_route).
RADAR_KEEP_CLEAR, RADAR_ROUTE_CLEARANCE = 10.0, 2.0
#: A truck's height (m): it stands through the flight band [2, 8] m.
TRUCK_HEIGHT = 4.0
#: Tries to place one threat by its rules before the attempt is given up.
TRIES = 100


class DrawFailed(Exception):
    """One attempt could not place a threat by its rules (the caller draws again)."""


@dataclass(frozen=True)
class Lattice:
    """Street centre lines ``xs`` (m, west to east) and ``ys`` (m, south to north), street ``width`` (m)."""

    xs: np.ndarray
    ys: np.ndarray
    width: float

    @property
    def start(self) -> tuple[float, float]:
        """The south-west corner intersection, snapped to a 1 m cell centre."""
        return (math.floor(self.xs[0]) + 0.5, math.floor(self.ys[0]) + 0.5)

    @property
    def goal(self) -> tuple[float, float]:
        """The north-east corner intersection, snapped to a 1 m cell centre."""
        return (math.floor(self.xs[-1]) + 0.5, math.floor(self.ys[-1]) + 0.5)

    def point(self, i: int, j: int) -> tuple[float, float]:
        """Intersection of street line x ``i`` and y ``j`` (m)."""
        return (float(self.xs[i]), float(self.ys[j]))


def lattice(extent: tuple[float, float], width: float, pitch: float) -> Lattice:
    """The largest lattice of ``pitch`` (m) blocks with ``width`` (m) streets that fits ``extent`` (m)."""
    lines = []
    for size in extent:
        n = int(math.floor((size - width) / pitch + 1e-9))
        offset = (size - (n * pitch + width)) / 2.0
        lines.append(offset + width / 2.0 + pitch * np.arange(n + 1))
    return Lattice(lines[0], lines[1], width)


def boxes(lat: Lattice, density: float, alley_share: float, alley_width: float,
          heights: tuple[float, float], rng: np.random.Generator) -> list[dict[str, Any]]:
    """Buildings on ``round(density x slots)`` block slots, each split by an alley with chance ``alley_share``."""
    slots = [(i, j) for i in range(len(lat.xs) - 1) for j in range(len(lat.ys) - 1)]
    built = sorted(rng.permutation(len(slots))[:int(round(density * len(slots)))].tolist())
    out = []
    half = lat.width / 2.0
    for k in built:
        i, j = slots[k]
        x0, x1 = lat.xs[i] + half, lat.xs[i + 1] - half
        y0, y1 = lat.ys[j] + half, lat.ys[j + 1] - half
        parts = [(x0, y0, x1, y1)]
        if rng.random() < alley_share:
            along_x = bool(rng.random() < 0.5)
            lo, hi = (x0, x1) if along_x else (y0, y1)
            cut = float(rng.uniform(lo + 1.0, hi - 1.0 - alley_width))
            parts = ([(x0, y0, cut, y1), (cut + alley_width, y0, x1, y1)] if along_x
                     else [(x0, y0, x1, cut), (x0, cut + alley_width, x1, y1)])
        for a, b, c, d in parts:
            out.append({"center": [(a + c) / 2, (b + d) / 2], "size": [c - a, d - b],
                        "height": float(rng.uniform(*heights))})
    return out


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) from point ``p`` to segments a[k]-b[k] (arrays (k, 2))."""
    ab = b - a
    den = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    u = np.clip(np.sum((p - a) * ab, axis=1) / den, 0.0, 1.0)
    return np.hypot(*(a + u[:, None] * ab - p).T)


def clear_of(points: list[list[float]], reach: float, loop: bool, spots: list[tuple[float, float]]) -> bool:
    """Whether a footprint reaching ``reach`` m from a point following ``points`` keeps
    :data:`THREAT_CLEAR` from every spot (start and goal)."""
    pts = np.asarray(points, dtype=float)
    ends = np.vstack([pts, pts[:1]]) if loop else pts
    for s in spots:
        if float(np.min(_segment_distance(np.asarray(s), ends[:-1], ends[1:]))) - reach < THREAT_CLEAR:
            return False
    return True


def segment(lat: Lattice, rng: np.random.Generator, across: bool = False) -> list[list[float]]:
    """A stretch of one street centre line between two intersections; ``across``: one crossing
    the start-goal line (a line inside the lattice when there is one). Its end or an inner
    point first, so the patrol starts anywhere."""
    vertical = bool(rng.random() < 0.5)
    lines, other = (lat.xs, lat.ys) if vertical else (lat.ys, lat.xs)
    n, m = len(lines) - 1, len(other) - 1
    k = int(rng.integers(1, n)) if across and n >= 2 else int(rng.integers(0, n + 1))
    if across:  # where the start-goal line crosses line k, in the other lines' index
        cross = k / n * m
        a, b = int(rng.integers(0, math.floor(cross) + 1)), int(rng.integers(math.ceil(cross), m + 1))
        if a == b:  # the line crosses at an intersection: one block either side of it at least
            a, b = (a - 1, b) if a > 0 else (a, b + 1)
    else:
        a = int(rng.integers(0, m))
        b = int(rng.integers(a + 1, m + 1))
    ends = [[float(lines[k]), float(other[q])] if vertical else [float(other[q]), float(lines[k])]
            for q in (a, b)]
    if rng.random() < 0.5:
        ends.reverse()
    if b - a >= 2 and rng.random() < 0.5:  # start at an inner intersection
        q = int(rng.integers(a + 1, b))
        mid = [float(lines[k]), float(other[q])] if vertical else [float(other[q]), float(lines[k])]
        ends = [mid, ends[1], ends[0]]
    return ends


def loop(lat: Lattice, rng: np.random.Generator) -> list[list[float]]:
    """A ring of street centre lines around one to two by one to two blocks, from a random corner
    either way round."""
    nx, ny = len(lat.xs) - 1, len(lat.ys) - 1
    i0 = int(rng.integers(0, nx))
    i1 = min(nx, i0 + int(rng.integers(1, 3)))
    j0 = int(rng.integers(0, ny))
    j1 = min(ny, j0 + int(rng.integers(1, 3)))
    ring = [list(lat.point(i0, j0)), list(lat.point(i1, j0)), list(lat.point(i1, j1)), list(lat.point(i0, j1))]
    shift = int(rng.integers(0, 4))
    ring = ring[shift:] + ring[:shift]
    return ring[::-1] if rng.random() < 0.5 else ring


def speed(ratio: float, cap: float, rng: np.random.Generator) -> float:
    """A threat speed (m/s): ``ratio`` x cruise x U(0.75, 1.25), at most ``cap``, to 3 decimals."""
    return round(min(cap, ratio * CRUISE * float(rng.uniform(0.75, 1.25))), 3)


def patrol(lat: Lattice, rng: np.random.Generator, reach: float, across: bool = False,
           loops: bool = True) -> tuple[list[list[float]], str]:
    """Points and mode of a street patrol keeping clear of start and goal.

    Raises
    ------
    DrawFailed
        After :data:`TRIES` draws that come too near start or goal.
    """
    spots = [lat.start, lat.goal]
    for _ in range(TRIES):
        if loops and not across and rng.random() < 0.5:
            pts, mode = loop(lat, rng), "loop"
        else:
            pts, mode = segment(lat, rng, across), "pingpong"
        if clear_of(pts, reach, mode == "loop", spots):
            return pts, mode
    raise DrawFailed(f"no street patrol keeps {THREAT_CLEAR:g} m from start and goal")


def radar(lat: Lattice, rng: np.random.Generator, radius: tuple[float, float], popup_rate: float,
          straight_time: float) -> dict[str, Any]:
    """A radar on an intersection or a block centre, up from t = 0 or popping up during the
    straight-line flight time, by the pop-up rule of :func:`worlds.radar_field.pops_up_on_route`.

    Raises
    ------
    DrawFailed
        After :data:`TRIES` draws the rule refuses.
    """
    xs, ys = lat.xs, lat.ys
    mids_x, mids_y = (xs[:-1] + xs[1:]) / 2, (ys[:-1] + ys[1:]) / 2
    spots = [(x, y) for x in xs for y in ys] + [(x, y) for x in mids_x for y in mids_y]
    for _ in range(TRIES):
        pos = spots[int(rng.integers(0, len(spots)))]
        r = round(float(rng.uniform(*radius)), 3)
        appear = round(float(rng.uniform(1.0, max(1.0, straight_time))), 3) if rng.random() < popup_rate else 0.0
        if not pops_up_on_route(pos, r, appear, lat.start, lat.goal, CRUISE, RADAR_KEEP_CLEAR,
                                RADAR_ROUTE_CLEARANCE):
            return {"position": [float(pos[0]), float(pos[1])], "radius": r, "appear": appear}
    raise DrawFailed(f"no radar spot keeps {RADAR_KEEP_CLEAR:g} m from start and goal and off the route")
