"""Statistics of the flight arena: Wilson intervals, bootstrap intervals, paired ratios.

Every function here is a pure function of its inputs (the bootstrap takes
its seed as an argument), so a summary is reproducible from the CSV alone.
The intervals are benchmarks.common's (scipy.stats), shared with the other
benchmarks.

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
from typing import Hashable, Mapping, Sequence

import numpy as np

from benchmarks.common import RESAMPLES, bootstrap_interval, wilson

__all__ = ["wilson", "bootstrap_interval", "paired_ratios", "describe_ratios", "RatioSummary", "Z95", "RESAMPLES"]

#: Two-sided 95 % standard normal quantile (scipy.stats.norm.ppf(0.975)).
Z95 = 1.959963984540054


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
    # Sorted: the intervals are a function of the sample, not of the order
    # its flights happened to finish in.
    x = sorted(float(v) for v in ratios if v is not None and math.isfinite(v))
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
