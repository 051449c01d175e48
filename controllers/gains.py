"""Gains of the position loop by pole placement, in closed form (no python-control).

The flight designs its gains here, so that flying never imports
python-control (and with it scipy.signal and matplotlib); the analysis of
the designed loop (margins, step response) is :mod:`controllers.tuning`,
which re-exports these names.

The vehicle (sim/world/vehicle.py) is a point mass with linear drag; per axis::

    m x'' = u - b x',        u = m a   (a: the commanded acceleration)

so from commanded acceleration to position the plant is
``P(s) = 1 / (s (s + c))`` with ``c = b / m`` [1/s]. With the derivative on
the measurement, the continuous characteristic polynomial of PID + plant is
``s^3 + (c + kd) s^2 + kp s + ki``; we ask for
``(s^2 + 2 zeta w s + w^2)(s + alpha w)``, i.e.::

    kd = (2 zeta + alpha) w - c,   kp = (1 + 2 zeta alpha) w^2,   ki = alpha w^3

These are the state-feedback gains ``[ki, kp, kd]`` that Ackermann's formula
gives for the plant augmented with the integral of the position, which is
how :func:`controllers.tuning.place_gains` computes them with python-control;
``tests/test_gains.py`` checks that the two agree over a wide range of
vehicles. The design is continuous: the gains are used as they are by the
discrete :class:`controllers.pid.PID` at the control period ``dt``
(no discretisation of the gains); the derivative filter's time constant is
``tf = 1 / (filter_ratio w)``.

``alpha`` (``integral_ratio``) defaults to 0, a PD loop: the plant already
integrates, so any integral action makes the step error integrate to zero,
which forces an overshoot and a slow tail (alpha = 0.05 at w = 2 rad/s gives
about 7 % overshoot and 17 s to settle within 2 %). Gravity and drag are fed
forward by the vehicle and the follower, so the nominal loop has no steady
error without it; raise ``integral_ratio`` for robustness to model error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.pid import PID


@dataclass(frozen=True)
class Gains:
    """PID gains of one axis (position in metres -> acceleration in m/s^2).

    Attributes
    ----------
    kp : float
        Proportional gain [1/s^2].
    ki : float
        Integral gain [1/s^3].
    kd : float
        Derivative gain [1/s].
    tf : float
        Derivative filter time constant [s].
    dt : float
        Control period [s].
    """

    kp: float
    ki: float
    kd: float
    tf: float
    dt: float

    def make_pid(self, accel_limit: float | np.ndarray = math.inf, n_axes: int = 3) -> PID:
        """A :class:`PID` with these gains and symmetric output limits ``+-accel_limit`` [m/s^2]."""
        lim = np.asarray(accel_limit, dtype=float)
        if np.any(lim <= 0):
            raise ValueError(f"accel_limit must be > 0 m/s^2 on every axis, got {accel_limit!r}")
        return PID(self.kp, self.ki, self.kd, self.dt, tf=self.tf, out_min=-lim, out_max=lim, n_axes=n_axes)


def check_plant(mass: float, drag: float) -> None:
    """Raise ValueError unless ``mass`` [kg] is positive and ``drag`` [N s/m] is >= 0 (both finite)."""
    if not (math.isfinite(mass) and mass > 0):
        raise ValueError(f"mass must be a positive number of kilograms, got {mass!r}")
    if not (math.isfinite(drag) and drag >= 0):
        raise ValueError(f"drag must be >= 0 N s/m, got {drag!r}")


def check_dt(dt: float) -> None:
    """Raise ValueError unless the control period ``dt`` [s] is a positive finite number."""
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"control period must be a positive number of seconds, got {dt!r}")


def check_design(
    bandwidth: float, damping: float, mass: float, drag: float, control_hz: float,
    integral_ratio: float, filter_ratio: float,
) -> None:
    """The checks of :func:`design_gains` (its parameters and units), shared with
    :func:`controllers.tuning.place_gains`; raises ValueError with what to change."""
    check_plant(mass, drag)
    for name, v in (("bandwidth", bandwidth), ("damping", damping), ("control_hz", control_hz), ("filter_ratio", filter_ratio)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    if not (math.isfinite(integral_ratio) and integral_ratio >= 0):
        raise ValueError(f"integral_ratio must be >= 0, got {integral_ratio!r}")
    w_nyq = math.pi * control_hz
    if bandwidth > 0.2 * w_nyq:
        raise ValueError(
            f"bandwidth {bandwidth} rad/s is too close to the Nyquist rate {w_nyq:.1f} rad/s of a "
            f"{control_hz} Hz loop; keep it below {0.2 * w_nyq:.1f} rad/s or raise control_hz"
        )
    c = drag / mass
    if (2.0 * damping + integral_ratio) * bandwidth - c < 0:
        raise ValueError(
            f"drag per mass {c:.3g} 1/s already exceeds the requested damping (2 zeta + alpha) w = "
            f"{(2 * damping + integral_ratio) * bandwidth:.3g} 1/s; ask for more bandwidth or damping"
        )


def design_gains(
    bandwidth: float = 2.0,
    damping: float = 1.0,
    mass: float = 1.0,
    drag: float = 0.3,
    control_hz: float = 48.0,
    integral_ratio: float = 0.0,
    filter_ratio: float = 10.0,
) -> Gains:
    """Gains by pole placement (see the module docstring).

    Parameters
    ----------
    bandwidth : float
        Natural frequency ``w`` of the dominant pole pair [rad/s].
    damping : float
        Damping ratio ``zeta`` of that pair (> 0).
    mass : float
        Vehicle mass [kg].
    drag : float
        Linear drag coefficient ``b`` [N s/m].
    control_hz : float
        Control rate [Hz]; the design must stay well below its Nyquist rate.
    integral_ratio : float
        ``alpha``: the integral pole sits at ``-alpha w`` (0: no integral).
    filter_ratio : float
        The derivative filter's corner is ``filter_ratio * w``
        (``tf = 1 / (filter_ratio w)``).

    Returns
    -------
    Gains
        ``kp`` [1/s^2], ``ki`` [1/s^3], ``kd`` [1/s], ``tf`` [s] and
        ``dt = 1 / control_hz`` [s].

    Raises
    ------
    ValueError
        For non-positive bandwidth, damping, mass, rate or filter ratio,
        negative ``integral_ratio``, a bandwidth above a tenth of the control
        rate in rad/s, or drag so large that ``kd`` would be negative.
    """
    check_design(bandwidth, damping, mass, drag, control_hz, integral_ratio, filter_ratio)
    c = drag / mass
    w, z, a = float(bandwidth), float(damping), float(integral_ratio)
    return Gains(
        kp=(1.0 + 2.0 * z * a) * w * w,
        ki=a * w**3,
        kd=(2.0 * z + a) * w - c,
        tf=1.0 / (filter_ratio * w),
        dt=1.0 / control_hz,
    )
