"""The frontier's difficulty axes: each says once which town settings it moves, in what unit, and its levels.

An axis moves one difficulty from the frontier's base town (:data:`BASE`,
which every good planner flies: A* arrived on 10 of 10 seeds when it was
chosen) towards where planners break. Every CLI flag, table and plot of
``benchmarks.frontier`` reads these descriptions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from benchmarks.runner.errors import RunnerError

#: The base town (worlds/town.py's settings; the rest at their defaults): two missiles, one truck and
#: two radars at 0.4 x cruise speed, 10 % ray dropout as in the arena, 50 s to fly a 79 m diagonal
#: (a base flight takes 22-30 s).
BASE: Mapping[str, Any] = {"time_limit": 50.0, "radars": 2, "movers": 1, "nofly": 0, "dropout": 0.1}


@dataclass(frozen=True)
class Axis:
    """One difficulty axis.

    Attributes
    ----------
    name : str
        As the command line spells it.
    unit : str
        Of a level.
    base : float
        The level of :data:`BASE` on this axis.
    levels : tuple of float
        The default levels beyond the base, increasing difficulty.
    doc : str
        What a level means.
    settings : callable(level) -> dict
        The town settings a level sets (over :data:`BASE`).
    lo, hi : float
        The range a level may take.
    scale : {"linear", "symlog"}
        How a plot spaces its levels (symlog: levels spanning decades, from 0).
    """

    name: str
    unit: str
    base: float
    levels: tuple[float, ...]
    doc: str
    settings: Callable[[float], dict[str, Any]]
    lo: float = 0.0
    hi: float = math.inf
    scale: str = "linear"


def _wind(level: float) -> dict[str, Any]:
    # Gusts a quarter of the mean: moderate turbulence (light is about 10 %, severe 30 %).
    return {"wind_speed": level, "gust": 0.25 * level}


def _latency(level: float) -> dict[str, Any]:
    return {"latency": "model", "latency_scale": level} if level > 0 else {"latency": "none"}


AXES: dict[str, Axis] = {a.name: a for a in (
    Axis("threat-speed", "x cruise", 0.4, (0.8, 1.2, 1.5), "every threat's speed over the vehicle's cruise speed (5 m/s)",
         lambda v: {"threat_speed": v}, 0.05, 3.0),
    Axis("density", "share of blocks", 0.6, (0.8, 0.9, 1.0), "share of the town's block slots that are built",
         lambda v: {"density": v}, 0.0, 1.0),
    Axis("latency", "x calibration", 0.0, (1000.0, 10000.0, 100000.0),
         "factor on each replan's modelled cost (0: the world waits for the planner; 1: the calibration "
         "machine's cost, 0.1 ms for A* to a few ms for a colony on a town; 1000: a colony's replan "
         "takes about a second, A*'s 0.1 s)", _latency, 0.0, 1e6, "symlog"),
    Axis("dropout", "share of rays", 0.1, (0.3, 0.5, 0.7, 0.85, 0.95), "share of the sensor's rays lost per scan",
         lambda v: {"dropout": v}, 0.0, 0.95),
    Axis("wind", "m/s", 0.0, (4.0, 7.0, 10.0, 13.0, 16.0), "mean wind speed (gusts with a standard deviation of a quarter of it)",
         _wind, 0.0, 20.0),
)}


def axis(name: str) -> Axis:
    """The axis called ``name``; RunnerError naming the axes otherwise."""
    if name not in AXES:
        raise RunnerError(f"--axis {name!r}: not an axis; the axes are {', '.join(AXES)}")
    return AXES[name]


def parse_levels(ax: Axis, text: str | None) -> tuple[float, ...]:
    """``"a,b,c"`` as the axis's levels (increasing, within its range), or its defaults for None."""
    if text is None:
        return ax.levels
    try:
        levels = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise RunnerError(f"--levels {text!r}: give numbers separated by commas, e.g. "
                          f"{','.join(f'{v:g}' for v in ax.levels)}") from None
    if not levels:
        raise RunnerError(f"--levels {text!r}: no level")
    bad = [v for v in levels if not (math.isfinite(v) and ax.lo <= v <= ax.hi)]
    if bad:
        raise RunnerError(f"--levels: {bad[0]:g} is outside the {ax.name} axis's range [{ax.lo:g}, {ax.hi:g}] "
                          f"({ax.unit})")
    if list(levels) != sorted(set(levels)):
        raise RunnerError(f"--levels {text!r}: give each level once, increasing")
    return levels


def settings_for(point: Mapping[str, float]) -> dict[str, Any]:
    """The town settings of a point ``{axis name: level}`` (empty: the base town)."""
    out = dict(BASE)
    for name, level in point.items():
        out.update(axis(name).settings(level))
    return out
