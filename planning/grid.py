"""The paper's grid environment model (section 2.1).

A cell is ``(row, col)``, zero-based; ``occupied[row, col]`` is True for an
obstacle. The vehicle moves in 8 directions; a diagonal costs sqrt(2). By
default a diagonal needs both orthogonal neighbours free (no corner cutting,
the MovingAI convention); ``corner_cutting=True`` gives the classic MATLAB
rule where only the target cell must be free.

The 8 directions are numbered clockwise from north so that ``k - 1`` and
``k + 1`` (mod 8) are the two directions next to ``k``; PDACO's diffusion
(eq. 4) relies on that order.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np

from planning._length_kernels import cells_length

SQRT2 = math.sqrt(2.0)

#: (8, 2) int array of (d_row, d_col): N, NE, E, SE, S, SW, W, NW (clockwise).
MOVES = np.array(
    [[-1, 0], [-1, 1], [0, 1], [1, 1], [1, 0], [1, -1], [0, -1], [-1, -1]],
    dtype=np.int64,
)
#: (8,) float array: the cost of each move in cells.
MOVE_COSTS = np.array([1.0, SQRT2] * 4)

Cell = tuple[int, int]


def direction_of(d_row: int, d_col: int) -> int:
    """Index into :data:`MOVES` of the unit step ``(d_row, d_col)``.

    Raises
    ------
    ValueError
        If the step is not one of the 8 moves.
    """
    for k in range(8):
        if MOVES[k, 0] == d_row and MOVES[k, 1] == d_col:
            return k
    raise ValueError(f"({d_row}, {d_col}) is not one of the 8 unit moves")


class Grid:
    """An occupancy grid with the 8-move rule.

    Parameters
    ----------
    occupied : array_like of bool, shape (rows, cols)
        True where a cell holds an obstacle (even partly, paper section 2.1).
    corner_cutting : bool, default False
        If False, a diagonal move needs both orthogonal neighbours free.

    Attributes
    ----------
    occupied : ndarray of bool, shape (rows, cols)
        A read-only, C-contiguous copy of the input.
    allowed : ndarray of bool, shape (rows, cols, 8)
        ``allowed[r, c, k]`` is True when move ``k`` from ``(r, c)`` stays in
        the grid, lands on a free cell and keeps the corner rule. The source
        cell itself is not checked. Computed on first use (a sensor scan
        returns a Grid every look), then kept; planners' kernels read it.
    """

    def __init__(self, occupied: np.ndarray | Sequence[Sequence[bool]], corner_cutting: bool = False):
        arr = np.asarray(occupied)
        if arr.ndim != 2:
            raise ValueError(
                f"occupancy must be a 2-D array (rows, cols), got {arr.ndim}-D with shape {arr.shape}"
            )
        if arr.size == 0:
            raise ValueError(f"occupancy grid is empty (shape {arr.shape}); give at least one cell")
        if arr.dtype != bool:
            if not np.isin(arr, (0, 1)).all():
                raise ValueError("occupancy must hold booleans or 0/1 values (1 = obstacle)")
            arr = arr.astype(bool)
        self.occupied = np.ascontiguousarray(arr, dtype=bool).copy()
        self.occupied.flags.writeable = False
        self.corner_cutting = bool(corner_cutting)
        self._allowed: np.ndarray | None = None

    @property
    def allowed(self) -> np.ndarray:
        """(rows, cols, 8) bool, read-only: see the class docstring."""
        if self._allowed is None:
            self._allowed = _allowed_moves(self.occupied, self.corner_cutting)
            self._allowed.flags.writeable = False
        return self._allowed

    # -- shape and cells -------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) in cells."""
        return self.occupied.shape  # type: ignore[return-value]

    @property
    def rows(self) -> int:
        return self.occupied.shape[0]

    @property
    def cols(self) -> int:
        return self.occupied.shape[1]

    def in_bounds(self, cell: Iterable[int]) -> bool:
        """Whether ``cell`` lies in the grid (a ValueError if it is not two integers)."""
        r, c = as_cell(cell)
        return 0 <= r < self.rows and 0 <= c < self.cols

    def is_free(self, cell: Iterable[int]) -> bool:
        r, c = as_cell(cell)
        return self.in_bounds((r, c)) and not self.occupied[r, c]

    def check_cell(self, cell: Iterable[int], name: str = "cell") -> Cell:
        """Return ``cell`` as an int tuple, or raise a ValueError naming it.

        Raises
        ------
        ValueError
            If the cell is not two integers (see :func:`as_cell`), lies outside
            the grid or is occupied.
        """
        r, c = as_cell(cell, name)
        if not self.in_bounds((r, c)):
            raise ValueError(
                f"{name} {(r, c)} is outside the grid of {self.rows} x {self.cols} cells "
                f"(rows 0..{self.rows - 1}, cols 0..{self.cols - 1})"
            )
        if self.occupied[r, c]:
            raise ValueError(f"{name} {(r, c)} is on an obstacle; choose a free cell")
        return (r, c)

    def move_allowed(self, cell: Cell, k: int) -> bool:
        """Whether move ``k`` from ``cell`` is allowed (see :attr:`allowed`)."""
        return bool(self.allowed[cell[0], cell[1], k])

    def neighbours(self, cell: Cell) -> list[tuple[Cell, float]]:
        """Free 8-neighbours of ``cell`` reachable under the corner rule, with costs."""
        r, c = cell
        return [
            ((r + int(MOVES[k, 0]), c + int(MOVES[k, 1])), float(MOVE_COSTS[k]))
            for k in range(8)
            if self.allowed[r, c, k]
        ]

    def with_occupied(self, occupied: np.ndarray) -> "Grid":
        """A new Grid with the same rule and other occupancy."""
        return Grid(occupied, corner_cutting=self.corner_cutting)

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Grid)
            and self.corner_cutting == other.corner_cutting
            and self.shape == other.shape
            and bool(np.array_equal(self.occupied, other.occupied))
        )

    def __hash__(self) -> int:
        return hash((self.shape, self.corner_cutting, self.occupied.tobytes()))

    def __repr__(self) -> str:
        return (
            f"Grid({self.rows}x{self.cols}, {int(self.occupied.sum())} occupied, "
            f"corner_cutting={self.corner_cutting})"
        )


