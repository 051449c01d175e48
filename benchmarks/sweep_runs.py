"""The runs of a sweep: scenarios, the frozen :class:`RunSpec` and :func:`run`.

A run is a pure function of its :class:`RunSpec`: the same spec gives the
same row on any machine, process or thread count, except for the timing
columns (:data:`TIMING_COLUMNS`). That is what lets ``benchmarks.sweep``
hand runs to local processes or a Dask cluster alike, and skip finished
runs when a sweep is started again.

Scenario forms (the string is the scenario's name in the results)::

    grid:RxC:DENSITY              static map, start (0, 0), goal (R-1, C-1)
    dynamic:RxC:DENSITY[:PERIODS] PERIODS change periods (default 8) of
                                  ``iterations`` iterations each; changes
                                  alternate translation and random toggling
    world:NAME                    a full closed-loop flight of worlds/NAME.toml

Maps: obstacles independently at DENSITY, (0, 0) and (R-1, C-1) kept free,
resampled until joined; seed s gives every planner the same map (for square
grids the same as ``benchmarks.paper``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.common import seeded_changes, seeded_map, warm_up
from benchmarks.runner.flight_task import planner_raised
from benchmarks.runner.identity import file_sha256, planner_settings, run_hash
from benchmarks.runner.provenance import flight_version, project_version
from planning.api import canonical_name, make_planner, planner_class, solve
from planning.grid import Grid
from planning.search import astar
from sim.decide.planner_guard import PlannerFault, PlannerWorker

#: Change periods of a dynamic scenario when the form does not say (the paper's Fig. 9).
DEFAULT_PERIODS = 8
#: The measured columns of a run's result (:func:`run`).
RESULT_COLUMNS: tuple[str, ...] = (
    "iterations", "unit", "success", "length", "optimum", "gap_pct", "plan_seconds", "iteration_ms", "arrived",
    "reason", "min_clearance", "flight_time", "replans", "wall_seconds", "error",
)
#: The columns that measure time on the machine that ran the row; the rest is deterministic.
TIMING_COLUMNS: frozenset[str] = frozenset({"plan_seconds", "iteration_ms", "wall_seconds", "date"})
#: The columns that name a run for a reader (label, not definition): see :attr:`RunSpec.key`.
KEY_COLUMNS: tuple[str, ...] = ("scenario", "planner", "seed", "iterations")
#: Largest grid scenario in cells (a colony keeps two int32 arrays of ants x cells).
MAX_CELLS = 1_000_000
#: Most change periods of a dynamic scenario.
MAX_PERIODS = 1_000


_SIZE = re.compile(r"^(\d+)x(\d+)$")


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario string.

    Attributes
    ----------
    text : str
        The scenario as written (its name in the results).
    kind : {"grid", "dynamic", "world"}
    rows, cols : int
        Grid size in cells (0 for worlds).
    density : float
        Obstacle probability per cell (grid and dynamic).
    periods : int
        Change periods (dynamic; 1 otherwise).
    world : str
        World name or TOML path (world).
    """

    text: str
    kind: str
    rows: int = 0
    cols: int = 0
    density: float = 0.0
    periods: int = 1
    world: str = ""


