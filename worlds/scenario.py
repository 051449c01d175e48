"""One scenario per seed: draw a world's random parts from its ``[scenario]`` ranges.

A world file states nominal values and, in its ``[scenario]`` table, the
ranges its random parts are drawn from (docs/worlds.md lists the keys).
``draw(spec, seed)`` returns a new :class:`WorldSpec` with

- start and goal moved uniformly within ``start_jitter`` / ``goal_jitter``
  (m) of the file's points, redrawn until clear of every obstacle at t = 0,
  and the goal redrawn while it lies within ``goal_tolerance`` of the drawn
  start (the file's own rule: the flight would end before it starts); the
  goal's redraws for that rule are the spec's ``redraws`` and, when there
  were any, the logged scenario's (a draw that keeps the rules uses the
  stream as it always did, so its flight is unchanged);
- every missile and mover with its speed times a factor from
  ``speed_scale``, a phase (the fraction of its cycle already run at t = 0)
  from ``phase`` and its whole path shifted by a uniform vector within
  ``path_offset`` m (a lane; points clipped to the extent);
- every explicit ``[[radar]]`` moved within ``radar_shift`` m, its appear
  and disappear times shifted by one draw from ``appear_shift`` s and its
  finite duration times a factor from ``duration_scale``; a draw that would
  pop up on the vehicle's likely position (the ``[[radar_field]]`` rule,
  :func:`worlds.spec.pops_up_on_route`) is redrawn, and after 50 tries
  the radar keeps its nominal values;
- every ``[[radar_field]]`` expanded again from a seed of the scenario
  stream (``radar_fields = true``);
- every building side times ``1 + U(-box_jitter, box_jitter)``.

One seed gives three independent streams (:func:`streams`): the scenario's,
the planner's and the sensor's, so one seed reproduces one flight exactly
and ``--nominal`` keeps the planner's and sensor's dice while flying the
file's values. The faults of ``[faults]`` (wind, sensor noise, state noise)
draw from streams of their own (:func:`fault_streams`), spawned from the seed
beside these three, so switching a fault on changes no other draw. This
module imports nothing of the project but worlds.spec.
"""

from __future__ import annotations

import math
from dataclasses import asdict, replace
from typing import Any, NamedTuple

import numpy as np

from worlds.spec import (
    MissileSpec,
    MoverSpec,
    PathSpec,
    RadarSpec,
    WorldError,
    WorldSpec,
    endpoint_problem,
    expand_field,
    pops_up_on_route,
)

#: Redraws of one random part before giving up (endpoints) or keeping the nominal value (radars).
TRIES = 50


def streams(seed: int) -> tuple[np.random.SeedSequence, int, int]:
    """The three streams of one seed: (scenario SeedSequence, planner seed, sensor seed).

    The planner and sensor seeds are integers in [0, 2**63) so that every
    planner (and its numba kernels) takes them as it takes any seed.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    scen, plan, sens = np.random.SeedSequence(int(seed)).spawn(3)
    return scen, int(plan.generate_state(2, np.uint64)[0] >> np.uint64(1)), \
        int(sens.generate_state(2, np.uint64)[0] >> np.uint64(1))


#: The second word of the faults' seed sequence: ``SeedSequence([seed, FAULT_STREAM])`` is not the
#: sequence of :func:`streams` (``SeedSequence(seed)``), so the faults' draws leave those untouched.
FAULT_STREAM = 0xFA17


class FaultStreams(NamedTuple):
    """The Generators of a flight's faults (:func:`fault_streams`)."""

    wind: np.random.Generator
    sensor: np.random.Generator
    state: np.random.Generator


