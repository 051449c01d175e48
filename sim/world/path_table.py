"""Where every path-following body is at time t, for all of them at once.

:meth:`worlds.schema.PathSpec.position` is the definition (a polyline
followed at constant speed, ``loop`` or ``pingpong``, with a ``phase``);
it rebuilds the polyline's arc-length table at every call, which made the
scene's threat update the largest cost of a headless flight. A
:class:`PathTable` packs the tables of many paths once, and
:meth:`PathTable.positions` evaluates them all at one time in a numba
kernel that repeats ``np.interp``'s arithmetic, so its positions equal
``PathSpec.position``'s (tests/test_path_table.py holds them to 1e-9).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from worlds.schema import PathSpec


class PathTable:
    """The arc-length tables of ``paths``, each at its own height.

    Parameters
    ----------
    paths : sequence of PathSpec
        n paths.
    heights : sequence of float
        z (m) of each path's body centre, n of them.

    Attributes
    ----------
    n : int
        Number of paths.
    """

    def __init__(self, paths: Sequence[PathSpec], heights: Sequence[float]):
        if len(paths) != len(heights):
            raise ValueError(f"need one height per path, got {len(paths)} paths and {len(heights)} heights")
        self.n = len(paths)
        polylines = []
        for path in paths:
            pts = path.array
            if path.mode == "loop":
                pts = np.vstack([pts, pts[:1]])
            polylines.append(pts)
        width = max((len(p) for p in polylines), default=1)
        self._pts = np.zeros((self.n, width, 2))
        self._cum = np.full((self.n, width), np.inf)
        self._count = np.zeros(self.n, dtype=np.int64)
        self._length = np.zeros(self.n)
        self._speed = np.array([p.speed for p in paths], dtype=float)
        self._phase = np.array([p.phase for p in paths], dtype=float)
        self._pingpong = np.array([p.mode == "pingpong" for p in paths], dtype=np.bool_)
        self._z = np.asarray(heights, dtype=float).reshape(self.n)
        for i, pts in enumerate(polylines):
            # The same numpy calls as PathSpec.position, so the tables are bit-equal.
            seg = np.hypot(*np.diff(pts, axis=0).T)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            self._pts[i, :len(pts)] = pts
            self._cum[i, :len(pts)] = cum
            self._count[i] = len(pts)
            self._length[i] = cum[-1]
        self._out = np.zeros((self.n, 3))

    def positions(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """Every path's body centre at time ``t`` (s; negative times hold the t = 0 point).

        Parameters
        ----------
        t : float
            Seconds.
        out : ndarray, shape (n, 3), optional
            Buffer to write into; default the table's own (overwritten by
            the next call).

        Returns
        -------
        ndarray, shape (n, 3)
            Metres.
        """
        buf = self._out if out is None else out
        _positions(float(t), self._pts, self._cum, self._count, self._length, self._speed, self._phase,
                   self._pingpong, self._z, buf)
        return buf


@njit(cache=True)
def _interp(s: float, cum: np.ndarray, fp: np.ndarray, count: int) -> float:
    """``np.interp(s, cum[:count], fp[:count])`` for ``cum[0] <= s``, with numpy's arithmetic."""
    if s >= cum[count - 1]:
        return fp[count - 1]
    j = 0
    while cum[j + 1] <= s:
        j += 1
    slope = (fp[j + 1] - fp[j]) / (cum[j + 1] - cum[j])
    v = slope * (s - cum[j]) + fp[j]
    if np.isnan(v):
        v = slope * (s - cum[j + 1]) + fp[j + 1]
        if np.isnan(v) and fp[j] == fp[j + 1]:
            v = fp[j]
    return v


@njit(cache=True)
def _positions(t, pts, cum, count, length, speed, phase, pingpong, z, out):
    tt = max(t, 0.0)
    for i in range(out.shape[0]):
        s = tt * speed[i] + phase[i]
        L = length[i]
        if pingpong[i]:
            s = L - abs(np.mod(s, 2.0 * L) - L)
        else:
            s = np.mod(s, L)
        n = count[i]
        out[i, 0] = _interp(s, cum[i], pts[i, :, 0], n)
        out[i, 1] = _interp(s, cum[i], pts[i, :, 1], n)
        out[i, 2] = z[i]
