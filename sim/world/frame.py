"""Where the grid lies in the world: :class:`GridFrame` maps points to cells and back.

Convention: the grid's lower-left corner is the world point ``origin = (x0, y0)``;
a cell is ``(row, col)`` with

    row = floor((y - y0) / cell),   col = floor((x - x0) / cell)

so rows grow with y (north) and columns with x (east), and the centre of
cell ``(row, col)`` is ``(x0 + (col + 0.5) * cell, y0 + (row + 0.5) * cell)``.
Plot grids with ``origin="lower"``. The sensor, the tracker, the safety
layer, the plan policy and the video all place cells through one frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from worlds.spec import WorldSpec


@dataclass(frozen=True)
class GridFrame:
    """Where the grid lies in the world.

    Parameters
    ----------
    origin : (x0, y0)
        World coordinates of the lower-left corner of cell (0, 0), metres.
    cell : float
        Cell width, metres.
    shape : (rows, cols)
        Cells along y and x.
    """

    origin: tuple[float, float]
    cell: float
    shape: tuple[int, int]

    @classmethod
    def from_spec(cls, spec: WorldSpec) -> "GridFrame":
        """The frame of a world: its origin, cell size and (rows, cols)."""
        return cls((float(spec.origin[0]), float(spec.origin[1])), float(spec.cell_size), spec.shape)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) metres; matplotlib's ``extent`` order."""
        x0, y0 = self.origin
        return (x0, x0 + self.shape[1] * self.cell, y0, y0 + self.shape[0] * self.cell)

    def cell_to_world(self, cells: Sequence[int] | np.ndarray) -> np.ndarray:
        """Centres of cells in metres.

        Parameters
        ----------
        cells : array_like of int, shape (2,) or (n, 2)
            ``(row, col)`` pairs.

        Returns
        -------
        ndarray of float, shape (2,) or (n, 2)
            ``(x, y)`` of each cell centre, metres.
        """
        c = np.asarray(cells)
        if c.shape[-1:] != (2,) or c.ndim > 2:
            raise ValueError(f"cells must have shape (2,) or (n, 2) of (row, col), got shape {c.shape}")
        x = self.origin[0] + (c[..., 1] + 0.5) * self.cell
        y = self.origin[1] + (c[..., 0] + 0.5) * self.cell
        return np.stack([x, y], axis=-1).astype(float)

    def world_to_cell(self, xy: Sequence[float] | np.ndarray, clip: bool = False) -> tuple[int, int] | np.ndarray:
        """The cell holding each point.

        Parameters
        ----------
        xy : array_like of float, shape (2,), (3,) or (n, 2), (n, 3)
            Points in metres; a z column is ignored.
        clip : bool, default False
            Clamp points outside the grid to the nearest border cell instead
            of raising.

        Returns
        -------
        tuple of int or ndarray of int, shape (n, 2)
            ``(row, col)`` for a single point, else an (n, 2) array. A point
            on the far edge (``x = x_max``) belongs to the last cell.

        Raises
        ------
        ValueError
            If a point lies outside the grid and ``clip`` is False.
        """
        a = np.asarray(xy, dtype=float)
        single = a.ndim == 1
        a = np.atleast_2d(a)
        if a.ndim != 2 or a.shape[1] not in (2, 3):
            raise ValueError(f"points must have shape (2,), (3,) or (n, 2|3), got {np.shape(xy)}")
        rows, cols = self.shape
        fc = (a[:, 0] - self.origin[0]) / self.cell
        fr = (a[:, 1] - self.origin[1]) / self.cell
        eps = 1e-9
        if not clip:
            bad = (fc < -eps) | (fr < -eps) | (fc > cols + eps) | (fr > rows + eps) | ~np.isfinite(fc + fr)
            if bad.any():
                p = a[np.flatnonzero(bad)[0], :2]
                x0, x1, y0, y1 = self.extent
                raise ValueError(
                    f"point ({p[0]:g}, {p[1]:g}) m is outside the grid x in [{x0:g}, {x1:g}], "
                    f"y in [{y0:g}, {y1:g}]; pass clip=True to clamp it"
                )
        r = np.clip(np.floor(fr), 0, rows - 1).astype(np.int64)
        c = np.clip(np.floor(fc), 0, cols - 1).astype(np.int64)
        out = np.stack([r, c], axis=1)
        return (int(out[0, 0]), int(out[0, 1])) if single else out

    def world_to_fractional(self, xy: Sequence[float] | np.ndarray) -> np.ndarray:
        """Points in fractional cell coordinates, cell centres at whole numbers.

        Parameters
        ----------
        xy : array_like, shape (2,) or (n, 2)
            Metres.

        Returns
        -------
        ndarray of float, shape (2,) or (n, 2)
            ``(row, col)``: the centre of cell (r, c) maps to (r, c). For
            drawing positions on a map of cells; no bounds check.
        """
        p = np.asarray(xy, dtype=float)
        row = (p[..., 1] - self.origin[1]) / self.cell - 0.5
        col = (p[..., 0] - self.origin[0]) / self.cell - 0.5
        return np.stack([row, col], axis=-1)


def cell_to_world(frame: GridFrame, cells: Sequence[int] | np.ndarray) -> np.ndarray:
    """Cell centres in metres; see :meth:`GridFrame.cell_to_world`."""
    return frame.cell_to_world(cells)


def world_to_cell(frame: GridFrame, xy: Sequence[float] | np.ndarray, clip: bool = False) -> tuple[int, int] | np.ndarray:
    """Cells of points; see :meth:`GridFrame.world_to_cell`."""
    return frame.world_to_cell(xy, clip)
