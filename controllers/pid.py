"""A discrete PID controller, vectorised over axes.

The law, per axis, at sample ``k`` with period ``dt`` (seconds)::

    e[k]  = r[k] - y[k]
    P[k]  = kp * e[k]
    I[k]  = I[k-1] + ki * dt * e[k]                    (backward Euler; anti-windup below)
    yd[k] = a * yd[k-1] + (1 - a) * (y[k] - y[k-1]) / dt,   a = tf / (tf + dt)
    D[k]  = kd * (r_dot[k] - yd[k])
    u[k]  = clip(P[k] + I[k] + D[k] + ff[k], lo, hi)

The derivative acts on the measurement (no kick when the setpoint jumps),
through a first-order low-pass of time constant ``tf`` discretised by
backward Euler; a setpoint rate ``r_dot`` (a feed-forward velocity) may be
given, and defaults to zero. Anti-windup is conditional integration: an axis
whose output is saturated does not integrate an error that pushes it further
into saturation. The state-space model of exactly this law (saturation
left out) is built by :func:`controllers.tuning.controller_ss`, so
python-control predicts what the simulation does.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def _as_axes(value: float | np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} must not contain NaN, got {arr}")
    return arr.copy()


class PID:
    """A discrete PID, one independent channel per axis.

    Parameters
    ----------
    kp, ki, kd : float or array_like, shape (n,)
        Proportional [1/s^2 for position -> acceleration], integral [1/s^3]
        and derivative [1/s] gains; each must be >= 0 and finite.
    dt : float
        Sample period in seconds (> 0); :meth:`update` must be called once
        per period.
    tf : float, default 0.0
        Time constant of the derivative's low-pass filter in seconds (>= 0;
        0 means an unfiltered backward difference).
    out_min, out_max : float or array_like, shape (n,), default -inf, +inf
        Output limits (per axis); ``out_min < out_max``.
    n_axes : int, default 3
        Number of axes.

    Raises
    ------
    ValueError
        For a negative or non-finite gain, a non-positive ``dt``, a negative
        ``tf`` or limits with ``out_min >= out_max``.
    """

    def __init__(
        self,
        kp: float | np.ndarray,
        ki: float | np.ndarray,
        kd: float | np.ndarray,
        dt: float,
        tf: float = 0.0,
        out_min: float | np.ndarray = -math.inf,
        out_max: float | np.ndarray = math.inf,
        n_axes: int = 3,
    ):
        if int(n_axes) != n_axes or n_axes < 1:
            raise ValueError(f"n_axes must be a positive integer, got {n_axes!r}")
        n = int(n_axes)
        self.kp = _as_axes(kp, n, "kp")
        self.ki = _as_axes(ki, n, "ki")
        self.kd = _as_axes(kd, n, "kd")
        for name, g in (("kp", self.kp), ("ki", self.ki), ("kd", self.kd)):
            if not np.all(np.isfinite(g)) or np.any(g < 0):
                raise ValueError(f"PID gain {name} must be finite and >= 0, got {g}; flip the sign of the error instead")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"PID sample period dt must be a positive number of seconds, got {dt!r}")
        if not (math.isfinite(tf) and tf >= 0):
            raise ValueError(f"derivative filter time constant tf must be >= 0 seconds, got {tf!r}")
        self.out_min = _as_axes(out_min, n, "out_min")
        self.out_max = _as_axes(out_max, n, "out_max")
        if np.any(self.out_min >= self.out_max):
            raise ValueError(
                f"PID output limits need out_min < out_max on every axis, got out_min={self.out_min}, out_max={self.out_max}"
            )
        self.dt = float(dt)
        self.tf = float(tf)
        self.n_axes = n
        # Filter pole of the backward-Euler discretisation of 1 / (tf s + 1).
        self.alpha = self.tf / (self.tf + self.dt)
        self._integral = np.zeros(n)
        self._y_prev = np.zeros(n)
        self._yd = np.zeros(n)
        self._started = False
        # The output buffer (update() allocates nothing) and a zero rate / feed-forward.
        self._out = np.zeros(n)
        self._zero = np.zeros(n)

    def reset(self, measurement: np.ndarray | None = None, integral: np.ndarray | None = None) -> None:
        """Clear the state.

        Parameters
        ----------
        measurement : array_like, shape (n,), optional
            The current measurement; given, the first derivative is taken
            against it rather than against the first sample (which is zero).
        integral : array_like, shape (n,), optional
            Initial integrator contribution to the output (e.g. a trim).
        """
        self._integral[:] = 0.0 if integral is None else np.asarray(integral, dtype=float)
        self._yd[:] = 0.0
        if measurement is None:
            self._started = False
        else:
            self._y_prev[:] = np.asarray(measurement, dtype=float)
            self._started = True

    @property
    def integral(self) -> np.ndarray:
        """(n,) the integrator's current contribution to the output (a copy)."""
        return self._integral.copy()

    def update(
        self,
        setpoint: np.ndarray,
        measurement: np.ndarray,
        setpoint_rate: np.ndarray | None = None,
        feedforward: np.ndarray | None = None,
    ) -> np.ndarray:
        """One sample of the law.

        Parameters
        ----------
        setpoint, measurement : ndarray, shape (n,)
            Reference and measured value (e.g. metres).
        setpoint_rate : ndarray, shape (n,), optional
            Time derivative of the setpoint (e.g. m/s), the derivative term's
            reference; zero when omitted.
        feedforward : ndarray, shape (n,), optional
            Added to the output before the limits (e.g. m/s^2).

        Returns
        -------
        ndarray, shape (n,)
            The limited output. The array is owned by the controller and
            overwritten by the next call; copy it to keep it.
        """
        n = self.n_axes
        setpoint, measurement = _axes_array(setpoint, n, "setpoint"), _axes_array(measurement, n, "measurement")
        rate = self._zero if setpoint_rate is None else _axes_array(setpoint_rate, n, "setpoint_rate")
        ff = self._zero if feedforward is None else _axes_array(feedforward, n, "feedforward")
        if not self._started:
            # No history yet: the first derivative sample is zero, not a spike.
            self._y_prev[:] = measurement
            self._started = True
        _pid_step(self.kp, self.ki, self.kd, self.dt, (1.0 - self.alpha) / self.dt, self.alpha, self.out_min,
                  self.out_max, self._integral, self._y_prev, self._yd, setpoint, measurement, rate,
                  setpoint_rate is not None, ff, feedforward is not None, self._out)
        return self._out


