"""The paper's dynamic obstacle methods (section 2.2) and random maps.

- Translational obstacle method (:func:`translate`): the whole obstacle field
  shifts one cell up, down, left or right; the row or column that enters is
  drawn at the map's density.
- Random obstacle method (:func:`toggle`): a small fraction of free cells
  become obstacles and of obstacle cells become free.
- :func:`random_grid` and :func:`dynamic_sequence`, which alternates the two
  methods to give one grid per change period.

Every function keeps the ``protected`` cells (start, goal) free, and with
``solvable=True`` resamples (at most ``max_tries`` times) until a path joins
the first two protected cells, then raises :class:`UnsolvableError`.
"""

from __future__ import annotations

from typing import Iterable, Iterator, Sequence

import numpy as np

from planning.grid import Cell, Grid
from planning.search import astar

#: name -> (d_row, d_col) of a shift of the obstacle field.
SHIFTS = {"up": (-1, 0), "down": (1, 0), "left": (0, -1), "right": (0, 1)}


class UnsolvableError(RuntimeError):
    """No sample with a path between start and goal was found."""


def _check_density(density: float) -> None:
    if not 0.0 <= density < 1.0:
        raise ValueError(f"density must be in [0, 1), got {density}")


def _protect(occ: np.ndarray, protected: Sequence[Cell]) -> None:
    for r, c in protected:
        if not (0 <= r < occ.shape[0] and 0 <= c < occ.shape[1]):
            raise ValueError(f"protected cell {(r, c)} is outside the {occ.shape[0]} x {occ.shape[1]} grid")
        occ[r, c] = False


def connected(grid: Grid, a: Iterable[int], b: Iterable[int]) -> bool:
    """Whether a path joins cells ``a`` and ``b`` under the grid's move rule."""


    if not (grid.is_free(a) and grid.is_free(b)):
        return False
    return astar(grid, a, b)[0] is not None


def _resample(make, protected: Sequence[Cell], solvable: bool, max_tries: int, corner_cutting: bool, what: str) -> Grid:
    if max_tries < 1:
        raise ValueError(f"max_tries must be at least 1, got {max_tries}")
    for _ in range(max_tries):
        occ = make()
        _protect(occ, protected)
        grid = Grid(occ, corner_cutting=corner_cutting)
        if not solvable or len(protected) < 2 or connected(grid, protected[0], protected[1]):
            return grid
    raise UnsolvableError(
        f"{what}: no sample in {max_tries} tries joins {tuple(protected[0])} to {tuple(protected[1])}; "
        "lower the density, raise max_tries or pass solvable=False"
    )


def random_grid(
    rows: int,
    cols: int,
    density: float,
    rng: np.random.Generator,
    protected: Sequence[Cell] = (),
    solvable: bool = False,
    max_tries: int = 100,
    corner_cutting: bool = False,
) -> Grid:
    """A grid whose cells are obstacles independently with probability ``density``.

    Parameters
    ----------
    rows, cols : int
        Size in cells.
    density : float
        Obstacle probability per cell, in [0, 1).
    rng : numpy.random.Generator
    protected : sequence of (row, col)
        Cells kept free; with ``solvable`` the first two must be joined.
    """
    if rows < 1 or cols < 1:
        raise ValueError(f"a grid needs at least one row and column, got {rows} x {cols}")
    _check_density(density)
    protected = [tuple(int(v) for v in p) for p in protected]
    return _resample(
        lambda: rng.random((rows, cols)) < density, protected, solvable, max_tries, corner_cutting, "random_grid"
    )


def translate(
    grid: Grid,
    direction: str,
    rng: np.random.Generator,
    density: float | None = None,
    protected: Sequence[Cell] = (),
    solvable: bool = False,
    max_tries: int = 100,
) -> Grid:
    """Shift every obstacle one cell ``direction`` ("up", "down", "left", "right").

    The row or column that enters is drawn at ``density`` (default: the
    map's current obstacle share); what leaves the map is dropped.
    Protected cells are then cleared, so an obstacle shifted onto one is lost.
    """
    if direction not in SHIFTS:
        raise ValueError(f"direction must be one of {', '.join(SHIFTS)}, got {direction!r}")
    dr, dc = SHIFTS[direction]
    p = float(grid.occupied.mean()) if density is None else density
    _check_density(p)
    protected = [tuple(int(v) for v in c) for c in protected]

    def make() -> np.ndarray:
        occ = np.empty_like(grid.occupied)
        src = grid.occupied
        rows, cols = src.shape
        occ[max(dr, 0) : rows + min(dr, 0), max(dc, 0) : cols + min(dc, 0)] = src[
            max(-dr, 0) : rows + min(-dr, 0), max(-dc, 0) : cols + min(-dc, 0)
        ]
        if dr == 1:
            occ[0, :] = rng.random(cols) < p
        elif dr == -1:
            occ[-1, :] = rng.random(cols) < p
        elif dc == 1:
            occ[:, 0] = rng.random(rows) < p
        else:
            occ[:, -1] = rng.random(rows) < p
        return occ

    return _resample(make, protected, solvable, max_tries, grid.corner_cutting, f"translate {direction}")


def toggle(
    grid: Grid,
    rng: np.random.Generator,
    fraction: float = 0.05,
    protected: Sequence[Cell] = (),
    solvable: bool = False,
    max_tries: int = 100,
) -> Grid:
    """Random obstacle method: flip ``fraction`` of free cells and of obstacle cells.

    ``round(fraction * n_free)`` free cells (never a protected one) become
    obstacles and ``round(fraction * n_occupied)`` obstacles become free.
    """
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"fraction must be in [0, 1], got {fraction}")
    protected = [tuple(int(v) for v in c) for c in protected]
    keep = np.zeros(grid.shape, dtype=bool)
    for r, c in protected:
        keep[r, c] = True

    def make() -> np.ndarray:
        occ = grid.occupied.copy()
        free = np.flatnonzero(~occ & ~keep)
        obst = np.flatnonzero(occ)
        n_new = int(round(fraction * free.size))
        n_gone = int(round(fraction * obst.size))
        flat = occ.reshape(-1)
        flat[rng.choice(free, n_new, replace=False)] = True
        flat[rng.choice(obst, n_gone, replace=False)] = False
        return occ

    return _resample(make, protected, solvable, max_tries, grid.corner_cutting, "toggle")


def dynamic_sequence(
    grid: Grid,
    periods: int,
    rng: np.random.Generator,
    protected: Sequence[Cell] = (),
    fraction: float = 0.05,
    density: float | None = None,
    solvable: bool = True,
    max_tries: int = 100,
) -> Iterator[tuple[Grid, str]]:
    """Yield ``periods`` grids, the first being ``grid``, each changed from the last.

    Changes alternate: a translation in a random direction, then a random
    toggle, and so on. Each item is ``(grid, what_changed)``.
    """
    if periods < 1:
        raise ValueError(f"periods must be at least 1, got {periods}")
    yield grid, "initial"
    for i in range(1, periods):
        if i % 2 == 1:
            # A shift can cut every path whatever row enters; then try another direction.
            for d in rng.permutation(list(SHIFTS)):
                try:
                    new = translate(grid, str(d), rng, density, protected, solvable, max_tries)
                    break
                except UnsolvableError:
                    continue
            else:
                raise UnsolvableError(
                    f"period {i}: every shift direction cuts the path from {tuple(protected[0])} "
                    f"to {tuple(protected[1])}; lower the density"
                )
            grid = new
            yield grid, f"translate {d}"
        else:
            grid = toggle(grid, rng, fraction, protected, solvable, max_tries)
            yield grid, f"toggle {fraction:g}"
