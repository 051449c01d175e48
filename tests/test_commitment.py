"""Plan commitment: a still-valid plan stays unless a clearly shorter one appears."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.flight import Mission
from worlds import load

DATA = Path(__file__).parent / "data" / "worlds"
SEEDS = [int(s) for s in np.random.default_rng(7001).integers(2000, 2**31 - 1, 6)]


@pytest.mark.parametrize("planner", ["pdaco", "aco"])
@pytest.mark.parametrize("seed", SEEDS[:3])
def test_two_equal_corridors_the_vehicle_does_not_reverse(planner, seed):
    with Mission(load(DATA / "corridors.toml"), planner=planner, seed=seed) as m:
        result, log = m.run()
    assert result.arrived, result.reason
    assert result.reversals == 0
    # Once beside the block it stays in one corridor.
    beside = (log.position[:, 0] > 9.0) & (log.position[:, 0] < 31.0)
    side = np.sign(log.position[beside, 1] - 12.5)
    assert len(side) and (np.all(side > 0) or np.all(side < 0))
    decisions = {r.decision for r in log.replans}
    assert "kept" in decisions and result.kept >= result.switched


def test_a_zero_margin_still_keeps_an_equal_plan():
    from dataclasses import replace

    spec = load(DATA / "corridors.toml")
    spec = replace(spec, planner=replace(spec.planner, switch_margin=0.0))
    with Mission(spec, planner="astar", seed=SEEDS[3]) as m:
        result, log = m.run()
    assert result.arrived and result.reversals == 0
    assert result.switched == 0  # an equally long new path is not shorter
