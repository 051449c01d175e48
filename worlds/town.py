"""Generated towns: a world file drawn from difficulty settings (:class:`TownSettings`) and a seed.

:func:`generate` lays a lattice of streets (worlds/town_draw.py), builds a
share of its blocks (some split by an alley), puts start and goal at
opposite corner intersections, and draws missiles and no-fly zones
patrolling streets, trucks pingponging along streets across the route and
radars on intersections and blocks. Each draw is checked solvable: the goal
reachable from the start at every time from 0 to the time limit
(:func:`worlds.raster.blocked_times`, every 0.25 s or finer for fast
threats); a draw that fails is drawn again from the same generator, and the
header records the attempts. The text is a pure function of (settings,
seed): every number comes from ``numpy.random.default_rng(seed)``.
This module imports nothing of the project but worlds/.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from worlds import town_draw as draw
from worlds.difficulty import measure
from worlds.keys import Key, key, keys_of
from worlds.raster import blocked_times, check_step
from worlds.reader import Reader, WorldError
from worlds.schema import MAX_THREAT_SPEED, FaultSpec, MissionSpec, SensorSpec, WorldSpec
from worlds.spec import loads

__all__ = ["TownSettings", "TownError", "generate", "generate_spec", "MAX_ATTEMPTS"]

#: Draws of one seed tried before :func:`generate` gives up.
MAX_ATTEMPTS = 50
#: The flight band (m) of every town: trucks (4 m) and buildings (3 m and up) stand through its floor.
BAND = (2.0, 8.0)
#: Largest side of a town (m): 500 x 500 cells of 1 m is the grid size a world may hold.
MAX_SIDE = 500.0


class TownError(ValueError):
    """Settings no town can be drawn from (the message says which to change)."""


def _same(cls: type, name: str) -> Any:
    """A field declaring the same key (type, default, range, unit) as ``cls``'s field ``name``."""
    k = dict(keys_of(cls))[name]
    return field(default=k.default, metadata={"key": k})


