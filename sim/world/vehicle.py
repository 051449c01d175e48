"""The quadrotor as a point mass in PyBullet.

Collision is a sphere of the stated radius and mass; the look is a small
quadrotor (a body plate, two arms, four rotors) built from visual primitives
on the same body, yawed toward the direction of travel for videos. The
controller commands an acceleration; :meth:`Vehicle.command` turns it into a
thrust with gravity compensation, a tilt limit and a total thrust limit, and
:meth:`Vehicle.apply_forces` applies that thrust plus linear drag ``-b v``
before every physics step (PyBullet's own damping is switched off so that
the drag is exactly the one the gain design assumes). A :class:`~sim.world.wind.Wind`
makes the drag ``-b (v - w)``: the wind adds ``b w``, stepped once per
control period; the controller is not told of it.

Orientation carries no physics here: the sphere's pose is reset to the
travel yaw (with zero angular velocity) once per control step, which also
keeps contacts from spinning it up.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Sequence

import numpy as np
import pybullet as p
from pybullet_utils.bullet_client import BulletClient

from sim.world.wind import Wind

GRAVITY = 9.81
#: The simulation's clock: physics steps and control periods per second (a flight
#: steps PHYSICS_HZ / CONTROL_HZ = 5 physics substeps per control period).
PHYSICS_HZ = 240
CONTROL_HZ = 48


def _quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


class Vehicle:
    """A point-mass quadrotor in a PyBullet world.

    Parameters
    ----------
    client : pybullet_utils.bullet_client.BulletClient
        The world; its gravity must be (0, 0, -9.81) and its time step
        ``1 / physics_hz`` (the constructor sets both).
    position : array_like, shape (3,)
        Initial position [m].
    radius : float, default 0.25
        Collision sphere radius [m].
    mass : float, default 1.0
        [kg].
    drag : float, default 0.3
        Linear drag coefficient ``b`` [N s/m]: the drag force is ``-b v``.
    max_thrust_ratio : float, default 2.0
        Total thrust limit as a multiple of the weight (> 1 so it can hover).
    max_tilt_deg : float, default 35.0
        Largest angle of the thrust from the vertical [deg], in (0, 90).
    physics_hz : int, default 240
    control_hz : int, default 48
        Must divide ``physics_hz``.
    yaw_min_speed : float, default 0.3
        Below this speed [m/s] the visual keeps its last yaw.
    wind : Wind, optional
        The wind the drag acts against (stepped once per control period); None: still air.

    Attributes
    ----------
    body : int
        PyBullet body id (the sphere), for contact and closest-point queries.
    substeps : int
        Physics steps per control step.
    dt : float
        Control period [s].
    thrust : ndarray, shape (3,)
        The thrust [N] applied by the next physics steps (after limits).
    saturated : bool
        Whether the last command hit the thrust or tilt limit.

    Raises
    ------
    ValueError
        For a non-positive radius, mass or rate, negative drag, a thrust
        ratio <= 1, a tilt outside (0, 90) degrees, or a control rate that
        does not divide the physics rate.
    """

    def __init__(
        self,
        client,
        position: Sequence[float] | np.ndarray,
        radius: float = 0.25,
        mass: float = 1.0,
        drag: float = 0.3,
        max_thrust_ratio: float = 2.0,
        max_tilt_deg: float = 35.0,
        physics_hz: int = 240,
        control_hz: int = 48,
        yaw_min_speed: float = 0.3,
        wind: Wind | None = None,
    ):
        pos = np.asarray(position, dtype=float)
        _check_parameters(pos, position, radius, mass, drag, max_thrust_ratio, max_tilt_deg, yaw_min_speed)
        physics_hz, control_hz = _check_rates(physics_hz, control_hz)
        self.client = client
        self.radius = float(radius)
        self.mass = float(mass)
        self.drag = float(drag)
        self.max_thrust = float(max_thrust_ratio) * self.mass * GRAVITY
        self.max_tilt = math.radians(max_tilt_deg)
        self._tan_tilt = math.tan(self.max_tilt)
        self.physics_hz = physics_hz
        self.control_hz = control_hz
        self.substeps = physics_hz // control_hz
        self.dt = 1.0 / control_hz
        self.yaw_min_speed = float(yaw_min_speed)
        self.wind = wind
        self.yaw, self.saturated = 0.0, False
        self.thrust = np.array([0.0, 0.0, self.mass * GRAVITY])
        self._pos = pos.copy()
        self._vel = np.zeros(3)
        self._fresh = False  # whether _pos/_vel hold the current state

        client.setGravity(0.0, 0.0, -GRAVITY)
        client.setTimeStep(1.0 / physics_hz)
        collision = client.createCollisionShape(p.GEOM_SPHERE, radius=self.radius)
        visual = _quad_visual(client, self.radius)
        self.body = client.createMultiBody(
            baseMass=self.mass,
            baseCollisionShapeIndex=collision,
            baseVisualShapeIndex=visual,
            basePosition=pos.tolist(),
        )
        # Our drag replaces Bullet's damping; a sleeping body would ignore forces;
        # a large inertia keeps contact torques from spinning it between resets.
        client.changeDynamics(
            self.body,
            -1,
            linearDamping=0.0,
            angularDamping=0.0,
            activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING,
            localInertiaDiagonal=[1e3, 1e3, 1e3],
        )
        # PyBullet calls bound once (BulletClient builds a partial at every
        # attribute access, 40 times per control step here).
        cid = client._client
        self._get_pose = partial(p.getBasePositionAndOrientation, self.body, physicsClientId=cid)
        self._get_velocity = partial(p.getBaseVelocity, self.body, physicsClientId=cid)
        self._apply_force = partial(p.applyExternalForce, self.body, -1, physicsClientId=cid)
        self._reset_pose = partial(p.resetBasePositionAndOrientation, self.body, physicsClientId=cid)
        self._reset_velocity = partial(p.resetBaseVelocity, self.body, physicsClientId=cid)
        self._step_simulation = partial(p.stepSimulation, physicsClientId=cid)

    # -- state ------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """(3,) position [m], a new array read from PyBullet."""
        return np.array(self.client.getBasePositionAndOrientation(self.body)[0])

    @property
    def velocity(self) -> np.ndarray:
        """(3,) velocity [m/s], a new array read from PyBullet."""
        return np.array(self.client.getBaseVelocity(self.body)[0])

    def read_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Read position [m] and velocity [m/s] into the vehicle's own buffers.

        Returns
        -------
        position, velocity : ndarray, shape (3,)
            Buffers owned by the vehicle, overwritten by the next call (no
            allocation per control step); copy them to keep them.
        """
        self._pos[:] = self._get_pose()[0]
        self._vel[:] = self._get_velocity()[0]
        self._fresh = True
        return self._pos, self._vel

    def reset(self, position: Sequence[float] | np.ndarray, velocity: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)) -> None:
        """Teleport to ``position`` [m] with ``velocity`` [m/s]; the thrust is reset to hover."""
        self.client.resetBasePositionAndOrientation(self.body, [float(v) for v in position], _quat_yaw(self.yaw))
        self.client.resetBaseVelocity(self.body, [float(v) for v in velocity], [0.0, 0.0, 0.0])
        self.thrust[:] = (0.0, 0.0, self.mass * GRAVITY)
        self._fresh = False

    # -- control ----------------------------------------------------------
    def command(self, accel: np.ndarray) -> np.ndarray:
        """Set the thrust for the next control period from a desired acceleration.

        ``thrust = m (accel + g e_z)``; drag is not compensated here (it is a
        disturbance the controller feeds forward). Limits, vertical first:
        the vertical thrust is clipped to ``[0, max_thrust]``, then the
        horizontal part is scaled down (keeping its direction) to at most
        ``min(T_z tan(max_tilt), sqrt(max_thrust^2 - T_z^2))``.

        Parameters
        ----------
        accel : ndarray, shape (3,)
            Desired acceleration [m/s^2], world frame.

        Returns
        -------
        ndarray, shape (3,)
            :attr:`thrust` [N] (the vehicle's buffer).
        """
        m = self.mass
        tx = m * float(accel[0])
        ty = m * float(accel[1])
        tz = m * (float(accel[2]) + GRAVITY)
        sat = False
        if not (math.isfinite(tx) and math.isfinite(ty) and math.isfinite(tz)):
            raise ValueError(f"commanded acceleration must be finite, got {accel!r}")
        if tz < 0.0:
            tz, sat = 0.0, True
        elif tz > self.max_thrust:
            tz, sat = self.max_thrust, True
        h_max = min(tz * self._tan_tilt, math.sqrt(max(self.max_thrust * self.max_thrust - tz * tz, 0.0)))
        h = math.hypot(tx, ty)
        if h > h_max:
            scale = h_max / h
            tx *= scale
            ty *= scale
            sat = True
        self.thrust[0] = tx
        self.thrust[1] = ty
        self.thrust[2] = tz
        self.saturated = sat
        return self.thrust

    def apply_forces(self) -> None:
        """Apply thrust and drag for the coming physics step.

        Call once before every ``stepSimulation`` (PyBullet clears external
        forces after each step).
        """
        v = self._get_velocity()[0]
        b = self.drag
        t = self.thrust
        if self.wind is not None:  # the drag acts on the airspeed v - w
            w = self.wind.velocity
            v = (v[0] - w[0], v[1] - w[1], v[2])
        # Applied at the last known position: any lever arm only spins the
        # sphere, whose orientation is reset each control step anyway.
        self._apply_force(
            (t[0] - b * v[0], t[1] - b * v[1], t[2] - b * v[2]),
            (self._pos[0], self._pos[1], self._pos[2]),
            p.WORLD_FRAME,
        )

    def update_attitude(self) -> None:
        """Yaw the visual toward the velocity and zero the spin.

        Uses the state of :meth:`read_state` if read since the last physics
        step, else reads it. Call once per control
        step; resetting the pose clears the velocity in PyBullet, so it is
        written back.
        """
        if not self._fresh:
            self.read_state()
        vx, vy = self._vel[0], self._vel[1]
        if vx * vx + vy * vy > self.yaw_min_speed * self.yaw_min_speed:
            self.yaw = math.atan2(vy, vx)
        self._reset_pose((self._pos[0], self._pos[1], self._pos[2]), _quat_yaw(self.yaw))
        self._reset_velocity((self._vel[0], self._vel[1], self._vel[2]), (0.0, 0.0, 0.0))

    def step(self, accel: np.ndarray | None = None) -> None:
        """One control period: command ``accel`` (if given) and run the physics.

        Runs :attr:`substeps` physics steps of the whole world, applying the
        vehicle's forces before each.

        Parameters
        ----------
        accel : ndarray, shape (3,), optional
            Desired acceleration [m/s^2]; omitted, the last thrust is kept.
        """
        if accel is not None:
            self.command(accel)
        if self.wind is not None:
            self.wind.step()
        self.update_attitude()
        for _ in range(self.substeps):
            self.apply_forces()
            self._step_simulation()
        self._fresh = False


