"""The planner protocol every method answers, the registry of planners, and ``solve()``.

Protocol (docs/adding_a_planner.md; the house: docs/architecture.md):

- ``reset(grid, start, goal)`` starts a new problem and forgets everything.
- ``iterate(grid=None, start=None)`` runs one iteration. Handing a new grid
  (the environment changed) or a new start (the vehicle moved) keeps the
  planner's learnt state (pheromone, Q-table, swarm, search tree) and starts
  a new change period. It returns the length of the best path this
  iteration produced (``inf`` if none).
- ``best`` is the best valid path since the last change, shape (k, 2), or
  None; ``best_length`` its length in cells (``inf`` if none).

One iteration is what Table 1 times: one colony pass for ACO/PDACO, one
swarm update for PSO, one episode for Q-learning, one tree batch for RRT,
one search or repair for A*/D* Lite.

A planner describes itself with class attributes (:class:`Planner`): its
name, aliases, label and colour, whether it is one-shot, which parameter is
eq. 5's T, what the flight panel can draw, and its parameters
(:class:`planning._params.Param`). Everything else (the flight, the sweeps,
the paper's figures, the CLIs) reads these facts from the registry here:

- :data:`PLANNERS`, the project's own planners (name -> ``"module:Class"``);
- the entry-point group :data:`ENTRY_POINT_GROUP` of installed packages;
- any ``"package.module:Class"`` importable from ``sys.path``.
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from planning._params import Param, check_int, check_params, check_seed
from planning.grid import Cell, Grid, check_path, is_valid_path, path_length

#: Most iterations ``solve()`` runs (its per-iteration records are preallocated).
MAX_ITERATIONS = 1_000_000

#: The project's planners: name -> "module:Class". Imported lazily so a
#: planner's numba kernels load only when it is used. Adding a planner to the
#: project is its file plus one line here; one from outside needs neither.
PLANNERS: dict[str, str] = {
    "aco": "planning.colony:ACOPlanner",
    "pdaco": "planning.colony:PDACOPlanner",
    "astar": "planning.search:AStarPlanner",
    "dijkstra": "planning.search:DijkstraPlanner",
    "dstar-lite": "planning.search:DStarLitePlanner",
    "pso": "planning.pso:PSOPlanner",
    "qlearning": "planning.qlearning:QLearningPlanner",
    "rrt": "planning.rrt:RRTPlanner",
    "pdaco-plus": "planning.colony:PDACOPlusPlanner",
    "theta-star": "planning.theta_star:ThetaStarPlanner",
    "sipp": "planning.time_planners:SIPPPlanner",
    "space-time-astar": "planning.time_planners:SpaceTimeAStarPlanner",
}
#: Installed packages register planners under this entry-point group, e.g. in
#: their pyproject.toml: ``[project.entry-points."pdaco_testbed.planners"]``
#: ``mine = "mypackage.planner:MyPlanner"``.
ENTRY_POINT_GROUP = "pdaco_testbed.planners"
#: What the flight's map panel can draw of a planner's state: a pheromone heat
#: map (:meth:`Planner.heat_map`), a search tree, a swarm, or nothing. Today
#: the panel draws the heat map; the other kinds are declared for the record.
PANELS = ("pheromone", "tree", "swarm", "none")


class Planner(ABC):
    """Base class of every planner: the protocol's bookkeeping and the facts it declares.

    Subclasses implement ``_reset()``, ``_iterate() -> path or None`` and
    optionally ``_changed(old_grid)`` (called after ``grid``/``start``
    changed, before the next ``_iterate``), and declare their facts as class
    attributes (each has a default; see docs/adding_a_planner.md):

    - ``name`` (str): registry name, lower case (default: the class name, lower case);
    - ``aliases`` (tuple of str): other names that select it;
    - ``label`` (str): for plots and tables (default: ``name``);
    - ``colour`` (str): a matplotlib colour ("" lets the plot choose);
    - ``one_shot`` (bool): one iteration already gives its final answer
      (a deterministic search), so a flight runs one per period;
    - ``period_param`` (str or None): the parameter that is eq. 5's T, which
      the experiments set to their change period;
    - ``panel`` (one of :data:`PANELS`): what the flight panel can draw;
    - ``parameters`` (tuple of :class:`~planning._params.Param`): every
      keyword argument, its type, range and default. The constructor checks
      them and keeps the values in ``self.params``;
    - ``work_unit`` (str) and ``work_seconds`` (float, s per unit): what one
      unit of its work is (ant steps, node expansions, particles, episodes;
      default one iteration) and what a unit costs on the calibration machine
      (``python -m benchmarks.latency_calibration``). A flight with ``[mission]
      latency = "model"`` waits ``units x work_seconds x latency_scale`` for a
      replan's result, so a seed flies the same on every machine; ``_work()``
      says how many units the last iteration did;
    - ``reads_forecast`` (bool): the flight hands it the tracked moving bodies
      (:class:`planning.forecast.Forecast`, in :attr:`forecast`) before each
      replan's iterations; a snapshot planner (the default) never sees one;
    - ``plans_in_time`` (bool): its ``best`` is a timed plan, with ``best_waits``
      ((k,) s waited in each cell of ``best``); the flight hands it the static
      obstacles only and flies the plan to its first wait, holding there, without
      the crossing rules (sim/decide/timed_policy.py);
    - ``reference_only`` (bool): a reference for correctness, too slow to fly in
      the benchmarks' default sets (:func:`benchmark_names` leaves it out; naming
      it flies it).

    Attributes
    ----------
    params : dict
        Every declared parameter's value (defaults filled in), checked.
    grid : Grid
    start, goal : tuple of int
        Cells ``(row, col)``.
    period_iteration : int
        Iterations run since the last change (0 right after it).
    """

    name = "planner"
    aliases: tuple[str, ...] = ()
    label = ""
    colour = ""
    one_shot = False
    period_param: str | None = None
    panel = "none"
    parameters: tuple[Param, ...] = ()
    work_unit = "iteration"
    reads_forecast = False
    plans_in_time = False
    reference_only = False
    #: Seconds per work unit on the calibration machine (docs/results/latency_calibration.md; a
    #: planner from outside measures its own with python -m benchmarks.latency_calibration).
    work_seconds = 1e-3

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        # Names and looks are the class's own: a subclass of PDACO must not
        # appear in a plot as "PDACO". Behaviour facts (one_shot, period_param,
        # panel, parameters) are inherited.
        own = cls.__dict__
        if "name" not in own:
            cls.name = cls.__name__.lower()
        if "label" not in own:
            cls.label = cls.name
        if "colour" not in own:
            cls.colour = ""
        if "aliases" not in own:
            cls.aliases = ()
        if cls.panel not in PANELS:
            raise TypeError(f"{cls.__name__}.panel must be one of {', '.join(PANELS)}, got {cls.panel!r}")
        if cls.plans_in_time and not cls.reads_forecast:
            raise TypeError(f"{cls.__name__} plans in time, so it must read the forecast (reads_forecast = True)")
        if cls.period_param is not None and cls.period_param not in {p.name for p in cls.parameters}:
            raise TypeError(f"{cls.__name__}.period_param {cls.period_param!r} is not one of its parameters")
        cost = cls.work_seconds
        if isinstance(cost, bool) or not isinstance(cost, (int, float)) or not (0 < cost < 1e3):
            raise TypeError(f"{cls.__name__}.work_seconds must be positive seconds per {cls.work_unit}, got {cost!r}")

    def __init__(self, seed: int | np.random.Generator | None = 0, **params: Any):
        self.rng = np.random.default_rng(check_seed(seed, owner=self.name))
        self.params: dict[str, Any] = check_params(type(self).parameters, params, owner=self.name)
        self.grid: Grid | None = None
        self.start: Cell = (0, 0)
        self.goal: Cell = (0, 0)
        self.best: np.ndarray | None = None
        self.best_length = float("inf")
        self.period_iteration = 0
        #: Work units done since construction (``work_unit``; the latency model's count).
        self.work_done = 0.0
        #: The flight's forecast of the replan under way (planners with ``reads_forecast``), or None.
        self.forecast = None
        #: Seconds (k,) waited in each cell of ``best`` (planners with ``plans_in_time``), or None.
        self.best_waits: np.ndarray | None = None

    # -- what it says about itself --------------------------------------------
    @classmethod
    def describe(cls) -> str:
        """Several lines: the planner's facts and every parameter (``--help-planner``)."""
        doc = (cls.__doc__ or "").strip().splitlines()
        lines = [f"{cls.name} ({cls.label}): {doc[0] if doc else cls.__name__}"]
        if cls.aliases:
            lines.append(f"  aliases: {', '.join(cls.aliases)}")
        kind = "one-shot (one iteration is its answer; a flight runs one per period)" if cls.one_shot \
            else "iterative (a flight runs the world's iterations per period)"
        lines.append(f"  kind: {kind}")
        if cls.plans_in_time:
            lines.append("  plans in time: reads the tracks' forecast; the flight flies its timed plans, waits included")
        elif cls.reads_forecast:
            lines.append("  reads the tracks' forecast")
        if cls.reference_only:
            lines.append("  reference only: the benchmarks' defaults leave it out (name it to fly it)")
        if cls.period_param:
            lines.append(f"  eq. 5's T: parameter {cls.period_param!r} (the experiments set it to the change period)")
        lines.append(f"  panel draws: {cls.panel}")
        lines.append("  parameters:" if cls.parameters else "  parameters: none")
        lines += [f"    {p.describe()}" for p in cls.parameters]
        return "\n".join(lines)

    @classmethod
    def warm_up(cls, **params: Any) -> None:
        """Load (or compile) the planner's numba kernels on a 6 x 6 grid, with a
        throwaway instance, so that a first timed iteration times the planner,
        not the JIT. Runs a first search, a change of grid and one of start."""
        grid = Grid(np.zeros((6, 6), dtype=bool))
        p = cls(seed=0, **params)
        p.reset(grid, (0, 0), (5, 5))
        p.iterate()
        p.iterate(grid.with_occupied(np.eye(6, k=3, dtype=bool)), (1, 0))

    def heat_map(self) -> np.ndarray | None:
        """(rows, cols) float map the panel shades (``panel == "pheromone"``), or None."""
        return None

    # -- protocol -----------------------------------------------------------
    def reset(self, grid: Grid, start: Iterable[int], goal: Iterable[int]) -> None:
        """Start a new problem on ``grid`` from ``start`` to ``goal`` (cells)."""
        if not isinstance(grid, Grid):
            raise ValueError(f"grid must be a planning.grid.Grid, got {type(grid).__name__}")
        self.grid = grid
        self.start = grid.check_cell(start, "start")
        self.goal = grid.check_cell(goal, "goal")
        self.best, self.best_length = None, float("inf")
        self.period_iteration = 0
        self._reset()

    def iterate(self, grid: Grid | None = None, start: Iterable[int] | None = None) -> float:
        """Run one iteration; see the module docstring. Returns a length in cells."""
        if self.grid is None:
            raise RuntimeError("call reset(grid, start, goal) before iterate()")
        changed = False
        old = self.grid
        if grid is not None and not isinstance(grid, Grid):
            raise ValueError(f"grid must be a planning.grid.Grid or None, got {type(grid).__name__}")
        if grid is not None and grid is not self.grid:
            if grid.shape != self.grid.shape:
                raise ValueError(
                    f"new grid has shape {grid.shape} but the problem has {self.grid.shape}; "
                    "call reset() for a different map"
                )
            if grid != self.grid:
                changed = True
            self.grid = grid
        if start is not None:
            s = self.grid.check_cell(start, "start")
            changed |= s != self.start
            self.start = s
        else:
            self.grid.check_cell(self.start, "start")
        self.grid.check_cell(self.goal, "goal")
        if changed:
            self.period_iteration = 0
            self.best, self.best_length = None, float("inf")
            self._changed(old)
        path = self._iterate()
        self.period_iteration += 1
        self.work_done += self._work()
        if path is None:
            return float("inf")
        path = check_path(path, self.grid.shape, "path")
        length = path_length(path)
        if length < self.best_length:
            self.best, self.best_length = path, length
        return length

    # -- to override -------------------------------------------------------
    @abstractmethod
    def _reset(self) -> None:
        """Hook: prepare learnt state for a new problem."""

    @abstractmethod
    def _iterate(self) -> np.ndarray | None:
        """Hook: one iteration; return its best path, shape (k, 2), or None."""

    def _changed(self, old_grid: Grid) -> None:
        """Hook: the grid or start changed; learnt state is kept by default."""

    def _work(self) -> float:
        """Hook: work units (``work_unit``) the last iteration did; by default 1 (an iteration)."""
        return 1.0


