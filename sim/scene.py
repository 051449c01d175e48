"""The PyBullet world of a WorldSpec: ground, buildings, missiles, movers, radars.

Every obstacle is a kinematic body (mass 0) that :meth:`Scene.update` moves
with ``resetBasePositionAndOrientation`` to where :mod:`sim.threats` says it
is at time ``t``. Radars are cylinders from the ground to 1 m above the
flight band; an inactive radar is parked 1000 m below the ground so that
rays and distance queries never see it.

Obstacle bodies carry the collision group bit :data:`OBSTACLE_GROUP`, so the
sensor's rays ignore the ground and the vehicle itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from sim import threats
from worlds.spec import WorldSpec

#: Collision group bit of every obstacle body (rays use it as their mask).
OBSTACLE_GROUP = 4
#: Static bodies keep Bullet's StaticFilter bit (2) so they do not collide with each other.
_STATIC_FILTER = 2
_ALL = -1
#: z of the centre of a parked (inactive) radar, metres.
PARKED_Z = -1000.0

_COLOURS = {
    "box": (0.55, 0.55, 0.6, 1.0),
    "mover": (0.35, 0.45, 0.8, 1.0),
    "missile": (0.9, 0.15, 0.1, 1.0),
    "radar": (1.0, 0.8, 0.1, 0.45),
}


@dataclass(frozen=True)
class Obstacle:
    """One body of the scene: ``kind`` is "box", "mover", "missile" or "radar"."""

    name: str
    kind: str
    body_id: int
    index: int


class Scene:
    """Builds and moves the PyBullet bodies of a world.

    Parameters
    ----------
    spec : WorldSpec
    client : BulletClient, optional
        A client to build into; by default a new DIRECT one (closed by
        :meth:`close`).
    ground : bool, default True
        Load ``plane.urdf`` as the ground (z = 0).

    Attributes
    ----------
    client : BulletClient
    obstacles : list of Obstacle
        Boxes, then movers, missiles and radars, in world-file order;
        ``obstacles[i].index == i`` is the position in :meth:`clearances`.
    names : tuple of str
        ``obstacles[i].name``.
    time : float
        The time of the last :meth:`update`, seconds.
    """

    def __init__(self, spec: WorldSpec, client: BulletClient | None = None, ground: bool = True):
        self.spec = spec
        self._own_client = client is None
        self.client = client if client is not None else BulletClient(connection_mode=p.DIRECT)
        c = self.client
        self.ground_id = -1
        if ground:
            c.setAdditionalSearchPath(pybullet_data.getDataPath())
            self.ground_id = c.loadURDF("plane.urdf")
        self.obstacles: list[Obstacle] = []
        self._by_id: dict[int, int] = {}
        for b in spec.boxes:
            cx, cy = b.center
            self._add(b.name, "box", p.GEOM_BOX, [cx, cy, b.height / 2],
                      halfExtents=[b.size[0] / 2, b.size[1] / 2, b.height / 2])
        self._movers = []
        for m in spec.movers:
            self._movers.append(self._add(m.name, "mover", p.GEOM_BOX, threats.mover_position(m, 0.0),
                                          halfExtents=[m.size[0] / 2, m.size[1] / 2, m.height / 2]))
        self._missiles = []
        for m in spec.missiles:
            self._missiles.append(self._add(m.name, "missile", p.GEOM_SPHERE,
                                            threats.missile_position(m, 0.0), radius=m.radius))
        self._radars = []
        self._radar_up = np.zeros(len(spec.radars), dtype=bool)
        h = spec.radar_height
        for r in spec.radars:
            self._radars.append(self._add(r.name, "radar", p.GEOM_CYLINDER,
                                          [r.position[0], r.position[1], PARKED_Z], radius=r.radius, height=h))
        self.names = tuple(o.name for o in self.obstacles)
        self._ids = np.array([o.body_id for o in self.obstacles], dtype=np.int64)
        self.time = 0.0
        self.switches = 0  # counts radar switch-ons and -offs, so callers can skip unchanged steps
        self.update(0.0)

    def _add(self, name: str, kind: str, geom: int, pos, **shape) -> int:
        c = self.client
        col = c.createCollisionShape(geom, **shape)
        vshape = dict(shape)
        if geom == p.GEOM_CYLINDER:
            vshape["length"] = vshape.pop("height")
        vis = c.createVisualShape(geom, rgbaColor=_COLOURS[kind], **vshape)
        body = c.createMultiBody(baseMass=0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                                 basePosition=list(map(float, pos)))
        c.setCollisionFilterGroupMask(body, -1, _STATIC_FILTER | OBSTACLE_GROUP, _ALL ^ _STATIC_FILTER)
        self._by_id[body] = len(self.obstacles)
        self.obstacles.append(Obstacle(name, kind, body, len(self.obstacles)))
        return body

    # -- time -------------------------------------------------------------
    def update(self, t: float) -> None:
        """Move every missile and mover to time ``t`` (s) and pop radars up or down."""
        c = self.client
        q = (0.0, 0.0, 0.0, 1.0)
        for body, m in zip(self._missiles, self.spec.missiles):
            c.resetBasePositionAndOrientation(body, threats.missile_position(m, t).tolist(), q)
        for body, m in zip(self._movers, self.spec.movers):
            c.resetBasePositionAndOrientation(body, threats.mover_position(m, t).tolist(), q)
        up = threats.active_radars(self.spec, t) if self.spec.radars else self._radar_up
        z_up = self.spec.radar_height / 2
        for i in np.flatnonzero(up != self._radar_up):
            r = self.spec.radars[i]
            c.resetBasePositionAndOrientation(self._radars[i], [r.position[0], r.position[1],
                                                                 z_up if up[i] else PARKED_Z], q)
        if (up != self._radar_up).any():
            self.switches += 1
        self._radar_up = up
        self.time = float(t)

    @property
    def active(self) -> np.ndarray:
        """(n_obstacles,) bool: which obstacles exist now (radars may be down)."""
        out = np.ones(len(self.obstacles), dtype=bool)
        first = len(self.obstacles) - len(self._radars)
        out[first:] = self._radar_up
        return out

    def body_of(self, name: str) -> int:
        """PyBullet body id of the obstacle called ``name``."""
        try:
            return self.obstacles[self.names.index(name)].body_id
        except ValueError:
            raise KeyError(f"no obstacle named '{name}' in world '{self.spec.name}'") from None

    # -- distances --------------------------------------------------------
    def clearances(self, body_id: int, max_distance: float = 10.0, out: np.ndarray | None = None) -> np.ndarray:
        """Signed distance (m) from body ``body_id`` to every obstacle.

        Negative means penetration. Obstacles farther than ``max_distance``
        and inactive radars read ``inf``. Only obstacles whose bounding box
        comes within ``max_distance`` of the body's are queried, so the cost
        grows with the number of nearby obstacles, not all of them.

        out : ndarray, shape (n_obstacles,), optional
            Buffer to write into.

        Returns
        -------
        ndarray of float, shape (n_obstacles,)
            In the order of :attr:`obstacles`.
        """
        c = self.client
        if out is None:
            out = np.empty(len(self.obstacles))
        out.fill(np.inf)  # the flight loop passes its own buffer: no allocation per step
        lo, hi = c.getAABB(body_id)
        d = float(max_distance)
        near = c.getOverlappingObjects([lo[0] - d, lo[1] - d, lo[2] - d], [hi[0] + d, hi[1] + d, hi[2] + d])
        for other, _link in near or ():
            i = self._by_id.get(other)
            if i is None:
                continue
            pts = c.getClosestPoints(body_id, other, d)
            if pts:
                out[i] = min(pt[8] for pt in pts)
        return out

    def min_clearance(self, body_id: int, max_distance: float = 10.0) -> tuple[float, str]:
        """The nearest obstacle to ``body_id``: (signed distance m, name).

        Returns ``(inf, "")`` when nothing is within ``max_distance``.
        """
        d = self.clearances(body_id, max_distance)
        if len(d) == 0 or not np.isfinite(d).any():
            return (float("inf"), "")
        i = int(np.argmin(d))
        return (float(d[i]), self.names[i])

    def close(self) -> None:
        """Disconnect the client if this scene created it."""
        if self._own_client and self.client is not None:
            try:
                self.client.disconnect()
            except p.error:
                pass  # already disconnected
            self._own_client = False

    def __enter__(self) -> "Scene":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
