"""The safety layer's static map: the sensed occupancy and its nearest-cell transforms, made as read.

:class:`StaticMap` holds what ``scipy.ndimage.distance_transform_edt(...,
return_indices=True)`` of the occupancy (nearest occupied cell) and of its
complement (nearest free cell) would return, but makes a row of them only when
a check first reads it (sim/decide/_static_map_kernels.py repeats scipy's
algorithm, ties included): a scan's checks read a few dozen of its 300 rows.
Its buffers are made once per grid shape and reused scan after scan.
"""

from __future__ import annotations

import numpy as np

from sim.decide import _static_map_kernels as SK


class StaticMap:
    """The last occupancy taken, with its transforms made row by row on demand.

    Parameters
    ----------
    shape : (rows, cols)
        The occupancy's shape (the sensor's sample grid).
    """

    def __init__(self, shape: tuple[int, int]):
        rows, cols = shape
        self.shape = (rows, cols)
        self.occupied = np.zeros(shape, dtype=bool)
        self._made = np.zeros(2, dtype=bool)  # each map's first pass (column by column)
        self._near = [np.empty(shape, dtype=np.int32) for _ in range(3)]  # first pass, rows, cols
        self._free = [np.empty(shape, dtype=np.int32) for _ in range(3)]
        self._near_done = np.zeros(rows, dtype=bool)
        self._free_done = np.zeros(rows, dtype=bool)
        self._above = np.empty(shape, dtype=np.int32)
        self._g = np.empty(cols, dtype=np.int64)
        self.maps = (self.occupied, self._near[1], self._near[2], self._free[1], self._free[2])

    def take(self, occupied: np.ndarray) -> None:
        """Take a new occupancy (rows, cols) bool (copied); no row of its transforms is made yet."""
        self.occupied[:] = occupied
        self._made[:] = False
        self._near_done[:] = False
        self._free_done[:] = False

    def prepare(self, traj: np.ndarray, x0: float, y0: float, cell: float) -> tuple[np.ndarray, ...]:
        """Make the rows the static clearance of the samples of ``traj`` (k, n, 2) m reads, the grid at
        ``x0``, ``y0`` (m) with cells of ``cell`` (m); returns (occupied, nearest occupied rows,
        cols, nearest free rows, cols), (rows, cols) each, as ``_safety_kernels.static_clearances``
        takes them (only the rows made are valid)."""
        SK.ensure_rows(traj, self.occupied, x0, y0, cell, self._made, *self._near, self._near_done,
                       *self._free, self._free_done, self._above, self._g)
        return self.maps