def parse_scenario(text: str) -> Scenario:
    """Parse a scenario string (module docstring) and check its numbers.

    Raises
    ------
    ValueError
        For an unknown form or out-of-range numbers, naming the forms.
    """
    forms = "grid:RxC:DENSITY, dynamic:RxC:DENSITY[:PERIODS] or world:NAME"
    parts = str(text).strip().split(":")
    kind = parts[0].lower()
    if kind == "world":
        if len(parts) < 2 or not ":".join(parts[1:]):
            raise ValueError(f"scenario {text!r}: give a world, e.g. world:battlefield")
        return Scenario(text=str(text).strip(), kind="world", world=":".join(parts[1:]))
    if kind not in ("grid", "dynamic") or len(parts) not in ((3,) if kind == "grid" else (3, 4)):
        raise ValueError(f"unknown scenario {text!r}; use {forms}")
    m = _SIZE.match(parts[1].lower())
    if not m:
        raise ValueError(f"scenario {text!r}: size must be RxC in cells, e.g. 20x20, got {parts[1]!r}")
    rows, cols = int(m.group(1)), int(m.group(2))
    if rows < 2 or cols < 2:
        raise ValueError(f"scenario {text!r}: a map needs at least 2 x 2 cells, got {rows} x {cols}")
    if rows * cols > MAX_CELLS:
        raise ValueError(f"scenario {text!r}: {rows} x {cols} = {rows * cols} cells is more than a run can hold "
                         f"here; at most {MAX_CELLS} cells (1000 x 1000)")
    try:
        density = float(parts[2])
    except ValueError:
        raise ValueError(f"scenario {text!r}: density must be a number in [0, 1), got {parts[2]!r}") from None
    if not 0.0 <= density < 1.0:
        raise ValueError(f"scenario {text!r}: density must be in [0, 1), got {density}")
    periods = 1
    if kind == "dynamic":
        periods = DEFAULT_PERIODS
        if len(parts) == 4:
            if not (parts[3].isascii() and parts[3].isdigit()) or not 1 <= int(parts[3]) <= MAX_PERIODS:
                raise ValueError(f"scenario {text!r}: PERIODS must be an integer in [1, {MAX_PERIODS}], "
                                 f"got {parts[3]!r}")
            periods = int(parts[3])
    return Scenario(text=str(text).strip(), kind=kind, rows=rows, cols=cols, density=density, periods=periods)


@dataclass(frozen=True)
class RunSpec:
    """Everything one run depends on.

    Attributes
    ----------
    scenario : str
        A scenario string (see :func:`parse_scenario`).
    planner : str
        The planner's label in the results (a registry name, or a variant's label).
    seed : int
        Seed of the map, its changes and the planner.
    iterations : int
        Iterations: in all (grid), per change period (dynamic) or per sensing period (world).
    name : str
        The planner's registry name or ``package.module:Class`` reference
        (:func:`planning.api.planner_class`); default ``planner``.
    params : tuple of (str, value) pairs
        Planner parameters, sorted, as a tuple so the spec stays hashable.
    """

    scenario: str
    planner: str
    seed: int
    iterations: int
    name: str = ""
    params: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> tuple[str, str, str, str]:
        """The run's identity in the results, as the CSV spells it."""
        return (self.scenario, self.planner, str(self.seed), str(self.iterations))

    @property
    def planner_name(self) -> str:
        return self.name or self.planner

    @functools.cached_property
    def definition(self) -> dict[str, Any]:
        """What the row is computed from besides seed and iterations: the
        parsed scenario, the world file's SHA-256 (flights), the planner's
        registry name and full parameters (defaults included), the project
        version and the flight version. Raises ValueError for a bad scenario,
        world or planner."""
        sc = parse_scenario(self.scenario)
        return {
            "scenario": {k: v for k, v in dataclasses.asdict(sc).items() if k != "text"},
            "world_sha256": world_sha256(sc.world) if sc.kind == "world" else "",
            "name": self.planner_name,
            "params": effective_params(sc, self.planner_name, dict(self.params), self.iterations),
            "version": project_version(),
            "flight_version": flight_version(),
        }

    @functools.cached_property
    def run_id(self) -> str:
        """16 hex digits hashing :attr:`definition`, seed and iterations: two
        specs with the same run_id give the same row (timing aside)."""
        return run_hash({**self.definition, "seed": self.seed, "iterations": self.iterations})

    def run(self) -> dict[str, Any]:
        """The run's result (:func:`run`)."""
        return run(self)


def world_file(world: str) -> Path:
    """The file ``worlds.load(world)`` reads (a shipped name or a path)."""
    from worlds.spec import world_dir

    path = Path(world)
    if not (path.suffix == ".toml" or path.exists() or "/" in world or "\\" in world):
        path = world_dir() / f"{world}.toml"
    return path


def world_sha256(world: str) -> str:
    """SHA-256 of the world's file after checking that it loads (a WorldError, a ValueError, if not)."""
    import worlds

    worlds.load(world)
    return file_sha256(world_file(world))


def effective_params(sc: Scenario, name: str, params: dict[str, Any], iterations: int) -> dict[str, Any]:
    """The parameters a run of ``name`` on ``sc`` really uses (flights: those of the world file,
    which its hash covers, so none here)."""
    if sc.kind == "world":
        return dict(params)
    return planner_settings(name, with_period(sc, name, params, iterations))


