"""World files (TOML) and their schema: load and validate into frozen dataclasses.

A world file describes one battlefield: the map (origin, extent, cell size,
flight altitude band), the mission (start, goal, time limit, seed), static
buildings, moving threats and the sensor/planner/vehicle settings. Distances
are metres, times seconds, speeds m/s. ``x`` grows east, ``y`` north, ``z`` up.

Schema (every table but ``[world]`` is optional; defaults in brackets)::

    [world]        name, description [""], origin [[0, 0]], extent = [w, h],
                   cell_size, altitude = [z_min, z_max] (the flight band),
                   start = [x, y], goal = [x, y]
    [vehicle]      radius [0.25], mass [1.0], cruise_speed [5.0],
                   max_speed [8.0], max_accel [4.0],
                   altitude [middle of the band] (cruise altitude, m)
    [mission]      time_limit [120.0], seed [0], goal_tolerance [1.0]
    [sensor]       range [30.0], period [0.5], samples [3] (k x k rays per
                   cell), margin [0.25] (inflation beyond the vehicle
                   radius), dropout [0.0] (fraction of rays lost)
    [planner]      name ["pdaco"] (a registered planner in any spelling, or
                   ``package.module:Class``; the flight looks it up in
                   planning/api.py, which this layer does not import),
                   iterations_per_period [30] (a one-shot planner runs 1),
                   switch_margin [0.05] (plan commitment: a replan's new
                   path replaces the still-valid current one only when it
                   is shorter by this fraction),
                   [planner.params] the planner's declared parameters
                   (``python -m sim.run --planner NAME --help-planner``),
                   checked when the flight builds it
    [scenario]     the ranges a seed draws one scenario from (see
                   worlds/scenario.py; every key defaults to "no draw"):
                   start_jitter [0] and goal_jitter [0] (m, radius of a
                   uniform disk), speed_scale [[1, 1]] (factor on every
                   missile and mover speed), phase [[0, 0]] (fraction of
                   its cycle each missile and mover has run at t = 0),
                   path_offset [0] (m, radius of a random shift of each
                   missile and mover path: lanes), radar_shift [0] (m,
                   radius of a random shift of each [[radar]]),
                   appear_shift [[0, 0]] (s, added to each [[radar]]'s
                   appear and disappear times), duration_scale [[1, 1]]
                   (factor on each finite radar duration), box_jitter [0]
                   (fraction: each building side times 1 + U(-j, j)),
                   radar_fields [true] (redraw every [[radar_field]] from
                   the scenario seed), keep_clear [10] and
                   route_clearance [2] (m: the pop-up rule of
                   [[radar_field]] applied to shifted [[radar]]s)
    [[box]]        name, center = [x, y], size = [sx, sy], height (m, the
                   box stands on the ground from z = 0 to z = height)
    [[missile]]    name, radius (kill radius), speed, path = [[x, y], ...]
                   (>= 2 points), mode ["loop" | "pingpong"],
                   altitude [cruise altitude] (height of the sphere centre)
    [[mover]]      name, size = [sx, sy], height, speed, path, mode:
                   a ground-standing box that drifts along a path (the
                   paper's translational obstacle method made physical)
    [[radar]]      name, position = [x, y], radius, appear [0.0],
                   disappear [inf]: a detection cylinder from the ground
                   through the band, active for t in [appear, disappear)
    [[radar_field]] count, radius = [lo, hi], appear = [lo, hi],
                   duration = [lo, hi] (omit: never vanish),
                   region = [[x0, y0], [x1, y1]] [the extent],
                   keep_clear [10.0] (m from the disk edge to start and goal),
                   route_clearance [2.0] (m from the disk edge to the stretch
                   of the straight start-goal line where a vehicle making
                   between 1/3 of and full cruise speed of progress would be
                   when the radar appears), seed [mission seed],
                   name ["field<i>"]: random pop-up radars (the paper's
                   random obstacle method made physical), expanded
                   deterministically at load time into ``WorldSpec.radars``.

Moving things start at the first point of their path at t = 0 and move at
constant speed along the polyline; ``loop`` goes back from the last point to
the first, ``pingpong`` turns around at both ends.

Every problem raises one :class:`WorldError` whose message names the file,
the table and key, and what is wrong.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

MODES = ("loop", "pingpong")
#: A world's name becomes file names (videos/<name>.mp4): a safe alphabet only.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")
#: Bounds of what this machine flies in reasonable time (cells, bodies, rays).
MAX_CELLS = 250_000
MAX_BODIES = 2000
#: Longest flight, simulated seconds.
MAX_TIME = 3600.0


class WorldError(ValueError):
    """A world file that cannot be loaded; the message says where and why."""


# ---------------------------------------------------------------------------
# dataclasses
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class BoxSpec:
    """A static building: an axis-aligned box standing on the ground.

    ``center`` (x, y) and ``size`` (sx, sy) in metres; it spans z in
    [0, height].
    """

    name: str
    center: tuple[float, float]
    size: tuple[float, float]
    height: float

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

    points: tuple[tuple[float, float], ...]
    speed: float
    mode: str = "loop"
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


@dataclass(frozen=True)
class MissileSpec:
    """A missile: a sphere of ``radius`` (kill radius, m) centred at ``altitude``."""

    name: str
    radius: float
    altitude: float
    path: PathSpec


@dataclass(frozen=True)
class MoverSpec:
    """A drifting box: footprint ``size`` (sx, sy), ground to ``height``, along ``path``."""

    name: str
    size: tuple[float, float]
    height: float
    path: PathSpec


@dataclass(frozen=True)
class RadarSpec:
    """A pop-up radar: a cylinder of ``radius`` at ``position`` active in [appear, disappear)."""

    name: str
    position: tuple[float, float]
    radius: float
    appear: float = 0.0
    disappear: float = math.inf
    field: str = ""  # the [[radar_field]] that generated it ("" for an explicit [[radar]])


@dataclass(frozen=True)
class RadarFieldSpec:
    """A generator of random radars (kept for provenance; already expanded)."""

    name: str
    count: int
    radius: tuple[float, float]
    appear: tuple[float, float]
    duration: tuple[float, float] | None
    region: tuple[tuple[float, float], tuple[float, float]]
    keep_clear: float
    route_clearance: float
    seed: int


@dataclass(frozen=True)
class SensorSpec:
    """Ray-cast sensor settings: ``range`` m, ``period`` s, ``samples`` k, ``margin`` m."""

    range: float = 30.0
    period: float = 0.5
    samples: int = 3
    margin: float = 0.25
    dropout: float = 0.0


@dataclass(frozen=True)
class PlannerSpec:
    """Which planner flies the mission and its keyword arguments."""

    name: str = "pdaco"
    iterations_per_period: int = 30
    switch_margin: float = 0.05
    params: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}), hash=False)


@dataclass(frozen=True)
class VehicleSpec:
    """The quadrotor point mass: radius m, mass kg, speeds m/s, accel m/s^2, altitude m."""

    radius: float = 0.25
    mass: float = 1.0
    cruise_speed: float = 5.0
    max_speed: float = 8.0
    max_accel: float = 4.0
    altitude: float = 0.0


@dataclass(frozen=True)
class MissionSpec:
    """``time_limit`` s, ``seed`` for all randomness, ``goal_tolerance`` m."""

    time_limit: float = 120.0
    seed: int = 0
    goal_tolerance: float = 1.0


@dataclass(frozen=True)
class ScenarioSpec:
    """The ranges a seed draws one scenario from (worlds/scenario.py).

    Distances m, times s; ``(lo, hi)`` pairs are uniform ranges. The
    defaults draw nothing: a world without a ``[scenario]`` table flies the
    same threats on every seed.
    """

    start_jitter: float = 0.0
    goal_jitter: float = 0.0
    speed_scale: tuple[float, float] = (1.0, 1.0)
    phase: tuple[float, float] = (0.0, 0.0)
    path_offset: float = 0.0
    radar_shift: float = 0.0
    appear_shift: tuple[float, float] = (0.0, 0.0)
    duration_scale: tuple[float, float] = (1.0, 1.0)
    box_jitter: float = 0.0
    radar_fields: bool = True
    keep_clear: float = 10.0
    route_clearance: float = 2.0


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

    name: str
    description: str
    source: str
    origin: tuple[float, float]
    extent: tuple[float, float]
    cell_size: float
    altitude: tuple[float, float]
    start: tuple[float, float]
    goal: tuple[float, float]
    boxes: tuple[BoxSpec, ...] = ()
    missiles: tuple[MissileSpec, ...] = ()
    movers: tuple[MoverSpec, ...] = ()
    radars: tuple[RadarSpec, ...] = ()
    radar_fields: tuple[RadarFieldSpec, ...] = ()
    sensor: SensorSpec = SensorSpec()
    planner: PlannerSpec = PlannerSpec()
    vehicle: VehicleSpec = VehicleSpec()
    mission: MissionSpec = MissionSpec()
    scenario: ScenarioSpec = ScenarioSpec()
    #: the seed this spec was drawn with (None: the file's nominal values)
    drawn_seed: int | None = None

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
    def top(self) -> float:
        """Height above every body in the world (where sensor rays start), metres."""
        tops = [self.altitude[1]]
        tops += [b.height for b in self.boxes] + [m.height for m in self.movers]
        tops += [m.altitude + m.radius for m in self.missiles]
        return max(tops) + 1.0

    @property
    def radar_height(self) -> float:
        """Top of the radar cylinders: 1 m above the flight band, metres."""
        return self.altitude[1] + 1.0


# ---------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------
def world_dir() -> Path:
    """The folder of the shipped world files."""
    return Path(__file__).resolve().parent


def available() -> list[str]:
    """Names of the shipped worlds (files ``worlds/*.toml``)."""
    return sorted(p.stem for p in world_dir().glob("*.toml"))


def load(name_or_path: str | Path) -> WorldSpec:
    """Load a shipped world by name (``"battlefield"``) or a TOML file by path.

    Raises
    ------
    WorldError
        If the file is missing, not valid TOML or breaks the schema.
    """
    s = str(name_or_path)
    path = Path(s)
    if not (path.suffix == ".toml" or path.exists() or "/" in s or "\\" in s):
        path = world_dir() / f"{s}.toml"
        if not path.exists():
            hint = difflib.get_close_matches(s, available(), n=1)
            extra = f"; did you mean '{hint[0]}'?" if hint else ""
            raise WorldError(
                f"no shipped world named '{s}' (available: {', '.join(available())}){extra}"
            )
    if not path.is_file():
        raise WorldError(f"{path}: world file not found")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise WorldError(f"{path}: cannot read the world file ({e})") from None
    return loads(text, source=str(path))


def loads(text: str, source: str = "<string>") -> WorldSpec:
    """Parse and validate the TOML text of a world; ``source`` names it in errors.

    Raises
    ------
    WorldError
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise WorldError(f"{source}: TOML syntax error: {e}") from None
    return _Parser(source).world(data)


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------
def _rect(center: tuple[float, float], size: tuple[float, float]) -> tuple[float, float, float, float]:
    cx, cy = center
    sx, sy = size
    return (cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2)


def _rect_distance(p: tuple[float, float], rect: tuple[float, float, float, float]) -> float:
    """Distance (m) from point ``p`` to a rectangle (0 inside)."""
    dx = max(rect[0] - p[0], 0.0, p[0] - rect[2])
    dy = max(rect[1] - p[1], 0.0, p[1] - rect[3])
    return math.hypot(dx, dy)


_TOP = {
    "world": "table", "vehicle": "table", "mission": "table", "sensor": "table",
    "planner": "table", "scenario": "table", "box": "array", "missile": "array", "mover": "array",
    "radar": "array", "radar_field": "array",
}
_KEYS = {
    "world": {"name", "description", "origin", "extent", "cell_size", "altitude", "start", "goal"},
    "vehicle": {"radius", "mass", "cruise_speed", "max_speed", "max_accel", "altitude"},
    "mission": {"time_limit", "seed", "goal_tolerance"},
    "sensor": {"range", "period", "samples", "margin", "dropout"},
    "planner": {"name", "iterations_per_period", "switch_margin", "params"},
    "scenario": {"start_jitter", "goal_jitter", "speed_scale", "phase", "path_offset", "radar_shift",
                 "appear_shift", "duration_scale", "box_jitter", "radar_fields", "keep_clear",
                 "route_clearance"},
    "box": {"name", "center", "size", "height"},
    "missile": {"name", "radius", "speed", "path", "mode", "altitude"},
    "mover": {"name", "size", "height", "speed", "path", "mode"},
    "radar": {"name", "position", "radius", "appear", "disappear"},
    "radar_field": {"name", "count", "radius", "appear", "duration", "region", "keep_clear",
                    "route_clearance", "seed"},
}


class _Parser:
    """Reads the raw TOML dict table by table; every check raises one WorldError."""

    def __init__(self, source: str):
        self.source = source

    # -- helpers -----------------------------------------------------------
    def fail(self, where: str, msg: str) -> WorldError:
        return WorldError(f"{self.source}: {where}: {msg}")

    def check_keys(self, where: str, table: Mapping[str, Any], allowed: set[str]) -> None:
        for key in table:
            if key not in allowed:
                hint = difflib.get_close_matches(key, sorted(allowed), n=1)
                extra = f"; did you mean '{hint[0]}'?" if hint else f"; allowed: {', '.join(sorted(allowed))}"
                raise self.fail(where, f"unknown key '{key}'{extra}")

    def number(self, where: str, t: Mapping[str, Any], key: str, default: Any = None, *,
               positive: bool = False, nonneg: bool = False, required: bool = False,
               minimum: float | None = None, maximum: float | None = None) -> float:
        if key not in t:
            if required or default is None:
                raise self.fail(where, f"missing required key '{key}'")
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail(where, f"key '{key}' must be a number, got {type(v).__name__} {v!r}")
        v = float(v)
        if not math.isfinite(v) and not (key == "disappear" and v == math.inf):
            raise self.fail(where, f"key '{key}' must be finite, got {v}")
        if positive and not v > 0:
            raise self.fail(where, f"key '{key}' must be positive, got {v:g}")
        if nonneg and v < 0:
            raise self.fail(where, f"key '{key}' must not be negative, got {v:g}")
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            lo = "-inf" if minimum is None else f"{minimum:g}"
            hi = "inf" if maximum is None else f"{maximum:g}"
            raise self.fail(where, f"key '{key}' must lie in [{lo}, {hi}], got {v:g}")
        return v

    def integer(self, where: str, t: Mapping[str, Any], key: str, default: int | None = None, *,
                minimum: int | None = None, maximum: int | None = None) -> int:
        if key not in t:
            if default is None:
                raise self.fail(where, f"missing required key '{key}'")
            return default
        v = t[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(where, f"key '{key}' must be an integer, got {type(v).__name__} {v!r}")
        if minimum is not None and v < minimum:
            raise self.fail(where, f"key '{key}' must be at least {minimum}, got {v}")
        if maximum is not None and v > maximum:
            raise self.fail(where, f"key '{key}' must be at most {maximum}, got {v}")
        return v

    def string(self, where: str, t: Mapping[str, Any], key: str, default: str | None = None) -> str:
        if key not in t:
            if default is None:
                raise self.fail(where, f"missing required key '{key}'")
            return default
        v = t[key]
        if not isinstance(v, str):
            raise self.fail(where, f"key '{key}' must be a string, got {type(v).__name__} {v!r}")
        return v

    def vector(self, where: str, t: Mapping[str, Any], key: str, n: int = 2, default: Any = None, *,
               positive: bool = False) -> tuple[float, ...]:
        if key not in t:
            if default is None:
                raise self.fail(where, f"missing required key '{key}'")
            return default
        v = t[key]
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
            raise self.fail(where, f"key '{key}' must be a list of {n} numbers, got {v!r}")
        out = tuple(float(x) for x in v)
        if any(not math.isfinite(x) for x in out):
            raise self.fail(where, f"key '{key}' must hold finite numbers, got {v!r}")
        if positive and any(x <= 0 for x in out):
            raise self.fail(where, f"key '{key}' must hold positive numbers, got {v!r}")
        return out

    def interval(self, where: str, t: Mapping[str, Any], key: str, default: Any = None, *,
                 positive: bool = False, nonneg: bool = False) -> tuple[float, float]:
        lo, hi = self.vector(where, t, key, 2, default)
        if lo > hi:
            raise self.fail(where, f"key '{key}' = [{lo:g}, {hi:g}] must have low <= high")
        if positive and lo <= 0:
            raise self.fail(where, f"key '{key}' must be positive, got [{lo:g}, {hi:g}]")
        if nonneg and lo < 0:
            raise self.fail(where, f"key '{key}' must not be negative, got [{lo:g}, {hi:g}]")
        return (lo, hi)

    def inside(self, where: str, key: str, p: tuple[float, float]) -> None:
        x0, y0 = self.origin
        w, h = self.extent
        if not (x0 <= p[0] <= x0 + w and y0 <= p[1] <= y0 + h):
            raise self.fail(
                where,
                f"'{key}' ({p[0]:g}, {p[1]:g}) is outside the extent "
                f"x in [{x0:g}, {x0 + w:g}], y in [{y0:g}, {y0 + h:g}]",
            )

    def table(self, data: Mapping[str, Any], name: str) -> Mapping[str, Any]:
        t = data.get(name, {})
        if not isinstance(t, dict):
            raise self.fail(f"[{name}]", f"must be a table, got {type(t).__name__}")
        self.check_keys(f"[{name}]", t, _KEYS[name])
        return t

    def tables(self, data: Mapping[str, Any], name: str) -> list[tuple[str, Mapping[str, Any]]]:
        arr = data.get(name, [])
        if not isinstance(arr, list) or any(not isinstance(x, dict) for x in arr):
            raise self.fail(f"[[{name}]]", f"must be an array of tables (write [[{name}]])")
        out = []
        for i, t in enumerate(arr):
            label = t.get("name") if isinstance(t.get("name"), str) else None
            where = f"[[{name}]] #{i + 1}" + (f" '{label}'" if label else "")
            self.check_keys(where, t, _KEYS[name])
            out.append((where, t))
        return out

    # -- tables ------------------------------------------------------------
    def world(self, data: Mapping[str, Any]) -> WorldSpec:
        for key, kind in data.items():
            if key not in _TOP:
                hint = difflib.get_close_matches(key, sorted(_TOP), n=1)
                extra = f"; did you mean '{hint[0]}'?" if hint else f"; allowed: {', '.join(sorted(_TOP))}"
                raise self.fail("top level", f"unknown table or key '{key}'{extra}")
        if "world" not in data:
            raise self.fail("top level", "missing the [world] table (extent, cell_size, altitude, start, goal)")
        w = self.table(data, "world")
        W = "[world]"
        # Without a name, the file's stem, made safe for file names.
        stem = re.sub(r"[^A-Za-z0-9._-]", "_", Path(self.source).stem).lstrip("._-")[:64] or "world"
        name = self.string(W, w, "name", stem)
        if not NAME_PATTERN.fullmatch(name):
            raise self.fail(W, f"key 'name' {name!r} must be 1-64 characters of letters, digits, '.', '_' "
                               f"or '-', starting with a letter or digit (it names the video and log files)")
        description = self.string(W, w, "description", "")
        cell = self.number(W, w, "cell_size", required=True, positive=True)
        self.origin = self.vector(W, w, "origin", 2, (0.0, 0.0))
        self.extent = self.vector(W, w, "extent", 2, positive=True)
        for axis, size in zip("xy", self.extent):
            n = size / cell
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise self.fail(W, f"key 'extent' along {axis} ({size:g} m) is not a whole number of "
                                   f"cells of {cell:g} m")
        rows, cols = (round(self.extent[1] / cell), round(self.extent[0] / cell))
        if rows * cols > MAX_CELLS:
            raise self.fail(W, f"{cols} x {rows} = {rows * cols:,} cells (extent / cell_size) is more than the "
                               f"{MAX_CELLS:,} this testbed plans and senses in real time; use a larger cell_size")
        if rows < 2 or cols < 2:
            raise self.fail(W, f"the grid is {cols} x {rows} cells; it needs at least 2 x 2 (lower cell_size)")
        z_min, z_max = self.interval(W, w, "altitude")
        if z_min <= 0 or z_max <= z_min:
            raise self.fail(W, f"key 'altitude' = [{z_min:g}, {z_max:g}] must satisfy 0 < z_min < z_max")
        start = self.vector(W, w, "start")
        goal = self.vector(W, w, "goal")
        self.inside(W, "start", start)
        self.inside(W, "goal", goal)

        vehicle = self.vehicle(self.table(data, "vehicle"), (z_min, z_max), cell)
        mission = self.mission(self.table(data, "mission"))
        self.mission_time = mission.time_limit
        sensor = self.sensor(self.table(data, "sensor"))
        planner = self.planner(self.table(data, "planner"))
        scenario = self.scenario(self.table(data, "scenario"))

        names: set[str] = set()

        def unique(where: str, kind: str, t: Mapping[str, Any], i: int) -> str:
            n = self.string(where, t, "name", f"{kind}{i + 1}")
            if n in names:
                raise self.fail(where, f"name '{n}' is used twice; names must be unique")
            names.add(n)
            return n

        boxes = []
        for i, (where, t) in enumerate(self.tables(data, "box")):
            nm = unique(where, "box", t, i)
            boxes.append(BoxSpec(nm, self.vector(where, t, "center"), self.vector(where, t, "size", positive=True),
                                 self.number(where, t, "height", positive=True, required=True)))
        missiles = []
        for i, (where, t) in enumerate(self.tables(data, "missile")):
            nm = unique(where, "missile", t, i)
            alt = self.number(where, t, "altitude", vehicle.altitude)
            if not z_min <= alt <= z_max:
                raise self.fail(where, f"key 'altitude' {alt:g} must lie in the flight band "
                                       f"[{z_min:g}, {z_max:g}]")
            missiles.append(MissileSpec(nm, self.number(where, t, "radius", positive=True, required=True),
                                        alt, self.path(where, t)))
        movers = []
        for i, (where, t) in enumerate(self.tables(data, "mover")):
            nm = unique(where, "mover", t, i)
            movers.append(MoverSpec(nm, self.vector(where, t, "size", positive=True),
                                    self.number(where, t, "height", positive=True, required=True),
                                    self.path(where, t)))
        radars = []
        for i, (where, t) in enumerate(self.tables(data, "radar")):
            nm = unique(where, "radar", t, i)
            pos = self.vector(where, t, "position")
            self.inside(where, "position", pos)
            appear = self.number(where, t, "appear", 0.0, nonneg=True)
            disappear = self.number(where, t, "disappear", math.inf)
            if disappear <= appear:
                raise self.fail(where, f"key 'disappear' {disappear:g} must be later than 'appear' {appear:g}")
            radars.append(RadarSpec(nm, pos, self.number(where, t, "radius", positive=True, required=True),
                                    appear, disappear))
        fields = []
        for i, (where, t) in enumerate(self.tables(data, "radar_field")):
            f = self.radar_field(where, t, i, mission.seed)
            fields.append(f)
            for r in expand_field(f, start, goal, vehicle.cruise_speed):
                if r.name in names:
                    raise self.fail(where, f"generated radar name '{r.name}' clashes with another name; "
                                           f"set a different 'name' for the field")
                names.add(r.name)
                radars.append(r)
            if sum(1 for r in radars if r.name.startswith(f.name + "_")) < f.count:
                raise self.fail(where, f"could not place {f.count} radars in the region with keep_clear "
                                       f"{f.keep_clear:g} m and route_clearance {f.route_clearance:g} m; "
                                       f"lower 'count' or the clearances, or enlarge 'region'")

        spec = WorldSpec(
            name=name, description=description, source=self.source, origin=self.origin,
            extent=self.extent, cell_size=cell, altitude=(z_min, z_max), start=start, goal=goal,
            boxes=tuple(boxes), missiles=tuple(missiles), movers=tuple(movers), radars=tuple(radars),
            radar_fields=tuple(fields), sensor=sensor, planner=planner, vehicle=vehicle, mission=mission,
            scenario=scenario,
        )
        problem = endpoint_problem(spec)
        if problem:
            raise self.fail("[world]", problem)
        if mission.goal_tolerance >= math.dist(start, goal):
            raise self.fail("[mission]", f"key 'goal_tolerance' {mission.goal_tolerance:g} m is not less than the "
                                         f"start-goal distance {math.dist(start, goal):g} m: the flight would end "
                                         f"before it starts")
        bodies = len(boxes) + len(missiles) + len(movers) + len(radars)
        if bodies > MAX_BODIES:
            raise self.fail("top level", f"{bodies} bodies (boxes, missiles, movers, radars) is more than the "
                                         f"{MAX_BODIES} a flight steps in reasonable time")
        return spec

    def path(self, where: str, t: Mapping[str, Any]) -> PathSpec:
        if "path" not in t:
            raise self.fail(where, "missing required key 'path' (a list of [x, y] waypoints)")
        pts = t["path"]
        if (not isinstance(pts, list)
                or any(not isinstance(p, list) or len(p) != 2
                       or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in p) for p in pts)):
            raise self.fail(where, f"key 'path' must be a list of [x, y] number pairs, got {pts!r}")
        if len(pts) < 2:
            raise self.fail(where, f"key 'path' needs at least two points, got {len(pts)}")
        points = tuple((float(p[0]), float(p[1])) for p in pts)
        for j, p in enumerate(points):
            self.inside(where, f"path point {j + 1}", p)
        arr = np.asarray(points)
        if float(np.sum(np.hypot(*np.diff(arr, axis=0).T))) <= 0:
            raise self.fail(where, "key 'path' has zero length (all points coincide)")
        mode = self.string(where, t, "mode", "loop")
        if mode not in MODES:
            raise self.fail(where, f"key 'mode' must be one of {', '.join(MODES)}, got '{mode}'")
        return PathSpec(points, self.number(where, t, "speed", positive=True, required=True), mode)

    def vehicle(self, t: Mapping[str, Any], band: tuple[float, float], cell: float) -> VehicleSpec:
        W = "[vehicle]"
        alt = self.number(W, t, "altitude", 0.5 * (band[0] + band[1]))
        if not band[0] <= alt <= band[1]:
            raise self.fail(W, f"key 'altitude' {alt:g} must lie in the flight band [{band[0]:g}, {band[1]:g}]")
        v = VehicleSpec(
            radius=self.number(W, t, "radius", 0.25, positive=True, maximum=5.0),
            mass=self.number(W, t, "mass", 1.0, minimum=0.01, maximum=100.0),
            cruise_speed=self.number(W, t, "cruise_speed", 5.0, positive=True, maximum=50.0),
            max_speed=self.number(W, t, "max_speed", 8.0, positive=True, maximum=50.0),
            max_accel=self.number(W, t, "max_accel", 4.0, minimum=0.1, maximum=50.0),
            altitude=alt,
        )
        if v.cruise_speed > v.max_speed:
            raise self.fail(W, f"key 'cruise_speed' {v.cruise_speed:g} exceeds 'max_speed' {v.max_speed:g}")
        # The sphere must fly inside the band (clear of the ground) and pass
        # where the grid says one cell is free.
        if not band[0] + v.radius <= alt <= band[1] - v.radius:
            raise self.fail(W, f"a vehicle of radius {v.radius:g} m at altitude {alt:g} m leaves the flight band "
                               f"[{band[0]:g}, {band[1]:g}]; the altitude must lie in "
                               f"[{band[0] + v.radius:g}, {band[1] - v.radius:g}] (widen the band or shrink the radius)")
        if v.radius > cell:
            raise self.fail(W, f"a vehicle of radius {v.radius:g} m does not fit a cell of {cell:g} m: the grid "
                               f"cannot represent where it fits; use cell_size >= {v.radius:g} m")
        return v

    def mission(self, t: Mapping[str, Any]) -> MissionSpec:
        W = "[mission]"
        return MissionSpec(
            time_limit=self.number(W, t, "time_limit", 120.0, positive=True, maximum=MAX_TIME),
            seed=self.integer(W, t, "seed", 0, minimum=0, maximum=2**63 - 1),
            goal_tolerance=self.number(W, t, "goal_tolerance", 1.0, positive=True),
        )

    def sensor(self, t: Mapping[str, Any]) -> SensorSpec:
        W = "[sensor]"
        s = SensorSpec(
            range=self.number(W, t, "range", 30.0, positive=True, maximum=500.0),
            period=self.number(W, t, "period", 0.5, minimum=0.05, maximum=10.0),
            samples=self.integer(W, t, "samples", 3, minimum=1, maximum=8),
            margin=self.number(W, t, "margin", 0.25, nonneg=True),
            dropout=self.number(W, t, "dropout", 0.0, nonneg=True),
        )
        if s.dropout >= 1.0:
            raise self.fail(W, f"key 'dropout' must be below 1 (a fraction of rays), got {s.dropout:g}")
        return s

    def planner(self, t: Mapping[str, Any]) -> PlannerSpec:
        W = "[planner]"
        params = t.get("params", {})
        if not isinstance(params, dict):
            raise self.fail(W, f"key 'params' must be a table ([planner.params]), got {type(params).__name__}")
        margin = self.number(W, t, "switch_margin", 0.05, nonneg=True)
        if margin >= 1.0:
            raise self.fail(W, f"key 'switch_margin' must be a fraction in [0, 1), got {margin:g}")
        name = self.string(W, t, "name", "pdaco")
        if not name.strip():
            raise self.fail(W, "key 'name' must name a planner, e.g. \"pdaco\" or \"package.module:Class\"")
        return PlannerSpec(
            name=name,
            iterations_per_period=self.integer(W, t, "iterations_per_period", 30, minimum=1, maximum=1000),
            switch_margin=margin,
            params=MappingProxyType(dict(params)),
        )

    def scenario(self, t: Mapping[str, Any]) -> ScenarioSpec:
        W = "[scenario]"
        d = ScenarioSpec()

        def fraction_pair(key: str, default: tuple[float, float], hi: float) -> tuple[float, float]:
            lo_v, hi_v = self.interval(W, t, key, default, nonneg=True)
            if hi_v > hi:
                raise self.fail(W, f"key '{key}' = [{lo_v:g}, {hi_v:g}] must lie in [0, {hi:g}]")
            return (lo_v, hi_v)

        radar_fields = t.get("radar_fields", d.radar_fields)
        if not isinstance(radar_fields, bool):
            raise self.fail(W, f"key 'radar_fields' must be true or false, got {radar_fields!r}")
        scale = self.interval(W, t, "speed_scale", d.speed_scale, positive=True)
        dur = self.interval(W, t, "duration_scale", d.duration_scale, positive=True)
        for key, (lo_v, hi_v) in (("speed_scale", scale), ("duration_scale", dur)):
            if hi_v > 10.0 or lo_v < 0.1:
                raise self.fail(W, f"key '{key}' = [{lo_v:g}, {hi_v:g}] must lie in [0.1, 10]")
        shift = self.interval(W, t, "appear_shift", d.appear_shift)
        if max(abs(shift[0]), abs(shift[1])) > self.mission_time:
            raise self.fail(W, f"key 'appear_shift' = [{shift[0]:g}, {shift[1]:g}] s must stay within "
                               f"the time limit ({self.mission_time:g} s) either way")
        size = max(self.extent)
        lengths = {}
        for key in ("start_jitter", "goal_jitter", "path_offset", "radar_shift", "keep_clear", "route_clearance"):
            lengths[key] = self.number(W, t, key, getattr(d, key), nonneg=True)
            if lengths[key] > size:
                raise self.fail(W, f"key '{key}' = {lengths[key]:g} m is larger than the world ({size:g} m)")
        box_jitter = self.number(W, t, "box_jitter", d.box_jitter, nonneg=True)
        if box_jitter >= 1.0:
            raise self.fail(W, f"key 'box_jitter' must be a fraction in [0, 1), got {box_jitter:g}")
        return ScenarioSpec(
            speed_scale=scale, phase=fraction_pair("phase", d.phase, 1.0), appear_shift=shift,
            duration_scale=dur, box_jitter=box_jitter, radar_fields=radar_fields, **lengths,
        )

    def radar_field(self, where: str, t: Mapping[str, Any], i: int, seed: int) -> RadarFieldSpec:
        x0, y0 = self.origin
        w, h = self.extent
        region = t.get("region", [[x0, y0], [x0 + w, y0 + h]])
        if (not isinstance(region, list) or len(region) != 2
                or any(not isinstance(p, list) or len(p) != 2
                       or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in p) for p in region)):
            raise self.fail(where, f"key 'region' must be [[x0, y0], [x1, y1]], got {region!r}")
        (rx0, ry0), (rx1, ry1) = region
        if not (rx0 < rx1 and ry0 < ry1):
            raise self.fail(where, f"key 'region' {region!r} must have x0 < x1 and y0 < y1")
        for j, p in enumerate(region):
            self.inside(where, f"region corner {j + 1}", (float(p[0]), float(p[1])))
        return RadarFieldSpec(
            name=self.string(where, t, "name", f"field{i + 1}"),
            count=self.integer(where, t, "count", minimum=1, maximum=200),
            radius=self.interval(where, t, "radius", positive=True),
            appear=self.interval(where, t, "appear", nonneg=True),
            duration=self.interval(where, t, "duration", positive=True) if "duration" in t else None,
            region=((float(rx0), float(ry0)), (float(rx1), float(ry1))),
            keep_clear=self.number(where, t, "keep_clear", 10.0, nonneg=True),
            route_clearance=self.number(where, t, "route_clearance", 2.0, nonneg=True),
            seed=self.integer(where, t, "seed", seed, minimum=0),
        )



def endpoint_problem(spec: WorldSpec) -> str:
    """Why start or goal is not clear of every obstacle present at t = 0
    (by the vehicle radius), or "" when both are clear."""
    r = spec.vehicle.radius
    for key, p in (("start", spec.start), ("goal", spec.goal)):
        for b in spec.boxes:
            if b.height > spec.altitude[0] and _rect_distance(p, b.bounds) <= r:
                return (f"'{key}' ({p[0]:g}, {p[1]:g}) is inside box '{b.name}' "
                        f"(or within the vehicle radius {r:g} m of it); move it")
        for m in spec.movers:
            if _rect_distance(p, _rect(tuple(m.path.position(0.0)), m.size)) <= r:
                return f"'{key}' ({p[0]:g}, {p[1]:g}) is inside mover '{m.name}' at t = 0; move it"
        for m in spec.missiles:
            if math.dist(p, m.path.position(0.0)) <= m.radius + r:
                return f"'{key}' ({p[0]:g}, {p[1]:g}) is inside missile '{m.name}' at t = 0; move it"
        for rd in spec.radars:
            if rd.appear <= 0.0 < rd.disappear and math.dist(p, rd.position) <= rd.radius + r:
                return f"'{key}' ({p[0]:g}, {p[1]:g}) is inside radar '{rd.name}' active at t = 0; move it"
    return ""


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
