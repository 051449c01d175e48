"""Fronts of moving threats with velocities, from consecutive full scans.

:class:`ThreatTracker` takes every full scan and finds the *fronts* of
moving threats: 8-connected groups of cells occupied now but free at an
earlier scan at least ``baseline`` seconds old (both observed). Each front's
velocity is its advance (its largest distance from the old occupancy, as in
sim/prediction.py, capped) along the mean offset of its cells from their
nearest old occupied cell that was once seen free (a missile filling its
street moves away from its own old cells, not from the buildings beside it;
the nearest of any kind when none is within reach), unless that differs by
more than 60 degrees from the way from the cells its old body vacated to
them (a missile coming out of a volume that stays, seen from the nearest old
cells, grows sideways along the volume's edge); the cells of its body within
``extent`` of it move with it, so two trucks merged into one body, or a
missile leaving a volume, keep their own motions. A front farther from every
old footprint than a threat can move appeared (a radar popping up) and gets
no velocity. A slow threat crosses a cell boundary only every few scans, so
fronts are remembered for ``memory`` seconds, each extrapolated from the
time it was seen, and up to ``hidden_memory`` seconds while predicted inside
a volume that is not moving (a missile crossing an opaque volume is hidden
from the sensor until it comes out).

The crossing map, the motion prediction's users and the safety layer read
its ``points``, ``velocities`` and ``times``.

Units: metres, seconds; positions are world (x, y).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy import ndimage

from worlds.tuning import TrackerTuning


_EIGHT = np.ones((3, 3), dtype=bool)


class ThreatTracker:
    """Fronts of moving threats with velocities, from consecutive scans.

    Parameters
    ----------
    origin : (x0, y0)
        World coordinates of cell (0, 0)'s lower-left corner, metres.
    cell : float
        Cell width, metres.
    max_speed : float
        Cap on an estimated threat speed, m/s.
    tuning : worlds.tuning.TrackerTuning
        The baseline between the scans compared, how long fronts are
        remembered (seen, and hidden in a still volume), a body's extent, the
        slow-threat bound, the agreement angle and the rasterisation slack;
        each field says its unit and why.

    Attributes
    ----------
    points : ndarray, shape (m, 2)
        World positions (m) of the remembered front cells when they were seen.
    velocities : ndarray, shape (m, 2)
        Their estimated velocities, m/s.
    times : ndarray, shape (m,)
        When each was seen, seconds.
    """

    def __init__(self, origin: tuple[float, float], cell: float, max_speed: float,
                 tuning: TrackerTuning = TrackerTuning()):
        if not (cell > 0 and max_speed >= 0 and tuning.memory <= tuning.hidden_memory):
            raise ValueError(f"need cell > 0, max_speed >= 0 and memory <= hidden_memory; got {cell}, {max_speed}, "
                             f"{tuning.memory}, {tuning.hidden_memory}")
        self.origin = (float(origin[0]), float(origin[1]))
        self.cell = float(cell)
        self.max_speed = float(max_speed)
        self.tuning = tuning
        self.baseline = float(tuning.baseline)
        self.memory = float(tuning.memory)
        self.hidden_memory = float(tuning.hidden_memory)
        self.extent = float(tuning.extent)
        # cos of the largest angle between a front's two motion estimates for the first to be kept
        self._agree = math.cos(math.radians(tuning.agree))
        self._history: deque[tuple[float, np.ndarray, np.ndarray]] = deque(maxlen=tuning.history)
        #: (t seen, points (m, 2), velocities (m, 2), on a front (m,)) per scan that found motion
        self._fronts: deque[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = deque()
        self._ever_free: np.ndarray | None = None  # cells once seen free: not part of a building
        self.points = np.zeros((0, 2))
        self.velocities = np.zeros((0, 2))
        self.times = np.zeros(0)

    def update(self, raw: np.ndarray, seen: np.ndarray, t: float) -> None:
        """Take a full scan: ``raw`` and ``seen`` (rows, cols) bool, at ``t`` seconds."""
        ref = None
        for snap in reversed(self._history):
            if t - snap[0] >= self.baseline:
                ref = snap
                break
        if self._ever_free is None:
            self._ever_free = np.zeros(raw.shape, dtype=bool)
        self._ever_free |= seen & ~raw
        self._history.append((float(t), raw.copy(), seen.copy()))
        found = None if ref is None else self._detect(raw, seen, t, *ref)
        still = raw & self._ever_free  # volumes, not buildings
        if found is not None:
            c, r = self._cells(found[0], raw.shape)
            still[r, c] = False  # a moving volume hides nothing for long
        self._forget(still, t)
        if found is not None:
            self._fronts.append((float(t),) + found)
        if self._fronts:
            self.points = np.concatenate([f[1] for f in self._fronts])
            self.velocities = np.concatenate([f[2] for f in self._fronts])
            self.times = np.concatenate([np.full(len(f[1]), f[0]) for f in self._fronts])
        else:
            self.points, self.velocities, self.times = np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0)

    def _cells(self, pts: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """(cols, rows) int of world points (m, 2) metres, clipped into a grid of ``shape``."""
        c = np.clip(np.floor((pts[:, 0] - self.origin[0]) / self.cell).astype(int), 0, shape[1] - 1)
        r = np.clip(np.floor((pts[:, 1] - self.origin[1]) / self.cell).astype(int), 0, shape[0] - 1)
        return c, r

    def _forget(self, still: np.ndarray, t: float) -> None:
        """Drop remembered fronts older than ``memory``, unless hidden.

        A front's cells predicted (within a cell) into a volume that is not moving,
        ``still`` (rows, cols) bool, may be a threat passing through it (a
        missile inside a radar's cylinder): it is kept up to ``hidden_memory``
        seconds. Elsewhere the scan shows where it went.
        """
        support = ndimage.binary_dilation(still, structure=_EIGHT)
        kept: deque[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = deque()
        for t_seen, pts, vels, front in self._fronts:
            age = t - t_seen
            if age <= self.memory:
                kept.append((t_seen, pts, vels, front))
            elif age <= self.hidden_memory:
                # Only the front cells themselves: the cells they carried may
                # be the still volume's own (a merged radar), and would haunt it.
                c, r = self._cells(pts + vels * age, still.shape)
                hidden = front & support[r, c]
                if hidden.any():
                    kept.append((t_seen, pts[hidden], vels[hidden], front[hidden]))
        self._fronts = kept

    def _detect(self, raw: np.ndarray, seen: np.ndarray, t: float, t0: float, old: np.ndarray,
                old_seen: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(points (m, 2) m, velocities (m, 2) m/s, on a front (m,) bool) of the bodies that moved since ``t0``, or None.

        A body is an 8-connected group of occupied cells, once seen free,
        holding cells that moved in; it moved (rather than appeared) when cells were vacated
        near it, within what a threat covers in the time between the scans.
        """
        both = seen & old_seen
        new = raw & ~old & both
        if not new.any() or not old.any():
            return None
        # A body holds only cells once seen free, so a threat passing a building
        # does not lend the building its velocity.
        bodies, _ = ndimage.label(raw & self._ever_free, structure=_EIGHT)
        # Each front (an 8-connected group of moved-in cells) gets its own
        # velocity: two trucks merged into one body, or a missile leaving a
        # radar's cylinder, must not share one average.
        fronts, n_fronts = ndimage.label(new & (bodies > 0), structure=_EIGHT)
        if n_fronts == 0:
            return None
        vel, moving = self._front_velocities(fronts, n_fronts, old, old & ~raw & both, t - t0)
        if not moving[1:].any():
            return None
        # The cells of a body that moved take the velocity of their nearest
        # front, within a threat's extent of it (the rest of a merged body,
        # a radar's cylinder say, stays put).
        extent = int(math.ceil(self.extent / self.cell))
        keep = np.where(moving[fronts], fronts, 0)
        near_dist, near_idx = ndimage.distance_transform_edt(keep == 0, return_indices=True)
        owner = keep[near_idx[0], near_idx[1]]
        carried = (bodies > 0) & (near_dist <= extent) & (owner > 0)
        carried &= np.isin(bodies, np.unique(bodies[keep > 0]))
        br, bc = np.nonzero(carried)
        pts = np.stack([self.origin[0] + (bc + 0.5) * self.cell, self.origin[1] + (br + 0.5) * self.cell], axis=1)
        return pts, vel[owner[br, bc]], keep[br, bc] > 0

    def _front_velocities(self, fronts: np.ndarray, n_fronts: int, old: np.ndarray, vacated: np.ndarray,
                          dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Velocity (n + 1, 2) m/s (x east, y north) of each labelled front of ``fronts`` (rows, cols)
        int, and whether it moved (n + 1,) bool (index 0: no front), from the old occupancy
        ``old`` and the cells vacated since, ``vacated`` (rows, cols) bool, ``dt`` seconds ago."""
        slack = self.tuning.slack  # cells
        reach = self.max_speed * dt / self.cell + slack
        slow = min(self.max_speed, self.tuning.slow_speed) * dt / self.cell + slack
        dist, idx = ndimage.distance_transform_edt(~old, return_indices=True)
        vel = np.zeros((n_fronts + 1, 2))
        moving = np.zeros(n_fronts + 1, dtype=bool)
        movable = None  # the old scan's movable bodies and their distance map, made when a front needs them
        for k, slc in enumerate(ndimage.find_objects(fronts), start=1):
            r, c = np.nonzero(fronts[slc] == k)
            r, c = r + slc[0].start, c + slc[1].start
            front = float(dist[r, c].max())
            if front > reach:
                continue  # farther from every old footprint than a threat moves: appeared
            pad = int(math.ceil(reach))
            win = tuple(slice(max(0, sl.start - pad), sl.stop + pad) for sl in slc)
            if not vacated[win].any() and front > slow:
                # Nothing left its place nearby and it grew faster than a slow
                # threat moves: it appeared (a radar popping up). A threat
                # leaving a volume that stays occupied (a missile out of a
                # radar's cylinder) vacates nothing either, hence the bound.
                continue
            if movable is None:
                movable = self._movable(old, idx)
            old_bodies, m_dist, m_idx = movable
            # Within reach of it; else the nearest old cell (a truck first seen
            # where it stood never was seen free there).
            own = m_dist[r, c] <= reach
            nr, nc = np.where(own, m_idx[0][r, c], idx[0][r, c]), np.where(own, m_idx[1][r, c], idx[1][r, c])
            off = np.stack([r - nr, c - nc], axis=1).astype(float).mean(axis=0)
            mine = np.unique(old_bodies[nr, nc])
            vr, vc = np.nonzero(vacated[win] & np.isin(old_bodies[win], mine[mine > 0]))
            if len(vr):
                # A body moved from where it left to where it came: the
                # centroids of the cells its old body vacated and of the new
                # ones. The nearest old cell may be a volume's that stays (a
                # missile leaving it looks as if it grew sideways out of it);
                # trust it only when the two agree.
                back = np.array([r.mean() - (vr.mean() + win[0].start), c.mean() - (vc.mean() + win[1].start)])
                nb, no = math.hypot(back[0], back[1]), math.hypot(off[0], off[1])
                if nb > 0 and (no == 0 or float(back @ off) < self._agree * nb * no):
                    off = back
            norm = math.hypot(off[0], off[1])
            if norm == 0:
                continue
            speed = min(front * self.cell / dt, self.max_speed)
            vel[k] = np.array([off[1], off[0]]) * (speed / norm)  # (x east, y north) m/s
            moving[k] = True
        return vel, moving

    def _movable(self, old: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The old scan's bodies of cells once seen free (labels, rows x cols) and the distance
        (cells) and index maps to the nearest of them (the nearest old cell ``idx`` when none)."""
        movable = old & self._ever_free
        old_bodies, _ = ndimage.label(movable, structure=_EIGHT)
        # The nearest old cell that can have moved (once seen free): a
        # missile filling a street moves away from its own old cells,
        # not from the buildings beside it (battlefield 5033 read east).
        if movable.any():
            m_dist, m_idx = ndimage.distance_transform_edt(~movable, return_indices=True)
        else:  # (its transform would measure from outside the grid)
            m_dist, m_idx = np.full(old.shape, np.inf), idx
        return old_bodies, m_dist, m_idx

    def predicted(self, t: float) -> np.ndarray:
        """(m, 2) front positions extrapolated to time ``t`` (s), metres."""
        return self.points + self.velocities * np.maximum(0.0, t - self.times)[:, None]