def with_period(sc: Scenario, name: str, params: dict[str, Any], iterations: int) -> dict[str, Any]:
    """``params`` with the planner's eq. 5 T (its declared ``period_param``) set to
    the change period of a dynamic scenario, unless given."""
    params = dict(params)
    period = planner_class(name).period_param
    if sc.kind == "dynamic" and period is not None:
        params.setdefault(period, iterations)
    return params


def scenario_map(sc: Scenario, seed: int) -> Grid:
    """The seed's initial map of a grid or dynamic scenario (the same map as
    every benchmark's seed, benchmarks.common.seeded_map)."""
    return seeded_map(sc.rows, seed, sc.density, sc.cols)


def _gap(length: float, optimum: float) -> float:
    """Percent above the optimum; nan without a finite path or optimum."""
    if math.isfinite(length) and math.isfinite(optimum) and optimum > 0:
        gap = 100.0 * (length / optimum - 1.0)
        # The same path summed in another order differs in the last bits; an
        # optimal path must read 0, not -2e-14.
        return 0.0 if abs(gap) < 1e-9 else gap
    return float("nan")


def _row(spec: RunSpec, unit: str) -> dict[str, Any]:
    row: dict[str, Any] = {c: None for c in RESULT_COLUMNS}
    row.update(iterations=spec.iterations, unit=unit, success=False, error="", progress=[])
    return row


def _progress(seconds: Any, lengths: Any) -> list[dict[str, Any]]:
    """The run's time series: cumulative planning seconds and the best length after each iteration
    (times made strictly increasing: they are the points' key)."""
    out, t = [], -math.inf
    for i, (s, b) in enumerate(zip(seconds, lengths), start=1):
        t = max(float(s), math.nextafter(t, math.inf))
        out.append({"time": t, "iteration": i, "best_length": float(b)})
    return out


def _run_grid(spec: RunSpec, sc: Scenario, row: dict[str, Any]) -> None:
    grid = scenario_map(sc, spec.seed)
    goal = (sc.rows - 1, sc.cols - 1)
    optimum = astar(grid, (0, 0), goal)[1]
    warm_up(spec.planner_name, spec.params)
    res = solve(spec.planner_name, grid, (0, 0), goal, iterations=spec.iterations, seed=spec.seed,
                **dict(spec.params))
    secs = float(res.iteration_seconds.sum())
    import numpy as np

    # A gap only for a valid path: an invalid one can be shorter than the optimum.
    row.update(success=bool(res.success), length=float(res.length), optimum=float(optimum),
               gap_pct=_gap(res.length, optimum) if res.success else math.nan, plan_seconds=secs,
               iteration_ms=1e3 * secs / len(res.iteration_seconds),
               progress=_progress(np.cumsum(res.iteration_seconds), res.best_lengths))


def _run_dynamic(spec: RunSpec, sc: Scenario, row: dict[str, Any]) -> None:
    # As benchmarks.paper's Fig. 9: the planner gets each new grid at the
    # first iteration of its period and keeps what it learnt.
    g0 = scenario_map(sc, spec.seed)
    goal = (sc.rows - 1, sc.cols - 1)
    seq = [g for g, _ in seeded_changes(g0, spec.seed, sc.periods)]
    params = with_period(sc, spec.planner_name, dict(spec.params), spec.iterations)
    warm_up(spec.planner_name, tuple(sorted(params.items())))
    planner = make_planner(spec.planner_name, seed=spec.seed, **params)
    planner.reset(g0, (0, 0), goal)
    total, optimum, secs, ok = 0.0, 0.0, 0.0, True
    times, bests = [], []
    for g in seq:
        for t in range(spec.iterations):
            t0 = time.perf_counter()
            planner.iterate(g if t == 0 else None)
            secs += time.perf_counter() - t0
            times.append(secs)
            bests.append(planner.best_length)
        ok &= planner.best is not None
        total += planner.best_length
        optimum += astar(g, (0, 0), goal)[1]
    # Lengths are sums over periods of the best path at each period's end,
    # so the gap is the total excess over the sum of the periods' optima.
    row.update(success=bool(ok), length=float(total), optimum=float(optimum),
               gap_pct=_gap(total, optimum) if ok else math.nan, plan_seconds=secs,
               iteration_ms=1e3 * secs / (spec.iterations * sc.periods), progress=_progress(times, bests))


