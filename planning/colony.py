"""ACO (eqs. 1-3) and PDACO (eqs. 4-5) on the 8-connected grid.

ACO, as in the paper's section 3:

- Eq. 1: an ant at cell i moves to an allowed neighbour j with probability
  proportional to ``tau_ij**alpha * eta_j**beta``, where ``eta_j = 1 / d(j, E)``
  is the inverse Euclidean distance (cells) from the candidate j to the goal E.
  At the goal itself d is taken as 0.5, so eta is finite (2) and the last step
  is strongly preferred. A tabu list keeps an ant from revisiting a cell.
- Eqs. 2-3: after all ants have walked, every edge evaporates by ``1 - rho``
  and each ant m that reached the goal deposits ``Q / L_m`` on every edge of
  its path. Pheromone lives on directed edges: an array (rows, cols, 8).
- Dead ends (the paper is silent): ``dead_end="backtrack"`` (default) steps
  the ant back and never lets it re-enter the dead cell; ``"discard"`` drops
  the ant, as the classic MATLAB code does. ``max_steps`` caps every walk.

PDACO adds, after the global update:

- Eq. 4, local diffusion on this iteration's best path: for every edge
  i -> j of it, with move direction k, the two edges that leave i in the
  directions next to k (k - 1 and k + 1 of the 8, i.e. 45 degrees either
  side) each receive ``sigma * tau_ij``, where those moves are allowed. This
  is our reading of "pheromones on the updating path are diffused in two
  adjacent directions x and y"; it widens the trail so that, when an
  obstacle cuts the path, ants leaving it still sense pheromone.
- Eq. 5, the dynamic diffusion factor ``sigma = C / (T - t + 1)**2``: t is the
  iteration within the current change period (1 at the first iteration
  after a change; it restarts whenever ``iterate()`` is handed a new grid or
  start), T the period length (default 30); t is held at T past the end of a
  period and sigma is clipped to (0, 1).

When the grid changes the pheromone is kept: that is the point of the method.
Defaults follow the lineage of grid-ACO code: 50 ants, alpha 1, beta 7,
rho 0.3, Q 1, tau0 1. ``aco`` and ``pdaco`` are exactly this (the
reproduction); every option below is off for them.

Options from the literature (``pdaco-plus`` is the combination that the
ablation, ``python -m benchmarks.colony_ablation``, recommends; see
:data:`PLUS_DEFAULTS`):

- ``heuristic``: ``"euclid"`` is eq. 1. ``"cost-to-go"`` puts the exact
  cost-to-go h (Dijkstra from the goal on the current grid, recomputed after
  every change of the grid; about 0.5 ms on 100 x 100) in place of the
  Euclidean distance, ``eta_j = 1 / h(j)``, as the A*-informed colonies of
  Dai et al. 2019 ("Mobile robot path planning based on ant colony algorithm
  with A* heuristic method", Frontiers in Neurorobotics 13:15) do.
  ``"detour"`` uses the same h as an A*-style f-cost of the move,
  ``eta_ij = exp(-(c_ij + h(j) - h(i)))``: the move's excess over the
  optimum, 0 on every optimal move. Unlike ``1 / h(j)``, whose ratio between
  neighbours tends to 1 far from the goal (``(h / (h - 1))**beta`` is 1.05 at
  h = 140 with beta 7), it discriminates equally at every distance. Cells cut
  off from the goal get eta = 0, so ants never enter them (no dead ends).
- ``bounds="mmas"``: MAX-MIN pheromone bounds (Stuetzle and Hoos, "MAX-MIN
  Ant System", FGCS 16, 2000): after each update every edge is clamped to
  ``[tau_min, tau_max]`` with ``tau_max = D q / (rho L)``, L the incumbent's
  length (the best path of the change period; before one exists the
  cost-to-go of the start when known), D the deposits an edge can get per
  iteration (1 + elitist for ``deposit="best"``, n_ants + elitist for
  ``"all"``), and ``tau_min = tau_max (1 - p**(1/n)) / ((avg - 1) p**(1/n))``
  with ``p = p_best``, n the incumbent's steps and avg = 4 choices per step.
  With the cost-to-go the field starts at tau_max.
- ``deposit="best"``: only the iteration's best ant deposits (MMAS);
  ``"all"`` is eq. 3.
- ``elitist``: the incumbent deposits ``elitist * q / L`` every iteration
  (Dorigo's elitist ant system); 0 is off.
- ``local_reset``: after the grid changes, the edges leaving every cell
  within this Chebyshev radius (cells) of a changed cell are reset, to
  tau_max with bounds, else to their mean (pheromone equalised near the
  change, as Eyckelhof and Snoek, "Ant systems for a dynamic TSP", ANTS
  2002, do around the changed cities); 0 is off.
- ``seed_path``: at reset and after every change of the grid, the edges of a
  fast initial path are raised to tau_max with bounds (else to the field's
  largest value): the greedy descent of the cost-to-go when it is known (an
  optimal path), else one A* search.
- ``parallel``: walk the ants in numba threads. Off by default: one
  iteration is a millisecond, and on a loaded machine the threads wait on
  each other (pdaco at 100 x 100 went from 1.8 to 4.4 ms per iteration with
  one other process busy on one of two cores). Parallelism pays across
  runs, flights and sweeps. Results are the same either way (one random
  stream per ant).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from planning import _colony_kernels as K
from planning._params import Param, check_params, check_real, with_defaults
from planning.api import Planner
from planning.grid import Grid

DEAD_END_RULES = ("backtrack", "discard")
HEURISTICS = ("euclid", "cost-to-go", "detour")
BOUNDS = ("none", "mmas")
DEPOSITS = ("all", "best")
#: Largest accepted values (far beyond any useful setting; they keep
#: ``tau**alpha`` and ``eta**beta`` finite).
MAX_ANTS = 100_000
MAX_ALPHA = 20.0
MAX_BETA = 50.0
MAX_STEPS = 10**9
MAX_PERIOD = 10**9
MAX_RADIUS = 10_000
#: Choices per step assumed by the MAX-MIN tau_min formula.
_AVG_CHOICES = 4.0


_INF = float("inf")
#: The colony's parameters, declared once (types, ranges, defaults): they check
#: :class:`ColonyConfig` and the planners' keyword arguments alike.
COLONY_PARAMETERS: tuple[Param, ...] = (
    Param("n_ants", "int", 50, 1, MAX_ANTS, doc="ants per iteration (M)"),
    Param("alpha", "real", 1.0, 0.0, MAX_ALPHA, doc="weight of the pheromone in eq. 1"),
    Param("beta", "real", 7.0, 0.0, MAX_BETA, doc="weight of the heuristic in eq. 1"),
    Param("rho", "real", 0.3, 0.0, 1.0, lo_open=True, doc="evaporation (eq. 2)"),
    Param("q", "real", 1.0, 0.0, _INF, lo_open=True, doc="deposit constant Q (eq. 3)"),
    Param("tau0", "real", 1.0, 0.0, _INF, lo_open=True, doc="initial pheromone on every edge"),
    Param("dead_end", "choice", "backtrack", choices=DEAD_END_RULES, doc="what an ant in a dead end does"),
    Param("max_steps", "int", None, 1, MAX_STEPS, optional=True,
          doc="step cap per ant; none: 2 x rows x cols"),
    Param("diffusion", "bool", False, doc="eq. 4's diffusion (PDACO)"),
    Param("c", "real", 0.5, 0.0, _INF, doc="diffusion constant C of eq. 5"),
    Param("period", "int", 30, 1, MAX_PERIOD, doc="T of eq. 5, iterations in a change period"),
    Param("sigma", "real", None, 0.0, 1.0, hi_open=True, optional=True,
          doc="a fixed diffusion factor instead of eq. 5 (ablations); none: eq. 5"),
    Param("tau_min", "real", 1e-200, 0.0, _INF, lo_open=True, doc="floor of evaporation, below tau0"),
    Param("heuristic", "choice", "euclid", choices=HEURISTICS, doc="eta: eq. 1's, or from the cost-to-go"),
    Param("bounds", "choice", "none", choices=BOUNDS, doc="MAX-MIN pheromone bounds"),
    Param("p_best", "real", 0.05, 0.0, 1.0, lo_open=True, hi_open=True,
          doc="MAX-MIN's probability of building the incumbent at convergence"),
    Param("deposit", "choice", "all", choices=DEPOSITS, doc="every arrived ant (eq. 3) or the best one"),
    Param("elitist", "real", 0.0, 0.0, 1000.0, doc="weight of the incumbent's deposit per iteration; 0 is off"),
    Param("local_reset", "int", 0, 0, MAX_RADIUS, doc="radius (cells) of the reset around changed cells; 0 is off"),
    Param("seed_path", "bool", False, doc="raise the pheromone along a fast initial path"),
    Param("parallel", "bool", False, doc="walk the ants in numba threads (same results)"),
)


@dataclass(frozen=True)
class ColonyConfig:
    """Parameters of ACO, PDACO and their options (see the module docstring).

    Every number is checked for type (a bool is not a number, an integer
    parameter refuses 2.7), finiteness and range; a bad value raises a
    ValueError naming the parameter, the value and the allowed range.

    Attributes
    ----------
    n_ants : int
        Ants per iteration (M), in [1, 100000].
    alpha, beta : float
        Weights of pheromone and heuristic in eq. 1, in [0, 20] and [0, 50].
    rho : float
        Evaporation in (0, 1] (eq. 2).
    q : float
        Deposit constant Q (eq. 3), > 0.
    tau0 : float
        Initial pheromone on every edge, > 0.
    dead_end : str
        "backtrack" or "discard".
    max_steps : int or None
        Step cap per ant, in [1, 10**9]; default 2 * rows * cols (a
        backtracking ant enters and leaves every cell at most once, so it
        never needs more).
    diffusion : bool
        False for ACO, True for PDACO.
    c : float
        Diffusion constant C of eq. 5 (PDACO only), >= 0.
    period : int
        T of eq. 5: iterations in a change period, in [1, 10**9].
    sigma : float or None
        A fixed diffusion factor in [0, 1) instead of eq. 5 (for ablations).
    tau_min : float
        Floor of evaporation, in (0, tau0). Not in the paper: it only stops
        ``(1 - rho)**t`` from underflowing to exactly zero over long
        dynamic runs, which would make an edge unchoosable forever.
    heuristic : str
        "euclid" (eq. 1), "cost-to-go" or "detour".
    bounds : str
        "none" or "mmas" (MAX-MIN bounds).
    p_best : float
        MAX-MIN's probability of building the incumbent at convergence, in (0, 1).
    deposit : str
        "all" (eq. 3) or "best" (the iteration's best ant only).
    elitist : float
        Weight of the incumbent's deposit per iteration, in [0, 1000]; 0 is off.
    local_reset : int
        Radius in cells of the reset around changed cells, in [0, 10000]; 0 is off.
    seed_path : bool
        Raise the pheromone along a fast initial path at reset and after changes.
    parallel : bool
        Walk the ants in numba threads (default False: single-threaded).
    """

    n_ants: int = 50
    alpha: float = 1.0
    beta: float = 7.0
    rho: float = 0.3
    q: float = 1.0
    tau0: float = 1.0
    dead_end: str = "backtrack"
    max_steps: int | None = None
    diffusion: bool = False
    c: float = 0.5
    period: int = 30
    sigma: float | None = None
    tau_min: float = 1e-200
    heuristic: str = "euclid"
    bounds: str = "none"
    p_best: float = 0.05
    deposit: str = "all"
    elitist: float = 0.0
    local_reset: int = 0
    seed_path: bool = False
    parallel: bool = False

    def __post_init__(self) -> None:
        checked = check_params(COLONY_PARAMETERS, {k: getattr(self, k) for k in self.__dataclass_fields__},
                               owner="colony")
        # Its range depends on tau0's value: checked here, not in the declaration.
        checked["tau_min"] = check_real("tau_min", self.tau_min, 0.0, checked["tau0"], lo_open=True, hi_open=True,
                                        owner="colony")
        for k, v in checked.items():
            object.__setattr__(self, k, v)

    @property
    def uses_cost_to_go(self) -> bool:
        return self.heuristic != "euclid"

    @property
    def paper_update(self) -> bool:
        """Whether the global update is exactly eqs. 2-3 (no bounds, deposit or elitist options)."""
        return self.bounds == "none" and self.deposit == "all" and self.elitist == 0.0


#: The options of ``pdaco-plus`` (the ablation's recommendation; any can be
#: overridden). The detour heuristic does the work; MAX-MIN (bounds and the
#: best-only deposit) changes no measured gap but bounds the pheromone ratio
#: (about exp(5) at 100 x 100), so a trail can never outweigh the recomputed
#: heuristic by more than that after a change. Elitist deposit, local reset
#: and the seed path earned nothing measurable on top and stay off.
PLUS_DEFAULTS = {
    "heuristic": "detour",
    "bounds": "mmas",
    "deposit": "best",
}

_SIGMA_MAX = float(np.nextafter(1.0, 0.0))


#: Visit stamps restart from 0 before they would pass int32's largest value.
_STAMP_LIMIT = int(np.iinfo(np.int32).max)


def diffusion_factor(c: float, period: int, t: int) -> float:
    """Eq. 5: ``sigma = C / (T - t + 1)**2`` with t in 1..T (held at T after), clipped to (0, 1)."""
    t = min(max(int(t), 1), int(period))
    return float(min(c / (period - t + 1) ** 2, _SIGMA_MAX))


def heuristic(shape: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """eta of eq. 1: (rows, cols) inverse Euclidean distance to the goal (2 at the goal)."""
    r = np.arange(shape[0])[:, None] - goal[0]
    c = np.arange(shape[1])[None, :] - goal[1]
    return 1.0 / np.maximum(np.hypot(r, c), 0.5)


class Colony:
    """The state of one colony: pheromone, heuristic, incumbent, buffers.

    Parameters
    ----------
    grid : Grid
    start, goal : (row, col)
    config : ColonyConfig

    Attributes
    ----------
    tau : ndarray, shape (rows, cols, 8)
        Pheromone on the directed edge leaving each cell in each direction.
    eta_b : ndarray, shape (rows, cols, 8)
        ``eta**beta`` per edge (0 where the move is not allowed).
    h : ndarray, shape (rows, cols), or None
        Cost-to-go to the goal (cells, inf where cut off) for the cost-to-go
        heuristics; None for "euclid".
    lengths : ndarray, shape (n_ants,)
        Path lengths (cells) of the last iteration's ants, inf for failures.
    sigma : float
        The diffusion factor used by the last iteration (0 for ACO).
    incumbent_length : float
        Length (cells) of the best path since the last change (inf if none).
    bounds : (float, float)
        (tau_min, tau_max) of the last MAX-MIN clamp ((0, inf) without bounds).
    """

    def __init__(self, grid: Grid, start: tuple[int, int], goal: tuple[int, int], config: ColonyConfig):
        self.config = config
        self.grid = grid
        self.start, self.goal = start, goal
        rows, cols = grid.shape
        n = rows * cols
        self.eta_b = np.zeros((rows, cols, 8))
        self._choice = np.zeros((rows, cols, 8))
        self.h: np.ndarray | None = None
        self._max_steps = config.max_steps or 2 * n
        # Preallocated: visit stamps save clearing tabu lists (one row shared by
        # the serial walk, a row per ant for the threaded one).
        self._visit = np.zeros((config.n_ants if config.parallel else 1, n), dtype=np.int32)
        self._stamp = 0
        self._paths = np.zeros((config.n_ants, n), dtype=np.int32)
        self.counts = np.zeros(config.n_ants, dtype=np.int64)
        self.lengths = np.full(config.n_ants, np.inf)
        self.sigma = 0.0
        self._inc = np.zeros(n, dtype=np.int32)
        self._inc_count = 0
        self.incumbent_length = float("inf")
        self.bounds = (0.0, float("inf"))
        self._alpha = float(config.alpha)
        self._discard = config.dead_end == "discard"
        # The paper's colony runs as one kernel per iteration (K.paper_iteration).
        self._fused = config.paper_update and not config.parallel and config.bounds != "mmas"
        self._build_heuristic()
        self.tau = np.full((rows, cols, 8), float(config.tau0))
        if config.bounds == "mmas" and self.h is not None and np.isfinite(self.h[start]):
            self.tau.fill(self._mmas_bounds(float(self.h[start]), float(self.h[start]))[1])
        if config.seed_path:
            self._seed_path()

    # -- heuristic and options ------------------------------------------------
    def _build_heuristic(self) -> None:
        """eta**beta per edge for the current grid and goal (and h for the cost-to-go)."""
        cfg, g = self.config, self.grid
        if cfg.heuristic == "euclid":
            K.cell_eta_to_edges(heuristic(g.shape, self.goal) ** cfg.beta, g.allowed, self.eta_b)
            return
        from planning.search import cost_to_go

        self.h = cost_to_go(g, self.goal)
        if cfg.heuristic == "detour":
            K.detour_eta(self.h, g.allowed, float(cfg.beta), self.eta_b)
        else:
            K.inverse_eta(self.h, g.allowed, float(cfg.beta), self.eta_b)

    def _mmas_bounds(self, length: float, steps: float) -> tuple[float, float]:
        """(tau_min, tau_max) for an incumbent of ``length`` cells and ``steps`` moves."""
        cfg = self.config
        d = (1.0 if cfg.deposit == "best" else float(cfg.n_ants)) + cfg.elitist
        hi = d * cfg.q / (cfg.rho * max(length, 1.0))
        root = cfg.p_best ** (1.0 / max(steps, 1.0))
        lo = hi * (1.0 - root) / ((_AVG_CHOICES - 1.0) * root)
        return max(min(lo, hi), cfg.tau_min), hi

    def _reference(self) -> tuple[float, float] | None:
        """(length, steps) of the incumbent, else the start's cost-to-go; None if neither is known."""
        if np.isfinite(self.incumbent_length):
            return self.incumbent_length, float(self._inc_count - 1)
        if self.h is not None and np.isfinite(self.h[self.start]):
            return float(self.h[self.start]), float(self.h[self.start])
        return None

    def _high_value(self) -> float:
        """tau_max with bounds when known, else the field's largest value."""
        ref = self._reference() if self.config.bounds == "mmas" else None
        return self._mmas_bounds(*ref)[1] if ref is not None else float(self.tau.max())

    def _seed_path(self) -> None:
        cols = self.grid.cols
        s, g = self.start[0] * cols + self.start[1], self.goal[0] * cols + self.goal[1]
        if self.h is not None:
            path = K.greedy_descent(self.h, self.grid.allowed, s, g)
        else:
            from planning.search import astar

            cells = astar(self.grid, self.start, self.goal)[0]
            path = np.empty(0, np.int64) if cells is None else cells[:, 0] * cols + cells[:, 1]
        if len(path) > 1:
            K.raise_path(self.tau, path.astype(np.int64), len(path), self._high_value(), cols)

    def update(self, grid: Grid, start: tuple[int, int]) -> None:
        """A new change period: the grid and/or the start moved on; pheromone is kept.

        The heuristic is rebuilt when the grid changed (moves allowed, and the
        cost-to-go), then the options act: local reset around the cells whose
        occupancy changed, and the seed path.
        """
        old, self.grid, self.start = self.grid, grid, start
        self._inc_count, self.incumbent_length = 0, float("inf")
        grid_changed = grid is not old and grid != old
        if grid_changed:
            self._build_heuristic()
        cfg = self.config
        if grid_changed and cfg.local_reset > 0:
            changed = np.ascontiguousarray(grid.occupied != old.occupied)
            value = self._high_value() if cfg.bounds == "mmas" else -1.0
            K.local_reset(self.tau, changed, cfg.local_reset, value)
        if cfg.seed_path and grid_changed:
            self._seed_path()

    # -- one iteration -------------------------------------------------------
    def iterate(self, period_iteration: int, base_seed: int) -> np.ndarray | None:
        """One colony pass: walks, global update, (PDACO) diffusion, (options) bounds.

        Parameters
        ----------
        period_iteration : int
            t of eq. 5, 1 at the first iteration after a change.
        base_seed : int
            Seed from which every ant's stream is derived.

        Returns
        -------
        ndarray of int, shape (k, 2), or None
            This iteration's best path, or None if no ant arrived.
        """
        cfg, cols = self.config, self.grid.cols
        if self._stamp + 2 * cfg.n_ants >= _STAMP_LIMIT:  # stamps would wrap: start afresh
            self._visit.fill(0)
            self._stamp = 0
        self._stamp += cfg.n_ants  # ant m of this pass stamps with self._stamp + m
        start, goal = self.start[0] * cols + self.start[1], self.goal[0] * cols + self.goal[1]
        if self._fused:
            # The paper's colony, serial: one kernel call per iteration.
            sigma = 0.0
            if cfg.diffusion:
                sigma = cfg.sigma if cfg.sigma is not None else diffusion_factor(cfg.c, cfg.period, period_iteration)
            best, found = K.paper_iteration(
                self._choice, self.tau, self.eta_b, self._alpha, self.grid.allowed, start, goal,
                self._max_steps, self._discard, np.uint64(base_seed), self._stamp, self._visit, self._paths,
                self.counts, self.lengths, cfg.rho, cfg.q, cfg.tau_min, sigma, cols,
            )
            self.sigma = sigma if found else 0.0
            self._keep_incumbent(best, found)
        else:
            best, found = self._iterate_options(period_iteration, base_seed, start, goal)
        if not found:
            return None
        flat = self._paths[best, : self.counts[best]]
        return np.stack((flat // cols, flat % cols), axis=1)

    def _keep_incumbent(self, best: int, found: bool) -> None:
        """Keep ant ``best``'s path as the incumbent if it arrived shorter than the incumbent."""
        if found and self.lengths[best] < self.incumbent_length:
            self.incumbent_length = float(self.lengths[best])
            self._inc_count = int(self.counts[best])
            self._inc[: self._inc_count] = self._paths[best, : self._inc_count]

    def _iterate_options(self, period_iteration: int, base_seed: int, start: int, goal: int) -> tuple[int, bool]:
        """One iteration with the options (threaded walks, pdaco-plus's updates, MAX-MIN bounds),
        kernel by kernel; returns the best ant and whether it arrived."""
        cfg, cols = self.config, self.grid.cols
        K.choice_weights(self.tau, self.eta_b, self._alpha, self._choice)
        walk = K.colony_pass_parallel if cfg.parallel else K.colony_pass
        walk(
            self._choice, start, goal, self._max_steps, self._discard, np.uint64(base_seed), self._stamp,
            self._visit, self._paths, self.counts, self.lengths,
        )
        best = int(np.argmin(self.lengths))
        found = bool(np.isfinite(self.lengths[best]))
        self._keep_incumbent(best, found)
        if cfg.paper_update:
            K.global_update(self.tau, cfg.rho, cfg.q, cfg.tau_min, self._paths, self.counts, self.lengths, cols)
        else:
            K.global_update_plus(
                self.tau, cfg.rho, cfg.q, cfg.tau_min, self._paths, self.counts, self.lengths, cols,
                cfg.deposit == "best", self._inc, self._inc_count, self.incumbent_length, float(cfg.elitist),
            )
        self.sigma = 0.0
        if found and cfg.diffusion:
            self.sigma = cfg.sigma if cfg.sigma is not None else diffusion_factor(cfg.c, cfg.period, period_iteration)
            K.diffuse(self.tau, self.grid.allowed, self._paths[best], self.counts[best], self.sigma, cols)
        if cfg.bounds == "mmas":
            ref = self._reference()
            if ref is not None:
                self.bounds = self._mmas_bounds(*ref)
                K.clamp(self.tau, *self.bounds)
        return best, found


class ACOPlanner(Planner):
    """Classic ACO (the paper's eqs. 1-3) under the planner protocol; see the module docstring.

    Parameters
    ----------
    seed : int or Generator
    **params
        Any :class:`ColonyConfig` field (declared in :data:`COLONY_PARAMETERS`).

    Raises
    ------
    ValueError
        For an unknown parameter (listing the known ones) or a bad value.
    """

    name = "aco"
    label = "ACO"
    colour = "tab:green"
    panel = "pheromone"
    parameters = COLONY_PARAMETERS
    work_unit = "ant step"
    work_seconds = 1.9e-8

    def __init__(self, seed: int | np.random.Generator | None = 0, **params):
        super().__init__(seed, **params)
        try:
            self.config = ColonyConfig(**self.params)
        except ValueError as err:
            raise ValueError(f"{self.name}: {str(err).removeprefix('colony: ')}") from None
        self.params = dataclasses.asdict(self.config)
        self.colony: Colony | None = None

    @property
    def pheromone(self) -> np.ndarray | None:
        """(rows, cols, 8) pheromone, or None before reset()."""
        return None if self.colony is None else self.colony.tau

    def heat_map(self) -> np.ndarray | None:
        """(rows, cols) total pheromone on the edges leaving each cell, or None before reset()."""
        return None if self.colony is None else self.colony.tau.sum(axis=2)

    def _reset(self) -> None:
        self.colony = Colony(self.grid, self.start, self.goal, self.config)

    def _changed(self, old_grid: Grid) -> None:
        # Pheromone is kept; the map and the start move on (options act here).
        self.colony.update(self.grid, self.start)

    def _iterate(self) -> np.ndarray | None:
        seed = int(self.rng.integers(0, 2**63 - 1))
        return self.colony.iterate(self.period_iteration + 1, seed)

    def _work(self) -> float:
        return float(self.colony.counts.sum())  # every ant's steps this pass


class PDACOPlanner(ACOPlanner):
    """PDACO: ACO with pheromone diffusion (eq. 4) and the dynamic factor (eq. 5)."""

    name = "pdaco"
    label = "PDACO"
    colour = "tab:red"
    work_seconds = 2.6e-8  # eq. 4's diffusion adds to each step
    period_param = "period"
    parameters = with_defaults(COLONY_PARAMETERS, diffusion=True)


class PDACOPlusPlanner(ACOPlanner):
    """PDACO with the options of :data:`PLUS_DEFAULTS` (the ablation's recommendation)."""

    name = "pdaco-plus"
    aliases = ("pdaco+",)
    label = "PDACO-plus"
    colour = "tab:orange"
    work_seconds = 3.4e-8
    period_param = "period"
    parameters = with_defaults(COLONY_PARAMETERS, diffusion=True, **PLUS_DEFAULTS)
