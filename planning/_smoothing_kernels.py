"""Numba kernels for line of sight on the grid (supercover traversal)."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def line_of_sight(occupied, r0, c0, r1, c1):
    """Whether the segment between the centres of cells (r0, c0) and (r1, c1)
    touches only free cells.

    Conservative supercover (Dedu's algorithm): every cell the segment passes
    through is checked, and where it passes exactly through a cell corner
    both cells beside the corner are checked too.
    """
    if occupied[r0, c0] or occupied[r1, c1]:
        return False
    dr, dc = r1 - r0, c1 - c0
    sr = 1 if dr >= 0 else -1
    sc = 1 if dc >= 0 else -1
    dr, dc = abs(dr), abs(dc)
    ddr, ddc = 2 * dr, 2 * dc
    r, c = r0, c0
    if ddc >= ddr:
        err = prev = dc
        for _ in range(dc):
            c += sc
            err += ddr
            if err > ddc:
                r += sr
                err -= ddc
                if err + prev < ddc:
                    if occupied[r - sr, c]:
                        return False
                elif err + prev > ddc:
                    if occupied[r, c - sc]:
                        return False
                else:
                    if occupied[r - sr, c] or occupied[r, c - sc]:
                        return False
            if occupied[r, c]:
                return False
            prev = err
    else:
        err = prev = dr
        for _ in range(dr):
            r += sr
            err += ddc
            if err > ddr:
                c += sc
                err -= ddr
                if err + prev < ddr:
                    if occupied[r, c - sc]:
                        return False
                elif err + prev > ddr:
                    if occupied[r - sr, c]:
                        return False
                else:
                    if occupied[r, c - sc] or occupied[r - sr, c]:
                        return False
            if occupied[r, c]:
                return False
            prev = err
    return True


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