def as_cell(cell: object, name: str = "cell") -> Cell:
    """``cell`` as a ``(row, col)`` tuple of Python ints, or a ValueError naming ``name``.

    A cell is a pair (tuple, list or 1-D integer array) of two integers:
    Python or numpy ints, never a bool, a float (``0.9`` is not cell 0, and
    ``1.0`` is refused too: a float here is usually metres or a mistake) or
    a string (``"11"`` is not ``(1, 1)``).
    """
    what = f"{name} must be a (row, col) pair of integers"
    if isinstance(cell, np.ndarray):
        if cell.shape != (2,) or cell.dtype.kind not in "iu":
            raise ValueError(f"{what}, got an array of shape {cell.shape} and dtype {cell.dtype}")
        return (int(cell[0]), int(cell[1]))
    if not isinstance(cell, (tuple, list)):
        raise ValueError(f"{what}, got {_show(cell)} ({type(cell).__name__})")
    if len(cell) != 2:
        raise ValueError(f"{what}, got {_show(cell)} ({len(cell)} values)")
    for v in cell:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            kind = "a boolean" if isinstance(v, (bool, np.bool_)) else type(v).__name__
            raise ValueError(f"{what}, got {_show(cell)} ({_show(v)} is {kind})")
    return (int(cell[0]), int(cell[1]))


