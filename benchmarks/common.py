"""What every benchmark shares: the seed's maps, the gap to the optimum,
intervals, the paper's Table 1, the JIT warm-up and a process pool.

- :func:`seeded_map` / :func:`seeded_changes`: seed ``s`` is the same map (and
  the same change sequence) in every benchmark and sweep.
- :func:`gap_pct`: percent above the A* optimum.
- :func:`bootstrap_interval` (scipy.stats.bootstrap, percentile method) for
  means and medians, :func:`wilson` (scipy.stats.binomtest) for rates.
  Percentile intervals are quantiles of resampled statistics, so they lie
  within the sample's range: a positive quantity (a time, a length, a gap)
  never gets a negative bound, as a t interval of a skewed sample can.
- :data:`PAPER_TABLE1`: the paper's ms per iteration (its Table 1).
- :func:`warm_up` (planning.warmup's), :func:`run_tasks`: compile the kernels outside the
  timings; run tasks in order through the runner's executors (benchmarks/runner: its
  worker set-up, numba on one thread, workers that end with their parent).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

import numpy as np

from planning.changes import dynamic_sequence, random_grid
from planning.grid import Grid
from planning.warmup import warm_up

__all__ = [
    "PAPER_TABLE1", "PAPER_SIZES", "map_rng", "seeded_map", "seeded_changes", "seeds_for", "gap_pct",
    "bootstrap_interval", "mean_interval", "wilson", "warm_up", "run_tasks",
]

#: The paper's Table 1: ms per iteration at 10, 20, 50 and 100 cells square (MATLAB, hardware not stated).
PAPER_TABLE1: dict[str, tuple[float, float, float, float]] = {
    "pdaco": (3.2, 24.3, 655.2, 9192.7),
    "aco": (2.6, 18.2, 601.3, 8237.6),
    "pso": (23.4, 130.9, 6595.4, 174228.5),
    "qlearning": (0.7, 1.5, 3.3, 12.3),
    "rrt": (2.3, 3.1, 12.0, 24.4),
}
#: The map sizes (cells square) of the paper's Table 1.
PAPER_SIZES = (10, 20, 50, 100)
#: Salts of the seed's streams: the map, then its changes.
MAP_SALT, CHANGE_SALT = 7, 9
#: Resamples of the bootstrap: the 2.5 % and 97.5 % quantiles are then stable to a few 0.1 %.
RESAMPLES = 9999


# -- the seed's problems ------------------------------------------------------------
def map_rng(seed: int, rows: int, cols: int, salt: int = MAP_SALT) -> np.random.Generator:
    """The seed's stream for a map (salt 7) or its changes (salt 9).

    Square maps keep the key ``[seed, n, salt]`` the paper benchmark has
    always used, so its results stay what the README reports.
    """
    return np.random.default_rng([seed, rows, salt] if rows == cols else [seed, rows, cols, salt])


def seeded_map(rows: int, seed: int, density: float = 0.25, cols: int | None = None) -> Grid:
    """The seed's ``rows`` x ``cols`` (square by default) map at ``density``
    obstacles, with (0, 0) and (rows-1, cols-1) free and joined."""
    cols = rows if cols is None else cols
    return random_grid(rows, cols, density, map_rng(seed, rows, cols), protected=[(0, 0), (rows - 1, cols - 1)],
                       solvable=True, max_tries=1000)


def seeded_changes(g0: Grid, seed: int, periods: int) -> list[tuple[Grid, str]]:
    """The seed's change sequence from ``g0`` (the paper's Fig. 9): ``periods``
    (grid, method) pairs, the first ``g0`` itself, every grid solvable."""
    rows, cols = g0.shape
    goal = (rows - 1, cols - 1)
    return list(dynamic_sequence(g0, periods, map_rng(seed, rows, cols, CHANGE_SALT), protected=[(0, 0), goal],
                                 solvable=True, max_tries=1000))


def seeds_for(count: int, base: int = 20_260_612) -> list[int]:
    """``count`` seeds drawn from a wide range (deterministic in ``base``)."""
    return [int(s) for s in np.random.default_rng(base).integers(1_000, 2**31 - 1, size=count)]


def gap_pct(length: np.ndarray | float, opt: np.ndarray | float) -> np.ndarray:
    """Gap to the optimum in % (inf where there is no path)."""
    g = 100.0 * (np.asarray(length, float) - opt) / opt
    # Sums of sqrt(2) in another order differ in the last bits: that is no gap.
    return np.where(np.abs(g) < 1e-9, 0.0, g)


# -- intervals ----------------------------------------------------------------------
def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")


def bootstrap_interval(values: Sequence[float], statistic: str = "median", confidence: float = 0.95,
                       resamples: int = RESAMPLES, seed: int = 0) -> tuple[float, float, float]:
    """The statistic of the finite values and its percentile bootstrap interval.

    Parameters
    ----------
    values : sequence of float
        Non-finite values (no path, a failed run) are left out.
    statistic : {"median", "mean"}
    confidence : float in (0, 1)
    resamples : int
    seed : int
        Seed of the resampling: the same values give the same interval.

    Returns
    -------
    (estimate, low, high)
        All nan without a finite value; the interval is nan with a single
        value. ``low <= estimate <= high`` and both bounds lie within
        [min(values), max(values)], so a positive sample has a positive interval.
    """
    from scipy import stats

    funcs: dict[str, Callable[..., Any]] = {"median": np.median, "mean": np.mean}
    if statistic not in funcs:
        raise ValueError(f"statistic must be 'median' or 'mean', got {statistic!r}")
    _check_confidence(confidence)
    if isinstance(resamples, bool) or int(resamples) != resamples or resamples < 1:
        raise ValueError(f"resamples must be a whole number of at least 1, got {resamples!r}")
    # Sorted: the same values in another order (a database's rows as the workers finished them) give
    # the same resamples, so the same interval.
    x = np.sort(np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float))
    if len(x) == 0:
        return (math.nan, math.nan, math.nan)
    f = funcs[statistic]
    est = float(f(x))
    if len(x) == 1:
        return (est, math.nan, math.nan)
    if x.min() == x.max():
        return (est, est, est)
    res = stats.bootstrap((x,), f, confidence_level=confidence, n_resamples=int(resamples), method="percentile",
                          vectorized=True, axis=-1, random_state=np.random.default_rng(seed))
    low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
    # Rounding of the mean can step a hair outside the sample's range.
    low, high = max(low, float(x.min())), min(high, float(x.max()))
    return (est, min(low, est), max(high, est))


def mean_interval(values: Sequence[float], confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """Mean of the finite values and its percentile bootstrap interval (see :func:`bootstrap_interval`)."""
    return bootstrap_interval(values, "mean", confidence, seed=seed)


def wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """Proportion ``k / n`` and its Wilson score interval (scipy.stats.binomtest).

    Returns
    -------
    (p, low, high)
        All nan when ``n == 0``. ``low`` is 0 at ``k == 0`` and ``high`` 1 at
        ``k == n``; otherwise ``0 <= low < p < high <= 1``.

    Raises
    ------
    ValueError
        Unless ``0 <= k <= n`` are integers and ``confidence`` is in (0, 1).
    """
    from scipy import stats

    if isinstance(k, bool) or isinstance(n, bool) or int(k) != k or int(n) != n:
        raise ValueError(f"wilson needs integer counts, got k={k!r}, n={n!r}")
    k, n = int(k), int(n)
    if n < 0 or not 0 <= k <= n:
        raise ValueError(f"wilson needs 0 <= k <= n, got k={k}, n={n}")
    _check_confidence(confidence)
    if n == 0:
        return (math.nan, math.nan, math.nan)
    ci = stats.binomtest(k, n).proportion_ci(confidence, method="wilson")
    # Exact at the ends (the formula gives them up to rounding).
    low = 0.0 if k == 0 else max(0.0, float(ci.low))
    high = 1.0 if k == n else min(1.0, float(ci.high))
    return (k / n, low, high)


# -- running ------------------------------------------------------------------------
def run_tasks(tasks: Sequence[tuple[Callable, tuple]], jobs: int, label: str) -> list:
    """Results of ``fn(*args)`` for each (fn, args) of ``tasks``, in the order of
    the list whatever ``jobs``, with a progress bar on stderr.

    ``jobs`` > 1 runs them in that many worker processes
    (:func:`benchmarks.runner.executors.run_ordered`); ``fn`` must then be
    importable (top level of a module).
    """
    from benchmarks.runner.executors import run_ordered
    from benchmarks.runner.tasks import Call

    return run_ordered([Call(fn, tuple(args)) for fn, args in tasks], jobs, label)