def _check_parameters(pos: np.ndarray, position, radius: float, mass: float, drag: float,
                      max_thrust_ratio: float, max_tilt_deg: float, yaw_min_speed: float) -> None:
    """Raise ValueError, saying what to change, for a bad vehicle parameter."""
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise ValueError(f"position must be 3 finite numbers (x, y, z) in metres, got {position!r}")
    for name, v in (("radius", radius), ("mass", mass)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"vehicle {name} must be a positive number, got {v!r}")
    if not (math.isfinite(drag) and drag >= 0):
        raise ValueError(f"drag must be >= 0 N s/m, got {drag!r}")
    if not (math.isfinite(max_thrust_ratio) and max_thrust_ratio > 1.0):
        raise ValueError(
            f"max_thrust_ratio must exceed 1 (thrust/weight) or the vehicle cannot hover, got {max_thrust_ratio!r}"
        )
    if not (math.isfinite(max_tilt_deg) and 0.0 < max_tilt_deg < 90.0):
        raise ValueError(f"max_tilt_deg must lie in (0, 90) degrees, got {max_tilt_deg!r}")
    if not (math.isfinite(yaw_min_speed) and yaw_min_speed >= 0):
        raise ValueError(f"yaw_min_speed must be >= 0 m/s, got {yaw_min_speed!r}")


