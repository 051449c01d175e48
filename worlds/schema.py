"""The schema of a world file: frozen dataclasses whose fields declare their TOML keys.

Each field of a table's dataclass carries a :class:`Key` in its metadata:
its type, meaning, unit, default and range. This is the one place the
schema is written: :mod:`worlds.spec` validates a file by walking these
fields, and :mod:`worlds.schema_doc` writes docs/worlds.md from them. The
fields of :class:`WorldSpec` say which tables exist: ``[world]`` keys carry
a :class:`Key`, the other tables a :func:`table`, arrays of tables
(``[[box]]``, ``[[missile]]``, ...) an :func:`array`.

Distances are metres, times seconds, speeds m/s; ``x`` grows east, ``y``
north, ``z`` up. A threat kind (a spec whose class derives from
:class:`ThreatSpec`) is one dataclass here plus one ``WorldSpec`` field;
its flight behaviour registers in :mod:`sim.world.threats`. This module imports
nothing of the project but :mod:`worlds.keys` (the vocabulary) and
:mod:`worlds.tuning` (the flight's tuning tables).
"""

from __future__ import annotations

import math
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from worlds.keys import REQUIRED, Key, array, key, keys_of, table  # noqa: F401  (the schema's vocabulary)
from worlds.tuning import (ControlTuning, CrossingTuning, PolicyTuning, PredictionTuning, SafetyTuning,
                           TrackerTuning, TrackTuning)

MODES = ("loop", "pingpong")
#: A world's name becomes file names (videos/<name>.mp4): a safe alphabet only.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
#: Bounds of what this machine flies in reasonable time (cells, bodies, rays).
MAX_CELLS = 250_000
MAX_BODIES = 2000
#: Longest flight, simulated seconds.
MAX_TIME = 3600.0
#: Fastest threat (missile, mover, no-fly zone), m/s, drawn speed included: the speed of sound.
#: A body this fast crosses 7 m per control period (1/48 s), a few cells of any shipped world's grid,
#: and subsonic missiles (cruise missiles fly about 250 m/s) stay below it; faster bodies jump past
#: the sensor's scans and the contact check between two periods.
MAX_THREAT_SPEED = 340.0
#: Fastest and hardest a vehicle may fly (m/s, m/s^2): racing quadrotors reach about 50 m/s and 5 g.
MAX_VEHICLE_SPEED = 50.0
MAX_VEHICLE_ACCEL = 50.0


def toml_keys(cls: type) -> list[str]:
    """The key names a table of ``cls`` allows (inline dataclasses' keys included)."""
    out = []
    for name, k in keys_of(cls):
        if k.type == "inline":
            out += toml_keys(k.inline)
        else:
            out.append(k.toml or name)
    return out


def _rect(center: tuple[float, float], size: tuple[float, float]) -> tuple[float, float, float, float]:
    cx, cy = center
    sx, sy = size
    return (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)


def rect_distance(p: tuple[float, float], rect: tuple[float, float, float, float]) -> float:
    """Distance (m) from point ``p`` to a rectangle (0 inside)."""
    dx = max(rect[0] - p[0], 0.0, p[0] - rect[2])
    dy = max(rect[1] - p[1], 0.0, p[1] - rect[3])
    return math.hypot(dx, dy)


# ---------------------------------------------------------------------------
# the static and moving parts
# ---------------------------------------------------------------------------
def _name(doc: str) -> Any:
    return key("string", doc, default_doc="<table>1, <table>2, ... (unique)")


