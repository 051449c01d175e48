"""PSO baseline initialised from the Dijkstra path (the paper's reference [11]).

A particle is ``n_via`` via-points in the continuous plane (row, col in
cells). Decoding (numba, :mod:`planning._pso_kernels`) snaps each via-point
to the nearest free cell that can reach the goal, joins consecutive points
by the straight line between cell centres where every touched cell is free
and by an A* repair where not, and cuts loops; so every particle decodes to
a valid 8-connected cell path. Fitness is its length plus ``penalty`` cells
per repaired (infeasible) segment.

As the paper says, the swarm starts from the Dijkstra path: each particle's
via-points are evenly spaced along it, jittered by ``init_noise`` cells (with
``init_noise=0`` every particle decodes to the optimum at once, which would
make the convergence curve trivial). One iteration is one velocity and
position update of the whole swarm (inertia ``w``, cognitive ``c1``, social
``c2``). After a change the swarm (positions, velocities, personal bests) is
kept and re-evaluated on the new grid, and the worst ``reseed_fraction`` of
it is re-seeded from the Dijkstra path of the new grid.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from planning import _pso_kernels as K
from planning._params import Param
from planning.api import Planner
from planning.grid import Grid
from planning.search import cost_to_go, dijkstra


#: Bounds of the parameters (beyond them a swarm is meaningless or would not fit the machine).
MAX_PARTICLES = 1_000
MAX_VIA = 100
MAX_WEIGHT = 10.0
MAX_CELLS = 1e6


class PSOPlanner(Planner):
    """Particle swarm over via-points, seeded from Dijkstra.

    Parameters
    ----------
    seed : int or numpy.random.Generator
    n_particles : int, default 20
        In [1, 1000].
    n_via : int or None
        Via-points per particle, in [1, 100]; default ``clip(round(max(rows, cols) / 8), 2, 10)``.
    w, c1, c2 : float, default 0.7, 1.5, 1.5
        Inertia, cognitive and social weights, each in [0, 10].
    vmax : float or None
        Velocity clamp per coordinate in cells, in (0, 1e6]; default ``max(1, max(rows, cols) / 10)``.
    init_noise : float, default 1.5
        Standard deviation in cells of the jitter around the Dijkstra via-points, in [0, 1e6].
    penalty : float, default 1.0
        Fitness penalty in cells per segment that needed an A* repair, in [0, 1e6].
    reseed_fraction : float, default 0.25
        Share of the swarm re-seeded from Dijkstra after a change, in [0, 1].

    Every parameter is checked for type, finiteness and range (a ValueError names it).
    """

    name = "pso"
    label = "PSO"
    colour = "tab:blue"
    panel = "swarm"
    work_unit = "particle evaluation"
    work_seconds = 9.4e-6
    parameters = (
        Param("n_particles", "int", 20, 1, MAX_PARTICLES, doc="particles in the swarm"),
        Param("n_via", "int", None, 1, MAX_VIA, optional=True,
              doc="via-points per particle; none: clip(round(max(rows, cols) / 8), 2, 10)"),
        Param("w", "real", 0.7, 0.0, MAX_WEIGHT, doc="inertia weight"),
        Param("c1", "real", 1.5, 0.0, MAX_WEIGHT, doc="cognitive weight"),
        Param("c2", "real", 1.5, 0.0, MAX_WEIGHT, doc="social weight"),
        Param("vmax", "real", None, 0.0, MAX_CELLS, lo_open=True, optional=True,
              doc="velocity clamp per coordinate (cells); none: max(1, max(rows, cols) / 10)"),
        Param("init_noise", "real", 1.5, 0.0, MAX_CELLS, doc="jitter (cells, standard deviation) around Dijkstra"),
        Param("penalty", "real", 1.0, 0.0, MAX_CELLS, doc="fitness penalty (cells) per repaired segment"),
        Param("reseed_fraction", "real", 0.25, 0.0, 1.0, doc="share of the swarm re-seeded after a change"),
    )

    def __init__(self, seed: int | np.random.Generator | None = 0, **params):
        super().__init__(seed, **params)
        p = self.params
        self.n_particles, self.n_via_param = p["n_particles"], p["n_via"]
        self.w, self.c1, self.c2, self.vmax_param = p["w"], p["c1"], p["c2"], p["vmax"]
        self.init_noise, self.penalty, self.reseed_fraction = p["init_noise"], p["penalty"], p["reseed_fraction"]
        self.pos = self.vel = self.pbest = None
        self.pbest_fit = None
        self.gbest: np.ndarray | None = None
        self.gbest_fit = float("inf")

    # -- helpers -------------------------------------------------------------
    def _prepare_grid(self) -> None:
        """Snap table and Dijkstra path of the current grid."""
        g: Grid = self.grid
        reach = np.isfinite(cost_to_go(g, self.goal))
        # Nearest (Euclidean) goal-reachable cell for every cell.
        _, idx = ndimage.distance_transform_edt(~reach, return_indices=True)
        self._snap = np.ascontiguousarray(np.stack(idx, axis=-1).astype(np.int64))
        self._dijkstra = dijkstra(g, self.start, self.goal)[0]

    def _seed_particles(self, n: int) -> np.ndarray:
        """(n, K, 2) via-points evenly along the Dijkstra path, jittered."""
        path = self._dijkstra
        if path is None:
            path = np.array([self.start, self.goal], dtype=np.int64)
        at = np.linspace(0, len(path) - 1, self.n_via + 2)[1:-1].round().astype(int)
        base = path[at].astype(float) + 0.5
        pts = base[None, :, :] + self.rng.normal(0.0, self.init_noise, (n, self.n_via, 2))
        return self._clip(pts)

    def _clip(self, pts: np.ndarray) -> np.ndarray:
        hi = np.array(self.grid.shape, dtype=float) - 1e-6
        return np.clip(pts, 0.0, hi)

    def _evaluate(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = self.grid
        return K.evaluate_swarm(
            g.occupied, g.allowed, self._snap, np.ascontiguousarray(pos),
            self.start[0], self.start[1], self.goal[0], self.goal[1], self.penalty,
        )

    def _decode(self, via: np.ndarray) -> np.ndarray | None:
        g = self.grid
        path, length = K.decode_one(
            g.occupied, g.allowed, self._snap, np.ascontiguousarray(via),
            self.start[0], self.start[1], self.goal[0], self.goal[1],
        )
        return path if np.isfinite(length) else None

    def _update_gbest(self) -> None:
        i = int(np.argmin(self.pbest_fit))
        self.gbest, self.gbest_fit = self.pbest[i].copy(), float(self.pbest_fit[i])

    # -- protocol hooks ----------------------------------------------------------
    def _reset(self) -> None:
        size = max(self.grid.shape)
        self.n_via = self.n_via_param or int(np.clip(round(size / 8), 2, 10))
        self.vmax = self.vmax_param or max(1.0, size / 10)
        self._prepare_grid()
        self.pos = self._seed_particles(self.n_particles)
        self.vel = self.rng.normal(0.0, 0.5, self.pos.shape)
        self.pbest = self.pos.copy()
        self.pbest_fit, _ = self._evaluate(self.pbest)
        self._update_gbest()

    def _changed(self, old_grid: Grid) -> None:
        self._prepare_grid()
        # Personal bests were scored on the old grid: score them again.
        self.pbest_fit, _ = self._evaluate(self.pbest)
        n = int(round(self.reseed_fraction * self.n_particles))
        if n:
            worst = np.argsort(self.pbest_fit, kind="stable")[::-1][:n]
            fresh = self._seed_particles(n)
            self.pos[worst] = fresh
            self.pbest[worst] = fresh
            self.vel[worst] = self.rng.normal(0.0, 0.5, fresh.shape)
            self.pbest_fit[worst], _ = self._evaluate(fresh)
        self._update_gbest()

    def _iterate(self) -> np.ndarray | None:
        if self.start == self.goal:
            return np.array([self.start], dtype=np.int64)
        r1 = self.rng.random(self.pos.shape)
        r2 = self.rng.random(self.pos.shape)
        self.vel = (
            self.w * self.vel
            + self.c1 * r1 * (self.pbest - self.pos)
            + self.c2 * r2 * (self.gbest[None] - self.pos)
        )
        np.clip(self.vel, -self.vmax, self.vmax, out=self.vel)
        self.pos = self._clip(self.pos + self.vel)
        fit, length = self._evaluate(self.pos)
        better = fit < self.pbest_fit
        self.pbest[better] = self.pos[better]
        self.pbest_fit[better] = fit[better]
        self._update_gbest()
        i = int(np.argmin(length))
        if not np.isfinite(length[i]):
            return None
        return self._decode(self.pos[i])

    def _work(self) -> float:
        return float(len(self.pos)) if self.start != self.goal else 1.0
