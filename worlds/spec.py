"""World files (TOML): load and validate them into the dataclasses of :mod:`worlds.schema`.

A world file describes one battlefield: the map (origin, extent, cell size,
flight altitude band), the mission (start, goal, time limit, seed), static
buildings, moving threats and the sensor/planner/vehicle settings. Its
schema (tables, keys, types, units, defaults, ranges) is declared once, in
the fields of worlds/schema.py; docs/worlds.md is generated from it
(``python -m worlds.schema_doc``). Loading walks those fields with the
generic :class:`worlds.reader.Reader`; the checks here are what no single
key can say (a cruise speed above the speed limit, a radar that vanishes
before it appears, a start inside a building). ``[[radar_field]]`` tables
are expanded by :mod:`worlds.radar_field`.

Every problem raises one :class:`WorldError` whose message names the file,
the table and key, and what is wrong.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from worlds.radar_field import expand_field, nominal_position, pops_up_on_route
from worlds.reader import Reader, WorldError
from worlds.schema import (
    MAX_BODIES,
    MAX_CELLS,
    MAX_THREAT_SPEED,
    MAX_TIME,
    MODES,
    NAME_PATTERN,
    BoxSpec,
    MissileSpec,
    MissionSpec,
    MoverSpec,
    PathSpec,
    PlannerSpec,
    RadarFieldSpec,
    RadarSpec,
    ScenarioSpec,
    SensorSpec,
    ThreatSpec,
    VehicleSpec,
    WorldSpec,
    rect_distance,
    keys_of,
    threat_fields,
    toml_keys,
)
from worlds.tuning import TrackerTuning

__all__ = [
    "MAX_BODIES", "MAX_CELLS", "MAX_DEPTH", "MAX_TEXT", "MAX_THREAT_SPEED", "MAX_TIME", "MODES", "NAME_PATTERN", "BoxSpec", "MissileSpec", "MissionSpec",
    "MoverSpec", "PathSpec", "PlannerSpec", "RadarFieldSpec", "RadarSpec", "ScenarioSpec", "SensorSpec",
    "ThreatSpec", "VehicleSpec", "WorldError", "WorldSpec", "available", "endpoint_problem", "expand_field",
    "load", "loads", "nominal_position", "pops_up_on_route", "world_dir",
]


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


#: Longest world text, characters: 2000 bodies (MAX_BODIES) of about 150 characters each, twice over.
MAX_TEXT = 600_000
#: Deepest nesting of arrays and tables a world file may hold: no table of the schema needs more than
#: four levels ([planner.params] with a list of lists), and tomllib parses each level by recursion.
MAX_DEPTH = 16
#: A UTF-8 byte-order mark, which some editors put at a file's start (TOML does not allow it).
BOM = "\ufeff"

#: The tokens of TOML text that matter to its nesting: strings and comments (skipped) and brackets.
_NESTING = re.compile(r'''"""(?:[^\\]|\\.)*?"""|\'\'\'.*?\'\'\'|"(?:[^"\\\n]|\\.)*"|'[^'\n]*'|#[^\n]*|[\[\]{}]''', re.S)


def nesting_depth(text: str) -> tuple[int, int]:
    """(deepest nesting of ``[`` and ``{``, the line where it is reached) in TOML ``text``, without
    parsing it (strings and comments skipped): what tomllib would parse by recursion."""
    depth = deepest = 0
    where, line, last = 1, 1, 0
    for m in _NESTING.finditer(text):
        tok = m.group()
        if tok in ("[", "{"):
            depth += 1
            if depth > deepest:
                line += text.count("\n", last, m.start())
                last = m.start()
                deepest, where = depth, line
        elif tok in ("]", "}"):
            depth = max(0, depth - 1)
    return deepest, where


def data_depth(data: Any) -> int:
    """How deep tables and arrays nest in parsed ``data`` (a dotted key makes one level per dot), counted
    without recursion."""
    deepest, todo = 0, [(data, 0)]
    while todo:
        v, d = todo.pop()
        if isinstance(v, dict):
            todo += [(x, d + 1) for x in v.values()]
        elif isinstance(v, list):
            todo += [(x, d + 1) for x in v]
        else:
            continue
        deepest = max(deepest, d)
    return deepest


def loads(text: str, source: str = "<string>") -> WorldSpec:
    """Parse and validate the TOML text of a world; ``source`` names it in errors.

    A leading UTF-8 byte-order mark is dropped; text longer than :data:`MAX_TEXT` characters or
    nested deeper than :data:`MAX_DEPTH` is refused before it is parsed.

    Raises
    ------
    WorldError
    """
    if not isinstance(text, str):
        raise WorldError(f"{source}: the world text must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT:
        raise WorldError(f"{source}: {len(text):,} characters is more than the {MAX_TEXT:,} a world file "
                         f"may hold ({MAX_BODIES} bodies fit in far fewer)")
    text = text.removeprefix(BOM)
    depth, line = nesting_depth(text)
    if depth > MAX_DEPTH:
        raise WorldError(f"{source}: line {line}: arrays or inline tables nested {depth} deep, more than "
                         f"the {MAX_DEPTH} a world file may hold (no table of the schema needs more than 4)")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise WorldError(f"{source}: TOML syntax error: {e}") from None
    if data_depth(data) > MAX_DEPTH:
        raise WorldError(f"{source}: tables nested {data_depth(data)} deep (dotted keys), more than the "
                         f"{MAX_DEPTH} a world file may hold (no table of the schema needs more than 4)")
    return _Parser(source).world(data)


# ---------------------------------------------------------------------------
# what no single key can check (each raises one WorldError through the reader)
# ---------------------------------------------------------------------------
def _check_path(r: "_Parser", where: str, v: dict[str, Any]) -> None:
    arr = np.asarray(v["points"])
    if float(np.sum(np.hypot(*np.diff(arr, axis=0).T))) <= 0:
        raise r.fail(where, "key 'path' has zero length (all points coincide)")


def _check_vehicle(r: "_Parser", where: str, v: dict[str, Any]) -> None:
    (lo, hi), alt, rad = r.band, v["altitude"], v["radius"]
    if not lo <= alt <= hi:
        raise r.fail(where, f"key 'altitude' {alt:g} must lie in the flight band [{lo:g}, {hi:g}]")
    if v["cruise_speed"] > v["max_speed"]:
        raise r.fail(where, f"key 'cruise_speed' {v['cruise_speed']:g} exceeds 'max_speed' {v['max_speed']:g}")
    # The sphere must fly inside the band (clear of the ground) and pass
    # where the grid says one cell is free.
    if not lo + rad <= alt <= hi - rad:
        raise r.fail(where, f"a vehicle of radius {rad:g} m at altitude {alt:g} m leaves the flight band "
                            f"[{lo:g}, {hi:g}]; the altitude must lie in "
                            f"[{lo + rad:g}, {hi - rad:g}] (widen the band or shrink the radius)")
    if rad > r.cell:
        raise r.fail(where, f"a vehicle of radius {rad:g} m does not fit a cell of {r.cell:g} m: the grid "
                            f"cannot represent where it fits; use cell_size >= {rad:g} m")


def _check_missile(r: "_Parser", where: str, v: dict[str, Any]) -> None:
    (lo, hi), alt = r.band, v["altitude"]
    if not lo <= alt <= hi:
        raise r.fail(where, f"key 'altitude' {alt:g} must lie in the flight band [{lo:g}, {hi:g}]")


def _check_radar(r: "_Parser", where: str, v: dict[str, Any]) -> None:
    if v["disappear"] <= v["appear"]:
        raise r.fail(where, f"key 'disappear' {v['disappear']:g} must be later than 'appear' {v['appear']:g}")


def _check_scenario(r: "_Parser", where: str, v: dict[str, Any]) -> None:
    shift = v["appear_shift"]
    if max(abs(shift[0]), abs(shift[1])) > r.mission_time:
        raise r.fail(where, f"key 'appear_shift' = [{shift[0]:g}, {shift[1]:g}] s must stay within "
                            f"the time limit ({r.mission_time:g} s) either way")
    size = max(r.extent)
    for name, k in keys_of(ScenarioSpec):
        if k.unit == "m" and v[name] > size:
            raise r.fail(where, f"key '{name}' = {v[name]:g} m is larger than the world ({size:g} m)")


def _check_planner(r: "_Parser", where: str, v: dict[str, Any]) -> None:
    if not v["name"].strip():
        raise r.fail(where, "key 'name' must name a planner, e.g. \"pdaco\" or \"package.module:Class\"")


def _check_tracker(r: "_Parser", where: str, v: dict[str, Any]) -> None:
    if v["memory"] > v["hidden_memory"]:
        raise r.fail(where, f"key 'memory' {v['memory']:g} s must not exceed 'hidden_memory' "
                            f"{v['hidden_memory']:g} s (a hidden front is remembered at least as long)")


#: Checks of whole tables, by dataclass: (parser, where, field values) -> None or raise.
_CHECKS: dict[type, Callable[["_Parser", str, dict[str, Any]], None]] = {
    PathSpec: _check_path, VehicleSpec: _check_vehicle, MissileSpec: _check_missile,
    RadarSpec: _check_radar, ScenarioSpec: _check_scenario, PlannerSpec: _check_planner,
    TrackerTuning: _check_tracker,
}


class _Parser(Reader):
    """Reads the raw TOML dict table by table, in the order of WorldSpec's fields."""

    def read(self, cls: type, where: str, t: Mapping[str, Any], defaults: Mapping[str, Any] = {},
             *, inside: bool = True) -> dict[str, Any]:
        values = super().read(cls, where, t, defaults, inside=inside)
        if cls in _CHECKS:
            _CHECKS[cls](self, where, values)
        return values

    def world(self, data: Mapping[str, Any]) -> WorldSpec:
        top = {"world": "table"} | {f.metadata.get("table") or f.metadata.get("array"): f
                                    for f in fields(WorldSpec) if {"table", "array"} & set(f.metadata)}
        for key in data:
            if key not in top:
                hint = difflib.get_close_matches(key, sorted(top), n=1)
                extra = f"; did you mean '{hint[0]}'?" if hint else f"; allowed: {', '.join(sorted(top))}"
                raise self.fail("top level", f"unknown table or key '{key}'{extra}")
        if "world" not in data:
            raise self.fail("top level", "missing the [world] table (extent, cell_size, altitude, start, goal)")
        values = self.world_table(self.toml_table(data, "world", WorldSpec))
        for f in fields(WorldSpec):
            if "table" in f.metadata:
                values[f.name] = self.settings(data, f)
        names: set[str] = set()
        for f in fields(WorldSpec):
            if "array" in f.metadata:
                values[f.name] = tuple(self.items(data, f, values, names))
        values["radars"] += tuple(self.expand(values, names))
        spec = WorldSpec(source=self.source, **values)
        self.whole(spec)
        return spec

    def world_table(self, w: Mapping[str, Any]) -> dict[str, Any]:
        W = "[world]"
        # Without a name, the file's stem, made safe for file names.
        stem = re.sub(r"[^A-Za-z0-9._-]", "_", Path(self.source).stem).lstrip("._-")[:64] or "world"
        v = self.read(WorldSpec, W, w, {"name": stem}, inside=False)
        if not NAME_PATTERN.fullmatch(v["name"]):
            raise self.fail(W, f"key 'name' {v['name']!r} must be 1-64 characters of letters, digits, '.', '_' "
                               f"or '-', starting with a letter or digit (it names the video and log files)")
        cell, self.origin, self.extent = v["cell_size"], v["origin"], v["extent"]
        cells = (self.extent[0] / cell) * (self.extent[1] / cell)
        if not cells <= MAX_CELLS * (1 + 1e-6):  # before rounding: a tiny cell makes it inf (hypothesis: 2e-308 m)
            raise self.fail(W, f"extent {self.extent[0]:g} x {self.extent[1]:g} m in cells of {cell:g} m is more than "
                               f"the {MAX_CELLS:,} cells this testbed plans and senses in real time; use a larger cell_size")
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
        z_min, z_max = v["altitude"]
        if z_min <= 0 or z_max <= z_min:
            raise self.fail(W, f"key 'altitude' = [{z_min:g}, {z_max:g}] must satisfy 0 < z_min < z_max")
        for name, k in keys_of(WorldSpec):
            if k.inside:
                self.inside(W, name, v[name])
        self.band, self.cell, self.start, self.goal = v["altitude"], cell, v["start"], v["goal"]
        return v

    def toml_table(self, data: Mapping[str, Any], name: str, cls: type) -> Mapping[str, Any]:
        t = data.get(name, {})
        if not isinstance(t, dict):
            raise self.fail(f"[{name}]", f"must be a table, got {type(t).__name__}")
        self.check_keys(f"[{name}]", t, toml_keys(cls))
        return t

    def settings(self, data: Mapping[str, Any], f: Any) -> Any:
        """One settings table (``[vehicle]``, ``[sensor]``, ...)."""
        name, cls = f.metadata["table"], f.metadata["cls"]
        defaults = {"altitude": 0.5 * (self.band[0] + self.band[1])} if cls is VehicleSpec else {}
        spec = cls(**self.read(cls, f"[{name}]", self.toml_table(data, name, cls), defaults))
        if cls is VehicleSpec:
            self.vehicle = spec
        if cls is MissionSpec:
            self.mission_time, self.seed = spec.time_limit, spec.seed
        return spec

    def items(self, data: Mapping[str, Any], f: Any, world: dict[str, Any], names: set[str]) -> list[Any]:
        """The specs of one array of tables (``[[box]]``, ``[[missile]]``, ...)."""
        name, cls = f.metadata["array"], f.metadata["cls"]
        arr = data.get(name, [])
        if not isinstance(arr, list) or any(not isinstance(x, dict) for x in arr):
            raise self.fail(f"[[{name}]]", f"must be an array of tables (write [[{name}]])")
        out = []
        for i, t in enumerate(arr):
            label = t.get("name") if isinstance(t.get("name"), str) else None
            where = f"[[{name}]] #{i + 1}" + (f" '{label}'" if label else "")
            self.check_keys(where, t, toml_keys(cls))
            defaults = self.item_defaults(cls, name, i)
            spec = cls(**self.read(cls, where, t, defaults))
            if cls is not RadarFieldSpec:
                if spec.name in names:
                    raise self.fail(where, f"name '{spec.name}' is used twice; names must be unique")
                names.add(spec.name)
            out.append(spec)
        return out

    def item_defaults(self, cls: type, name: str, i: int) -> dict[str, Any]:
        if cls is RadarFieldSpec:
            (x0, y0), (w, h) = self.origin, self.extent
            return {"name": f"field{i + 1}", "seed": self.seed, "region": ((x0, y0), (x0 + w, y0 + h))}
        return {"name": f"{name}{i + 1}", "altitude": self.vehicle.altitude}

    def expand(self, values: dict[str, Any], names: set[str]) -> list[RadarSpec]:
        """The radars of every ``[[radar_field]]``, drawn now (names unique)."""
        out = []
        for i, f in enumerate(values["radar_fields"]):
            where = f"[[radar_field]] #{i + 1}"
            placed = expand_field(f, self.start, self.goal, self.vehicle.cruise_speed)
            for r in placed:
                if r.name in names:
                    raise self.fail(where, f"generated radar name '{r.name}' clashes with another name; "
                                           f"set a different 'name' for the field")
                names.add(r.name)
            if len(placed) < f.count:
                raise self.fail(where, f"could not place {f.count} radars in the region with keep_clear "
                                       f"{f.keep_clear:g} m and route_clearance {f.route_clearance:g} m; "
                                       f"lower 'count' or the clearances, or enlarge 'region'")
            out += placed
        return out

    def whole(self, spec: WorldSpec) -> None:
        """Checks of the assembled world: clear endpoints, a flight longer than zero, few enough bodies."""
        problem = endpoint_problem(spec)
        if problem:
            raise self.fail("[world]", problem)
        tol, d = spec.mission.goal_tolerance, math.dist(spec.start, spec.goal)
        if tol >= d:
            raise self.fail("[mission]", f"key 'goal_tolerance' {tol:g} m is not less than the "
                                         f"start-goal distance {d:g} m: the flight would end before it starts")
        fastest = spec.scenario.speed_scale[1]
        for name in threat_fields():
            for x in getattr(spec, name):
                path = getattr(x, "path", None)
                if path is not None and path.speed * fastest > MAX_THREAT_SPEED:
                    raise self.fail(f"[[{_table_of(name)}]] '{x.name}'",
                                    f"key 'speed' {path.speed:g} m/s times the scenario's speed_scale up to "
                                    f"{fastest:g} is more than {MAX_THREAT_SPEED:g} m/s (the speed of sound: "
                                    "a faster body jumps past the scans and the contact check)")
        arrays = ("boxes",) + threat_fields()
        bodies = sum(len(getattr(spec, name)) for name in arrays)
        if bodies > MAX_BODIES:
            raise self.fail("top level", f"{bodies} bodies ({', '.join(arrays)}) is more than the "
                                         f"{MAX_BODIES} a flight steps in reasonable time")


def _table_of(field_name: str) -> str:
    return WorldSpec.__dataclass_fields__[field_name].metadata["array"]


def endpoint_problem(spec: WorldSpec) -> str:
    """Why start or goal is not clear of every obstacle present at t = 0
    (by the vehicle radius), or "" when both are clear."""
    r = spec.vehicle.radius
    for key, p in (("start", spec.start), ("goal", spec.goal)):
        for b in spec.boxes:
            if b.height > spec.altitude[0] and rect_distance(p, b.bounds) <= r:
                return (f"'{key}' ({p[0]:g}, {p[1]:g}) is inside box '{b.name}' "
                        f"(or within the vehicle radius {r:g} m of it); move it")
        for name in threat_fields():
            for x in getattr(spec, name):
                if x.footprint_distance(p, 0.0) <= r:
                    return f"'{key}' ({p[0]:g}, {p[1]:g}) is inside {_table_of(name)} '{x.name}' at t = 0; move it"
    return ""
