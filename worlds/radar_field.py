"""Random radars: the ``[[radar_field]]`` generator and its pop-up rule.

A field draws ``count`` radars deterministically from its seed by rejection
sampling, keeping them away from start and goal and off the stretch of the
straight route where the vehicle is likely to be when each switches on
(:func:`pops_up_on_route`); :func:`worlds.scenario.draw` applies the same rule
to shifted explicit radars. This module imports nothing of the project but
worlds.schema.
"""

from __future__ import annotations

import math

import numpy as np

from worlds.schema import RadarFieldSpec, RadarSpec


def nominal_position(start: tuple[float, float], goal: tuple[float, float], speed: float,
                     t: float) -> tuple[float, float]:
    """Where a vehicle flying the straight line start -> goal at ``speed`` is at time ``t``.

    Used to keep random radars from popping up on the vehicle's likely position.
    """
    d = math.dist(start, goal)
    if d == 0:
        return start
    f = min(1.0, speed * t / d)
    return (start[0] + f * (goal[0] - start[0]), start[1] + f * (goal[1] - start[1]))


def pops_up_on_route(position: tuple[float, float], radius: float, appear: float, start: tuple[float, float],
                     goal: tuple[float, float], cruise_speed: float, keep_clear: float,
                     route_clearance: float) -> bool:
    """The pop-up rule that keeps ambushes rare: True when a radar disk (m)
    appearing at ``appear`` (s) comes within ``keep_clear`` of start or goal,
    or within ``route_clearance`` of the stretch of the straight route where
    a vehicle making between a third of and full cruise speed of progress
    can be when it switches on (detours slow real flights down)."""
    if min(math.dist(position, start), math.dist(position, goal)) - radius < keep_clear:
        return True
    if appear <= 0.0:
        return False  # up from the start: the planner sees it before it flies
    near = nominal_position(start, goal, cruise_speed / 3.0, appear)
    far = nominal_position(start, goal, cruise_speed, appear)
    return _segment_distance(position, near, far) - radius < route_clearance


def _segment_distance(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    """Distance (m) from point p to the segment a-b."""
    ax, ay = b[0] - a[0], b[1] - a[1]
    den = ax * ax + ay * ay
    u = 0.0 if den == 0 else min(1.0, max(0.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / den))
    return math.dist(p, (a[0] + u * ax, a[1] + u * ay))


def expand_field(f: RadarFieldSpec, start: tuple[float, float], goal: tuple[float, float],
                  cruise_speed: float) -> list[RadarSpec]:
    """Draw ``f.count`` radars deterministically from ``f.seed`` by rejection sampling.

    Returns fewer than ``count`` if the constraints leave no room (the caller raises).
    """
    rng = np.random.default_rng(f.seed)
    (x0, y0), (x1, y1) = f.region
    out: list[RadarSpec] = []
    tries = 0
    while len(out) < f.count and tries < 200 * f.count:
        tries += 1
        x, y = float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))
        radius = float(rng.uniform(*f.radius))
        appear = float(rng.uniform(*f.appear))
        disappear = appear + float(rng.uniform(*f.duration)) if f.duration is not None else math.inf
        if min(math.dist((x, y), start), math.dist((x, y), goal)) - radius < f.keep_clear:
            continue
        near = nominal_position(start, goal, cruise_speed / 3.0, appear)
        far = nominal_position(start, goal, cruise_speed, appear)
        if _segment_distance((x, y), near, far) - radius < f.route_clearance:
            continue
        out.append(RadarSpec(f"{f.name}_{len(out) + 1}", (round(x, 3), round(y, 3)), round(radius, 3),
                             round(appear, 3), round(disappear, 3) if math.isfinite(disappear) else math.inf,
                             field=f.name))
    return out