def fault_streams(seed: int) -> FaultStreams:
    """The faults' Generators of one seed: the gusts', the sensor noise's and the state noise's.

    Spawned from ``SeedSequence([seed, FAULT_STREAM])``: :func:`streams` of the same seed stays
    as it was, so a world without faults flies as before.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    wind, sensor, state = np.random.SeedSequence([int(seed), FAULT_STREAM]).spawn(3)
    return FaultStreams(np.random.default_rng(wind), np.random.default_rng(sensor), np.random.default_rng(state))


def _disk(rng: np.random.Generator, radius: float) -> np.ndarray:
    """A uniform point of the disk of ``radius`` (m) around the origin, (2,)."""
    if radius <= 0:
        return np.zeros(2)
    r = radius * math.sqrt(rng.uniform())
    a = rng.uniform(0.0, 2.0 * math.pi)
    return np.array([r * math.cos(a), r * math.sin(a)])


def _clip(spec: WorldSpec, p: np.ndarray, margin: float = 0.0) -> tuple[float, float]:
    x0, y0 = spec.origin
    w, h = spec.extent
    return (round(float(np.clip(p[0], x0 + margin, x0 + w - margin)), 4),
            round(float(np.clip(p[1], y0 + margin, y0 + h - margin)), 4))


def _path(spec: WorldSpec, path: PathSpec, rng: np.random.Generator) -> PathSpec:
    sc = spec.scenario
    speed = path.speed * rng.uniform(*sc.speed_scale)
    offset = _disk(rng, sc.path_offset)
    points = tuple(_clip(spec, np.asarray(p) + offset) for p in path.points)
    if len(set(points)) < 2:
        points = path.points  # the shift squashed the path against a border
    drawn = replace(path, points=points, speed=round(float(speed), 6))
    return replace(drawn, phase=round(float(rng.uniform(*sc.phase) * drawn.cycle), 6))


def _radar(spec: WorldSpec, r: RadarSpec, rng: np.random.Generator, start, goal) -> RadarSpec:
    sc = spec.scenario
    for _ in range(TRIES):
        pos = _clip(spec, np.asarray(r.position) + _disk(rng, sc.radar_shift))
        appear = max(0.0, r.appear + rng.uniform(*sc.appear_shift)) if r.appear > 0 else 0.0
        disappear = math.inf
        if math.isfinite(r.disappear):
            disappear = appear + (r.disappear - r.appear) * rng.uniform(*sc.duration_scale)
        if not pops_up_on_route(pos, r.radius, appear, start, goal, spec.vehicle.cruise_speed,
                                sc.keep_clear, sc.route_clearance):
            return replace(r, position=pos, appear=round(appear, 4),
                           disappear=round(disappear, 4) if math.isfinite(disappear) else math.inf)
    return r


def _endpoint(spec: WorldSpec, which: str, rng: np.random.Generator, radius: float) -> tuple[tuple[float, float], int]:
    """A drawn start or goal clear of every obstacle at t = 0, and how many draws were refused because
    the goal fell within the goal tolerance of ``spec.start`` (the load-time rule; a goal only).

    A draw that keeps the rules takes the stream values it always took; a refused one is redrawn
    from the next values of the same stream, at most :data:`TRIES` draws in all.
    """
    nominal = getattr(spec, which)
    if radius <= 0:
        return nominal, 0
    margin = spec.vehicle.radius + 0.01
    too_near = 0
    for _ in range(TRIES):
        p = _clip(spec, np.asarray(nominal) + _disk(rng, radius), margin)
        if endpoint_problem(replace(spec, start=p, goal=spec.goal) if which == "start" else replace(spec, goal=p)):
            continue
        if which == "goal" and math.dist(p, spec.start) <= spec.mission.goal_tolerance:
            too_near += 1  # the flight would end before it starts
            continue
        return p, too_near
    near = f", {too_near} of them within goal_tolerance {spec.mission.goal_tolerance:g} m of the start" \
        if too_near else ""
    raise WorldError(f"{spec.source}: [scenario]: no clear {which} within {which}_jitter = {radius:g} m "
                     f"of ({nominal[0]:g}, {nominal[1]:g}) in {TRIES} draws{near}; lower the jitter")


def draw(spec: WorldSpec, seed: int) -> WorldSpec:
    """The scenario of ``seed``: ``spec`` with its random parts drawn from its ranges.

    Parameters
    ----------
    spec : WorldSpec
        A world as loaded (nominal values); a spec drawn before is refused.
    seed : int
        Non-negative; the same seed gives the same scenario.

    Raises
    ------
    WorldError
        When no clear start or goal, or no placement of a radar field, is
        found within the ranges.
    """
    if spec.drawn_seed is not None:
        raise ValueError(f"this world was already drawn with seed {spec.drawn_seed}; draw from the loaded spec")
    scen_ss, _, _ = streams(seed)
    rng = np.random.default_rng(scen_ss)
    sc = spec.scenario
    boxes = spec.boxes
    if sc.box_jitter > 0:
        boxes = tuple(replace(b, size=tuple(round(s * (1.0 + rng.uniform(-sc.box_jitter, sc.box_jitter)), 4)
                                            for s in b.size)) for b in spec.boxes)
    base = replace(spec, boxes=boxes)
    start, _ = _endpoint(base, "start", rng, sc.start_jitter)
    base = replace(base, start=start)
    goal, redraws = _endpoint(base, "goal", rng, sc.goal_jitter)
    base = replace(base, goal=goal, redraws=redraws)
    missiles: list[MissileSpec] = []
    movers: list[MoverSpec] = []
    threats = [(m, missiles) for m in spec.missiles] + [(m, movers) for m in spec.movers]
    for thing, out in threats:
        for _ in range(TRIES):
            drawn = replace(thing, path=_path(spec, thing.path, rng))
            trial = replace(base, missiles=(drawn,) if out is missiles else (),
                            movers=(drawn,) if out is movers else (), radars=())
            if not endpoint_problem(trial):
                break
        else:
            drawn = thing  # nominal values keep start and goal clear (checked at load)
        out.append(drawn)
    radars = [_radar(spec, r, rng, start, goal) for r in spec.radars if not r.field]
    names = {r.name for r in radars}
    for f in spec.radar_fields:
        f_drawn = replace(f, seed=int(rng.integers(0, 2**31 - 1))) if sc.radar_fields else f
        placed = expand_field(f_drawn, start, goal, spec.vehicle.cruise_speed)
        if len(placed) < f.count:
            placed = expand_field(f, start, goal, spec.vehicle.cruise_speed)
        if len(placed) < f.count:
            raise WorldError(f"{spec.source}: [[radar_field]] '{f.name}': could not place {f.count} radars "
                             f"around the drawn start and goal; lower 'count' or the clearances")
        radars += [r for r in placed if r.name not in names]
    out = replace(base, missiles=tuple(missiles), movers=tuple(movers), radars=tuple(radars),
                  drawn_seed=int(seed))
    problem = endpoint_problem(out)
    if problem:
        raise WorldError(f"{spec.source}: scenario of seed {seed}: {problem}")
    return out


def describe(spec: WorldSpec) -> dict[str, Any]:
    """The scenario's drawn values as a JSON-ready dict (inf as None): what a log records."""

    def clean(v: Any) -> Any:
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v

    out = {
        "seed": spec.drawn_seed,
        "start": spec.start,
        "goal": spec.goal,
        "missiles": [asdict(m) for m in spec.missiles],
        "movers": [asdict(m) for m in spec.movers],
        "radars": [asdict(r) for r in spec.radars],
        "boxes": [asdict(b) for b in spec.boxes] if spec.scenario.box_jitter > 0 else "nominal",
    }
    if spec.redraws:  # only then: the logs of draws that kept the rules stay as they were
        out["redraws"] = spec.redraws
    return clean(out)


__all__ = ["draw", "describe", "streams"]