@dataclass(frozen=True)
class TownSettings:
    """The difficulty settings of a generated town; every field declares its key and is checked
    (ranges here, relations in ``__post_init__``) when a settings object is made."""

    extent: tuple[float, float] = key("pair", "size along x and y, whole metres, at most 500", (62.0, 62.0),
                                      unit="m", positive=True,
                                      reason="4 x 4 blocks of 14 m: a corner-to-corner flight is 78-110 m, "
                                             "16-22 s at cruise")
    street_width: float = key("number", "width of every street", 6.0, unit="m", minimum=3.0, maximum=50.0,
                              reason="the minimum 3 m leaves a 0.25 m vehicle with its 0.25 m margin "
                                     "a metre of room on the 1 m grid")
    block_pitch: float = key("number", "street centre line to the next (block side plus street width), "
                                       "more than street width + 4", 14.0, unit="m", minimum=7.0,
                             maximum=250.0, reason="an 8 m block holds two buildings split by a 2 m alley")
    density: float = key("number", "share of the block slots built", 0.6, nonneg=True, maximum=1.0,
                         reason="open blocks are shortcuts: 0 is an open field, 1 a street maze")
    alley_share: float = key("number", "chance a built block is split in two by an alley", 0.25,
                             nonneg=True, maximum=1.0)
    alley_width: float = key("number", "width of an alley, at most block side - 2", 2.0, unit="m",
                             minimum=1.0, maximum=20.0,
                             reason="2 m fits the grown vehicle (1 m) with a cell to spare")
    heights: tuple[float, float] = key("interval", "range of building heights", (6.0, 20.0), unit="m",
                                       minimum=3.0, maximum=100.0,
                                       reason="above the flight band's floor (2 m): every building blocks")
    missiles: int = key("integer", "missiles patrolling streets (loops round blocks or pingpong)", 2,
                        minimum=0, maximum=50)
    movers: int = key("integer", "trucks pingponging along streets across the route", 2,
                      minimum=0, maximum=50)
    radars: int = key("integer", "radars on intersections or block centres", 3, minimum=0, maximum=50)
    nofly: int = key("integer", "no-fly zones patrolling streets", 1, minimum=0, maximum=50)
    threat_speed: float = key("number", "threat speed as a ratio of the cruise speed (5 m/s); each "
                                        "threat's speed is U(0.75, 1.25) times it, capped so the "
                                        "shield's bound stays within 340 m/s", 0.4, positive=True,
                              maximum=60.0, reason="2 m/s: the shipped missiles' 1.5-2.5 m/s")
    missile_radius: tuple[float, float] = key("interval", "range of the missiles' kill radius", (0.8, 1.2),
                                              unit="m", positive=True, maximum=10.0)
    truck_size: tuple[float, float] = key("pair", "a truck's footprint (length along its street, width)",
                                          (4.0, 2.0), unit="m", positive=True,
                                          reason="a small lorry; 2 m wide leaves 2 m either side in a 6 m street")
    nofly_radius: tuple[float, float] = key("interval", "range of the no-fly zones' radius", (1.5, 2.5),
                                            unit="m", positive=True, maximum=20.0)
    radar_radius: tuple[float, float] = key("interval", "range of the radars' radius", (2.0, 4.0),
                                            unit="m", positive=True, maximum=50.0)
    popup_rate: float = key("number", "share of the radars that pop up during the flight (appear "
                                      "U(1 s, straight-line time)) rather than stand from t = 0", 0.5,
                            nonneg=True, maximum=1.0)
    time_limit: float | None = key("number", "the flight's time limit", None, unit="s", positive=True,
                                   maximum=3600.0, optional=True,
                                   default_doc="3 x the straight-line time at cruise + 20 s")
    dropout: float = _same(SensorSpec, "dropout")
    wind_speed: float = _same(FaultSpec, "wind_speed")
    gust: float = _same(FaultSpec, "gust")
    false_occupied: float = _same(FaultSpec, "false_occupied")
    false_free: float = _same(FaultSpec, "false_free")
    position_noise: float = _same(FaultSpec, "position_noise")
    velocity_noise: float = _same(FaultSpec, "velocity_noise")
    latency: str = _same(MissionSpec, "latency")
    latency_scale: float = _same(MissionSpec, "latency_scale")

    def __post_init__(self) -> None:
        table = {f.name: list(getattr(self, f.name)) if isinstance(getattr(self, f.name), tuple)
                 else getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None}
        values = Reader("town settings").read(TownSettings, "[town]", table, inside=False)
        for name, v in values.items():  # ints for floats and lists for pairs, as a TOML file gives them
            object.__setattr__(self, name, v)
        self._relations()

    def _relations(self) -> None:
        fail = Reader("town settings").fail
        for size in self.extent:
            if size != round(size) or size > MAX_SIDE:
                raise fail("[town]", f"key 'extent' {list(self.extent)} must be whole metres, at most {MAX_SIDE:g}")
            if size < self.block_pitch + self.street_width:
                raise fail("[town]", f"key 'extent' {list(self.extent)} m holds no block of pitch "
                                     f"{self.block_pitch:g} m with {self.street_width:g} m streets; enlarge it")
        side = self.block_pitch - self.street_width
        if side < 4.0:
            raise fail("[town]", f"key 'block_pitch' {self.block_pitch:g} m leaves blocks of {side:g} m; it must "
                                 f"exceed street_width ({self.street_width:g} m) by at least 4 m")
        if self.alley_width > side - 2.0:
            raise fail("[town]", f"key 'alley_width' {self.alley_width:g} m must be at most the block side "
                                 f"{side:g} m less 2 m (a metre of building either side)")

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any], source: str = "town settings") -> "TownSettings":
        """Settings from a table of keys (a settings file, ``--set`` pairs); unknown keys refused.

        Raises
        ------
        WorldError
            Naming ``source``, the key and what is wrong.
        """
        r = Reader(source)
        r.check_keys("[town]", table, [name for name, _ in keys_of(cls)])
        try:
            return cls(**r.read(cls, "[town]", table, inside=False))
        except WorldError as e:
            raise WorldError(str(e).replace("town settings:", f"{source}:", 1)) from None

    def items(self) -> list[tuple[str, Any]]:
        """(key, value) of every setting, in declaration order."""
        return [(f.name, getattr(self, f.name)) for f in fields(self)]


def setting_keys() -> list[tuple[str, Key]]:
    """(key, Key) of every setting: what the documentation lists."""
    return keys_of(TownSettings)


