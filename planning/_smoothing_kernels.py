"""Numba kernel of line-of-sight pruning on the grid.

The line of sight itself (the conservative supercover of a segment between
cell centres) is :func:`planning._geometry.line_of_sight`, imported here for
the callers that know it under this module.
"""

from __future__ import annotations

from numba import njit

from planning._geometry import line_of_sight

__all__ = ["line_of_sight", "prune_kernel"]


@njit(cache=True)
def prune_kernel(occupied, path):
    """Indices of the cells of ``path`` (k, 2) kept by greedy line-of-sight pruning."""
    k = path.shape[0]
    keep = [0]
    anchor = 0
    j = 1
    while j < k:
        if j + 1 < k and line_of_sight(occupied, path[anchor, 0], path[anchor, 1], path[j + 1, 0], path[j + 1, 1]):
            j += 1
            continue
        keep.append(j)
        anchor = j
        j += 1
    return keep
