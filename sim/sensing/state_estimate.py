"""The state the vehicle believes it is in: the true position and velocity plus Gaussian noise.

A GNSS/INS-like estimate: independent zero-mean Gaussian noise on each
axis of the position (``[faults] position_noise``, m) and of the velocity
(``velocity_noise``, m/s), drawn afresh once per control period. The
planner (the cycle's scan, replan and watch), the follower, the PID and the
safety layer read it (sim/flight/loop.py); the flight's books (the monitor,
the flown track of the log, the contact and arrival checks) keep the truth.
Draws come from the Generator handed in (worlds/scenario.py's
``fault_streams``) into preallocated buffers: no allocation per period.
"""

from __future__ import annotations

import math

import numpy as np

from worlds.schema import FaultSpec


class StateEstimate:
    """Noisy copies of the vehicle's state, one draw per call of :meth:`update`.

    Parameters
    ----------
    position_noise : float
        Standard deviation of the position noise, each axis [m], >= 0.
    velocity_noise : float
        Standard deviation of the velocity noise, each axis [m/s], >= 0.
    rng : numpy.random.Generator
        Source of the noise.

    Attributes
    ----------
    position : ndarray, shape (3,)
        The last estimate of the position [m] (a buffer :meth:`update` overwrites).
    velocity : ndarray, shape (3,)
        The last estimate of the velocity [m/s] (likewise).

    Raises
    ------
    ValueError
        For a negative or non-finite standard deviation.
    """

    def __init__(self, position_noise: float, velocity_noise: float, rng: np.random.Generator):
        for name, v, unit in (("position_noise", position_noise, "m"), ("velocity_noise", velocity_noise, "m/s")):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be >= 0 {unit}, got {v!r}")
        self.position_noise = float(position_noise)
        self.velocity_noise = float(velocity_noise)
        self.rng = rng
        self._n = np.empty(6)
        self._sigma = np.repeat([self.position_noise, self.velocity_noise], 3)
        self.position = np.zeros(3)
        self.velocity = np.zeros(3)

    @classmethod
    def of(cls, faults: FaultSpec, rng: np.random.Generator) -> StateEstimate | None:
        """The estimate of a world's ``[faults]`` table, or None when it adds no noise (the truth is read)."""
        if faults.position_noise <= 0 and faults.velocity_noise <= 0:
            return None
        return cls(faults.position_noise, faults.velocity_noise, rng)

    def update(self, position: np.ndarray, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Draw this period's estimate of the true ``position`` (m, (3,)) and ``velocity`` (m/s, (3,)).

        Returns
        -------
        position, velocity : ndarray, shape (3,)
            :attr:`position` and :attr:`velocity` (buffers: copy to keep).
        """
        self.rng.standard_normal(out=self._n)
        self._n *= self._sigma
        np.add(position, self._n[:3], out=self.position)
        np.add(velocity, self._n[3:], out=self.velocity)
        return self.position, self.velocity
