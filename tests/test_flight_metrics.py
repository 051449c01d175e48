"""Route and plan reversals of a flown trajectory (sim/flight/metrics.py)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.flight.metrics import evading_samples, route_reversals

DT = 0.05  # s


def flown(*legs: tuple[tuple[float, float], float]) -> np.ndarray:
    """(k, 2) positions: each leg a velocity (m/s) held for a duration (s), from the origin."""
    v = np.concatenate([np.tile(np.asarray(vel, dtype=float), (int(round(sec / DT)), 1)) for vel, sec in legs])
    return np.vstack([np.zeros(2), np.cumsum(v * DT, axis=0)])


def test_a_u_turn_is_a_reversal_and_a_corner_is_not():
    assert route_reversals(flown(((4, 0), 6), ((-4, 0), 6)), DT) == 1
    assert route_reversals(flown(((4, 0), 6), ((0, 4), 6)), DT) == 0  # 90 degrees
    assert route_reversals(flown(((4, 0), 6), ((-4, 0), 6), ((4, 0), 6)), DT) == 2
    # Turns closer than the merge time count once; dithering below min_speed not at all.
    assert route_reversals(flown(((4, 0), 3), ((-4, 0), 2), ((4, 0), 3)), DT) == 1
    assert route_reversals(flown(((0.2, 0), 3), ((-0.2, 0), 3), ((0.2, 0), 3)), DT) == 0
    assert route_reversals(np.zeros((3, 2)), DT) == 0


def test_a_retreat_flown_under_the_safety_layer_is_not_a_plan_reversal():
    # East, a retreat west while evading (6-12 s), then east again (the
    # return: a second turn), then a U-turn of the plan at 20 s.
    p = flown(((4, 0), 6), ((-4, 0), 6), ((4, 0), 8), ((-4, 0), 6))
    t = np.arange(len(p)) * DT
    evading = evading_samples(t, [[6.0, 12.0]])
    assert evading.sum() == pytest.approx(6.0 / DT, abs=2)
    assert route_reversals(p, DT) == 3
    assert route_reversals(p, DT, exclude=evading) == 1
    assert route_reversals(p, DT, exclude=np.ones(len(p), dtype=bool)) == 0
    with pytest.raises(ValueError, match="one flag per position"):
        route_reversals(p, DT, exclude=evading[:-1])


def test_an_evasion_still_open_runs_to_the_last_sample():
    t = np.arange(0.0, 2.0, 0.5)
    assert evading_samples(t, [[1.0, None]]).tolist() == [False, False, True, True]
    assert evading_samples(t, []).tolist() == [False] * 4