@dataclass(frozen=True)
class BoxSpec:
    """A static building: an axis-aligned box standing on the ground from z = 0 to ``height``."""

    name: str = _name("unique name")
    center: tuple[float, float] = key("pair", "centre of the footprint (x, y)", unit="m")
    size: tuple[float, float] = key("pair", "footprint (sx, sy)", unit="m", positive=True)
    height: float = key("number", "height of the top", unit="m", positive=True)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the footprint, metres."""
        return _rect(self.center, self.size)


@dataclass(frozen=True)
class PathSpec:
    """A polyline followed at constant speed.

    ``points`` shape (n, 2) as tuples, metres, n >= 2; ``speed`` m/s;
    ``mode`` "loop" (closed) or "pingpong" (back and forth); ``phase`` the
    arc length (m) already run at t = 0 (0 in a world file; a drawn
    scenario sets it).
    """

    points: tuple[tuple[float, float], ...] = key(
        "points", "waypoints [[x, y], ...], at least two, followed from the first at t = 0",
        unit="m", toml="path", inside=True)
    speed: float = key("number", "constant speed along the path (times the scenario's speed_scale at most "
                                 f"{MAX_THREAT_SPEED:g})", unit="m/s", positive=True, maximum=MAX_THREAT_SPEED,
                       reason="the speed of sound: faster bodies cross more than 7 m per control period, "
                              "past the sensor's scans and the contact check")
    mode: str = key("string", "'loop' goes back from the last point to the first, 'pingpong' "
                              "turns around at both ends", "loop", choices=MODES)
    phase: float = 0.0

    @property
    def array(self) -> np.ndarray:
        """(n, 2) float array of the waypoints."""
        return np.asarray(self.points, dtype=float)

    @property
    def cycle(self) -> float:
        """Arc length (m) of one cycle: the closed polyline (loop) or there and back (pingpong)."""
        pts = self.array
        if self.mode == "loop":
            pts = np.vstack([pts, pts[:1]])
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        return length if self.mode == "loop" else 2.0 * length

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Position on the path at time(s) ``t`` (s; negative times hold the t = 0 point).

        Returns shape (2,) for a scalar ``t``, (m, 2) for an array of m times; metres.
        """
        pts = self.array
        if self.mode == "loop":
            pts = np.vstack([pts, pts[:1]])
        seg = np.hypot(*np.diff(pts, axis=0).T)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        length = cum[-1]
        s = np.maximum(np.asarray(t, dtype=float), 0.0) * self.speed + self.phase
        if self.mode == "loop":
            s = np.mod(s, length)
        else:
            # Back and forth: the arc length folds over a cycle of 2 * length.
            s = length - np.abs(np.mod(s, 2.0 * length) - length)
        return np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=-1)


def _path() -> Any:
    return key("inline", "path, speed and mode (PathSpec)", inline=PathSpec)


class ThreatSpec(ABC):
    """Base of the specs of threat kinds: what loading needs to know of one, geometrically.

    A subclass is a frozen dataclass with a ``name`` field; its flight
    behaviour (shape, pose, solidity) registers in :mod:`sim.world.threats`.
    """

    @abstractmethod
    def footprint_distance(self, p: tuple[float, float], t: float) -> float:
        """Horizontal distance (m) from point ``p`` to the footprint at ``t`` (0 inside; inf when absent)."""

    def top(self, world: "WorldSpec") -> float:
        """Highest point (m), at most the flight band's top for kinds spanning the band."""
        return world.altitude[1]


@dataclass(frozen=True)
class MissileSpec(ThreatSpec):
    """A missile: a kill sphere of ``radius`` centred at ``altitude``, moving along a path."""

    name: str = _name("unique name")
    radius: float = key("number", "kill radius", unit="m", positive=True)
    altitude: float = key("number", "height of the sphere's centre, in the flight band", unit="m",
                          default_doc="the vehicle's cruise altitude")
    path: PathSpec = _path()

    def footprint_distance(self, p: tuple[float, float], t: float) -> float:
        return max(0.0, math.dist(p, self.path.position(t)) - self.radius)

    def top(self, world: "WorldSpec") -> float:
        return self.altitude + self.radius


@dataclass(frozen=True)
class MoverSpec(ThreatSpec):
    """A drifting box standing on the ground (the paper's translational obstacle made physical)."""

    name: str = _name("unique name")
    size: tuple[float, float] = key("pair", "footprint (sx, sy)", unit="m", positive=True)
    height: float = key("number", "height of the top", unit="m", positive=True)
    path: PathSpec = _path()

    def footprint_distance(self, p: tuple[float, float], t: float) -> float:
        return rect_distance(p, _rect(tuple(self.path.position(t)), self.size))

    def top(self, world: "WorldSpec") -> float:
        return self.height


