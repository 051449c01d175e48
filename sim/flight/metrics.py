"""Measures of a flown trajectory that a summary reports (no pybullet).

A *route reversal* is the vehicle turning back on itself: its heading over
the ``window`` seconds after a moment points more than ``angle`` degrees
away from its heading over the ``window`` seconds before it, both while it
travelled at least ``min_speed`` on average. Turns around a corner (90
degrees) are not reversals; a U-turn in a street, flying east then west, or
a retreat from a threat are. Detections closer than ``merge`` seconds count
once.

A *plan reversal* is a route reversal flown on the plan: no sample of its two
windows was flown under the safety layer (an evasion's retreat and its return
are the reactive layer's, not the plan's turning back). It is what plan
commitment is meant to prevent: replans flipping between routes.
"""

from __future__ import annotations

import numpy as np


def route_reversals(positions: np.ndarray, dt: float, window: float = 1.5, angle: float = 135.0,
                    min_speed: float = 0.5, merge: float = 4.0, exclude: np.ndarray | None = None) -> int:
    """Count route reversals of a flown trajectory.

    Parameters
    ----------
    positions : ndarray, shape (k, 2) or (k, 3)
        Positions sampled every ``dt`` seconds, metres (z ignored).
    dt : float
        Sample period, seconds.
    window, min_speed, angle, merge
        Seconds, m/s, degrees, seconds (see the module docstring).
    exclude : ndarray of bool, shape (k,), optional
        Samples whose detections do not count: a turn counts only when
        neither window holds one (plan reversals: the samples evading).

    Returns
    -------
    int
    """
    p = np.asarray(positions, dtype=float)[:, :2]
    w = max(1, int(round(window / dt)))
    if len(p) < 2 * w + 1:
        return 0
    before = p[w:-w] - p[:-2 * w]
    after = p[2 * w:] - p[w:-w]
    nb = np.hypot(before[:, 0], before[:, 1])
    na = np.hypot(after[:, 0], after[:, 1])
    moving = (nb >= min_speed * window) & (na >= min_speed * window)
    cos = np.einsum("ij,ij->i", before, after) / np.maximum(nb * na, 1e-12)
    turned = moving & (cos < np.cos(np.radians(angle)))
    if exclude is not None:
        ex = np.asarray(exclude, dtype=bool)
        if ex.shape != (len(p),):
            raise ValueError(f"exclude must have one flag per position ({len(p)}), got shape {ex.shape}")
        # Sample j's windows span [j, j + 2w] of the positions.
        c = np.concatenate([[0], np.cumsum(ex)])
        turned &= (c[2 * w + 1:] - c[:-2 * w - 1]) == 0
    hits = np.flatnonzero(turned)
    if len(hits) == 0:
        return 0
    gap = max(1, int(round(merge / dt)))
    return int(1 + np.count_nonzero(np.diff(hits) > gap))


def evading_samples(t: np.ndarray, evades: list) -> np.ndarray:
    """(k,) bool: the samples at times ``t`` (k,) s inside an evasion ``[start, end]`` s
    (an open end: to the last sample)."""
    t = np.asarray(t, dtype=float)
    out = np.zeros(len(t), dtype=bool)
    for start, end in evades:
        out |= (t >= start) & (t <= (np.inf if end is None else end))
    return out
