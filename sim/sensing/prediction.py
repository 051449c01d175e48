"""Clearance from moving threats, estimated from consecutive scans.

The planner sees where threats were at the last scan, but a missile keeps
moving until the next one. The sensor, not the world file, says how fast:
a cell occupied now but free at the previous scan (both observed) belongs to
something that moved in, or appeared. For every 8-connected group of such
cells, the front advance is the largest distance (cells) of the group from
the previous scan's occupancy; divided by the time between scans it gives a
speed, capped at ``max_speed``. The group is then grown by the distance that
speed covers over ``horizon`` seconds (the time until the next scan plus the
time the vehicle needs to react), so the planner keeps clear of where the
threat can be before it next looks.

A group farther from every old footprint than ``max_speed`` covers between
scans did not move there: it appeared (a radar popping up, or a threat
entering the sensor's range) and is not grown; from the next scan on it is
tracked like any other. A static obstacle is never grown.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from worlds.tuning import PredictionTuning

_EIGHT = np.ones((3, 3), dtype=bool)


def disk(radius: int) -> np.ndarray:
    """(2r+1, 2r+1) bool disk structuring element of ``radius`` cells."""
    r = np.arange(-radius, radius + 1)
    return r[:, None] ** 2 + r[None, :] ** 2 <= radius * radius + 1e-9


class MotionInflator:
    """Grows cells that moved in since the last scan.

    Parameters
    ----------
    cell_size : float
        Metres per cell.
    horizon : float
        Seconds to look ahead (at least the sensing period).
    max_speed : float
        Cap on an estimated threat speed, m/s.
    tuning : worlds.tuning.PredictionTuning
        The rasterisation slack on a threat's advance between two scans
        (its ``horizon_periods`` is the caller's: ``horizon`` is given).

    Attributes
    ----------
    speeds : list of float
        Estimated speeds (m/s) of the moving groups of the last update.
    """

    def __init__(self, cell_size: float, horizon: float, max_speed: float,
                 tuning: PredictionTuning = PredictionTuning()):
        if cell_size <= 0 or horizon < 0 or max_speed < 0:
            raise ValueError(
                f"need cell_size > 0, horizon >= 0, max_speed >= 0; got {cell_size}, {horizon}, {max_speed}"
            )
        self.cell_size = float(cell_size)
        self.horizon = float(horizon)
        self.max_speed = float(max_speed)
        self.slack = float(tuning.slack)
        self._prev: np.ndarray | None = None
        self._prev_seen: np.ndarray | None = None
        self._prev_t = 0.0
        self.speeds: list[float] = []

    def reset(self) -> None:
        self._prev = None
        self.speeds = []

    def update(self, raw: np.ndarray, seen: np.ndarray, t: float) -> np.ndarray:
        """Take a scan and return the extra cells to block.

        Parameters
        ----------
        raw : ndarray of bool, shape (rows, cols)
            Uninflated occupancy of this scan.
        seen : ndarray of bool, shape (rows, cols)
            Cells this scan observed.
        t : float
            Time of the scan, seconds.

        Returns
        -------
        ndarray of bool, shape (rows, cols)
            Cells to add to the planner's occupancy (all False at the first scan).
        """
        extra = np.zeros(raw.shape, dtype=bool)
        self.speeds = []
        if self._prev is not None and t > self._prev_t:
            dt = t - self._prev_t
            new = raw & ~self._prev & seen & self._prev_seen
            if new.any():
                labels, n = ndimage.label(new, structure=_EIGHT)
                # Distance of every cell from the previous occupancy, in cells.
                dist = ndimage.distance_transform_edt(~self._prev) if self._prev.any() else None
                fronts = (
                    ndimage.maximum(dist, labels, np.arange(1, n + 1))
                    if dist is not None
                    else np.full(n, np.inf)
                )
                fronts = np.atleast_1d(fronts)
                reach = self.max_speed * dt / self.cell_size + self.slack  # cells
                boxes = ndimage.find_objects(labels)
                for i, front in enumerate(fronts, start=1):
                    if front > reach:
                        # Farther from every old footprint than any threat moves in dt:
                        # it appeared (a radar popping up), it did not move.
                        self.speeds.append(0.0)
                        continue
                    speed = min(float(front) * self.cell_size / dt, self.max_speed)
                    self.speeds.append(speed)
                    grow = math.ceil(speed * self.horizon / self.cell_size)
                    if grow > 0:
                        # Dilated within the group's box grown by the radius: the same
                        # cells as dilating the whole map, at a fraction of the cost.
                        rs, cs = boxes[i - 1]
                        r0, r1 = max(0, rs.start - grow), min(raw.shape[0], rs.stop + grow)
                        c0, c1 = max(0, cs.start - grow), min(raw.shape[1], cs.stop + grow)
                        group = labels[r0:r1, c0:c1] == i
                        extra[r0:r1, c0:c1] |= ndimage.binary_dilation(group, structure=disk(grow))
        self._prev = raw.copy()
        self._prev_seen = seen.copy()
        self._prev_t = float(t)
        return extra
