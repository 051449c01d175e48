"""benchmarks.arena_stats: Wilson intervals, bootstrap intervals, paired ratios."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.arena_stats import Z95, bootstrap_interval, describe_ratios, paired_ratios, wilson


def test_wilson_matches_the_textbook_values():
    # Newcombe (1998), table I: 81/263 -> 0.2553 to 0.3662; 0/10 -> 0 to 0.2775.
    p, lo, hi = wilson(81, 263)
    assert p == pytest.approx(81 / 263)
    assert (lo, hi) == pytest.approx((0.2553, 0.3662), abs=5e-5)
    assert wilson(0, 10) == pytest.approx((0.0, 0.0, 0.2775), abs=5e-5)
    assert wilson(10, 10) == pytest.approx((1.0, 0.7225, 1.0), abs=5e-5)


def test_wilson_bounds_at_the_ends_and_in_between():
    assert wilson(0, 100)[1] == 0.0 and 0.03 < wilson(0, 100)[2] < 0.04
    assert wilson(100, 100)[2] == 1.0
    for n in (1, 2, 7, 50, 1000):
        for k in range(0, n + 1, max(1, n // 7)):
            p, lo, hi = wilson(k, n)
            assert 0.0 <= lo <= p <= hi <= 1.0
            assert hi > lo
    # Wider at lower confidence is wrong; narrower it must be.
    assert np.diff(wilson(5, 20, 0.8)[1:]) < np.diff(wilson(5, 20)[1:])
    assert Z95 == pytest.approx(1.959963984540054)


def test_wilson_refuses_bad_counts_and_is_nan_without_trials():
    assert all(math.isnan(v) for v in wilson(0, 0))
    for k, n in ((3, 2), (-1, 5), (1.5, 3), (True, 3)):
        with pytest.raises(ValueError, match="wilson"):
            wilson(k, n)
    with pytest.raises(ValueError, match="confidence"):
        wilson(1, 2, confidence=1.0)


def test_bootstrap_interval_contains_the_estimate_and_stays_in_the_sample_range():
    # Positive ratios with one far outlier: the normal interval of their mean
    # (mean -/+ 1.96 sd / sqrt(n)) goes below zero.
    x = np.array([0.9, 1.0, 1.05, 1.1, 1.2, 40.0])
    for stat in ("median", "mean"):
        est, lo, hi = bootstrap_interval(x, stat)
        assert lo <= est <= hi
        assert x.min() <= lo and hi <= x.max()
        assert lo > 0
    assert x.mean() - Z95 * x.std(ddof=1) / math.sqrt(len(x)) < 0  # what the bootstrap avoids


def test_bootstrap_interval_is_reproducible_and_narrows_with_more_data():
    rng = np.random.default_rng(2)
    small, large = rng.normal(1.0, 0.1, 20), rng.normal(1.0, 0.1, 2000)
    assert bootstrap_interval(small, seed=3) == bootstrap_interval(small, seed=3)
    # The same values in another order (rows as the workers finished them): the same interval.
    assert bootstrap_interval(small, "mean", seed=3) == bootstrap_interval(small[::-1], "mean", seed=3)
    # (A median of resamples takes few values; the mean shows the seed.)
    assert bootstrap_interval(small, "mean", seed=3) != bootstrap_interval(small, "mean", seed=4)
    w_small = np.diff(bootstrap_interval(small)[1:])[0]
    w_large = np.diff(bootstrap_interval(large)[1:])[0]
    assert w_large < w_small / 3
    # For a large normal sample the bootstrap interval of the mean is the t-interval.
    m, lo, hi = bootstrap_interval(large, "mean")
    half = Z95 * large.std(ddof=1) / math.sqrt(len(large))
    assert m == pytest.approx(large.mean())
    assert (lo, hi) == pytest.approx((m - half, m + half), abs=0.1 * half)


def test_bootstrap_interval_degenerate_samples():
    assert all(math.isnan(v) for v in bootstrap_interval([]))
    assert all(math.isnan(v) for v in bootstrap_interval([math.nan, math.inf]))
    est, lo, hi = bootstrap_interval([2.0, math.nan])
    assert est == 2.0 and math.isnan(lo) and math.isnan(hi)
    assert bootstrap_interval([1.5] * 5) == (1.5, 1.5, 1.5)
    with pytest.raises(ValueError, match="statistic"):
        bootstrap_interval([1.0, 2.0], "mode")


def test_paired_ratios_pair_by_key_and_skip_what_cannot_be_paired():
    values = {("w", 1): 12.0, ("w", 2): 30.0, ("w", 3): 9.0, ("w", 4): math.nan, ("w", 5): 5.0}
    ref = {("w", 1): 10.0, ("w", 2): 20.0, ("w", 4): 10.0, ("w", 5): 0.0, ("w", 6): 3.0}
    r = paired_ratios(values, ref)
    assert r == {("w", 1): pytest.approx(1.2), ("w", 2): pytest.approx(1.5)}


def test_describe_ratios():
    s = describe_ratios([1.0, 1.1, 1.2, 1.3, 2.0])
    assert s.n == 5
    assert s.median == pytest.approx(1.2)
    assert (s.q1, s.q3) == pytest.approx((1.1, 1.3))
    assert s.mean == pytest.approx(1.32)
    assert 1.0 <= s.median_low <= s.median <= s.median_high <= 2.0
    assert 1.0 <= s.mean_low <= s.mean <= s.mean_high <= 2.0
    assert describe_ratios([]).n == 0 and math.isnan(describe_ratios([]).median)
    with pytest.raises(ValueError, match="positive"):
        describe_ratios([1.0, -0.5])


def test_describe_ratios_does_not_depend_on_the_order_of_the_sample():
    # The arena's rows come in the order flights finish: the summary of one
    # set of flights must not change with it.
    x = list(np.random.default_rng(20261215).lognormal(0.0, 0.1, 60))
    shuffled = list(np.random.default_rng(7).permutation(x))
    assert describe_ratios(x) == describe_ratios(shuffled)
