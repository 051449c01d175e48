"""Statistics of the flight arena: Wilson intervals, bootstrap intervals, paired ratios.

Every function here is a pure function of its inputs (the bootstrap takes
its seed as an argument), so a summary is reproducible from the CSV alone.

- :func:`wilson` -- the Wilson score interval of a proportion ``k / n``:
  unlike the normal approximation it stays inside [0, 1] and is not empty
  at 0 or n successes (0 collisions in 100 flights still leaves a 3.7 %
  upper bound).
- :func:`bootstrap_interval` -- a percentile bootstrap interval of the
  median (or mean) of a sample. Percentile intervals are quantiles of
  resampled statistics, so they lie within the sample's range: a positive
  quantity (a ratio of flight times) never gets a negative bound.
- :func:`paired_ratios` -- a planner's value over the reference planner's
  value on the same pairing key (world, scenario seed, dropout), where both
  are usable.
- :func:`describe_ratios` -- median, quartiles, bootstrap interval of the
  median and mean in one record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Hashable, Mapping, Sequence

import numpy as np

__all__ = ["wilson", "bootstrap_interval", "paired_ratios", "describe_ratios", "RatioSummary", "Z95"]

#: Two-sided 95 % standard normal quantile (scipy.stats.norm.ppf(0.975)).
Z95 = 1.959963984540054
#: Resamples of the bootstrap; enough that the 2.5 % and 97.5 % quantiles are stable to a few 0.1 %.
RESAMPLES = 9999


def _z(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if confidence == 0.95:
        return Z95
    from scipy import stats

    return float(stats.norm.ppf(0.5 + confidence / 2))


def wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """Proportion ``k / n`` and its Wilson score interval.

    Returns
    -------
    (p, low, high)
        All nan when ``n == 0``. ``low`` is 0 at ``k == 0`` and ``high`` 1 at
        ``k == n``; otherwise ``0 <= low < p < high <= 1``.

    Raises
    ------
    ValueError
        Unless ``0 <= k <= n`` are integers.
    """
    if isinstance(k, bool) or isinstance(n, bool) or int(k) != k or int(n) != n:
        raise ValueError(f"wilson needs integer counts, got k={k!r}, n={n!r}")
    k, n = int(k), int(n)
    if n < 0 or not 0 <= k <= n:
        raise ValueError(f"wilson needs 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return (math.nan, math.nan, math.nan)
    z = _z(confidence)
    p = k / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # Exact at the ends (the formula gives them up to rounding).
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return (p, low, high)


def bootstrap_interval(values: Sequence[float], statistic: str = "median", confidence: float = 0.95,
                       resamples: int = RESAMPLES, seed: int = 0) -> tuple[float, float, float]:
    """The statistic of the finite values and its percentile bootstrap interval.

    Parameters
    ----------
    values : sequence of float
        Non-finite values are left out.
    statistic : {"median", "mean"}
    confidence : float
    resamples : int
    seed : int
        Seed of the resampling (numpy ``default_rng``): the same values give
        the same interval.

    Returns
    -------
    (estimate, low, high)
        All nan without a finite value; the interval is nan with a single
        value. ``low <= estimate <= high`` and both bounds lie within
        [min(values), max(values)], so a positive sample has a positive interval.
    """
    funcs: dict[str, Callable[..., Any]] = {"median": np.median, "mean": np.mean}
    if statistic not in funcs:
        raise ValueError(f"statistic must be 'median' or 'mean', got {statistic!r}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if resamples < 1:
        raise ValueError(f"resamples must be at least 1, got {resamples}")
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if len(x) == 0:
        return (math.nan, math.nan, math.nan)
    f = funcs[statistic]
    est = float(f(x))
    if len(x) == 1:
        return (est, math.nan, math.nan)
    rng = np.random.default_rng(seed)
    stats = np.empty(resamples)
    # In blocks, so that 10 000 resamples of 10 000 values stay a few MB.
    block = max(1, 2_000_000 // len(x))
    for i in range(0, resamples, block):
        idx = rng.integers(0, len(x), size=(min(block, resamples - i), len(x)))
        stats[i : i + len(idx)] = f(x[idx], axis=1)
    a = (1.0 - confidence) / 2
    low, high = (float(q) for q in np.quantile(stats, [a, 1.0 - a]))
    # Rounding of the mean can step a hair outside the sample's range.
    low, high = max(low, float(x.min())), min(high, float(x.max()))
    return (est, min(low, est), max(high, est))


def paired_ratios(values: Mapping[Hashable, float], reference: Mapping[Hashable, float]) -> dict[Hashable, float]:
    """``values[key] / reference[key]`` for every key both have with finite values
    and a positive reference (a flight of zero time has no ratio)."""
    out: dict[Hashable, float] = {}
    for key, v in values.items():
        r = reference.get(key)
        if r is None or v is None or not (math.isfinite(v) and math.isfinite(r)) or r <= 0:
            continue
        out[key] = float(v) / float(r)
    return out


@dataclass(frozen=True)
class RatioSummary:
    """A sample of paired ratios: pairs, median with its bootstrap interval,
    quartiles, and mean with its bootstrap interval (nan where undefined)."""

    n: int
    median: float
    median_low: float
    median_high: float
    q1: float
    q3: float
    mean: float
    mean_low: float
    mean_high: float


def describe_ratios(ratios: Sequence[float], confidence: float = 0.95, seed: int = 0) -> RatioSummary:
    """Median (bootstrap interval), quartiles and mean (bootstrap interval) of positive ratios.

    Raises
    ------
    ValueError
        For a ratio that is not positive: the intervals rely on it.
    """
    x = [float(v) for v in ratios if v is not None and math.isfinite(v)]
    bad = [v for v in x if v <= 0]
    if bad:
        raise ValueError(f"ratios must be positive, got {bad[0]!r}")
    if not x:
        nan = math.nan
        return RatioSummary(0, nan, nan, nan, nan, nan, nan, nan, nan)
    med = bootstrap_interval(x, "median", confidence, seed=seed)
    mean = bootstrap_interval(x, "mean", confidence, seed=seed)
    q1, q3 = (float(q) for q in np.quantile(x, [0.25, 0.75]))
    return RatioSummary(len(x), med[0], med[1], med[2], q1, q3, mean[0], mean[1], mean[2])