@dataclass(frozen=True)
class RadarSpec(ThreatSpec):
    """A pop-up radar: a detection cylinder from the ground to 1 m above the band, up in [appear, disappear)."""

    name: str = _name("unique name")
    position: tuple[float, float] = key("pair", "centre (x, y)", unit="m", inside=True)
    radius: float = key("number", "detection radius", unit="m", positive=True)
    appear: float = key("number", "switch-on time", 0.0, unit="s", nonneg=True)
    disappear: float = key("number", "switch-off time, later than appear", math.inf, unit="s", allow_inf=True)
    field: str = ""  # the [[radar_field]] that generated it ("" for an explicit [[radar]])

    def footprint_distance(self, p: tuple[float, float], t: float) -> float:
        if not self.appear <= t < self.disappear:
            return math.inf
        return max(0.0, math.dist(p, self.position) - self.radius)


@dataclass(frozen=True)
class NoFlySpec(ThreatSpec):
    """A patrolling no-fly zone: a vertical cylinder of ``radius`` from the ground to 1 m
    above the band whose axis moves along a path (looping or back and forth)."""

    name: str = _name("unique name")
    radius: float = key("number", "radius of the zone", unit="m", positive=True)
    path: PathSpec = _path()

    def footprint_distance(self, p: tuple[float, float], t: float) -> float:
        return max(0.0, math.dist(p, self.path.position(t)) - self.radius)


@dataclass(frozen=True)
class RadarFieldSpec:
    """Random pop-up radars (the paper's random obstacle method made physical), drawn
    deterministically at load time into ``WorldSpec.radars`` (kept for provenance)."""

    name: str = key("string", "prefix of the radars' names", default_doc="'field<i>'")
    count: int = key("integer", "number of radars", minimum=1, maximum=200)
    radius: tuple[float, float] = key("interval", "range of the radius", unit="m", positive=True)
    appear: tuple[float, float] = key("interval", "range of the switch-on time", unit="s", nonneg=True)
    duration: tuple[float, float] | None = key("interval", "range of the time up", None, unit="s",
                                               positive=True, optional=True, default_doc="never vanish",
                                               keep_default=False)
    region: tuple[tuple[float, float], tuple[float, float]] = key(
        "region", "where the centres lie, [[x0, y0], [x1, y1]]", unit="m", default_doc="the extent")
    keep_clear: float = key("number", "from the disk's edge to start and goal", 10.0, unit="m",
                            nonneg=True, keep_default=False)
    route_clearance: float = key(
        "number", "from the disk's edge to the stretch of the straight start-goal line where a "
        "vehicle making between 1/3 of and full cruise speed of progress would be when the radar "
        "appears", 2.0, unit="m", nonneg=True, keep_default=False)
    seed: int = key("integer", "seed of the draw", default_doc="the mission seed", minimum=0)


# ---------------------------------------------------------------------------
# settings
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class SensorSpec:
    """The ray-cast sensor."""

    range: float = key("number", "cells whose centre lies this near the vehicle are observed", 30.0,
                       unit="m", positive=True, maximum=500.0)
    period: float = key("number", "time between scans (and replans)", 0.5, unit="s", minimum=0.05, maximum=10.0)
    samples: int = key("integer", "k: k x k vertical rays per cell", 3, minimum=1, maximum=8)
    margin: float = key("number", "inflation of obstacles beyond the vehicle radius", 0.25, unit="m", nonneg=True)
    dropout: float = key("number", "fraction of rays lost per scan", 0.0, nonneg=True, below=1.0)


@dataclass(frozen=True)
class PlannerSpec:
    """Which planner flies the mission and its keyword arguments."""

    name: str = key("string", "a registered planner in any spelling (python -m sim.run --help lists them) "
                              "or package.module:Class; the flight looks it up in planning/api.py and "
                              "runs a one-shot planner once per period", "pdaco")
    iterations_per_period: int = key("integer", "planner iterations per sensing period", 30,
                                     minimum=1, maximum=1000)
    switch_margin: float = key("number", "plan commitment: a replan's new path replaces the still-valid "
                                         "current one only when it is shorter by this fraction",
                               0.05, nonneg=True, below=1.0)
    params: Mapping[str, Any] = key("table", "the planner's declared parameters ([planner.params]; "
                                             "python -m sim.run --planner NAME --help-planner lists them), "
                                             "checked when the flight builds it", MappingProxyType({}))


