"""Motion of missiles and drifting boxes, pop-up schedule of radars.

Pure functions of time (seconds), no pybullet: the scene asks them where
each threat is and whether it is active, and moves its kinematic bodies
there. A path is followed at constant speed from its first point at t = 0;
``loop`` closes the polyline (last point back to the first), ``pingpong``
turns around at both ends; ``phase`` (a drawn scenario's) is the arc length
already run at t = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worlds.spec import MissileSpec, MoverSpec, PathSpec, RadarSpec, WorldSpec


def path_position(path: PathSpec, t: float | np.ndarray) -> np.ndarray:
    """Position on ``path`` at time(s) ``t``.

    Parameters
    ----------
    path : PathSpec
        Waypoints (n, 2) in metres, speed m/s, mode.
    t : float or ndarray, shape (m,)
        Seconds; negative times hold the first point.

    Returns
    -------
    ndarray
        Shape (2,) for a scalar ``t``, (m, 2) for an array; metres.
    """
    return path.position(t)


def missile_position(missile: MissileSpec, t: float) -> np.ndarray:
    """(3,) centre of the missile's kill sphere at time ``t``, metres."""
    x, y = path_position(missile.path, t)
    return np.array([x, y, missile.altitude])


def mover_position(mover: MoverSpec, t: float) -> np.ndarray:
    """(3,) centre of the drifting box at time ``t`` (z is half its height), metres."""
    x, y = path_position(mover.path, t)
    return np.array([x, y, mover.height / 2.0])


def radar_active(radar: RadarSpec, t: float) -> bool:
    """Whether the radar is up at time ``t``: ``appear <= t < disappear``."""
    return bool(radar.appear <= t < radar.disappear)


def active_radars(spec: WorldSpec, t: float) -> np.ndarray:
    """(n_radars,) bool: which of ``spec.radars`` are up at time ``t``."""
    return np.array([radar_active(r, t) for r in spec.radars], dtype=bool)


def radar_events(spec: WorldSpec) -> list[tuple[float, str, bool]]:
    """Sorted (time s, radar name, appears?) of every pop-up and vanish."""
    ev = [(r.appear, r.name, True) for r in spec.radars if r.appear > 0]
    ev += [(r.disappear, r.name, False) for r in spec.radars if np.isfinite(r.disappear)]
    return sorted(ev)


@dataclass(frozen=True)
class ThreatState:
    """One threat at one time: ``kind`` "missile", "mover" or "radar"; position (3,) m."""

    name: str
    kind: str
    position: tuple[float, float, float]
    radius: float
    active: bool


def threat_states(spec: WorldSpec, t: float) -> list[ThreatState]:
    """Every moving or popping threat of the world at time ``t``.

    ``radius`` is the kill/detection radius for missiles and radars and the
    half-diagonal of the footprint for movers.
    """
    out = []
    for m in spec.missiles:
        out.append(ThreatState(m.name, "missile", tuple(missile_position(m, t)), m.radius, True))
    for m in spec.movers:
        out.append(ThreatState(m.name, "mover", tuple(mover_position(m, t)),
                               float(np.hypot(*m.size) / 2), True))
    for r in spec.radars:
        z = spec.radar_height / 2.0
        out.append(ThreatState(r.name, "radar", (r.position[0], r.position[1], z), r.radius,
                               radar_active(r, t)))
    return out
