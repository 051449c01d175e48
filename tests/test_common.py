"""benchmarks.common: one map per seed everywhere, intervals that respect a positive quantity."""

import io
import math

import numpy as np
import pytest

from benchmarks import colony_ablation, common, diffusion_sweep, iteration_time, paper, sweep_summary
from benchmarks.progress import Progress
from benchmarks.sweep_runs import parse_scenario, scenario_map

SEEDS = [int(s) for s in np.random.default_rng(91_443).integers(1_000, 2**31 - 1, size=3)]


@pytest.mark.parametrize("seed", SEEDS)
def test_seed_s_is_the_same_map_in_every_benchmark(seed):
    n = 16
    ref = common.seeded_map(n, seed)
    assert paper.paper_map(n, seed) == ref
    assert iteration_time.problem(n, seed)[0] == ref
    assert scenario_map(parse_scenario(f"grid:{n}x{n}:0.25"), seed) == ref
    seq, _ = colony_ablation.dynamic_problem(n, seed, 3)
    assert seq[0] == ref
    assert [g for g, _ in common.seeded_changes(ref, seed, 3)] == seq
    assert common.seeded_map(n, seed + 1) != ref  # a seed is a map, not a constant


def test_diffusion_sweep_reads_the_seeds_map():
    # C = 0 is ACO; the static gap is a function of the seed's map only.
    a = diffusion_sweep.static_gap(12, 0.0, SEEDS[0], 3)
    assert a == diffusion_sweep.static_gap(12, 0.0, SEEDS[0], 3) and a >= 0.0


def _skewed_positive(rng, n):
    # A few large values among small ones: a t interval of the mean goes below 0 here.
    return np.concatenate([rng.uniform(0.001, 0.01, n - 1), [rng.uniform(5.0, 50.0)]])


@pytest.mark.parametrize("seed", SEEDS)
def test_a_positive_quantity_never_gets_a_negative_bound(seed):
    rng = np.random.default_rng(seed)
    for n in (2, 3, 5, 8):
        x = _skewed_positive(rng, n)
        assert x.mean() - 2.0 * x.std(ddof=1) / math.sqrt(n) < 0  # what a t interval would print
        for lo in (common.mean_interval(x)[1], sweep_summary.mean_interval(list(x))[1], paper.mean_ci(x)[1],
                   common.bootstrap_interval(x, "median")[1]):
            assert lo >= x.min() > 0


def test_mean_interval_contains_the_mean_and_is_reproducible():
    x = np.random.default_rng(SEEDS[1]).lognormal(0.0, 1.0, 40)
    m, lo, hi = common.mean_interval(x)
    assert lo < m < hi and m == pytest.approx(x.mean())
    assert common.mean_interval(x) == (m, lo, hi)
    assert common.mean_interval(x, seed=5) != (m, lo, hi)
    assert common.mean_interval([1.0, math.inf, math.nan])[0] == 1.0
    assert all(math.isnan(v) for v in common.mean_interval([]))
    with pytest.raises(ValueError, match="confidence"):
        common.mean_interval(x, confidence=1.5)


def test_wilson_stays_in_the_unit_interval():
    for n in (1, 7, 100):
        for k in range(n + 1):
            p, lo, hi = common.wilson(k, n)
            assert 0.0 <= lo <= p <= hi <= 1.0
    assert common.wilson(100, 100)[1] == pytest.approx(0.963, abs=5e-4)  # the README's arena rows


def test_gap_is_zero_at_the_optimum_and_inf_without_a_path():
    assert common.gap_pct(2.0 + 1e-14, 2.0) == 0.0
    assert common.gap_pct(3.0, 2.0) == pytest.approx(50.0)
    assert common.gap_pct(math.inf, 2.0) == math.inf


def _square(x):
    return x * x


def test_run_tasks_keeps_the_order_and_checks_jobs():
    assert common.run_tasks([(_square, (i,)) for i in range(5)], 1, "t") == [0, 1, 4, 9, 16]
    with pytest.raises(ValueError, match="jobs"):
        common.run_tasks([], 0, "t")


def test_the_paper_table_is_written_once():
    assert paper.PAPER_TABLE1 is common.PAPER_TABLE1
    assert common.PAPER_TABLE1["pdaco"][1] == 24.3


def test_progress_bar_is_tqdm_and_keeps_its_label():
    buf = io.StringIO()
    with Progress(4, "sweep", stream=buf, min_interval=0.0) as bar:
        bar.update(3)
        bar.label = "sweep 1 failed"
        bar.update()
        assert bar.done == 4 and bar.label == "sweep 1 failed" and bar.stream is buf
    assert "4/4" in buf.getvalue() and "sweep 1 failed" in buf.getvalue()
    with pytest.raises(ValueError):
        Progress(-1)