@dataclass(frozen=True)
class VehicleSpec:
    """The quadrotor point mass."""

    radius: float = key("number", "radius of its sphere", 0.25, unit="m", positive=True, maximum=5.0)
    mass: float = key("number", "mass", 1.0, unit="kg", minimum=0.01, maximum=100.0)
    cruise_speed: float = key("number", "speed along the path, at most max_speed", 5.0, unit="m/s",
                              positive=True, maximum=MAX_VEHICLE_SPEED,
                              reason="at most max_speed, whose bound is what a racing quadrotor flies")
    max_speed: float = key("number", "speed limit", 8.0, unit="m/s", positive=True, maximum=MAX_VEHICLE_SPEED,
                           reason="racing quadrotors reach about 50 m/s; the default is a small survey quadrotor's")
    max_accel: float = key("number", "acceleration limit", 4.0, unit="m/s^2", minimum=0.1,
                           maximum=MAX_VEHICLE_ACCEL,
                           reason="racing quadrotors pull about 5 g; the default is a small quadrotor's 0.4 g")
    altitude: float = key("number", "cruise altitude; the sphere must fit in the band", 0.0, unit="m",
                          default_doc="the middle of the flight band")


#: How a replan's result takes effect (sim/decide/latency.py): at once (the world waits for the
#: planner), after the planner's modelled cost (deterministic), or after its measured wall time.
LATENCY_MODES = ("none", "model", "wall")
#: Largest factor on a replan's cost: a planner a million times the calibration's cost.
MAX_LATENCY_SCALE = 1e6


@dataclass(frozen=True)
class FaultSpec:
    """Faults of the flight, each seeded from the mission seed: wind on the vehicle, noise on
    the sensor's cells, noise on the state the planner and the follower read (the monitor
    keeps the truth). The defaults are no faults."""

    wind_speed: float = key("number", "mean wind speed", 0.0, unit="m/s", nonneg=True, maximum=30.0,
                            reason="a strong gale is 20 m/s; a small quadrotor cannot hold station past it")
    wind_direction: float = key("number", "direction the mean wind blows towards, counter-clockwise from +x",
                                0.0, unit="deg", minimum=-360.0, maximum=360.0)
    gust: float = key("number", "standard deviation of the gusts about the mean, each horizontal axis",
                      0.0, unit="m/s", nonneg=True, maximum=15.0,
                      reason="light air turbulence is about 10 % of the mean wind, severe about 30 %")
    gust_time: float = key("number", "correlation time of the gusts (a first-order coloured-noise process)",
                           2.0, unit="s", minimum=0.05, maximum=60.0,
                           reason="the Dryden model's length scale over airspeed at low altitude: "
                                  "about 10 m at 5 m/s")
    false_occupied: float = key("number", "chance per scan that an observed free cell is reported occupied",
                                0.0, nonneg=True, maximum=0.5)
    false_free: float = key("number", "chance per scan that an observed occupied cell is reported free",
                            0.0, nonneg=True, maximum=0.5)
    position_noise: float = key("number", "standard deviation of the noise on the position the planner "
                                          "and the follower read, each axis", 0.0, unit="m", nonneg=True,
                                maximum=5.0, reason="consumer GNSS is good to about 1-2 m, RTK to 2 cm")
    velocity_noise: float = key("number", "standard deviation of the noise on the velocity they read, each "
                                          "axis", 0.0, unit="m/s", nonneg=True, maximum=5.0)

    @property
    def any(self) -> bool:
        """Whether any fault is switched on."""
        return any(getattr(self, f.name) > 0 for f in fields(self) if f.name not in ("wind_direction", "gust_time"))


