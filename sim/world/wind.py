"""Wind on the vehicle: a mean plus gusts, a first-order coloured-noise process per horizontal axis.

The gusts are an Ornstein-Uhlenbeck process (the first-order, Dryden-like
shaping of white noise), one per horizontal axis, stepped once per control
period with its exact discretisation

    a = exp(-dt / T),   x <- a x + sqrt(1 - a^2) sigma n,   n ~ N(0, 1)

so that its standard deviation is ``sigma`` and its lag-k autocorrelation
``a^k`` whatever the period. The process starts from its stationary
distribution. The vehicle (sim/world/vehicle.py) feels the wind through its
linear drag: the drag force is ``-b (v - w) = -b v + b w``. Its controller is
not told: the wind is a disturbance it rejects. The draws come from the
Generator handed in (worlds/scenario.py's ``fault_streams``), into a
preallocated buffer: no allocation per step.
"""

from __future__ import annotations

import math

import numpy as np

from worlds.schema import FaultSpec


class Wind:
    """The wind velocity of one flight, horizontal, in m/s.

    Parameters
    ----------
    speed : float
        Mean wind speed [m/s], >= 0.
    direction : float
        Direction the mean wind blows towards [deg], counter-clockwise from +x.
    gust : float
        Standard deviation of the gusts about the mean, each horizontal axis [m/s], >= 0.
    gust_time : float
        Correlation time of the gusts [s], > 0.
    dt : float
        The step [s] (the control period), > 0.
    rng : numpy.random.Generator
        Source of the gusts.

    Attributes
    ----------
    velocity : ndarray, shape (2,)
        The wind now [m/s] (the buffer :meth:`step` overwrites).
    mean : ndarray, shape (2,)
        The mean wind [m/s].
    gusts : ndarray, shape (2,)
        The gust part of :attr:`velocity` [m/s].
    decay : float
        ``a = exp(-dt / gust_time)``, the lag-one autocorrelation of the gusts.

    Raises
    ------
    ValueError
        For a negative or non-finite speed or gust, or a non-positive gust time or step.
    """

    def __init__(self, speed: float, direction: float, gust: float, gust_time: float, dt: float,
                 rng: np.random.Generator):
        for name, v in (("speed", speed), ("gust", gust)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"wind {name} must be >= 0 m/s, got {v!r}")
        for name, v in (("gust_time", gust_time), ("dt", dt)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"wind {name} must be a positive number of seconds, got {v!r}")
        if not math.isfinite(direction):
            raise ValueError(f"wind direction must be finite degrees, got {direction!r}")
        theta = math.radians(direction)
        self.mean = np.array([speed * math.cos(theta), speed * math.sin(theta)])
        self.gust = float(gust)
        self.decay = math.exp(-dt / gust_time)
        self._kick = math.sqrt(1.0 - self.decay * self.decay) * self.gust
        self.rng = rng
        self._n = np.empty(2)
        self.gusts = np.zeros(2)
        if self.gust > 0:  # the stationary distribution
            rng.standard_normal(out=self.gusts)
            self.gusts *= self.gust
        self.velocity = self.mean + self.gusts

    @classmethod
    def of(cls, faults: FaultSpec, dt: float, rng: np.random.Generator) -> Wind | None:
        """The wind of a world's ``[faults]`` table, or None when it has none (no wind, no gusts)."""
        if faults.wind_speed <= 0 and faults.gust <= 0:
            return None
        return cls(faults.wind_speed, faults.wind_direction, faults.gust, faults.gust_time, dt, rng)

    def step(self) -> np.ndarray:
        """Advance one period; the wind [m/s], (2,) (the :attr:`velocity` buffer)."""
        if self.gust > 0:
            self.rng.standard_normal(out=self._n)
            self.gusts *= self.decay
            self._n *= self._kick
            self.gusts += self._n
            np.add(self.mean, self.gusts, out=self.velocity)
        return self.velocity
