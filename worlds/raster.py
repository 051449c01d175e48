"""A world rasterised on its grid in numpy: buildings, threats at given times, reachability.

Cells are the world's grid cells (``spec.cell_size``, rows along y); a cell is
occupied when its centre lies within ``grow`` metres of a footprint (the
footprints of :mod:`worlds.schema`: a building's rectangle when it reaches
into the flight band, a missile's or no-fly zone's disk, a mover's
rectangle, a radar's disk while it is up). Threat masks are computed for
many times at once; reachability is a labelling per time
(``scipy.ndimage.label``): time is not a move, so each time is its own
picture. Cells connect through their four sides, which is the same as the
8-connected king moves under the corner rule (a diagonal move needs both
cells beside it free): what the planners fly. This module imports nothing of the project but :mod:`worlds.schema`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import ndimage

from worlds.schema import MissileSpec, MoverSpec, NoFlySpec, RadarSpec, WorldSpec

#: 4-connectivity for ``ndimage.label``: king moves under the corner rule reach the same cells.
FOUR = ndimage.generate_binary_structure(2, 1)
#: Times rasterised per chunk (bounds the memory of the threat masks).
CHUNK = 64


def centres(spec: WorldSpec) -> tuple[np.ndarray, np.ndarray]:
    """World x and y (m) of every cell centre, each shape (rows, cols)."""
    rows, cols = spec.shape
    c = spec.cell_size
    x = spec.origin[0] + (np.arange(cols) + 0.5) * c
    y = spec.origin[1] + (np.arange(rows) + 0.5) * c
    return np.meshgrid(x, y)


def cell_of(spec: WorldSpec, p: tuple[float, float]) -> tuple[int, int]:
    """(row, col) of the cell holding world point ``p`` (m), clipped to the grid."""
    rows, cols = spec.shape
    col = int(np.clip(np.floor((p[0] - spec.origin[0]) / spec.cell_size), 0, cols - 1))
    row = int(np.clip(np.floor((p[1] - spec.origin[1]) / spec.cell_size), 0, rows - 1))
    return row, col


def _rect_dist(x: np.ndarray, y: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Distance (m) of points (x, y) to axis-aligned rectangles [lo, hi] (0 inside); broadcasting."""
    dx = np.maximum(np.maximum(lo[..., 0] - x, 0.0), x - hi[..., 0])
    dy = np.maximum(np.maximum(lo[..., 1] - y, 0.0), y - hi[..., 1])
    return np.hypot(dx, dy)


def static_occupancy(spec: WorldSpec, grow: float) -> np.ndarray:
    """Cells (rows, cols) within ``grow`` m of a building that reaches into the flight band."""
    x, y = centres(spec)
    occ = np.zeros(spec.shape, dtype=bool)
    for b in spec.boxes:
        if b.height > spec.altitude[0]:
            x0, y0, x1, y1 = b.bounds
            occ |= _rect_dist(x, y, np.array([x0, y0]), np.array([x1, y1])) <= grow
    return occ