def normalise(name: str) -> str:
    """The one spelling rule of planner names: case, surrounding blanks and ``_``
    against ``-`` do not matter (``DStar_Lite`` is ``dstar-lite``). A
    ``module:Class`` reference is returned stripped, its case kept."""
    text = name.strip()
    return text if ":" in text else text.lower().replace("_", "-")


def _import(ref: str, what: str) -> type:
    module, _, attr = ref.partition(":")
    if not module or not attr:
        raise ValueError(f"planner {what!r}: a reference from outside is 'package.module:Class'")
    try:
        obj: Any = importlib.import_module(module)
    except ImportError as err:
        raise ValueError(f"planner {what!r}: cannot import {module!r} ({err}); is its folder on PYTHONPATH?") from None
    for part in attr.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            raise ValueError(f"planner {what!r}: module {module!r} has no {attr!r}")
    if not (isinstance(obj, type) and issubclass(obj, Planner)):
        raise ValueError(f"planner {what!r} is not a planning.api.Planner subclass")
    return obj


@functools.lru_cache(maxsize=1)
def entry_points() -> dict[str, str]:
    """Installed planners: normalised entry-point name -> ``"module:Class"`` (cached;
    ``entry_points.cache_clear()`` reads them again)."""
    eps = importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
    return {normalise(ep.name): ep.value for ep in eps}


