"""When a replan's result takes effect: the world does not wait for the planner.

With ``[mission] latency = "none"`` a replan's path is flown at once: simulated
time stops while the planner thinks, so compute costs the vehicle nothing (the
paper's set-up, and every flight before flight version 5 of this testbed). With
``"model"`` the result takes effect after the planner's modelled cost, the work
units its iterations did (``Planner.work_unit``: ant steps, node expansions,
particles, episode steps) times its calibration ``Planner.work_seconds`` times
``latency_scale``: deterministic, so a seed flies the same flight on every
machine. With ``"wall"`` it is the measured wall time of the turn times
``latency_scale``. Meanwhile the vehicle flies the plan it has, the safety
layer active, and the planner plans from where the vehicle will be when its
plan takes effect (:func:`ahead`, as CL-RRT commits to its trajectory for the
planning period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from worlds.schema import LATENCY_MODES


@dataclass(frozen=True)
class Latency:
    """How long a replan's result waits before it is flown.

    Parameters
    ----------
    mode : {"none", "model", "wall"}
    scale : float
        Factor on the cost (0: no delay), >= 0.
    work_seconds : float
        The planner's calibration: seconds per work unit (``Planner.work_seconds``).
    """

    mode: str = "none"
    scale: float = 1.0
    work_seconds: float = 1e-3

    def __post_init__(self) -> None:
        if self.mode not in LATENCY_MODES:
            raise ValueError(f"latency must be one of {', '.join(LATENCY_MODES)}, got {self.mode!r}")
        for name in ("scale", "work_seconds"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
                raise ValueError(f"latency {name} must be a non-negative finite number, got {v!r}")

    @property
    def waits(self) -> bool:
        """Whether a result may wait at all (mode not "none" and a positive scale)."""
        return self.mode != "none" and self.scale > 0

    def delay(self, work: float, seconds: float) -> float:
        """Seconds a turn's result waits: ``work`` units (model) or ``seconds`` of wall time (wall)."""
        if not self.waits:
            return 0.0
        cost = work * self.work_seconds if self.mode == "model" else seconds
        return float(cost * self.scale)


def ahead(position: np.ndarray, waypoints: np.ndarray | None, progress: float, distance: float) -> np.ndarray:
    """Where a vehicle following ``waypoints`` is after flying ``distance`` more along them.

    Parameters
    ----------
    position : (3,) m
        Where it is now (returned, a copy, with no path or no distance).
    waypoints : (n, 3) m or None
        The polyline the follower flies, from where it was set.
    progress : float
        Arc length (m) of the follower's reference along it now.
    distance : float
        Metres more (cruise speed times the expected delay).

    Returns
    -------
    (3,) m, the point ``progress + distance`` along the polyline (its end past it).
    """
    if waypoints is None or len(waypoints) < 2 or distance <= 0:
        return np.array(position, dtype=float)
    seg = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = min(max(progress, 0.0) + distance, cum[-1])
    return np.array([np.interp(s, cum, waypoints[:, i]) for i in range(3)])
