"""Vehicle and controller benchmark: ``python -m benchmarks.vehicle``.

Prints the designed loop's margins, the 1 m step figures predicted by
python-control against those of the simulated vehicle, the tracking of a
20 m square flown at 5 m/s, and how many simulated seconds per wall second
the vehicle and its controller run headless (laps of the square). Saves the
step response plot to ``results/vehicle_step.png`` and the table to
``results/vehicle.md``.

The small flight loop here (:func:`run_waypoints`, :func:`step_response`) is
what the tests use too; the mission's closed loop lives in sim/flight/loop.py,
through the same :class:`~sim.decide.autopilot.Autopilot`.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from controllers.follower import WaypointFollower
from controllers.pid import PID
from controllers.tuning import Gains, LoopReport, analyse, design_gains, step_figures
from sim.decide.autopilot import Autopilot
from sim.world.vehicle import Vehicle, make_world
from worlds.tuning import ControlTuning

#: The flight's design (worlds/tuning.py's ControlTuning): bandwidth rad/s, damping, PD, and the
#: per-axis output limit of the PID [m/s^2], below the vehicle's tilt limit (g tan 35 deg =
#: 6.9 m/s^2) so that the PID's anti-windup sees the saturation.
BANDWIDTH = ControlTuning().bandwidth
DAMPING = ControlTuning().damping
ACCEL_LIMIT = ControlTuning().accel_cap


@dataclass
class TrackingLog:
    """Samples at the control rate, one row per control step.

    Attributes
    ----------
    t : ndarray, shape (k,)
        [s]
    position, velocity, setpoint, command : ndarray, shape (k, 3)
        Vehicle position [m] and velocity [m/s] at the start of the step, the
        follower's setpoint position [m] and the commanded acceleration [m/s^2].
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    setpoint: np.ndarray
    command: np.ndarray


def make_controller(vehicle: Vehicle, bandwidth: float = BANDWIDTH, damping: float = DAMPING) -> tuple[Gains, PID]:
    """Gains designed for ``vehicle`` and a PID with them."""
    gains = design_gains(bandwidth, damping, vehicle.mass, vehicle.drag, vehicle.control_hz)
    return gains, gains.make_pid(ACCEL_LIMIT)


def run_waypoints(
    vehicle: Vehicle,
    follower: WaypointFollower,
    pid: PID,
    steps: int,
    on_step: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
    log: bool = True,
) -> TrackingLog | None:
    """Fly ``steps`` control steps: follower -> PID (+ feed-forward) -> vehicle,
    through the missions' :class:`~sim.decide.autopilot.Autopilot`.

    Parameters
    ----------
    vehicle, follower, pid
        The follower must already have a path (or it hovers where it starts).
    steps : int
        Number of control steps.
    on_step : callable(k, position, velocity), optional
        Called at the start of each step before the follower (e.g. to swap
        the path); the arrays are the vehicle's buffers.
    log : bool
        Record a :class:`TrackingLog` (preallocated); otherwise return None.
    """
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    autopilot = Autopilot(vehicle, follower, pid)
    if log:
        t = np.arange(steps) * vehicle.dt
        P, V, S, U = (np.zeros((steps, 3)) for _ in range(4))
    for k in range(steps):
        pos, vel = vehicle.read_state()
        if on_step is not None:
            on_step(k, pos, vel)
        sp = autopilot.setpoint(pos, vel)
        u = autopilot.track(sp, pos)
        if log:
            P[k], V[k], S[k], U[k] = pos, vel, sp.position, u
        vehicle.step(u)
    return TrackingLog(t, P, V, S, U) if log else None


def step_response(
    gains: Gains, duration: float = 8.0, step: float = 1.0, hover_s: float = 1.0, **vehicle_kw
) -> tuple[np.ndarray, np.ndarray]:
    """Simulated step of the real vehicle: hover at (0, 0, 2), then the
    setpoint jumps ``step`` metres along x.

    Returns
    -------
    t, x : ndarray, shape (k,)
        Time from the jump [s] and x position [m], sampled at the control rate
        at the start of each control step (as the prediction is).
    """
    client, vehicle = make_world((0.0, 0.0, 2.0), **vehicle_kw)
    try:
        pid = gains.make_pid(ACCEL_LIMIT)
        sp = np.array([0.0, 0.0, 2.0])
        pos, _ = vehicle.read_state()
        pid.reset(pos)
        for _ in range(int(round(hover_s / vehicle.dt))):
            pos, _ = vehicle.read_state()
            vehicle.step(pid.update(sp, pos))
        sp[0] += step
        n = int(round(duration / vehicle.dt)) + 1
        x = np.zeros(n)
        for k in range(n):
            pos, _ = vehicle.read_state()
            x[k] = pos[0]
            vehicle.step(pid.update(sp, pos))
        return np.arange(n) * vehicle.dt, x
    finally:
        client.disconnect()


def square_waypoints(side: float = 20.0, z: float = 2.0) -> np.ndarray:
    """(4, 3) corners of a square starting next to (0, 0, z), counter-clockwise, ending at the start."""
    return np.array([[side, 0.0, z], [side, side, z], [0.0, side, z], [0.0, 0.0, z]])


