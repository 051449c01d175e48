"""Difficulty metrics of a world, after BARN (Perille et al. 2020): how built, how long, how
winding, how exposed and how narrow its best static route is.

:func:`measure` rasterises the world on its grid (worlds/raster.py) and returns

- ``density``: share of the grid's cells whose centre lies in a building reaching into the
  flight band (the built share of the area in the band);
- ``straight``: distance (m) between the start's and the goal's cell centres;
- ``path_length``: the shortest 8-connected path (m) between them on the static grid grown by
  the vehicle radius plus the sensor margin (``spec.inflation``), diagonal moves cutting no
  corner (``scipy.sparse.csgraph.dijkstra``); ``path_ratio`` is it over ``straight`` (at most
  1.0824, the octile bound, in an open field);
- ``tortuosity``: total absolute turning angle (rad) of that path pruned by line of sight,
  per metre of the pruned path (rad/m; 0 for a straight line);
- ``exposure``: share of the path's flight time, flown at cruise speed from t = 0, during
  which a threat's footprint is within :data:`EXPOSURE_DISTANCE` (5 m) of the vehicle;
- ``narrowest_gap``: least free width (m) along the path: for each path cell, twice the radius
  of the largest free disk of the (ungrown) static map covering it (the distance transform,
  the world's edge counting as built), the least over the path.

With no static path, ``path_length``, ``path_ratio`` are inf and the path metrics nan. This
module imports nothing of the project but worlds.schema and worlds.raster (numpy and scipy).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from worlds.raster import cell_of, nearest_threat, static_occupancy
from worlds.schema import WorldSpec

#: A threat's footprint this near (m) counts as exposure.
EXPOSURE_DISTANCE = 5.0
#: Time step (s) of the exposure samples.
EXPOSURE_STEP = 0.05
#: Order of the metrics :func:`measure` returns.
METRICS = ("density", "straight", "path_length", "path_ratio", "tortuosity", "exposure", "narrowest_gap")

_MOVES = ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))


def shortest_path(blocked: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> np.ndarray | None:
    """Cells (k, 2) of a shortest 8-connected path a -> b through free cells, diagonals cutting
    no corner (cell steps 1 and sqrt 2); None when there is none."""
    rows, cols = blocked.shape
    free = ~blocked
    idx = np.arange(rows * cols).reshape(rows, cols)
    src, dst, w = [], [], []
    for dr, dc in _MOVES:
        ok = free.copy()
        ok &= np.roll(free, (-dr, -dc), axis=(0, 1))
        if dr and dc:
            ok &= np.roll(free, -dr, axis=0) & np.roll(free, -dc, axis=1)
        r0, r1 = max(0, -dr), rows - max(0, dr)
        c0, c1 = max(0, -dc), cols - max(0, dc)
        mask = np.zeros_like(ok)
        mask[r0:r1, c0:c1] = ok[r0:r1, c0:c1]
        s = idx[mask]
        src.append(s)
        dst.append(s + dr * cols + dc)
        w.append(np.full(len(s), math.hypot(dr, dc)))
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))),
                       shape=(rows * cols,) * 2).tocsr()
    if not (free[a] and free[b]):
        return None
    start, goal = idx[a], idx[b]
    dist, pred = dijkstra(graph, indices=start, return_predecessors=True)
    if not np.isfinite(dist[goal]):
        return None
    path = [goal]
    while path[-1] != start:
        path.append(pred[path[-1]])
    return np.stack(np.divmod(np.asarray(path[::-1]), cols), axis=1)


def _visible(blocked: np.ndarray, a: np.ndarray, bs: np.ndarray) -> np.ndarray:
    """Whether the straight segments from cell ``a`` to each of cells ``bs`` (k, 2) cross only free
    cells (sampled every 0.2 cell)."""
    n = int(np.max(np.abs(bs - a))) * 5 + 2
    u = np.linspace(0.0, 1.0, n)[None, :, None]
    pts = np.rint(a + u * (bs[:, None, :] - a)).astype(int)
    return ~np.any(blocked[pts[..., 0], pts[..., 1]], axis=1)


def pruned(blocked: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The path's cells kept by line-of-sight pruning: from each kept cell, the farthest visible one."""
    keep = [0]
    while keep[-1] < len(path) - 1:
        i = keep[-1]
        vis = np.flatnonzero(_visible(blocked, path[i], path[i + 1:]))
        keep.append(i + 1 + int(vis[-1]) if vis.size else i + 1)
    return path[keep]


def turning(points: np.ndarray) -> float:
    """Total absolute turning angle (rad) of a polyline (k, 2)."""
    d = np.diff(points.astype(float), axis=0)
    if len(d) < 2:
        return 0.0
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.mod(np.diff(ang) + math.pi, 2 * math.pi) - math.pi
    return float(np.sum(np.abs(turn)))


def narrowest_gap(built: np.ndarray, path: np.ndarray, cell: float) -> float:
    """Least free width (m) at the path's cells: twice the largest free disk covering each."""
    padded = np.pad(built, 1, constant_values=True)
    dt = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1]
    q = np.argwhere(dt > 0)
    rq = dt[q[:, 0], q[:, 1]]
    chunk = max(1, 2_000_000 // max(1, len(q)))
    best = np.inf
    for i in range(0, len(path), chunk):
        p = path[i:i + chunk].astype(float)
        d = np.hypot(p[:, None, 0] - q[None, :, 0], p[:, None, 1] - q[None, :, 1])
        cover = np.where(d <= rq[None, :], rq[None, :], 0.0).max(axis=1)
        best = min(best, float(cover.min()))
    return 2.0 * best * cell


def exposure(spec: WorldSpec, points: np.ndarray) -> float:
    """Share of the time of a polyline (k, 2, m) flown at cruise speed from t = 0 with a threat's
    footprint within :data:`EXPOSURE_DISTANCE` m."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] == 0:
        return 0.0
    t = np.arange(0.0, cum[-1] / spec.vehicle.cruise_speed, EXPOSURE_STEP)
    s = t * spec.vehicle.cruise_speed
    pos = np.stack([np.interp(s, cum, points[:, 0]), np.interp(s, cum, points[:, 1])], axis=1)
    return float(np.mean(nearest_threat(spec, pos, t) <= EXPOSURE_DISTANCE))


def measure(spec: WorldSpec) -> dict[str, float]:
    """The difficulty metrics of ``spec`` (module docstring), in the order of :data:`METRICS`."""
    cell = spec.cell_size
    built = static_occupancy(spec, 0.0)
    grown = static_occupancy(spec, spec.inflation)
    a, b = cell_of(spec, spec.start), cell_of(spec, spec.goal)
    straight = math.dist(a, b) * cell
    out = {"density": float(built.mean()), "straight": straight}
    path = shortest_path(grown, a, b)
    if path is None:
        return out | {"path_length": math.inf, "path_ratio": math.inf, "tortuosity": math.nan,
                      "exposure": math.nan, "narrowest_gap": math.nan}
    length = float(np.sum(np.hypot(*np.diff(path, axis=0).T))) * cell
    corners = pruned(grown, path)
    corner_len = float(np.sum(np.hypot(*np.diff(corners, axis=0).T))) * cell
    world = np.asarray(spec.origin) + (path[:, ::-1] + 0.5) * cell  # (row, col) -> (x, y)
    return out | {"path_length": length, "path_ratio": length / straight if straight > 0 else 1.0,
                  "tortuosity": turning(corners) / corner_len if corner_len > 0 else 0.0,
                  "exposure": exposure(spec, world), "narrowest_gap": narrowest_gap(built, path, cell)}