@dataclass(frozen=True)
class MissionSpec:
    """Time limit, seed and arrival tolerance."""

    time_limit: float = key("number", "the flight ends here", 120.0, unit="s", positive=True, maximum=MAX_TIME)
    seed: int = key("integer", "seed of all randomness (python -m sim.run --seed overrides it)", 0,
                    minimum=0, maximum=2**63 - 1)
    goal_tolerance: float = key("number", "arrival distance, less than the start-goal distance", 1.0,
                                unit="m", positive=True)
    ambush_reaction: float = key(
        "number", "a radar switching on closer than cruise speed times this is an unavoidable ambush, "
                  "not a collision (sim/flight/monitor.py)", 0.6, unit="s", nonneg=True, maximum=10.0,
        reason="what the vehicle needs to react to a threat that appears: a short look (0.125 s), a "
               "replan and the controller's lag (about 0.5 s)")
    replan_limit: float = key(
        "number", "a replan still running after this many wall seconds is abandoned: the plan flown (or "
                  "a hover) holds, and the planner is not called again until it returns (sim/decide/"
                  "planner_guard.py; python -m sim.run --replan-limit overrides it)", 30.0, unit="s",
        positive=True, maximum=3600.0,
        reason="a hung planner must not hang the flight, and a slow one must not be cut: the shipped "
               "planners' longest replan on the battlefield is under 0.1 s on 2 cores, a first compile of "
               "a planner's kernels a few seconds; the budget (--replan-budget) is what bounds a slow one")
    latency: str = key(
        "string", "when a replan's result takes effect: 'none' at once (simulated time waits for the "
                  "planner), 'model' after the planner's modelled cost (its work units times its "
                  "calibration, times latency_scale: the same on every machine), 'wall' after the "
                  "measured wall time times latency_scale (sim/decide/latency.py)", "none",
        choices=LATENCY_MODES)
    latency_scale: float = key(
        "number", "factor on a replan's cost in 'model' and 'wall' latency (0: no delay)", 1.0, nonneg=True,
        maximum=MAX_LATENCY_SCALE,
        reason="1 is the calibration machine's cost (a desktop core); larger factors stand in for a slower "
               "flight computer (an embedded board is 5-20 times slower) or a larger problem (a planner's "
               "cost grows with its grid and its iterations)")


@dataclass(frozen=True)
class ScenarioSpec:
    """The ranges a seed draws one scenario from (worlds/scenario.py).

    Distances m, times s; ``(lo, hi)`` pairs are uniform ranges. The
    defaults draw nothing: a world without a ``[scenario]`` table flies the
    same threats on every seed. Distances may not exceed the world's size.
    """

    start_jitter: float = key("number", "radius of a uniform disk around the start", 0.0, unit="m", nonneg=True)
    goal_jitter: float = key("number", "radius of a uniform disk around the goal", 0.0, unit="m", nonneg=True)
    speed_scale: tuple[float, float] = key("interval", "factor on every missile and mover speed", (1.0, 1.0),
                                           positive=True, minimum=0.1, maximum=10.0)
    phase: tuple[float, float] = key("interval", "fraction of its cycle each missile and mover has run at t = 0",
                                     (0.0, 0.0), nonneg=True, maximum=1.0)
    path_offset: float = key("number", "radius of a random shift of each missile and mover path (lanes)",
                             0.0, unit="m", nonneg=True)
    radar_shift: float = key("number", "radius of a random shift of each [[radar]]", 0.0, unit="m", nonneg=True)
    appear_shift: tuple[float, float] = key("interval", "added to each [[radar]]'s appear and disappear "
                                                        "times, within the time limit either way",
                                            (0.0, 0.0), unit="s")
    duration_scale: tuple[float, float] = key("interval", "factor on each finite radar duration", (1.0, 1.0),
                                              positive=True, minimum=0.1, maximum=10.0)
    box_jitter: float = key("number", "each building side times 1 + U(-j, j)", 0.0, nonneg=True, below=1.0)
    radar_fields: bool = key("boolean", "redraw every [[radar_field]] from the scenario seed", True)
    keep_clear: float = key("number", "the pop-up rule of [[radar_field]] applied to shifted [[radar]]s: "
                                      "from the disk's edge to start and goal", 10.0, unit="m", nonneg=True)
    route_clearance: float = key("number", "the same rule: from the disk's edge to the likely stretch of "
                                           "the route", 2.0, unit="m", nonneg=True)


