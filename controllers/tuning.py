"""Gain design and loop analysis with python-control.

The vehicle (sim/vehicle.py) is a point mass with linear drag; per axis::

    m x'' = u - b x',        u = m a   (a: the commanded acceleration)

so from commanded acceleration to position the plant is
``P(s) = 1 / (s (s + c))`` with ``c = b / m`` [1/s]. The controller holds
its output for one control period, so the discrete plant is the zero-order
hold of ``P`` at the control rate.

Gains come from pole placement. With derivative on the measurement the
continuous characteristic polynomial of PID + plant is
``s^3 + (c + kd) s^2 + kp s + ki``; we ask for
``(s^2 + 2 zeta w s + w^2)(s + alpha w)``, i.e.::

    kd = (2 zeta + alpha) w - c,   kp = (1 + 2 zeta alpha) w^2,   ki = alpha w^3

``alpha`` (``integral_ratio``) defaults to 0, a PD loop: the plant already
integrates, so any integral action makes the step error integrate to zero,
which forces an overshoot and a slow tail (alpha = 0.05 at w = 2 rad/s gives
about 7 % overshoot and 17 s to settle within 2 %). Gravity and drag are fed
forward by the vehicle and the follower, so the nominal loop has no steady
error without it; raise ``integral_ratio`` for robustness to model error.

The analysis closes the loop with the discrete PID exactly as
:class:`controllers.pid.PID` implements it (backward-Euler integral and
filtered derivative of the measurement), so the step figures predict what
the simulation does.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control as ct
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


@dataclass(frozen=True)
class LoopReport:
    """Margins and step figures of the designed discrete loop (one axis).

    Attributes
    ----------
    gains : Gains
    gain_margin : float
        Gain margin as a factor (inf if the phase never crosses -180 deg).
    gain_margin_db : float
    phase_margin_deg : float
    crossover_rad_s : float
        Gain crossover frequency [rad/s].
    overshoot_pct, settling_time_s, rise_time_s, peak, peak_time_s : float
        Of the 1 m step response (``control.step_info``, 2 % settling band,
        10-90 % rise).
    peak_accel : float
        Largest commanded acceleration during the 1 m step [m/s^2]; the
        prediction holds only while it stays inside the vehicle's limits.
    t, y : ndarray, shape (k,)
        The predicted step response: time [s] and position [m].
    loop : control.StateSpace
        Open loop broken at the plant input, ``C_y(z) P(z)``.
    closed : control.StateSpace
        Closed loop from the position setpoint to the position.
    """

    gains: Gains
    gain_margin: float
    gain_margin_db: float
    phase_margin_deg: float
    crossover_rad_s: float
    overshoot_pct: float
    settling_time_s: float
    rise_time_s: float
    peak: float
    peak_time_s: float
    peak_accel: float
    t: np.ndarray = field(repr=False)
    y: np.ndarray = field(repr=False)
    loop: ct.StateSpace = field(repr=False)
    closed: ct.StateSpace = field(repr=False)


def _check_plant(mass: float, drag: float) -> None:
    if not (math.isfinite(mass) and mass > 0):
        raise ValueError(f"mass must be a positive number of kilograms, got {mass!r}")
    if not (math.isfinite(drag) and drag >= 0):
        raise ValueError(f"drag must be >= 0 N s/m, got {drag!r}")


def _check_dt(dt: float) -> None:
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"control period must be a positive number of seconds, got {dt!r}")


def plant_tf(mass: float, drag: float) -> ct.TransferFunction:
    """Continuous plant of one axis, commanded acceleration [m/s^2] -> position [m].

    From ``m x'' = u - b x'`` with the force ``u = m a``:
    ``X(s) / A(s) = m / (m s^2 + b s)``.

    Raises
    ------
    ValueError
        If ``mass <= 0`` or ``drag < 0``.
    """
    _check_plant(mass, drag)
    return ct.tf([mass], [mass, drag, 0.0])


def discrete_plant(mass: float, drag: float, dt: float) -> ct.StateSpace:
    """The plant held by a zero-order hold at period ``dt`` [s] (state: position, velocity)."""
    _check_plant(mass, drag)
    _check_dt(dt)
    c = drag / mass
    sys = ct.ss([[0.0, 1.0], [0.0, -c]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    return ct.sample_system(sys, dt, method="zoh")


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

    Raises
    ------
    ValueError
        For non-positive bandwidth, damping, mass, rate or filter ratio,
        negative ``integral_ratio``, a bandwidth above a tenth of the control
        rate in rad/s, or drag so large that ``kd`` would be negative.
    """
    _check_plant(mass, drag)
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
    w, z, a = float(bandwidth), float(damping), float(integral_ratio)
    kd = (2.0 * z + a) * w - c
    if kd < 0:
        raise ValueError(
            f"drag per mass {c:.3g} 1/s already exceeds the requested damping (2 zeta + alpha) w = "
            f"{(2 * z + a) * w:.3g} 1/s; ask for more bandwidth or damping"
        )
    return Gains(
        kp=(1.0 + 2.0 * z * a) * w * w,
        ki=a * w**3,
        kd=kd,
        tf=1.0 / (filter_ratio * w),
        dt=1.0 / control_hz,
    )