def _show(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _allowed_moves(occupied: np.ndarray, corner_cutting: bool) -> np.ndarray:
    """(rows, cols, 8) bool: move k from each cell is allowed (vectorised)."""
    rows, cols = occupied.shape
    # Pad with obstacles so moves off the grid are never allowed.
    pad = np.ones((rows + 2, cols + 2), dtype=bool)
    pad[1:-1, 1:-1] = occupied
    free = ~pad
    out = np.empty((rows, cols, 8), dtype=bool)
    for k in range(8):
        dr, dc = int(MOVES[k, 0]), int(MOVES[k, 1])
        ok = free[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols].copy()
        if dr != 0 and dc != 0 and not corner_cutting:
            ok &= free[1 + dr : 1 + dr + rows, 1 : 1 + cols]
            ok &= free[1 : 1 + rows, 1 + dc : 1 + dc + cols]
        out[:, :, k] = ok
    return out


def octile(a: Iterable[int], b: Iterable[int]) -> float:
    """Octile distance in cells: the shortest 8-move length with no obstacles."""
    ar, ac = (int(v) for v in a)
    br, bc = (int(v) for v in b)
    dr, dc = abs(ar - br), abs(ac - bc)
    return (SQRT2 - 1.0) * min(dr, dc) + max(dr, dc)


def path_length(path: np.ndarray | Sequence[Sequence[int]]) -> float:
    """Length in cells of a path of cells, shape (k, 2): sum of step lengths."""
    p = np.ascontiguousarray(np.asarray(path, dtype=np.int64).reshape(-1, 2))
    if len(p) < 2:
        return 0.0
    return float(cells_length(p, np.empty(len(p) - 1)))


def is_valid_path(grid: Grid, path: np.ndarray | Sequence[Sequence[int]], start: Iterable[int], goal: Iterable[int]) -> bool:
    """Whether ``path`` (shape (k, 2)) goes from ``start`` to ``goal`` on ``grid``.

    Every step must be one 8-move allowed under the grid's corner rule and
    every cell free.
    """
    p = np.asarray(path, dtype=np.int64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0:
        return False
    if tuple(p[0]) != tuple(int(v) for v in start) or tuple(p[-1]) != tuple(int(v) for v in goal):
        return False
    if not all(grid.is_free(c) for c in p):
        return False
    d = np.diff(p, axis=0)
    if len(d) and (np.abs(d).max() > 1 or (np.abs(d).sum(axis=1) == 0).any()):
        return False
    for (r, c), (dr, dc) in zip(p[:-1], d):
        if not grid.allowed[r, c, direction_of(int(dr), int(dc))]:
            return False
    return True


def check_path(path: object, shape: tuple[int, int], what: str = "path") -> np.ndarray:
    """``path`` as the protocol's (k, 2) int64 array of cells inside a grid of ``shape``.

    A planner answers with whole cells, so nothing is converted that would change a
    value: a float array (NaN included), a boolean one, a (k, 3) or flat one, an
    empty one, a cell outside the grid or a path with more cells than the grid
    are refused rather than truncated or reshaped. A sequence of integer pairs
    (a list of tuples) is taken as the array it makes.

    Raises
    ------
    ValueError
        Naming ``what`` and what is wrong with it.
    """
    try:
        arr = np.asarray(path)
    except (TypeError, ValueError) as err:  # ragged sequences
        raise ValueError(f"{what} must be a (k, 2) integer array of cells, got {type(path).__name__} ({err})") from None
    if arr.dtype.kind not in "iu":
        raise ValueError(f"{what} must be a (k, 2) integer array of cells, got dtype {arr.dtype} "
                         f"(a {type(path).__name__})")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{what} must be a (k, 2) integer array of cells, got shape {arr.shape}")
    rows, cols = shape
    if not 1 <= len(arr) <= rows * cols:
        raise ValueError(f"{what} must hold 1 to {rows * cols} cells (the grid's {rows} x {cols}), "
                         f"got {len(arr)}; no path is None")
    arr = arr.astype(np.int64, copy=False)  # as before: an int64 answer is kept, not copied
    bad = (arr[:, 0] < 0) | (arr[:, 0] >= rows) | (arr[:, 1] < 0) | (arr[:, 1] >= cols)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{what} leaves the {rows} x {cols} grid: cell {i} is {tuple(int(v) for v in arr[i])}")
    return arr