def flight_optimum(spec: Any) -> float:
    """A* length (m) from start to goal on the fully observed map at t = 0.

    A reference, not a bound: threats move and pop up later, and the flown
    path is pruned by line of sight, so a flight can be shorter than it.
    """
    from sim.world.scene import Scene  # pybullet only when a flight is swept
    from sim.sensing.sensor import Sensor

    with Scene(spec) as scene:
        sensor = Sensor(scene, dropout=0.0, rng=0)
        grid = sensor.scan_full()
        start = tuple(int(x) for x in sensor.world_to_cell(spec.start, clip=True))
        goal = tuple(int(x) for x in sensor.world_to_cell(spec.goal, clip=True))
        length = astar(grid, start, goal)[1]
    return float(length) * float(spec.cell_size)


def _run_world(spec: RunSpec, sc: Scenario, row: dict[str, Any]) -> None:
    import worlds

    from benchmarks.runner.flight_task import fly_world

    world = worlds.load(sc.world)
    optimum = flight_optimum(world)
    if spec.params:
        raise ValueError(f"{spec.planner}: planner parameters of flights come from the world file, "
                         "not the sweep; make a world file variant instead")
    res = fly_world(world, spec.planner_name, spec.seed, spec.iterations)
    if res.outcome == "error":  # the planner failed (the flight braked to a hover and stopped)
        row["error"] = res.reason
    row.update(success=bool(res.arrived), length=float(res.distance), optimum=optimum,
               gap_pct=_gap(res.distance, optimum) if res.arrived else float("nan"),
               plan_seconds=float(res.planning_seconds),
               iteration_ms=1e3 * res.planning_seconds / max(1, res.replans * spec.iterations),
               arrived=bool(res.arrived), reason=res.reason, min_clearance=float(res.min_clearance),
               flight_time=float(res.flight_time), replans=int(res.replans))


def world_iterations(world: str, planner: str) -> int:
    """Iterations per sensing period a flight of ``planner`` runs in ``world``
    (the world's setting; one for a one-shot planner)."""
    import worlds

    if planner_class(planner).one_shot:
        return 1
    return int(worlds.load(world).planner.iterations_per_period)


def run(spec: RunSpec) -> dict[str, Any]:
    """Run one spec and return its result (keys :data:`RESULT_COLUMNS` and ``progress``,
    a list of points ``time``, ``iteration``, ``best_length``).

    Never raises for a failing run: the error's type and message go to the
    ``error`` column, ``success`` is False, and the sweep carries on. A grid or
    dynamic run calls its planner on a thread of its own
    (:class:`sim.decide.planner_guard.PlannerWorker`), so that what the planner
    raises, ``SystemExit`` and ``KeyboardInterrupt`` included, is the row's
    error while a real Ctrl-C still reaches this thread; a flight contains
    its planner itself (outcome "error").
    """
    wall0 = time.perf_counter()
    kind = spec.scenario.split(":", 1)[0].lower()
    row = _row(spec, "m" if kind == "world" else "cells")
    try:
        sc = parse_scenario(spec.scenario)
        canonical_name(spec.planner_name)  # ValueError naming the known ones
        if spec.iterations < 1:
            raise ValueError(f"iterations must be at least 1, got {spec.iterations}")
        if sc.kind == "world":
            _run_world(spec, sc, row)
        else:
            worker = PlannerWorker(spec.planner_name, None)  # no limit: a run takes what it takes
            try:
                worker.call({"grid": _run_grid, "dynamic": _run_dynamic}[sc.kind], spec, sc, row,
                            where=f"a {sc.kind} run")
            finally:
                worker.close()
    # Any exception of one run (an unsolvable map, a bad parameter, a crash in
    # the simulator) must become a failed row, not end the other runs.
    except PlannerFault as err:  # what the run raised on its thread, named as before
        e = err.error
        row.update(success=False, error=" ".join(f"{type(e).__name__}: {e}".rstrip(": ").split()))
    except Exception as err:  # noqa: BLE001
        row.update(success=False, error=f"{type(err).__name__}: {err}")
    except (SystemExit, GeneratorExit, KeyboardInterrupt) as err:  # a flight's planner's constructor
        if not planner_raised(err):
            raise
        row.update(success=False, error=f"{type(err).__name__}: {err}")
    row["wall_seconds"] = time.perf_counter() - wall0
    return row
