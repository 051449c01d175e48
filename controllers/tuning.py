"""Loop analysis with python-control, and the gain design cross-checked with it.

The gains themselves are designed in closed form by
:func:`controllers.gains.design_gains` (re-exported here), which the flight
uses without importing python-control; see :mod:`controllers.gains` for the
plant and the pole-placement formulas. This module is for designing and
analysing gains: :func:`place_gains` computes the same gains with
python-control's Ackermann formula, and :func:`analyse` predicts margins and
the step response of the designed loop.

The vehicle (sim/world/vehicle.py) is a point mass with linear drag; per axis
the plant from commanded acceleration to position is
``P(s) = 1 / (s (s + c))`` with ``c = b / m`` [1/s]. The controller holds
its output for one control period, so the discrete plant is the zero-order
hold of ``P`` at the control rate.

The analysis closes the loop with the discrete PID exactly as
:class:`controllers.pid.PID` implements it (backward-Euler integral and
filtered derivative of the measurement), so the step figures predict what
the simulation does. Importing this module costs about a second (python-control
loads scipy.signal and matplotlib); nothing on the flight's path imports it.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np

from controllers.gains import Gains, check_design, check_dt, check_plant, design_gains

__all__ = [
    "Gains", "LoopReport", "analyse", "close_loop", "controller_ss", "design_gains", "discrete_plant",
    "place_gains", "plant_tf", "step_figures",
]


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


def plant_tf(mass: float, drag: float) -> ct.TransferFunction:
    """Continuous plant of one axis, commanded acceleration [m/s^2] -> position [m].

    From ``m x'' = u - b x'`` with the force ``u = m a``:
    ``X(s) / A(s) = m / (m s^2 + b s)``.

    Raises
    ------
    ValueError
        If ``mass <= 0`` or ``drag < 0``.
    """
    check_plant(mass, drag)
    return ct.tf([mass], [mass, drag, 0.0])


def discrete_plant(mass: float, drag: float, dt: float) -> ct.StateSpace:
    """The plant held by a zero-order hold at period ``dt`` [s] (state: position, velocity)."""
    check_plant(mass, drag)
    check_dt(dt)
    c = drag / mass
    sys = ct.ss([[0.0, 1.0], [0.0, -c]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    return ct.sample_system(sys, dt, method="zoh")


def place_gains(
    bandwidth: float = 2.0,
    damping: float = 1.0,
    mass: float = 1.0,
    drag: float = 0.3,
    control_hz: float = 48.0,
    integral_ratio: float = 0.0,
    filter_ratio: float = 10.0,
) -> Gains:
    """The gains of :func:`design_gains`, computed numerically with python-control.

    The plant of one axis augmented with the integral of the position
    (state ``[int x, x, x']``; without it when ``integral_ratio == 0``) under
    the state feedback ``a = -[ki, kp, kd] [int x, x, x']`` has the closed-loop
    polynomial ``s^3 + (c + kd) s^2 + kp s + ki``; ``control.acker`` places
    its roots at ``w (-zeta +- sqrt(zeta^2 - 1))`` and ``-alpha w``. This is the
    reference the closed-form design is tested against; parameters, units and
    errors are those of :func:`design_gains`.
    """
    check_design(bandwidth, damping, mass, drag, control_hz, integral_ratio, filter_ratio)
    c = drag / mass
    w, z, a = float(bandwidth), float(damping), float(integral_ratio)
    root = np.sqrt(complex(z * z - 1.0))
    pair = np.array([w * (-z + root), w * (-z - root)])
    if a == 0.0:
        A = np.array([[0.0, 1.0], [0.0, -c]])
        B = np.array([[0.0], [1.0]])
        kp, kd = np.asarray(ct.acker(A, B, pair)).reshape(-1)
        ki = 0.0
    else:
        A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -c]])
        B = np.array([[0.0], [0.0], [1.0]])
        ki, kp, kd = np.asarray(ct.acker(A, B, np.append(pair, -a * w))).reshape(-1)
    return Gains(kp=float(kp), ki=float(ki), kd=float(kd), tf=1.0 / (filter_ratio * w), dt=1.0 / control_hz)


def controller_ss(gains: Gains) -> ct.StateSpace:
    """The discrete PID of :class:`controllers.pid.PID` as a state-space system.

    Inputs ``[r, y]`` (setpoint, measurement), output ``u``; states: the
    integral (omitted when ``ki == 0``), the filtered derivative and the
    previous measurement. The setpoint rate is zero (a step).
    """
    dt, kp, ki, kd = gains.dt, gains.kp, gains.ki, gains.kd
    check_dt(dt)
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