def refresh() -> None:
    """Read the installed entry points again (after installing a package in this process)."""
    entry_points.cache_clear()
    _aliases.cache_clear()


def _references() -> dict[str, str]:
    """Every registered name -> ``"module:Class"`` (the project's win a clash)."""
    return {**entry_points(), **PLANNERS}


@functools.lru_cache(maxsize=1)
def _aliases() -> dict[str, str]:
    """alias -> registered name, over every registered planner (imports them all, once)."""
    out: dict[str, str] = {}
    for key, ref in _references().items():
        try:
            cls = _import(ref, key)
        except ValueError:
            continue  # a broken installed package must not break the others; naming it says why
        for alias in cls.aliases:
            out.setdefault(normalise(alias), key)
    return out


def known_names() -> list[str]:
    """The registered names, sorted (cheap: imports nothing)."""
    return sorted(_references())


def _unknown(name: Any) -> ValueError:
    return ValueError(f"unknown planner {name!r}; choose one of {', '.join(known_names())} "
                      "or give package.module:Class")


def canonical_name(name: str) -> str:
    """The registered name of ``name`` (an alias or another spelling), or a
    ``module:Class`` reference as given. Raises ValueError for an unknown name."""
    if not isinstance(name, str) or not name.strip():
        raise _unknown(name)
    key = normalise(name)
    if ":" in key or key in _references():
        return key
    if key in _aliases():
        return _aliases()[key]
    raise _unknown(name)