def _check_rates(physics_hz: int, control_hz: int) -> tuple[int, int]:
    """The two rates as ints; ValueError unless the control rate divides the physics rate."""
    for name, v in (("physics_hz", physics_hz), ("control_hz", control_hz)):
        if int(v) != v or v <= 0:
            raise ValueError(f"{name} must be a positive integer number of hertz, got {v!r}")
    physics_hz, control_hz = int(physics_hz), int(control_hz)
    if physics_hz % control_hz != 0:
        divisors = [d for d in range(1, physics_hz + 1) if physics_hz % d == 0]
        raise ValueError(
            f"control rate {control_hz} Hz does not divide the physics rate {physics_hz} Hz; "
            f"choose one of {divisors}"
        )
    return physics_hz, control_hz


def _quad_visual(client, radius: float) -> int:
    """Visual shape array of a small quadrotor (X layout) fitting in ``radius``."""
    arm = 0.8 * radius  # rotor hub distance from the centre
    rotor_r = 0.35 * radius
    d = arm / math.sqrt(2.0)
    thin = 0.04 * radius
    shape_types = [p.GEOM_BOX, p.GEOM_BOX, p.GEOM_BOX]
    half_extents = [
        [0.25 * radius, 0.18 * radius, 0.08 * radius],  # body plate, longer along +x (the nose)
        [arm, thin, thin],
        [arm, thin, thin],
    ]
    q45 = (0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8))
    qm45 = (0.0, 0.0, -math.sin(math.pi / 8), math.cos(math.pi / 8))
    orientations = [(0.0, 0.0, 0.0, 1.0), q45, qm45]
    positions = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    colours = [[0.15, 0.15, 0.18, 1.0], [0.3, 0.3, 0.32, 1.0], [0.3, 0.3, 0.32, 1.0]]
    radii = [0.0, 0.0, 0.0]
    lengths = [0.0, 0.0, 0.0]
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, -1), (-1, 1))):
        shape_types.append(p.GEOM_CYLINDER)
        half_extents.append([0.0, 0.0, 0.0])
        radii.append(rotor_r)
        lengths.append(0.02 * radius + 0.005)
        positions.append([sx * d, sy * d, thin + 0.01 * radius])
        orientations.append((0.0, 0.0, 0.0, 1.0))
        # Front rotors red, rear ones grey, so the heading reads in videos.
        colours.append([0.85, 0.15, 0.1, 0.9] if sx > 0 else [0.6, 0.6, 0.65, 0.9])
    return client.createVisualShapeArray(
        shapeTypes=shape_types,
        halfExtents=half_extents,
        radii=radii,
        lengths=lengths,
        visualFramePositions=positions,
        visualFrameOrientations=orientations,
        rgbaColors=colours,
    )


def make_world(position: Sequence[float] = (0.0, 0.0, 2.0), **vehicle_kw) -> tuple[BulletClient, Vehicle]:
    """An empty DIRECT-mode world holding one vehicle at ``position`` [m].

    The caller owns the client (``client.disconnect()`` when done).
    """
    client = BulletClient(connection_mode=p.DIRECT)
    return client, Vehicle(client, position, **vehicle_kw)
