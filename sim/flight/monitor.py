"""What a flight measures about itself: distance, clearance, ambushes, contact.

:class:`FlightMonitor` keeps the books of one flight from the clearances
PyBullet measured (sim/world/scene.py); it imports no PyBullet, so it can be
tested on plain arrays. It is not the reactive safety layer (sim/decide/safety.py),
which acts on what the sensor saw; this one only records the truth.

A radar that switches on around the vehicle, closer than the vehicle can
react (``reach`` metres), is an *ambush*: logged, and its clearance does not
count towards the least clearance (so not as a collision) until the vehicle
is clear of it after the ``reaction`` seconds it needs to react (a radar
switching on 0.6 m ahead of a vehicle at 5 m/s is entered before any
reaction: popup 3007).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


class FlightMonitor:
    """The books of one flight.

    Parameters
    ----------
    names : sequence of str
        The obstacles, in the order of the clearance arrays.
    active : ndarray of bool, shape (n,)
        Which obstacles exist at the start.
    position : ndarray, shape (3,)
        The vehicle's start, metres.
    reach : float
        Metres: a radar switching on closer than this is an ambush.
    reaction : float, optional
        Seconds after an ambush during which entering the radar is part of
        it (the time the vehicle needs to react; default 0).
    floor : float, optional
        Metres: the vehicle's centre at or below this height touches the
        ground (a collision with "ground"; the scene's ground is visual
        only). None: no ground.

    Attributes
    ----------
    distance : float
        Metres flown.
    min_clearance : float
        Least counted clearance (m) so far, inf before any.
    min_clearance_to : str
        The obstacle it was measured to.
    ambushes : list of (t s, name, clearance m)
    """

    def __init__(self, names: Sequence[str], active: np.ndarray, position: np.ndarray, reach: float,
                 floor: float | None = None, reaction: float = 0.0):
        if not (isinstance(reach, (int, float)) and math.isfinite(reach) and reach >= 0):
            raise ValueError(f"reach must be a non-negative number of metres, got {reach!r}")
        if not (isinstance(reaction, (int, float)) and math.isfinite(reaction) and reaction >= 0):
            raise ValueError(f"reaction must be a non-negative number of seconds, got {reaction!r}")
        self.reaction = float(reaction)
        if floor is not None and not (isinstance(floor, (int, float)) and math.isfinite(floor) and floor >= 0):
            raise ValueError(f"floor must be a non-negative number of metres or None, got {floor!r}")
        self.floor = -math.inf if floor is None else float(floor)
        self.names = tuple(names)
        active = np.asarray(active, dtype=bool)
        if active.shape != (len(self.names),):
            raise ValueError(f"active must have one entry per obstacle ({len(self.names)}), got shape {active.shape}")
        self.reach = float(reach)
        self.distance = 0.0
        self.min_clearance = float("inf")
        self.min_clearance_to = ""
        self.ambushes: list[tuple[float, str, float]] = []
        self._was_active = active.copy()
        self._ambushed = np.zeros(len(self.names), dtype=bool)
        self._react_by = np.zeros(len(self.names))  # s: when the vehicle could have reacted to each ambush
        self._last = np.array(position, dtype=float)

    @property
    def contact(self) -> bool:
        """Whether the vehicle has touched a counted obstacle (a collision)."""
        return self.min_clearance <= 0.0

    def switched(self, t: float, active: np.ndarray, clearance: np.ndarray) -> None:
        """Some radars switched (call only then): those that came on within reach are ambushes at ``t`` (s)."""
        for i in np.flatnonzero(active & ~self._was_active):
            if clearance[i] < self.reach:
                self._ambushed[i] = True
                self._react_by[i] = t + self.reaction
                self.ambushes.append((round(t, 4), self.names[i], round(float(clearance[i]), 3)))
        self._was_active[:] = active

    def observe(self, t: float, position: np.ndarray, clearance: np.ndarray) -> None:
        """One sample at ``t`` (s): the vehicle at ``position`` (m, (3,)), ``clearance`` (m, (n,), inf far or inactive)."""
        if any_ambush := bool(self._ambushed.any()):
            # Clear of it once the vehicle could react: it counts from now on.
            self._ambushed &= ~((clearance > 0.0) & (t >= self._react_by))
        self.distance += math.dist(position, self._last)
        self._last[:] = position
        if len(clearance):
            counted = np.where(self._ambushed, np.inf, clearance) if any_ambush else clearance
            i = int(np.argmin(counted))
            if counted[i] < self.min_clearance:
                self.min_clearance, self.min_clearance_to = float(counted[i]), self.names[i]
        if position[2] <= self.floor and position[2] - self.floor < self.min_clearance:
            self.min_clearance, self.min_clearance_to = float(position[2] - self.floor), "ground"