def _axes_array(value: np.ndarray, n: int, name: str) -> np.ndarray:
    """``value`` as a float64 array of shape (n,) (no copy when it is one); ValueError otherwise
    (the kernel reads n entries and checks nothing)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"PID {name} must have shape ({n},), one value per axis, got shape {arr.shape}")
    return arr


@njit(cache=True)
def _pid_step(kp, ki, kd, dt, d_gain, alpha, lo, hi, integral, y_prev, yd, setpoint, measurement, rate, has_rate,
              ff, has_ff, out):
    """One sample of the law on every axis, into ``out``: the module docstring's equations with the
    operations in the order the numpy form had them (so the same numbers). ``d_gain`` is
    ``(1 - alpha) / dt``; without ``has_rate`` the derivative's reference is 0, without ``has_ff``
    nothing is fed forward."""
    for i in range(out.shape[0]):
        e = setpoint[i] - measurement[i]
        # Filtered derivative of the measurement.
        yd[i] = yd[i] * alpha + (measurement[i] - y_prev[i]) * d_gain
        y_prev[i] = measurement[i]
        d = (rate[i] - yd[i]) if has_rate else -yd[i]
        u = kp[i] * e + d * kd[i]
        if has_ff:
            u += ff[i]
        # Candidate integral; kept unless integrating deepens a saturation
        # (conditional integration).
        cand = ki[i] * e * dt + integral[i]
        u += cand
        if not ((u > hi[i] and e > 0.0) or (u < lo[i] and e < 0.0)):
            integral[i] = cand
        # Output with the integral actually kept.
        u -= cand
        u += integral[i]
        if u != u:
            out[i] = u
        else:
            out[i] = min(max(u, lo[i]), hi[i])