# ---------------------------------------------------------------------------
# the world
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class WorldSpec:
    """A validated world.

    Attributes
    ----------
    origin : (x0, y0)
        World coordinates of the grid's lower-left corner, metres.
    extent : (width, height)
        Size along x and y, metres; multiples of ``cell_size``.
    altitude : (z_min, z_max)
        The flight band, metres; anything inside it blocks a cell.
    start, goal : (x, y)
        Metres.
    radars : tuple of RadarSpec
        Explicit radars followed by those expanded from ``radar_fields``.
    """

    name: str = key("string", "names the video and log files: 1-64 letters, digits, '.', '_' or '-'",
                    default_doc="the file's stem")
    description: str = key("string", "one line about the world", "", keep_default=False)
    source: str = field(metadata={})
    origin: tuple[float, float] = key("pair", "world point of the grid's lower-left corner", (0.0, 0.0),
                                      unit="m", keep_default=False)
    extent: tuple[float, float] = key("pair", "size along x and y, whole numbers of cells", unit="m",
                                      positive=True)
    cell_size: float = key("number", "side of a grid cell", unit="m", positive=True)
    altitude: tuple[float, float] = key("interval", "the flight band [z_min, z_max], 0 < z_min; anything "
                                                    "inside it blocks a cell", unit="m")
    start: tuple[float, float] = key("pair", "where the vehicle starts", unit="m", inside=True)
    goal: tuple[float, float] = key("pair", "where it flies to", unit="m", inside=True)
    boxes: tuple[BoxSpec, ...] = array("box", BoxSpec, "static buildings")
    missiles: tuple[MissileSpec, ...] = array("missile", MissileSpec, "moving kill spheres")
    movers: tuple[MoverSpec, ...] = array("mover", MoverSpec, "drifting ground boxes")
    radars: tuple[RadarSpec, ...] = array("radar", RadarSpec, "pop-up detection cylinders")
    radar_fields: tuple[RadarFieldSpec, ...] = array("radar_field", RadarFieldSpec, "random pop-up radars")
    nofly: tuple[NoFlySpec, ...] = array("nofly", NoFlySpec, "patrolling no-fly zones")
    sensor: SensorSpec = table("sensor", SensorSpec, "the ray-cast sensor")
    planner: PlannerSpec = table("planner", PlannerSpec, "the planner")
    vehicle: VehicleSpec = table("vehicle", VehicleSpec, "the vehicle")
    mission: MissionSpec = table("mission", MissionSpec, "the mission")
    scenario: ScenarioSpec = table("scenario", ScenarioSpec, "what a scenario seed draws")
    policy: PolicyTuning = table("policy", PolicyTuning, "tuning of the plan decisions")
    safety: SafetyTuning = table("safety", SafetyTuning, "tuning of the safety layer")
    tracker: TrackerTuning = table("tracker", TrackerTuning, "tuning of the threat tracker")
    tracks: TrackTuning = table("tracks", TrackTuning, "tuning of the body tracks and the shield's speed bound")
    crossing: CrossingTuning = table("crossing", CrossingTuning, "tuning of the crossing map")
    prediction: PredictionTuning = table("prediction", PredictionTuning, "tuning of the motion prediction")
    control: ControlTuning = table("control", ControlTuning, "tuning of the autopilot")
    faults: FaultSpec = table("faults", FaultSpec, "wind, sensor noise and state noise (none by default)")
    #: the seed this spec was drawn with (None: the file's nominal values)
    drawn_seed: int | None = None
    #: goal draws of that seed refused for lying within the goal tolerance of the drawn start
    #: (worlds/scenario.py); 0 for a first draw that kept the rule
    redraws: int = 0

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the grid: rows along y, columns along x."""
        return (
            int(round(self.extent[1] / self.cell_size)),
            int(round(self.extent[0] / self.cell_size)),
        )

    @property
    def inflation(self) -> float:
        """Vehicle radius plus sensor margin: how far obstacles grow, metres."""
        return self.vehicle.radius + self.sensor.margin

    @property
    def threats(self) -> list[ThreatSpec]:
        """Every threat of the world (specs of ThreatSpec subclasses), in field order."""
        return [x for name in threat_fields() for x in getattr(self, name)]

    @property
    def top(self) -> float:
        """Height above every body in the world (where sensor rays start), metres."""
        tops = [self.altitude[1]] + [b.height for b in self.boxes] + [x.top(self) for x in self.threats]
        return max(tops) + 1.0

    @property
    def radar_height(self) -> float:
        """Top of the radar cylinders: 1 m above the flight band, metres."""
        return self.altitude[1] + 1.0


def threat_fields() -> tuple[str, ...]:
    """Names of the WorldSpec fields that hold threat specs (``"missiles"``, ...)."""
    return tuple(f.name for f in fields(WorldSpec)
                 if "array" in f.metadata and issubclass(f.metadata["cls"], ThreatSpec))
