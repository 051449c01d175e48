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
rho 0.3, Q 1, tau0 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning import _colony_kernels as K
from planning.api import Planner
from planning.grid import Grid

DEAD_END_RULES = ("backtrack", "discard")


@dataclass(frozen=True)
class ColonyConfig:
    """Parameters of ACO and PDACO.

    Attributes
    ----------
    n_ants : int
        Ants per iteration (M).
    alpha, beta : float
        Weights of pheromone and heuristic in eq. 1.
    rho : float
        Evaporation in (0, 1] (eq. 2).
    q : float
        Deposit constant Q (eq. 3).
    tau0 : float
        Initial pheromone on every edge.
    dead_end : str
        "backtrack" or "discard".
    max_steps : int or None
        Step cap per ant; default 2 * rows * cols (a backtracking ant enters
        and leaves every cell at most once, so it never needs more).
    diffusion : bool
        False for ACO, True for PDACO.
    c : float
        Diffusion constant C of eq. 5 (PDACO only).
    period : int
        T of eq. 5: iterations in a change period.
    sigma : float or None
        A fixed diffusion factor instead of eq. 5 (for ablations).
    tau_min : float
        Floor of evaporation. Not in the paper: it only stops
        ``(1 - rho)**t`` from underflowing to exactly zero over long
        dynamic runs, which would make an edge unchoosable forever.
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

    def __post_init__(self) -> None:
        if self.n_ants < 1:
            raise ValueError(f"n_ants must be at least 1, got {self.n_ants}")
        if self.alpha < 0 or self.beta < 0:
            raise ValueError(f"alpha and beta must be non-negative, got {self.alpha}, {self.beta}")
        if not 0.0 < self.rho <= 1.0:
            raise ValueError(f"rho (evaporation) must be in (0, 1], got {self.rho}")
        if self.q <= 0 or self.tau0 <= 0:
            raise ValueError(f"q and tau0 must be positive, got {self.q}, {self.tau0}")
        if self.dead_end not in DEAD_END_RULES:
            raise ValueError(f"dead_end must be one of {DEAD_END_RULES}, got {self.dead_end!r}")
        if self.max_steps is not None and self.max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {self.max_steps}")
        if self.c < 0:
            raise ValueError(f"the diffusion constant c must be non-negative, got {self.c}")
        if self.period < 1:
            raise ValueError(f"period (T) must be at least 1, got {self.period}")
        if not 0.0 < self.tau_min < self.tau0:
            raise ValueError(f"tau_min must be in (0, tau0), got {self.tau_min}")
        if self.sigma is not None and not 0.0 <= self.sigma < 1.0:
            raise ValueError(f"sigma must be in [0, 1), got {self.sigma}")


_SIGMA_MAX = float(np.nextafter(1.0, 0.0))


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
    """The state of one colony: pheromone, heuristic, buffers.

    Parameters
    ----------
    grid : Grid
    start, goal : (row, col)
    config : ColonyConfig

    Attributes
    ----------
    tau : ndarray, shape (rows, cols, 8)
        Pheromone on the directed edge leaving each cell in each direction.
    lengths : ndarray, shape (n_ants,)
        Path lengths (cells) of the last iteration's ants, inf for failures.
    sigma : float
        The diffusion factor used by the last iteration (0 for ACO).
    """

    def __init__(self, grid: Grid, start: tuple[int, int], goal: tuple[int, int], config: ColonyConfig):
        self.config = config
        self.grid = grid
        self.start, self.goal = start, goal
        rows, cols = grid.shape
        n = rows * cols
        self.tau = np.full((rows, cols, 8), float(config.tau0))
        self._eta_b = heuristic(grid.shape, goal) ** config.beta
        self._max_steps = config.max_steps or 2 * n
        # Preallocated: a visit stamp per ant and cell saves clearing tabu lists.
        self._visit = np.zeros((config.n_ants, n), dtype=np.int32)
        self._stamp = 0
        self._paths = np.zeros((config.n_ants, n), dtype=np.int32)
        self.counts = np.zeros(config.n_ants, dtype=np.int64)
        self.lengths = np.full(config.n_ants, np.inf)
        self.sigma = 0.0

    def set_goal(self, goal: tuple[int, int]) -> None:
        self.goal = goal
        self._eta_b = heuristic(self.grid.shape, goal) ** self.config.beta

    def iterate(self, period_iteration: int, base_seed: int) -> np.ndarray | None:
        """One colony pass: walks, global update, and (PDACO) diffusion.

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
        self._stamp += 1
        K.colony_pass(
            self.grid.allowed, self._eta_b, self.tau, float(cfg.alpha),
            self.start[0] * cols + self.start[1], self.goal[0] * cols + self.goal[1],
            self._max_steps, cfg.dead_end == "discard", np.uint64(base_seed), self._stamp,
            self._visit, self._paths, self.counts, self.lengths,
        )
        K.global_update(self.tau, cfg.rho, cfg.q, cfg.tau_min, self._paths, self.counts, self.lengths, cols)
        best = int(np.argmin(self.lengths))
        if not np.isfinite(self.lengths[best]):
            self.sigma = 0.0
            return None
        if cfg.diffusion:
            self.sigma = cfg.sigma if cfg.sigma is not None else diffusion_factor(cfg.c, cfg.period, period_iteration)
            K.diffuse(self.tau, self.grid.allowed, self._paths[best], self.counts[best], self.sigma, cols)
        flat = self._paths[best, : self.counts[best]]
        return np.stack((flat // cols, flat % cols), axis=1)

    def cell_pheromone(self) -> np.ndarray:
        """(rows, cols) total pheromone on the edges leaving each cell (for pictures)."""
        return self.tau.sum(axis=2)


class ACOPlanner(Planner):
    """Classic ACO under the planner protocol; see the module docstring.

    Parameters
    ----------
    seed : int or Generator
    **params
        Any :class:`ColonyConfig` field.
    """

    name = "aco"
    _diffusion = False

    def __init__(self, seed: int | np.random.Generator | None = 0, **params):
        super().__init__(seed)
        params.setdefault("diffusion", self._diffusion)
        try:
            self.config = ColonyConfig(**params)
        except TypeError as err:
            fields = ", ".join(ColonyConfig.__dataclass_fields__)
            raise ValueError(f"{self.name}: {err}; known parameters: {fields}") from None
        self.colony: Colony | None = None

    @property
    def pheromone(self) -> np.ndarray | None:
        """(rows, cols, 8) pheromone, or None before reset()."""
        return None if self.colony is None else self.colony.tau

    def _reset(self) -> None:
        self.colony = Colony(self.grid, self.start, self.goal, self.config)

    def _changed(self, old_grid: Grid) -> None:
        # Pheromone is kept; only the map and the start move on.
        self.colony.grid = self.grid
        self.colony.start = self.start

    def _iterate(self) -> np.ndarray | None:
        seed = int(self.rng.integers(0, 2**63 - 1))
        return self.colony.iterate(self.period_iteration + 1, seed)


class PDACOPlanner(ACOPlanner):
    """PDACO: ACO with pheromone diffusion (eq. 4) and the dynamic factor (eq. 5)."""

    name = "pdaco"
    _diffusion = True