def planner_class(name: str | type) -> type[Planner]:
    """The class a name, alias or ``module:Class`` reference selects (a class is returned as is).

    Raises
    ------
    ValueError
        For an unknown name (listing the known ones), a module that does not
        import, or an object that is not a :class:`Planner` subclass.
    """
    if isinstance(name, type):
        if not issubclass(name, Planner):
            raise ValueError(f"{name.__name__} is not a planning.api.Planner subclass")
        return name
    key = canonical_name(name)
    return _import(_references().get(key, key), name)


def benchmark_names() -> list[str]:
    """The project's planners a benchmark flies by default: :data:`PLANNERS` less the ``reference_only``."""
    return [n for n in PLANNERS if not planner_class(n).reference_only]


def registered() -> dict[str, type[Planner]]:
    """Every registered planner: name -> class (the project's and the installed ones)."""
    return {key: _import(ref, key) for key, ref in sorted(_references().items())}


def make_planner(name: str | type, seed: int | np.random.Generator | None = 0, **params: Any) -> Planner:
    """Build a planner from a name, alias, ``module:Class`` reference or class, with its parameters.

    Raises
    ------
    ValueError
        For an unknown name (listing the known ones), an unknown parameter
        (listing the declared ones) or a bad value.
    """
    return planner_class(name)(seed=seed, **params)