# ---------------------------------------------------------------------------
# the world file
# ---------------------------------------------------------------------------
def toml_value(v: Any) -> str:
    """``v`` written as TOML (numbers to 3 decimals, the same text for the same value)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(round(float(v), 3) + 0.0)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML for {type(v).__name__} {v!r}")


def _table(title: str, values: Mapping[str, Any]) -> list[str]:
    return [title] + [f"{k} = {toml_value(v)}" for k, v in values.items()] + [""]


def _threats(s: TownSettings, lat: draw.Lattice, straight_time: float,
             rng: np.random.Generator) -> dict[str, list[dict[str, Any]]]:
    """The threats of one draw, by TOML array name (raises draw.DrawFailed)."""
    cap = math.floor(MAX_THREAT_SPEED / 1.05 * 1000) / 1000
    out: dict[str, list[dict[str, Any]]] = {"missile": [], "mover": [], "radar": [], "nofly": []}
    for i in range(s.missiles):
        r = round(float(rng.uniform(*s.missile_radius)), 3)
        pts, mode = draw.patrol(lat, rng, r)
        out["missile"].append({"name": f"missile{i + 1}", "radius": r, "speed": draw.speed(s.threat_speed, cap, rng),
                               "mode": mode, "path": pts})
    length, width = s.truck_size
    for i in range(s.movers):
        pts, mode = draw.patrol(lat, rng, math.hypot(length, width) / 2, across=True, loops=False)
        size = [width, length] if pts[0][0] == pts[1][0] else [length, width]
        out["mover"].append({"name": f"truck{i + 1}", "size": size, "height": draw.TRUCK_HEIGHT,
                             "speed": draw.speed(s.threat_speed, cap, rng), "mode": mode, "path": pts})
    for i in range(s.radars):
        out["radar"].append({"name": f"radar{i + 1}"} | draw.radar(lat, rng, s.radar_radius, s.popup_rate,
                                                                  straight_time))
    for i in range(s.nofly):
        r = round(float(rng.uniform(*s.nofly_radius)), 3)
        pts, mode = draw.patrol(lat, rng, r)
        out["nofly"].append({"name": f"nofly{i + 1}", "radius": r, "speed": draw.speed(s.threat_speed, cap, rng),
                             "mode": mode, "path": pts})
    return out


def _body(s: TownSettings, seed: int, rng: np.random.Generator) -> str:
    """The TOML text of one draw, without its header (raises draw.DrawFailed)."""
    lat = draw.lattice(s.extent, s.street_width, s.block_pitch)
    straight_time = math.dist(lat.start, lat.goal) / draw.CRUISE
    time_limit = s.time_limit if s.time_limit is not None else round(3.0 * straight_time + 20.0, 3)
    boxes = draw.boxes(lat, s.density, s.alley_share, s.alley_width, s.heights, rng)
    threats = _threats(s, lat, straight_time, rng)
    speeds = [x["speed"] for name in ("missile", "mover", "nofly") for x in threats[name]]
    bound = math.ceil(max(5.0, 1.05 * max(speeds, default=0.0)) * 1000) / 1000
    lines = _table("[world]", {"name": f"town_{seed}", "description": f"A generated town (seed {seed})",
                               "extent": list(s.extent), "cell_size": 1.0, "altitude": list(BAND),
                               "start": list(lat.start), "goal": list(lat.goal)})
    lines += _table("[mission]", {"time_limit": time_limit, "seed": seed, "latency": s.latency,
                                  "latency_scale": s.latency_scale})
    lines += _table("[sensor]", {"dropout": s.dropout})
    lines += _table("[faults]", {k: getattr(s, k) for k in ("wind_speed", "gust", "false_occupied", "false_free",
                                                             "position_noise", "velocity_noise")})
    lines += _table("[tracks]", {"speed_bound": min(MAX_THREAT_SPEED, bound)})
    for i, b in enumerate(boxes):
        lines += _table("[[box]]", {"name": f"building{i + 1}"} | b)
    for name, items in threats.items():
        for x in items:
            lines += _table(f"[[{name}]]", x)
    return "\n".join(lines)


def _header(s: TownSettings, seed: int, attempts: int, metrics: Mapping[str, float]) -> str:
    lines = ["# A generated town: python -m worlds.generate (worlds/town.py). No [scenario]: the seed's",
             "# variation is the world itself. Solvable: the goal is reachable from the start at every",
             "# checked time from 0 to the time limit (worlds/raster.py).",
             f"# seed = {seed}, attempts = {attempts} (draws refused as unsolvable: {attempts - 1})",
             "# settings:"]
    lines += [f"#   {k} = {toml_value(v) if v is not None else 'default'}" for k, v in s.items()]
    lines += ["# difficulty (worlds/difficulty.py):"]
    lines += [f"#   {k} = {v:.4g}" for k, v in metrics.items()]
    return "\n".join(lines) + "\n\n"


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= 2**63 - 1:
        raise TownError(f"seed must be an integer in [0, 2**63 - 1], got {seed!r}")
    return int(seed)


def generate(settings: TownSettings, seed: int) -> str:
    """The TOML text of the town of ``seed`` under ``settings``: the same text on every call.

    Raises
    ------
    TownError
        When :data:`MAX_ATTEMPTS` draws leave the goal unreachable at some time (or place no
        threat by its rules): fewer or slower threats, lower density or wider streets help.
    """
    seed = _check_seed(seed)
    rng = np.random.default_rng(seed)
    why = ""
    for attempt in range(1, MAX_ATTEMPTS + 1):
        try:
            body = _body(settings, seed, rng)
        except draw.DrawFailed as e:
            why = str(e)
            continue
        spec = loads(body, source=f"town seed {seed}")
        times = np.arange(0.0, spec.mission.time_limit + 1e-9, check_step(spec))
        blocked = blocked_times(spec, times[::8], spec.inflation, first=True)  # most failures show coarsely
        if blocked.size == 0:
            blocked = blocked_times(spec, times, spec.inflation, first=True)
        if blocked.size == 0:
            return _header(settings, seed, attempt, measure(spec)) + body
        why = f"the goal was cut off from the start at t = {blocked[0]:g} s"
    raise TownError(f"seed {seed}: no solvable town in {MAX_ATTEMPTS} draws (last: {why}); lower density or the "
                    f"threat counts, radii or threat_speed, or widen street_width")


def generate_spec(settings: TownSettings, seed: int) -> WorldSpec:
    """The town of :func:`generate`, loaded (``worlds.spec.loads``)."""
    return loads(generate(settings, seed), source=f"town_{_check_seed(seed)}.toml")