def cross_track(log: TrackingLog, corners: np.ndarray, exclude: float = 3.0) -> tuple[float, int]:
    """Largest distance [m] from the polyline ``corners`` (closed through the
    first point) over samples farther than ``exclude`` metres from every corner.

    Returns
    -------
    max_error, samples : float, int
        The error and how many samples counted.
    """
    pts = log.position
    a = corners
    b = np.roll(corners, -1, axis=0)
    ab = b - a
    rel = pts[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("kij,ij->ki", rel, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    dist = np.linalg.norm(rel - t[..., None] * ab[None], axis=2).min(axis=1)
    near = np.linalg.norm(pts[:, None, :] - corners[None], axis=2).min(axis=1) <= exclude
    keep = ~near
    return (float(dist[keep].max()) if keep.any() else math.nan), int(keep.sum())


def fly_square(
    vehicle: Vehicle, pid: PID, speed: float = 5.0, side: float = 20.0, duration: float = 30.0
) -> tuple[TrackingLog, WaypointFollower, np.ndarray]:
    """Fly one square from the vehicle's position (which should be (0, 0, z))."""
    pos = vehicle.position
    wps = square_waypoints(side, float(pos[2]))
    follower = WaypointFollower(vehicle.dt, speed=speed)
    follower.set_path(wps, pos)
    pid.reset(pos)
    log = run_waypoints(vehicle, follower, pid, int(round(duration / vehicle.dt)))
    assert log is not None
    return log, follower, np.vstack([[0.0, 0.0, pos[2]], wps[:-1]])


def realtime_factor(pid: PID, vehicle: Vehicle, sim_seconds: float = 60.0) -> float:
    """Simulated seconds per wall second flying laps of the square, no logging."""
    pos = vehicle.position
    wps = square_waypoints(20.0, float(pos[2]))
    follower = WaypointFollower(vehicle.dt, speed=5.0)
    follower.set_path(wps, pos)

    def relap(k: int, position: np.ndarray, velocity: np.ndarray) -> None:
        if follower.remaining <= 0.0:
            follower.set_path(wps, position)

    steps = int(round(sim_seconds / vehicle.dt))
    t0 = time.perf_counter()
    run_waypoints(vehicle, follower, pid, steps, on_step=relap, log=False)
    return steps * vehicle.dt / (time.perf_counter() - t0)


def _plot(report: LoopReport, t: np.ndarray, x: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    ax.plot(report.t, report.y, lw=2.5, color="0.6", label="predicted (python-control, ZOH + discrete PID)")
    ax.plot(t, x, "--", lw=1.5, color="C0", label="simulated (PyBullet, 240 Hz physics)")
    ax.axhspan(0.98, 1.02, color="C2", alpha=0.15, label="2 % band")
    g = report.gains
    ax.set_title(f"1 m step along x: kp={g.kp:.2f}, kd={g.kd:.2f}, ki={g.ki:.2f}, tf={g.tf:.3f} s, {1 / g.dt:.0f} Hz")
    ax.set_xlabel("time from the setpoint jump [s]")
    ax.set_ylabel("x [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bandwidth", type=float, default=BANDWIDTH, help="rad/s")
    ap.add_argument("--damping", type=float, default=DAMPING)
    ap.add_argument("--control-hz", type=int, default=48)
    ap.add_argument("--sim-seconds", type=float, default=60.0, help="simulated seconds timed")
    ap.add_argument("--out", type=Path, default=Path("results"))
    a = ap.parse_args(argv)
    try:
        if not a.sim_seconds > 0:
            raise ValueError(f"--sim-seconds must be > 0, got {a.sim_seconds}")
        kw = {"control_hz": a.control_hz}
        client, vehicle = make_world((0.0, 0.0, 2.0), **kw)
        gains = design_gains(a.bandwidth, a.damping, vehicle.mass, vehicle.drag, vehicle.control_hz)
        report = analyse(gains, vehicle.mass, vehicle.drag)
        t, x = step_response(gains, **kw)
        sim = step_figures(t, x, 1.0)
        pid = gains.make_pid(ACCEL_LIMIT)
        log, _, corners = fly_square(vehicle, pid)
        xte, nkeep = cross_track(log, corners)
        stop = float(np.linalg.norm(log.position[-1] - corners[0]))
        client.disconnect()
        client, vehicle = make_world((0.0, 0.0, 2.0), **kw)
        rtf = realtime_factor(gains.make_pid(ACCEL_LIMIT), vehicle, a.sim_seconds)
        client.disconnect()
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    lines = [
        f"Gains (bandwidth {a.bandwidth} rad/s, damping {a.damping}, {a.control_hz} Hz): "
        f"kp={gains.kp:.3f} 1/s^2, ki={gains.ki:.3f} 1/s^3, kd={gains.kd:.3f} 1/s, tf={gains.tf:.3f} s",
        f"Margins: gain {report.gain_margin_db:.1f} dB, phase {report.phase_margin_deg:.1f} deg "
        f"at {report.crossover_rad_s:.2f} rad/s",
        "",
        "| 1 m step | predicted | simulated |",
        "|---|---|---|",
        f"| overshoot (%) | {report.overshoot_pct:.3f} | {sim['overshoot_pct']:.3f} |",
        f"| settling time, 2 % (s) | {report.settling_time_s:.3f} | {sim['settling_time_s']:.3f} |",
        f"| rise time, 10-90 % (s) | {report.rise_time_s:.3f} | {sim['rise_time_s']:.3f} |",
        f"| peak (m) | {report.peak:.4f} | {sim['peak']:.4f} |",
        f"| max abs difference (m) | | {float(np.max(np.abs(x - report.y))):.4f} |",
        "",
        f"Square 20 m at 5 m/s: max cross-track {xte:.3f} m on the straight parts "
        f"(samples > 3 m from every corner, {nkeep} of {len(log.t)}); stopped {stop:.3f} m from the last waypoint",
        f"Real-time factor: {rtf:.0f}x ({a.sim_seconds:g} s simulated, headless, laps of the square)",
    ]
    print("\n".join(lines))
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "vehicle.md").write_text("\n".join(lines) + "\n")
    _plot(report, t, x, a.out / "vehicle_step.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
