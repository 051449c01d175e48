"""The vehicle step of every flight: follower -> PID (+ feed-forward) -> vehicle.

:class:`Autopilot` is the one place that turns the waypoint follower's
setpoint into the PID's acceleration command with its feed-forwards (the
follower's acceleration and the drag at the setpoint velocity); the mission
(sim/flight/loop.py) and the vehicle benchmark (benchmarks/vehicle.py) both fly
through it. :class:`VelocityHold` flies a horizontal velocity at a fixed
altitude instead: the safety layer's evasion and the Gymnasium action.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.follower import Setpoint, WaypointFollower
from controllers.pid import PID
from sim.world.vehicle import Vehicle


class Autopilot:
    """Follower -> PID -> vehicle for one vehicle.

    Parameters
    ----------
    vehicle : Vehicle
    follower : WaypointFollower
        Give it a path (``set_path``) or it hovers where it holds.
    pid : PID
        Per-axis position controller whose output is an acceleration [m/s^2].
    """

    def __init__(self, vehicle: Vehicle, follower: WaypointFollower, pid: PID):
        self.vehicle = vehicle
        self.follower = follower
        self.pid = pid
        self.drag_per_mass = vehicle.drag / vehicle.mass  # 1/s
        self._ff = np.zeros(3)

    def hold(self, position: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Hover at ``position`` (m, (3,)): the PID's memory cleared, the follower holding there
        (with ``velocity`` (m/s, (3,)), a path set next starts at the vehicle's speed along it)."""
        self.pid.reset(position.copy())
        self.follower.hold(position.copy(), None if velocity is None else velocity.copy())

    def setpoint(self, position: np.ndarray, velocity: np.ndarray) -> Setpoint:
        """The follower's setpoint for this control step (its buffers, overwritten by the next call)."""
        return self.follower.update(position, velocity)

    def track(self, sp: Setpoint, position: np.ndarray) -> np.ndarray:
        """Acceleration command (m/s^2, (3,)) tracking ``sp`` from ``position``.

        ``kp e + kd (v_sp - v) + ki int e`` plus the setpoint's acceleration
        and the drag at the setpoint velocity (``b / m * v_sp``), both fed forward.
        """
        np.multiply(sp.velocity, self.drag_per_mass, out=self._ff)
        self._ff += sp.acceleration
        return self.pid.update(sp.position, position, sp.velocity, self._ff)


class VelocityHold:
    """Acceleration commands that fly a horizontal velocity at a fixed altitude.

    Parameters
    ----------
    gain : float
        1/s, how fast the horizontal velocity error is closed.
    max_accel : float
        Largest horizontal acceleration commanded, m/s^2.
    kp, kd : float
        Altitude gains (1/s^2, 1/s), those of the position controller.
    drag_per_mass : float
        The vehicle's ``b / m`` (1/s): the drag is fed forward.
    altitude : float
        Metres held.
    """

    def __init__(self, gain: float, max_accel: float, kp: float, kd: float, drag_per_mass: float, altitude: float):
        for name, v in (("gain", gain), ("max_accel", max_accel), ("kp", kp), ("kd", kd)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        self.gain, self.max_accel, self.kp, self.kd = float(gain), float(max_accel), float(kp), float(kd)
        self.drag_per_mass = float(drag_per_mass)
        self.altitude = float(altitude)

    def command(self, position: np.ndarray, velocity: np.ndarray, target: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Write into ``out`` (m/s^2, (3,)) and return it: the acceleration flying the
        horizontal velocity ``target`` (m/s, its first two entries) at :attr:`altitude`."""
        out[0] = self.gain * (target[0] - velocity[0])
        out[1] = self.gain * (target[1] - velocity[1])
        norm = math.hypot(out[0], out[1])
        if norm > self.max_accel:
            out[:2] *= self.max_accel / norm
        out[:2] += velocity[:2] * self.drag_per_mass
        out[2] = self.kp * (self.altitude - position[2]) - self.kd * velocity[2] + velocity[2] * self.drag_per_mass
        return out


def brake_point(position: np.ndarray, velocity: np.ndarray | None, accel: float, altitude: float) -> np.ndarray:
    """Where braking at ``accel`` (m/s^2) brings a vehicle at ``position`` ((3,) m) flying
    ``velocity`` ((3,) m/s; None: at rest) to a hover, at ``altitude`` (m): a new (3,) array."""
    stop = np.array(position, dtype=float)
    if velocity is not None:
        speed = math.hypot(float(velocity[0]), float(velocity[1]))
        stop[:2] += np.asarray(velocity[:2], dtype=float) * (speed / (2.0 * accel))
    stop[2] = altitude
    return stop
