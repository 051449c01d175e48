"""The PyBullet world of a WorldSpec: ground and one body per spec of every threat kind.

Every obstacle is a kinematic body (mass 0) built from its kind's shape
(:data:`sim.world.threats.KINDS`, the registry of kinds: buildings, movers,
missiles, radars, ...). :meth:`Scene.update` moves the kinds that move to
where their ``pose(t)`` says with ``resetBasePositionAndOrientation``; a body
whose kind is not ``active`` at ``t`` (a radar that is down) is parked 1000 m
below the ground so that rays and distance queries never see it.

Obstacle bodies carry the collision group bit :data:`OBSTACLE_GROUP`, so the
sensor's rays ignore the ground and the vehicle itself, and one of
:data:`MOVING_GROUP`, :data:`STILL_GROUP` and :data:`ZONE_GROUP` (still and
transparent), so it can cast at each alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
import pybullet as p
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from sim.world import threats
from sim.world.path_table import PathTable
from worlds.spec import WorldSpec

#: Collision group bit of every obstacle body (rays use it as their mask).
OBSTACLE_GROUP = 4
#: Also on the obstacles whose kind moves, and on those that never move
#: (buildings; radars, raised or parked only when they switch).
MOVING_GROUP = 8
STILL_GROUP = 16
#: Instead of STILL_GROUP on the still bodies of a transparent kind (radars:
#: detection volumes the sensor sees through, sim/world/threats.py).
ZONE_GROUP = 32
#: Static bodies keep Bullet's StaticFilter bit (2).
_STATIC_FILTER = 2
_ALL = -1
#: z of the centre of a parked (inactive) radar, metres.
PARKED_Z = -1000.0

_GEOMS = {"box": p.GEOM_BOX, "sphere": p.GEOM_SPHERE, "cylinder": p.GEOM_CYLINDER}


@dataclass(frozen=True)
class Obstacle:
    """One body of the scene: ``kind`` names its :class:`sim.world.threats.ThreatKind`."""

    name: str
    kind: str
    body_id: int
    index: int

    @property
    def solid(self) -> bool:
        """Whether the vehicle collides with it physically (else a kill or detection volume)."""
        return threats.KINDS[self.kind].solid

    @property
    def moves(self) -> bool:
        """Whether its kind moves it with time (else it stays put, raised or parked)."""
        return threats.KINDS[self.kind].moves

    @property
    def sensed_as_box(self) -> bool:
        """Whether its bounding box is the body (the sensor trusts samples deep inside it)."""
        return threats.KINDS[self.kind].sensed_as_box


class Scene:
    """Builds and moves the PyBullet bodies of a world.

    Parameters
    ----------
    spec : WorldSpec
    client : BulletClient, optional
        A client to build into; by default a new DIRECT one (closed by
        :meth:`close`).
    ground : bool, default True
        Show ``plane.urdf`` as the ground (z = 0). It is visual only: its
        collision box (200 m wide, overlapping every body's bounding box)
        tripled the cost of a physics step, and nothing flies into it: the
        flight counts the vehicle reaching the ground as a collision
        (sim/flight/monitor.py).

    Attributes
    ----------
    client : BulletClient
    obstacles : list of Obstacle
        The bodies of every kind in registry order (boxes, movers,
        missiles, radars, ...), each kind's in world-file order;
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
            self.ground_id = c.loadURDF("plane.urdf", flags=p.URDF_IGNORE_COLLISION_SHAPES)
        self.obstacles: list[Obstacle] = []
        self._by_id: dict[int, int] = {}
        self._moving: list[tuple[int, threats.ThreatKind, object]] = []  # (obstacle index, kind, spec)
        self._scheduled: list[tuple[int, threats.ThreatKind, object]] = []
        for kind, item in threats.bodies(spec):
            i = len(self.obstacles)
            # A body with a schedule starts parked; update(0) raises those up at t = 0.
            pos = kind.pose(item, spec, 0.0) if kind.active is None else self._parked(kind, item)
            self._add(item.name, kind, kind.shape(item, spec), pos)
            if kind.moves:
                self._moving.append((i, kind, item))
            if kind.active is not None:
                self._scheduled.append((i, kind, item))
        self._up = np.zeros(len(self._scheduled), dtype=bool)
        self._up_list = [False] * len(self._scheduled)
        self._scheduled_index = np.array([i for i, _, _ in self._scheduled], dtype=np.int64)
        # Bodies that follow their spec's path move from one packed table
        # (sim/world/path_table.py); any other moving kind is asked for its pose.
        on_path = [(i, kind, item) for i, kind, item in self._moving if isinstance(kind.pose, threats.OnPath)]
        self._on_path = [(self.obstacles[i].body_id, kind, item) for i, kind, item in on_path]
        self._table = PathTable([item.path for _, _, item in on_path], [kind.pose.z(item, spec) for _, kind, item in on_path])
        self._other_moving = [(i, kind, item) for i, kind, item in self._moving if not isinstance(kind.pose, threats.OnPath)]
        # PyBullet calls bound once: BulletClient builds a partial at every attribute access.
        self._reset_pose = partial(p.resetBasePositionAndOrientation, physicsClientId=c._client)
        self._aabb = partial(p.getAABB, physicsClientId=c._client)
        self._overlapping = partial(p.getOverlappingObjects, physicsClientId=c._client)
        self._closest = partial(p.getClosestPoints, physicsClientId=c._client)
        self.names = tuple(o.name for o in self.obstacles)
        self._ids = np.array([o.body_id for o in self.obstacles], dtype=np.int64)
        self.time = 0.0
        self.switches = 0  # counts switch-ons and -offs, so callers can skip unchanged steps
        self.update(0.0)

    def _parked(self, kind: threats.ThreatKind, item) -> list[float]:
        x, y, _ = kind.pose(item, self.spec, 0.0)
        return [float(x), float(y), PARKED_Z]

    def _add(self, name: str, kind: threats.ThreatKind, shape: threats.Shape, pos) -> int:
        c = self.client
        geom = _GEOMS[shape.geom]
        dims = {"box": lambda s: {"halfExtents": list(s)}, "sphere": lambda s: {"radius": s[0]},
                "cylinder": lambda s: {"radius": s[0], "height": s[1]}}[shape.geom](shape.size)
        col = c.createCollisionShape(geom, **dims)
        vshape = dict(dims)
        if geom == p.GEOM_CYLINDER:
            vshape["length"] = vshape.pop("height")
        vis = c.createVisualShape(geom, rgbaColor=kind.colour, **vshape)
        # A plain rigid body (maximal coordinates), not a fixed-base multibody:
        # Bullet steps every multibody each physics step, so 40 of them tripled
        # the step (12 -> 4 us); distances, rays and pictures are the same.
        body = c.createMultiBody(baseMass=0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                                 basePosition=list(map(float, pos)), useMaximalCoordinates=True)
        # Obstacles never collide with each other: a moved kinematic body wakes
        # up, and its pairs with every building it passed stayed in Bullet's
        # pair cache, quintupling the physics step over a flight.
        ray_group = MOVING_GROUP if kind.moves else ZONE_GROUP if kind.transparent else STILL_GROUP
        group = _STATIC_FILTER | OBSTACLE_GROUP | ray_group
        c.setCollisionFilterGroupMask(
            body, -1, group, _ALL ^ (_STATIC_FILTER | OBSTACLE_GROUP | MOVING_GROUP | STILL_GROUP | ZONE_GROUP))
        self._by_id[body] = len(self.obstacles)
        self.obstacles.append(Obstacle(name, kind.name, body, len(self.obstacles)))
        return body

    # -- time -------------------------------------------------------------
    def update(self, t: float) -> None:
        """Move every moving body to time ``t`` (s) and raise or park the scheduled ones."""
        reset = self._reset_pose
        q = (0.0, 0.0, 0.0, 1.0)
        up = [bool(kind.active(item, t)) for _, kind, item in self._scheduled]
        if self._table.n:
            for (body, kind, item), pos in zip(self._on_path, self._table.positions(t).tolist()):
                if kind.active is not None and not kind.active(item, t):
                    pos = self._parked(kind, item)
                reset(body, pos, q)
        for i, kind, item in self._other_moving:
            if kind.active is None or kind.active(item, t):
                pos = kind.pose(item, self.spec, t).tolist()
            else:
                pos = self._parked(kind, item)
            reset(self.obstacles[i].body_id, pos, q)
        if up != self._up_list:  # a switch: raise or park the still bodies that switched
            for j, (now, before) in enumerate(zip(up, self._up_list)):
                i, kind, item = self._scheduled[j]
                if now != before and not kind.moves:
                    pos = kind.pose(item, self.spec, t).tolist() if now else self._parked(kind, item)
                    reset(self.obstacles[i].body_id, pos, q)
            self.switches += 1
            self._up_list = up
            self._up = np.array(up, dtype=bool)
        self.time = float(t)

    @property
    def active(self) -> np.ndarray:
        """(n_obstacles,) bool: which obstacles exist now (a scheduled one may be down)."""
        out = np.ones(len(self.obstacles), dtype=bool)
        out[self._scheduled_index] = self._up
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
        if out is None:
            out = np.empty(len(self.obstacles))
        out.fill(np.inf)  # the flight loop passes its own buffer: no allocation per step
        lo, hi = self._aabb(body_id)
        d = float(max_distance)
        near = self._overlapping((lo[0] - d, lo[1] - d, lo[2] - d), (hi[0] + d, hi[1] + d, hi[2] + d))
        for other, _link in near or ():
            i = self._by_id.get(other)
            if i is None:
                continue
            pts = self._closest(body_id, other, d)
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
