"""Threat kinds: every kind of body a world holds, and where each one is at time t.

:data:`KINDS` is the registry. Each :class:`ThreatKind` names its spec
dataclass (in :mod:`worlds.schema`, which declares its TOML table), the
:class:`~worlds.schema.WorldSpec` attribute holding the specs, its PyBullet
shape, ``pose(t)``, ``active(t)``, whether the vehicle collides with it
physically and whether the sensor may take its bounding box as the body.
The scene, the sensor, the mission and the map panel loop over this
registry and never name a kind. Adding a kind is one dataclass in
worlds/schema.py (with its ``WorldSpec`` field) and one :func:`register`
call here.

Everything here is a pure function of time (seconds), no pybullet. A path
is followed at constant speed from its first point at t = 0; ``loop``
closes the polyline (last point back to the first), ``pingpong`` turns
around at both ends; ``phase`` (a drawn scenario's) is the arc length
already run at t = 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np

from worlds.schema import (
    BoxSpec,
    MissileSpec,
    MoverSpec,
    NoFlySpec,
    RadarSpec,
    WorldSpec,
)


@dataclass(frozen=True)
class Shape:
    """A body's collision shape, metres: ``geom`` "box" (``size`` = half extents
    x, y, z), "sphere" (``size`` = (radius,)) or "cylinder" (``size`` =
    (radius, height)), centred on the pose."""

    geom: str
    size: tuple[float, ...]


@dataclass(frozen=True)
class ThreatKind:
    """What the flight needs to know about one kind of body.

    Attributes
    ----------
    name : str
        The kind, as :attr:`sim.world.scene.Obstacle.kind` and logs spell it.
    field : str
        The :class:`WorldSpec` attribute with its specs (``"missiles"``).
    spec : type
        The spec dataclass (its TOML table is the field's, worlds/schema.py).
    shape : callable (spec, world) -> Shape
    pose : callable (spec, world, t) -> ndarray (3,)
        Centre of the body at time ``t`` (s), metres. An :class:`OnPath`
        (the body follows its spec's ``path``) is evaluated in bulk.
    active : callable (spec, t) -> bool, or None
        Whether the body exists at ``t``; None: always. A body that is not
        active is parked far below the ground (rays and distances miss it).
    moves : bool
        Whether ``pose`` depends on time (the scene moves it every step).
    solid : bool
        Whether the vehicle collides with it physically. Missiles, radars
        and no-fly zones are kill or detection volumes: the vehicle never
        bounces off them, PyBullet only measures the distance. Contact
        (clearance below 0) ends a flight either way.
    sensed_as_box : bool
        Its bounding box is the body (an axis-aligned box), so the sensor
        takes samples deep inside it as hits without casting rays.
    colour : (r, g, b, a)
        Colour in the 3-D view.
    panel_radius : callable (spec) -> float, or None
        Radius (m) of its circle on the map panel; None: not drawn there
        (buildings show in the sensed occupancy).
    transparent : bool
        A detection volume, not an object: the sensor reports it, and sees
        what is inside it too (:attr:`sim.sensing.sensor.Sensor.raw_opaque` leaves it
        out), so the threat tracker follows a missile across a radar's
        cylinder. Only a kind that never moves and is no box may be.
    """

    name: str
    field: str
    spec: type
    shape: Callable[[Any, WorldSpec], Shape]
    pose: Callable[[Any, WorldSpec, float], np.ndarray]
    active: Callable[[Any, float], bool] | None
    moves: bool
    solid: bool
    sensed_as_box: bool
    colour: tuple[float, float, float, float]
    panel_radius: Callable[[Any], float] | None = None
    transparent: bool = False


#: Every kind, in the order the scene builds (and numbers) its bodies.
KINDS: dict[str, ThreatKind] = {}


def register(kind: ThreatKind) -> ThreatKind:
    """Add ``kind`` to :data:`KINDS` (after those registered before it).

    Raises
    ------
    ValueError
        If the name is taken, ``kind.field`` is not a WorldSpec field of
        ``kind.spec`` items, or a moving or box kind is transparent.
    """
    if kind.name in KINDS:
        raise ValueError(f"threat kind '{kind.name}' is already registered")
    if kind.transparent and (kind.moves or kind.sensed_as_box):
        raise ValueError(f"threat kind '{kind.name}': only a still kind that is no box may be transparent "
                         "(the sensor casts at transparent bodies with the still ones' rays)")
    if kind.field not in WorldSpec.__dataclass_fields__:
        raise ValueError(f"threat kind '{kind.name}': WorldSpec has no field '{kind.field}'; "
                         f"add '{kind.field}: tuple[{kind.spec.__name__}, ...]' to worlds/schema.py")
    KINDS[kind.name] = kind
    return kind


def bodies(spec: WorldSpec) -> Iterator[tuple[ThreatKind, Any]]:
    """(kind, spec item) of every body of the world, in :data:`KINDS` order."""
    for kind in KINDS.values():
        for item in getattr(spec, kind.field):
            yield kind, item


@dataclass(frozen=True)
class OnPath:
    """A pose that follows the spec's ``path`` at the height ``z(spec, world)`` (m).

    The scene evaluates every ``OnPath`` body at once from a packed table
    (sim/world/path_table.py) instead of calling this per body.
    """

    z: Callable[[Any, WorldSpec], float]

    def __call__(self, item: Any, world: WorldSpec, t: float) -> np.ndarray:
        x, y = item.path.position(t)
        return np.array([x, y, self.z(item, world)])


def _scheduled(item: Any, t: float) -> bool:
    """``appear <= t < disappear``."""
    return bool(item.appear <= t < item.disappear)


register(ThreatKind(
    name="box", field="boxes", spec=BoxSpec,
    shape=lambda b, w: Shape("box", (b.size[0] / 2, b.size[1] / 2, b.height / 2)),
    pose=lambda b, w, t: np.array([b.center[0], b.center[1], b.height / 2]),
    active=None, moves=False, solid=True, sensed_as_box=True, colour=(0.55, 0.55, 0.6, 1.0),
))
register(ThreatKind(
    name="mover", field="movers", spec=MoverSpec,
    shape=lambda m, w: Shape("box", (m.size[0] / 2, m.size[1] / 2, m.height / 2)),
    pose=OnPath(lambda m, w: m.height / 2.0),
    active=None, moves=True, solid=True, sensed_as_box=True, colour=(0.35, 0.45, 0.8, 1.0),
    panel_radius=lambda m: float(np.hypot(*m.size) / 2),
))
register(ThreatKind(
    name="missile", field="missiles", spec=MissileSpec,
    shape=lambda m, w: Shape("sphere", (m.radius,)),
    pose=OnPath(lambda m, w: m.altitude),
    active=None, moves=True, solid=False, sensed_as_box=False, colour=(0.9, 0.15, 0.1, 1.0),
    panel_radius=lambda m: m.radius,
))
register(ThreatKind(
    name="radar", field="radars", spec=RadarSpec,
    shape=lambda r, w: Shape("cylinder", (r.radius, w.radar_height)),
    pose=lambda r, w, t: np.array([r.position[0], r.position[1], w.radar_height / 2.0]),
    active=_scheduled, moves=False, solid=False, sensed_as_box=False, colour=(1.0, 0.8, 0.1, 0.45),
    panel_radius=lambda r: r.radius, transparent=True,
))

register(ThreatKind(
    name="nofly", field="nofly", spec=NoFlySpec,
    shape=lambda z, w: Shape("cylinder", (z.radius, w.radar_height)),
    pose=OnPath(lambda z, w: w.radar_height / 2.0),
    active=None, moves=True, solid=False, sensed_as_box=False, colour=(0.6, 0.2, 0.8, 0.4),
    panel_radius=lambda z: z.radius,
))


@dataclass(frozen=True)
class ThreatState:
    """One threat at one time: ``kind`` a name of :data:`KINDS`; position (3,) m."""

    name: str
    kind: str
    position: tuple[float, float, float]
    radius: float
    active: bool


def threat_states(spec: WorldSpec, t: float) -> list[ThreatState]:
    """Every threat the map panel draws (kinds with a ``panel_radius``) at time ``t``.

    ``radius`` is the kind's ``panel_radius``: the kill or detection radius
    for missiles, radars and no-fly zones, the half-diagonal of the
    footprint for movers.
    """
    out = []
    for kind, item in bodies(spec):
        if kind.panel_radius is None:
            continue
        up = True if kind.active is None else kind.active(item, t)
        out.append(ThreatState(item.name, kind.name, tuple(kind.pose(item, spec, t)),
                               kind.panel_radius(item), up))
    return out
