"""Moving bodies as tracks: connected groups of the sensor's opaque view, each a Kalman filter.

Every full scan, :class:`BodyTracker`:

1. finds the *bodies*: 8-connected groups of opaque occupied cells that were
   once seen free (a building's cells never are, so only what moved in is a
   body; a missile inside a radar's cylinder stays in the opaque view);
2. predicts every track to now (sim/sensing/kalman.py, constant velocity,
   white-noise acceleration ``accel_noise``);
3. associates tracks and bodies one to one by
   :func:`scipy.optimize.linear_sum_assignment` on the distance from a
   track's predicted position to a body's centre, within a gate: the speed
   bound times ``gate_factor`` times the time since the track was last seen,
   plus ``gate`` metres;
4. updates the associated tracks with their body's centre (noise
   ``measurement``; the gate instead when the body's cell count changed by more
   than ``reshaped`` times since, as when two bodies merge or one is half out
   of sight: its centre then moved without the body moving); a track unseen for more than ``lost`` seconds is
   dropped; a body left over is born as a track at rest with the speed
   bound as its velocity's standard deviation;
5. calls a track *confirmed* once seen in ``confirm`` scans, and a *mover*
   once confirmed and its filtered position has left its birthplace by
   ``moved`` metres.

A mover's cells (the body it was last seen as, carried at its filtered
velocity) are what the shield (sim/decide/safety.py) treats as a moving
threat, and what it takes out of its static map: before, the hunter's body
in the last scan was a wall in the shield's static map, every fast move
"hit" it, and the vehicle was caught dithering (battlefield A* 7081).

The shield assumes no threat moves faster than ``speed_bound``. A confirmed
track, seen in this scan as the same shape, whose filtered speed exceeds the
bound by more than twice its own standard deviation breaks that assumption: :attr:`BodyTracker.over_bound`
records it, and the flight's result says so.

Units: metres, seconds; positions are world (x, y).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy import ndimage
from scipy.optimize import linear_sum_assignment

from sim.sensing import kalman
from worlds.tuning import TrackTuning

__all__ = ["BodyTracker", "ThreatSet"]

_EIGHT = np.ones((3, 3), dtype=bool)
#: Cost of a pair outside the gate (never chosen over a gated one; pairs at it are dropped).
_FAR = 1e9


class ThreatSet(NamedTuple):
    """Points of moving threats as the shield reads them.

    Attributes
    ----------
    points : ndarray, shape (m, 2)
        World positions (m) when seen.
    velocities : ndarray, shape (m, 2)
        Their velocities, m/s.
    times : ndarray, shape (m,)
        When each was seen, seconds.
    """

    points: np.ndarray
    velocities: np.ndarray
    times: np.ndarray


def _empty_set() -> ThreatSet:
    return ThreatSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))


class BodyTracker:
    """Tracks of moving bodies from consecutive full scans, each a constant-velocity Kalman filter.

    Parameters
    ----------
    origin : (x0, y0)
        World coordinates (m) of cell (0, 0)'s lower-left corner.
    cell : float
        Cell width, metres.
    tuning : worlds.tuning.TrackTuning
        Speed bound, measurement noise, process noise, gate, confirmation,
        how long an unseen track lives and the mover's distance; each field says its unit and why.

    Attributes
    ----------
    states : ndarray, shape (n, 4)
        Filtered (x, y, vx, vy) of the tracks, m and m/s, at :attr:`t`.
    covariances : ndarray, shape (n, 4, 4)
    ids : ndarray of int, shape (n,)
        A track's number, never reused in a flight.
    hits : ndarray of int, shape (n,)
        Scans each was seen in.
    misses : ndarray of int, shape (n,)
        Scans since each was last seen.
    movers : ndarray of bool, shape (n,)
        Confirmed tracks that have left their birthplace.
    moving_cells : ndarray of bool, shape (rows, cols)
        The cells of the bodies of the movers seen in the last scan.
    threats : ThreatSet
        The movers' cells (their last seen body) with the track's velocity and the time seen.
    over_bound : list of (t s, track id, speed m/s)
        Each track that first broke the speed bound, and when. A threat that moves more
        than the gate between two scans (``gate_factor`` times the bound plus ``gate`` / the
        scan period: 16 m/s at the defaults and a scan every 0.5 s) is never associated,
        so never measured: the bound's check cannot see it.
    fastest : float
        The highest filtered speed (m/s) of a track checked against the bound so far.
    """

    def __init__(self, origin: tuple[float, float], cell: float, tuning: TrackTuning = TrackTuning()):
        if not cell > 0:
            raise ValueError(f"need cell > 0 m, got {cell!r}")
        self.origin = (float(origin[0]), float(origin[1]))
        self.cell = float(cell)
        self.tuning = tuning
        self.states = np.zeros((0, 4))
        self.covariances = np.zeros((0, 4, 4))
        self.ids = np.zeros(0, dtype=np.int64)
        self.hits = np.zeros(0, dtype=np.int64)
        self.misses = np.zeros(0, dtype=np.int64)
        self.movers = np.zeros(0, dtype=bool)
        self._born = np.zeros((0, 2))  # where each was born, m
        self._seen_at = np.zeros(0)  # when each was last seen, s
        self._sizes = np.zeros(0)  # cells of the body each was last seen as
        self._reshaped = np.zeros(0, dtype=bool)  # its body changed shape at the last update
        self._bodies: list[np.ndarray] = []  # each track's last seen cells, (k, 2) world m
        self._next_id = 0
        self._ever_free: np.ndarray | None = None
        self.moving_cells: np.ndarray | None = None
        self.threats = _empty_set()
        self.over_bound: list[tuple[float, int, float]] = []
        self._broke: set[int] = set()
        self.fastest = 0.0
        self.t: float | None = None

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def speeds(self) -> np.ndarray:
        """(n,) filtered speeds of the tracks, m/s."""
        return np.hypot(self.states[:, 2], self.states[:, 3])

    def update(self, raw: np.ndarray, seen: np.ndarray, t: float) -> None:
        """Take a full scan: the opaque occupancy ``raw`` and the observed cells ``seen``, (rows, cols) bool, at ``t`` s."""
        if self.t is not None and not t >= self.t:
            raise ValueError(f"scans come in time order; got t = {t!r} s after {self.t!r} s")
        if self._ever_free is None:
            self._ever_free = np.zeros(raw.shape, dtype=bool)
            self.moving_cells = np.zeros(raw.shape, dtype=bool)
        self._ever_free |= seen & ~raw
        # Only cells seen now: an occluded cell keeps its last value, and a body's stale trail
        # behind it would drag its centre.
        labels, n_bodies = ndimage.label(raw & seen & self._ever_free, structure=_EIGHT)
        rows, cols = np.nonzero(labels)
        lab = labels[rows, cols]
        counts = np.bincount(lab, minlength=n_bodies + 1)[1:]  # cells per body
        centres = self._centres(rows, cols, lab, counts)
        tune = self.tuning
        if len(self.ids):
            self.states, self.covariances = kalman.predict(self.states, self.covariances, t - self.t, tune.accel_noise)
        self.t = float(t)
        track_of = self._associate(centres)  # (n_bodies,) track index or -1
        got = track_of >= 0
        seen_tracks = track_of[got]
        sizes = counts.astype(float)
        if len(seen_tracks):
            change = sizes[got] / self._sizes[seen_tracks]
            reshaped = (change > tune.reshaped) | (change < 1.0 / tune.reshaped)
            noise = np.where(reshaped, tune.gate, tune.measurement)
            x, p = kalman.update(self.states[seen_tracks], self.covariances[seen_tracks], centres[got], noise)
            self.states[seen_tracks], self.covariances[seen_tracks] = x, p
            self._sizes[seen_tracks] = sizes[got]
            self._reshaped[:] = False
            self._reshaped[seen_tracks] = reshaped
        self.misses += 1
        self.misses[seen_tracks] = 0
        self.hits[seen_tracks] += 1
        self._seen_at[seen_tracks] = t
        order = np.argsort(lab, kind="stable")
        cells = np.stack([self.origin[0] + (cols[order] + 0.5) * self.cell,
                          self.origin[1] + (rows[order] + 0.5) * self.cell], axis=1)
        split = np.split(cells, np.cumsum(counts)[:-1]) if n_bodies else []
        for b in np.flatnonzero(got):
            self._bodies[track_of[b]] = split[b]
        self._judge(t)  # before the drops and births: track_of's indices hold until then
        moving_body = np.zeros(n_bodies + 1, dtype=bool)
        moving_body[1:][got] = self.movers[track_of[got]]
        self.moving_cells[:] = False
        self.moving_cells[rows, cols] = moving_body[lab]
        self._drop(self.t - self._seen_at <= tune.lost)
        self._birth(centres[~got], [split[b] for b in np.flatnonzero(~got)], sizes[~got])
        self._threats()

    def _centres(self, rows: np.ndarray, cols: np.ndarray, lab: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """(n, 2) world centres (m) of the n labelled bodies of ``counts`` (n,) cells each."""
        n = len(counts)
        if n == 0:
            return np.zeros((0, 2))
        cx = np.bincount(lab, weights=cols + 0.5, minlength=n + 1)[1:] / counts
        cy = np.bincount(lab, weights=rows + 0.5, minlength=n + 1)[1:] / counts
        return np.stack([self.origin[0] + cx * self.cell, self.origin[1] + cy * self.cell], axis=1)

    def _associate(self, centres: np.ndarray) -> np.ndarray:
        """(n_bodies,) the index of the track each body is assigned to, or -1."""
        track_of = np.full(len(centres), -1, dtype=np.int64)
        if not len(self.ids) or not len(centres):
            return track_of
        tune = self.tuning
        cost = np.hypot(self.states[:, None, 0] - centres[None, :, 0], self.states[:, None, 1] - centres[None, :, 1])
        # The wider reach only for a confirmed track seen in the last scan: one coasting or
        # newborn took a new body 6-13 m off as its own, and read the jump as a speed.
        factor = np.where((self.misses == 0) & (self.hits >= tune.confirm), tune.gate_factor, 1.0)
        reach = factor * tune.speed_bound * (self.t - self._seen_at) + tune.gate
        cost = np.where(cost <= reach[:, None], cost, _FAR)
        ti, bi = linear_sum_assignment(cost)
        ok = cost[ti, bi] < _FAR
        track_of[bi[ok]] = ti[ok]
        return track_of

    def _drop(self, keep: np.ndarray) -> None:
        self.states, self.covariances = self.states[keep], self.covariances[keep]
        self.ids, self.hits, self.misses = self.ids[keep], self.hits[keep], self.misses[keep]
        self.movers, self._born, self._seen_at = self.movers[keep], self._born[keep], self._seen_at[keep]
        self._sizes, self._reshaped = self._sizes[keep], self._reshaped[keep]
        self._bodies = [b for b, k in zip(self._bodies, keep) if k]

    def _birth(self, centres: np.ndarray, bodies: list[np.ndarray], sizes: np.ndarray) -> None:
        """New tracks at ``centres`` (k, 2) m (bodies of ``sizes`` (k,) cells), at rest, their speed
        unknown up to the bound."""
        k = len(centres)
        if k == 0:
            return
        tune = self.tuning
        x = np.zeros((k, 4))
        x[:, :2] = centres
        p = np.zeros((k, 4, 4))
        p[:, 0, 0] = p[:, 1, 1] = tune.measurement ** 2
        p[:, 2, 2] = p[:, 3, 3] = tune.speed_bound ** 2
        self.states = np.concatenate([self.states, x])
        self.covariances = np.concatenate([self.covariances, p])
        self.ids = np.concatenate([self.ids, np.arange(self._next_id, self._next_id + k)])
        self._next_id += k
        self.hits = np.concatenate([self.hits, np.ones(k, dtype=np.int64)])
        self.misses = np.concatenate([self.misses, np.zeros(k, dtype=np.int64)])
        self.movers = np.concatenate([self.movers, np.zeros(k, dtype=bool)])
        self._born = np.concatenate([self._born, centres])
        self._seen_at = np.concatenate([self._seen_at, np.full(k, self.t)])
        self._sizes = np.concatenate([self._sizes, sizes])
        self._reshaped = np.concatenate([self._reshaped, np.zeros(k, dtype=bool)])
        self._bodies.extend(bodies)

    def _judge(self, t: float) -> None:
        """Confirmation, movers, and the speed bound's check."""
        tune = self.tuning
        confirmed = self.hits >= tune.confirm
        away = np.hypot(*(self.states[:, :2] - self._born).T) >= tune.moved
        self.movers |= confirmed & away
        # The bound is checked on confirmed tracks seen in this scan as the same shape: a body
        # merging or coming out of sight moves its centre without moving.
        measured = confirmed & (self.misses == 0) & ~self._reshaped
        if not measured.any():
            return
        speed = self.speeds
        self.fastest = max(self.fastest, float(speed[measured].max()))
        # The speed's standard deviation along the filtered velocity.
        u = self.states[:, 2:] / np.maximum(speed, 1e-9)[:, None]
        sd = np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", u, self.covariances[:, 2:, 2:], u), 0.0))
        for i in np.flatnonzero(measured & (speed - 2.0 * sd > tune.speed_bound)):
            tid = int(self.ids[i])
            if tid not in self._broke:
                self._broke.add(tid)
                self.over_bound.append((round(float(t), 4), tid, round(float(speed[i]), 3)))

    def mover_bodies(self, seen_twice: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The movers now (with ``seen_twice``, also the tracks not yet confirmed that two scans saw
        and that have moved ``moved`` metres from where they were born): filtered states (m, 4)
        (x, y m; vx, vy m/s), covariances (m, 4, 4), and the radius (m) of the body each was last
        seen as, from its filtered centre to its farthest cell's far corner (the cells' half
        diagonal added)."""
        away = np.hypot(*(self.states[:, :2] - self._born).T) >= self.tuning.moved if len(self.ids) else self.movers
        idx = np.flatnonzero(self.movers | (seen_twice & (self.hits >= 2) & away))
        half = 0.5 * math.sqrt(2.0) * self.cell
        radii = np.array([np.max(np.hypot(*(self._bodies[i] - self.states[i, :2]).T)) + half for i in idx]) \
            if len(idx) else np.zeros(0)
        return self.states[idx], self.covariances[idx], radii

    def _threats(self) -> None:
        """The movers' last seen cells, carried at the track's velocity from when they were seen."""
        idx = np.flatnonzero(self.movers)
        if not len(idx):
            self.threats = _empty_set()
            return
        pts = [self._bodies[i] for i in idx]
        n = np.array([len(b) for b in pts])
        # The cells were seen at _seen_at; the filtered velocity is now's.
        self.threats = ThreatSet(np.concatenate(pts), np.repeat(self.states[idx, 2:], n, axis=0),
                                 np.repeat(self._seen_at[idx], n))
