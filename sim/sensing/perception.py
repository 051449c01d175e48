"""What the vehicle knows after a scan: the planner's occupancy and what blocks the plan flown.

Every full scan (:meth:`Perception.scan`) updates, in order: the sensor's
grids; the motion prediction (cells that moved in are grown by what their
threat covers before the sensor looks again, sim/sensing/prediction.py); the
tracker, on the sensor's opaque view (no radars' cylinders: a missile inside
one stays in sight); the body tracks (sim/sensing/tracks.py, the same view); the
shield's view (the fronts and the tracked movers' cells, :attr:`Perception.shield`, and
the sensed occupancy less the movers' cells, :attr:`Perception.shield_static`); the crossing map (cells a tracked front passes while the
vehicle would be there, sim/sensing/crossing.py). The planner's occupancy is
the sensed cells, the growth and the crossings.

The growth says where a threat may be before the next look. The planner
keeps clear of all of it (without the far growth convoy A* met trucks in
their lanes and timed out), but a plan already flown is not blocked by growth
where the vehicle cannot be by then (what the sensor saw there, and the
crossing map, still block it): a hunter's growth 17 m off closed every way
across its street in turn. :attr:`held` is that occupancy. The vehicle's
reach is its top speed times the growth's horizon, plus the inflation and a
cell's diagonal.

A short look between scans (:meth:`Perception.look`) rescans near the
vehicle and returns the sensed cells and the near growth of the last scan.
"""

from __future__ import annotations

import math

import numpy as np

from sim.sensing.crossing import CrossingMap
from sim.sensing.prediction import MotionInflator
from sim.sensing.sensor import Sensor
from sim.sensing.tracker import ThreatTracker
from sim.sensing.tracks import BodyTracker, ThreatSet


class Perception:
    """The sensor, the prediction, the tracker and the crossing map of one flight.

    Parameters
    ----------
    sensor : Sensor
    inflator : MotionInflator
    tracker : ThreatTracker
    crossing_map : CrossingMap
    tracks : BodyTracker
        The body tracks (Kalman filters) the shield reads.
    max_speed : float
        The vehicle's top speed, m/s (its reach before the growth is renewed).

    Attributes
    ----------
    extra : ndarray of bool, shape (rows, cols)
        The last scan's motion growth.
    far_extra : ndarray of bool, shape (rows, cols)
        The part of it beyond the vehicle's reach that the sensor did not see
        and no crossing covers: planned round, but blocking no plan flown.
    near_extra : ndarray of bool, shape (rows, cols)
        The rest of the growth (what a short look checks the plan against).
    crossing : ndarray of bool, shape (rows, cols)
        The last scan's crossing cells.
    shield : ThreatSet
        What the shield checks moves against as moving: the tracker's fronts and the
        tracked movers' cells, each with its velocity and the time it was seen.
    shield_static : ndarray of bool, shape (rows * k, cols * k)
        The sensor's samples that hit (k a side per cell, sim/sensing/sensor.py's ``fine``)
        less those in the cells of the movers seen in the last scan: what the shield treats
        as standing where it was seen, at the samples' pitch (a cell is coarser than the
        obstacle in it; its samples are not).
    reach : float
        Metres the vehicle can be from here before the growth is renewed.
    """

    def __init__(self, sensor: Sensor, inflator: MotionInflator, tracker: ThreatTracker, crossing_map: CrossingMap,
                 tracks: BodyTracker, max_speed: float):
        self.sensor = sensor
        self.tracks = tracks
        self.inflator = inflator
        self.tracker = tracker
        self.crossing_map = crossing_map
        frame = sensor.frame
        self.frame = frame
        self.reach = max_speed * inflator.horizon + sensor.inflation + math.sqrt(2.0) * frame.cell
        rows, cols = frame.shape
        self._cell_x = frame.origin[0] + (np.arange(cols) + 0.5) * frame.cell  # cell centres, m
        self._cell_y = frame.origin[1] + (np.arange(rows) + 0.5) * frame.cell
        self.extra = np.zeros(frame.shape, dtype=bool)
        self.far_extra = np.zeros(frame.shape, dtype=bool)
        self.near_extra = np.zeros(frame.shape, dtype=bool)
        self.crossing = np.zeros(frame.shape, dtype=bool)
        self.shield = ThreatSet(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
        k = sensor.samples
        self.shield_static = np.zeros((frame.shape[0] * k, frame.shape[1] * k), dtype=bool)
        self._moving_fine = np.zeros_like(self.shield_static)

    @property
    def threats(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The tracked fronts: points (m, 2) m when seen, velocities (m, 2) m/s, times seen (m,) s."""
        tr = self.tracker
        return tr.points, tr.velocities, tr.times

    def scan(self, t: float, position: np.ndarray) -> np.ndarray:
        """A full scan at ``t`` (s) from ``position`` (m): the planner's occupancy (rows, cols) bool (a new array)."""
        sensor = self.sensor
        sensor.scan(position)
        seen = sensor.last_observed
        self.extra = self.inflator.update(sensor.raw, seen, t)
        tracker = self.tracker
        tracker.update(sensor.raw_opaque, seen, t)
        tracks = self.tracks
        tracks.update(sensor.raw_opaque, seen, t)
        movers = tracks.threats
        if len(movers.times):
            self.shield = ThreatSet(np.concatenate([tracker.points, movers.points]),
                                    np.concatenate([tracker.velocities, movers.velocities]),
                                    np.concatenate([tracker.times, movers.times]))
        else:
            self.shield = ThreatSet(tracker.points, tracker.velocities, tracker.times)
        k = sensor.samples
        # Each cell's k x k samples, written in place (the scan allocates nothing for it).
        rows, cols = tracks.moving_cells.shape
        self._moving_fine.reshape(rows, k, cols, k)[:] = tracks.moving_cells[:, None, :, None]
        np.greater(sensor.fine, self._moving_fine, out=self.shield_static)  # hit and not a mover's
        occ = sensor.occupied | self.extra
        if len(tracker.points):
            here = tuple(int(x) for x in self.frame.world_to_cell(position[:2], clip=True))
            self.crossing = self.crossing_map.blocked(occ, here, tracker.points, tracker.velocities, t - tracker.times)
        else:
            self.crossing[:] = False
        self.far_extra[:] = False
        if self.extra.any():
            dx = self._cell_x - position[0]
            dy = self._cell_y - position[1]
            np.greater(dy[:, None] ** 2 + dx[None, :] ** 2, self.reach ** 2, out=self.far_extra)
            self.far_extra &= self.extra & ~sensor.occupied & ~self.crossing
        self.near_extra = self.extra & ~self.far_extra
        return occ | self.crossing

    def static_occupancy(self) -> np.ndarray:
        """The last scan's obstacles less the tracked movers, inflated as the sensor inflates:
        (rows, cols) bool, a new array. The grid of a planner that plans in time (the movers are
        in its forecast, sim/sensing/forecast.py), and what blocks its plan."""
        return self.sensor.inflated(self.shield_static)

    def held(self, occ: np.ndarray) -> np.ndarray:
        """What blocks the plan flown, of the planner's occupancy ``occ`` (rows, cols) bool: a new array."""
        return occ & ~self.far_extra

    def look(self, position: np.ndarray, radius: float) -> np.ndarray:
        """A short look within ``radius`` (m) of ``position`` (m): the sensed cells and the last
        scan's near growth, (rows, cols) bool (a new array)."""
        self.sensor.scan(position, radius=min(radius, self.sensor.range))
        return self.sensor.occupied | self.near_extra
