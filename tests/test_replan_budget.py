"""The per-replan time budget: iterations stop early when it is spent, and the log says so."""

from __future__ import annotations

import math

import pytest

from sim.flight import Mission
from sim.run import main
from worlds import load


def _fly(budget, seed):
    with Mission(load("static"), seed=seed, replan_budget=budget) as m:
        result, log = m.run(max_time=6.0)
        return m.iterations, result, log


@pytest.mark.parametrize("seed", [2917, 660_013])
def test_a_spent_budget_stops_every_replan_after_its_first_iteration(seed):
    iterations, result, log = _fly(1e-9, seed)
    assert iterations > 1
    planned = [r for r in log.replans if r.iterations > 0]
    assert planned and all(r.iterations == 1 and r.cut for r in planned)
    assert result.cut == len(planned)
    assert "cut short by the budget" in result.summary()


@pytest.mark.parametrize("seed", [2917, 660_013])
def test_without_a_budget_every_iteration_runs_and_nothing_is_cut(seed):
    iterations, result, log = _fly(None, seed)
    planned = [r for r in log.replans if r.iterations > 0]
    assert planned and all(r.iterations == iterations and not r.cut for r in planned)
    assert result.cut == 0


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, True, "0.1"])
def test_a_bad_budget_is_refused(bad):
    with pytest.raises(ValueError, match="replan_budget"):
        Mission(load("static"), replan_budget=bad)


@pytest.mark.parametrize("text", ["0", "-2", "nan", "inf", "61", "soon"])
def test_the_cli_refuses_a_bad_budget_in_one_line(text, capsys, tmp_path):
    assert main(["--world", "static", "--no-video", "--log", str(tmp_path / "l.json"), "--replan-budget", text]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--replan-budget" in err[0]
    assert not (tmp_path / "l.json").exists()