def controller_ss(gains: Gains) -> ct.StateSpace:
    """The discrete PID of :class:`controllers.pid.PID` as a state-space system.

    Inputs ``[r, y]`` (setpoint, measurement), output ``u``; states: the
    integral (omitted when ``ki == 0``), the filtered derivative and the
    previous measurement. The setpoint rate is zero (a step).
    """
    dt, kp, ki, kd = gains.dt, gains.kp, gains.ki, gains.kd
    _check_dt(dt)
    a = gains.tf / (gains.tf + dt)
    g = (1.0 - a) / dt
    # States x = [I_prev, yd_prev, y_prev]; inputs [e, y].
    A = np.array([[1.0, 0.0, 0.0], [0.0, a, -g], [0.0, 0.0, 0.0]])
    B = np.array([[ki * dt, 0.0], [0.0, g], [0.0, 1.0]])
    C = np.array([[1.0, -kd * a, kd * g]])
    D = np.array([[kp + ki * dt, -kd * g]])
    if ki == 0.0:
        # The integral state would be an uncontrollable pole at z = 1.
        A, B, C = A[1:, 1:], B[1:], C[:, 1:]
    # e = r - y: inputs [r, y].
    T = np.array([[1.0, -1.0], [0.0, 1.0]])
    return ct.ss(A, B @ T, C, D @ T, dt)


def close_loop(gains: Gains, mass: float, drag: float) -> tuple[ct.StateSpace, ct.StateSpace, ct.StateSpace]:
    """Discrete loop of one axis.

    Returns
    -------
    closed : StateSpace
        Setpoint [m] -> position [m].
    closed_u : StateSpace
        Setpoint [m] -> commanded acceleration [m/s^2].
    loop : StateSpace
        Open loop at the plant input, ``-(y -> u) * P``, for margins.
    """
    P = discrete_plant(mass, drag, gains.dt)
    K = controller_ss(gains)
    Ap, Bp, Cp = P.A, P.B, P.C
    Ak, Bk, Ck, Dk = K.A, K.B, K.C, K.D
    Bkr, Bky, Dkr, Dky = Bk[:, [0]], Bk[:, [1]], Dk[:, [0]], Dk[:, [1]]
    nk = Ak.shape[0]
    # u = Ck xk + Dkr r + Dky Cp xp  (the ZOH plant has no feedthrough).
    Acl = np.block([[Ap + Bp @ Dky @ Cp, Bp @ Ck], [Bky @ Cp, Ak]])
    Bcl = np.vstack([Bp @ Dkr, Bkr])
    closed = ct.ss(Acl, Bcl, np.hstack([Cp, np.zeros((1, nk))]), np.zeros((1, 1)), gains.dt)
    closed_u = ct.ss(Acl, Bcl, np.hstack([Dky @ Cp, Ck]), Dkr, gains.dt)
    feedback = ct.ss(Ak, Bky, -Ck, -Dky, gains.dt)
    loop = ct.series(P, feedback)
    return closed, closed_u, loop


def step_figures(t: np.ndarray, y: np.ndarray, final: float = 1.0) -> dict[str, float]:
    """Step figures of a sampled response via ``control.step_info``.

    Parameters
    ----------
    t, y : ndarray, shape (k,)
        Time [s] from the step, and the response [m] relative to its start.
    final : float
        The value the response should settle at (the step size) [m].

    Returns
    -------
    dict
        ``overshoot_pct``, ``settling_time_s`` (2 % band), ``rise_time_s``
        (10-90 %), ``peak``, ``peak_time_s``.
    """
    # Positional time and the legacy keyword work on every python-control 0.10.x.
    info = ct.step_info(np.asarray(y, dtype=float), np.asarray(t, dtype=float), yfinal=final)
    return {
        "overshoot_pct": float(info["Overshoot"]),
        "settling_time_s": float(info["SettlingTime"]),
        "rise_time_s": float(info["RiseTime"]),
        "peak": float(info["Peak"]),
        "peak_time_s": float(info["PeakTime"]),
    }


def analyse(gains: Gains, mass: float = 1.0, drag: float = 0.3, duration: float = 8.0) -> LoopReport:
    """Margins and 1 m step figures of the discrete loop with these gains.

    Parameters
    ----------
    gains : Gains
    mass, drag : float
        Plant [kg], [N s/m].
    duration : float
        Length of the step response [s]; long enough to settle.

    Raises
    ------
    ValueError
        If the closed loop is unstable, or for bad plant parameters.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    closed, closed_u, loop = close_loop(gains, mass, drag)
    rho = float(np.max(np.abs(np.linalg.eigvals(closed.A))))
    if rho >= 1.0:
        raise ValueError(f"the designed loop is unstable (largest pole magnitude {rho:.4f}); lower the bandwidth")
    with warnings.catch_warnings():
        # python-control falls back to the frequency-response method on
        # discrete loops and says so; the fallback is what we want.
        warnings.simplefilter("ignore", UserWarning)
        gm, pm, _sm, _wpc, wgc, _wms = ct.stability_margins(loop)
    n = int(round(duration / gains.dt)) + 1
    t = np.arange(n) * gains.dt
    y = np.asarray(ct.step_response(closed, t).outputs).reshape(-1)
    u = np.asarray(ct.step_response(closed_u, t).outputs).reshape(-1)
    fig = step_figures(t, y, 1.0)
    gm = float(gm)
    return LoopReport(
        gains=gains,
        gain_margin=gm,
        gain_margin_db=20.0 * math.log10(gm) if math.isfinite(gm) and gm > 0 else math.inf,
        phase_margin_deg=float(pm),
        crossover_rad_s=float(wgc),
        overshoot_pct=fig["overshoot_pct"],
        settling_time_s=fig["settling_time_s"],
        rise_time_s=fig["rise_time_s"],
        peak=fig["peak"],
        peak_time_s=fig["peak_time_s"],
        peak_accel=float(np.max(np.abs(u))),
        t=t,
        y=y,
        loop=loop,
        closed=closed,
    )