def disks(spec: WorldSpec, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (n, m, 2), radii (n,) and up-masks (n, m) of every disk footprint at ``times`` (s)."""
    cs, rs, up = [], [], []
    for x in (*spec.missiles, *spec.nofly):
        cs.append(x.path.position(times))
        rs.append(x.radius)
        up.append(np.ones(len(times), dtype=bool))
    for r in spec.radars:
        cs.append(np.broadcast_to(np.asarray(r.position, dtype=float), (len(times), 2)))
        rs.append(r.radius)
        up.append((times >= r.appear) & (times < r.disappear))
    if not cs:
        return np.zeros((0, len(times), 2)), np.zeros(0), np.zeros((0, len(times)), dtype=bool)
    return np.stack(cs), np.asarray(rs, dtype=float), np.stack(up)


def _stamp(out: np.ndarray, pad: int, spec: WorldSpec, c: np.ndarray, reach: tuple[float, float],
           hit: Any) -> None:
    """Or into ``out`` (m, rows + 2 pad, cols + 2 pad) the cells near centres ``c`` (m, 2, m) that
    ``hit(dx, dy, k)`` says are covered, testing only a window reaching ``reach`` (x, y, m) around each."""
    cell = spec.cell_size
    w = [int(math.ceil(2.0 * r / cell)) + 2 for r in reach]
    lo = np.floor((c - np.asarray(spec.origin) - np.asarray(reach)) / cell).astype(int)  # (m, 2): col, row
    cols = lo[:, 0, None] + np.arange(w[0])[None]
    rows = lo[:, 1, None] + np.arange(w[1])[None]
    dx = spec.origin[0] + (cols + 0.5) * cell - c[:, 0, None]  # (m, wx)
    dy = spec.origin[1] + (rows + 0.5) * cell - c[:, 1, None]  # (m, wy)
    mask = hit(dx[:, None, :], dy[:, :, None])
    ti = np.arange(len(c))[:, None, None]
    out[ti, rows[:, :, None] + pad, cols[:, None, :] + pad] |= mask


def threat_occupancy(spec: WorldSpec, times: np.ndarray, grow: float) -> np.ndarray:
    """Cells within ``grow`` m of any threat's footprint at each time: shape (m, rows, cols).

    Each footprint is tested only in a window around it (a few cells), so the cost is the
    threats' size, not the grid's.

    Raises
    ------
    TypeError
        For a threat kind this module does not know how to rasterise.
    """
    known = (MissileSpec, MoverSpec, NoFlySpec, RadarSpec)
    for t in spec.threats:
        if not isinstance(t, known):
            raise TypeError(f"worlds.raster cannot rasterise threat '{t.name}' of kind {type(t).__name__}")
    times = np.asarray(times, dtype=float)
    centre, radius, up = disks(spec, times)
    halves = [np.asarray(mv.size, dtype=float) / 2.0 + grow for mv in spec.movers]
    reaches = [r + grow for r in radius] + [float(np.max(h)) for h in halves]
    pad = int(math.ceil(max(reaches, default=0.0) / spec.cell_size)) + 2
    rows, cols = spec.shape
    out = np.zeros((len(times), rows + 2 * pad, cols + 2 * pad), dtype=bool)
    for c, r, u in zip(centre, radius, up):
        reach = r + grow
        _stamp(out, pad, spec, c, (reach, reach),
               lambda dx, dy, u=u, reach=reach: (dx * dx + dy * dy <= reach * reach) & u[:, None, None])
    for mv, h in zip(spec.movers, halves):
        hx, hy = h - grow
        _stamp(out, pad, spec, mv.path.position(times), (float(h[0]), float(h[1])),
               lambda dx, dy, hx=hx, hy=hy: np.hypot(np.maximum(np.abs(dx) - hx, 0.0),
                                                     np.maximum(np.abs(dy) - hy, 0.0)) <= grow)
    return out[:, pad:pad + rows, pad:pad + cols]


def reachable(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether cell ``b`` is connected to cell ``a`` through ``free`` cells (rows, cols) by king
    moves under the corner rule (the same as through cell sides)."""
    if not (free[a] and free[b]):
        return False
    labels, _ = ndimage.label(free, structure=FOUR)
    return bool(labels[a] == labels[b])


def blocked_times(spec: WorldSpec, times: np.ndarray, grow: float, first: bool = False) -> np.ndarray:
    """The times (s) among ``times`` at which the goal cannot be reached from the start.

    At each time the buildings and every threat's footprint at that time,
    grown by ``grow`` m, block cells; start and goal must be free and
    connected by king moves that cut no corner. ``first``: stop at the first blocked chunk of times.
    """
    times = np.asarray(times, dtype=float)
    static = static_occupancy(spec, grow)
    a, b = cell_of(spec, spec.start), cell_of(spec, spec.goal)
    bad = []
    for i in range(0, len(times), CHUNK):
        chunk = times[i:i + CHUNK]
        occ = threat_occupancy(spec, chunk, grow) | static[None]
        bad += [t for t, o in zip(chunk, occ) if not reachable(~o, a, b)]
        if first and bad:
            break
    return np.asarray(bad, dtype=float)


def check_step(spec: WorldSpec, step: float = 0.25) -> float:
    """Time step (s) of the every-time check: ``step``, or shorter so that no threat moves more
    than half a cell between two checked times."""
    speeds = [x.path.speed for x in (*spec.missiles, *spec.movers, *spec.nofly)]
    fastest = max(speeds, default=0.0)
    return step if fastest == 0 else min(step, 0.5 * spec.cell_size / fastest)


def nearest_threat(spec: WorldSpec, points: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Distance (m) from ``points[k]`` (shape (k, 2), m) at ``times[k]`` (s) to the nearest threat
    footprint present then (inf when none is)."""
    points, times = np.asarray(points, dtype=float), np.asarray(times, dtype=float)
    best = np.full(len(times), np.inf)
    centre, radius, up = disks(spec, times)
    for c, r, u in zip(centre, radius, up):
        d = np.maximum(np.hypot(*(points - c).T) - r, 0.0)
        best = np.where(u, np.minimum(best, d), best)
    for mv in spec.movers:
        c = mv.path.position(times)
        half = np.asarray(mv.size, dtype=float) / 2.0
        best = np.minimum(best, _rect_dist(points[:, 0], points[:, 1], c - half, c + half))
    return best