def label_of(name: str) -> str:
    """The label for plots and tables of a planner name; the name itself when it names none."""
    try:
        return planner_class(name).label
    except ValueError:
        return str(name)


def colour_of(name: str) -> str | None:
    """The planner's declared matplotlib colour, None when it declares none or names no planner."""
    try:
        return planner_class(name).colour or None
    except ValueError:
        return None


@dataclass
class PlanResult:
    """What ``solve()`` returns.

    Attributes
    ----------
    path : ndarray of int, shape (k, 2)
        Best path, cells (row, col); shape (0, 2) if none was found.
    length : float
        Its length in cells (inf if none).
    success : bool
    best_lengths : ndarray, shape (iterations,)
        Best length so far after each iteration (cells, inf before a path).
    iteration_lengths : ndarray, shape (iterations,)
        Length of the best path of each iteration alone (cells, inf if none).
    iteration_seconds : ndarray, shape (iterations,)
        Wall time of each iteration (seconds).
    """

    path: np.ndarray
    length: float
    success: bool
    best_lengths: np.ndarray
    iteration_lengths: np.ndarray
    iteration_seconds: np.ndarray
    planner: str = ""


def solve(
    name: str | Planner,
    grid: Grid,
    start: Iterable[int],
    goal: Iterable[int],
    iterations: int = 100,
    seed: int | np.random.Generator | None = 0,
    **params: Any,
) -> PlanResult:
    """Plan on a static grid for ``iterations`` iterations (an integer in [1, 10**6]).

    ``name`` is anything :func:`make_planner` takes, or a :class:`Planner`
    instance, which is used as it is: it was built with its own seed and
    parameters, so ``seed`` is ignored and ``params`` must be empty.

    Raises
    ------
    ValueError
        For an unknown planner or parameter, a bad value, cell or iteration count.
    """
    iterations = check_int("iterations", iterations, 1, MAX_ITERATIONS)
    if isinstance(name, Planner):
        if params:
            raise ValueError(f"{name.name}: a planner instance comes with its parameters; "
                             f"drop {', '.join(sorted(params))} or pass its name instead")
        planner, label = name, name.name
    else:
        planner = make_planner(name, seed=seed, **params)
        label = name
    planner.reset(grid, start, goal)
    best = np.empty(iterations)
    per = np.empty(iterations)
    secs = np.empty(iterations)
    for i in range(iterations):
        t0 = time.perf_counter()
        per[i] = planner.iterate()
        secs[i] = time.perf_counter() - t0
        best[i] = planner.best_length
    path = planner.best if planner.best is not None else np.empty((0, 2), dtype=np.int64)
    ok = planner.best is not None and is_valid_path(grid, path, planner.start, planner.goal)
    return PlanResult(path, planner.best_length, bool(ok), best, per, secs, planner=label)
