"""The crossing map: cells a tracked front passes while the vehicle would be there."""

import math

import numpy as np
import pytest

from sim.sensing.crossing import CrossingMap
from worlds.tuning import CrossingTuning

CELL = 1.0


def corridor(rows=40, cols=40):
    """A free map; the vehicle at cell (5, 20) (x = 20.5, y = 5.5 m), flying north."""
    return np.zeros((rows, cols), dtype=bool), (5, 20)


def front(x, y, vx, vy, n=1):
    """``n`` copies of one front seen now (age 0)."""
    return np.tile([[x, y]], (n, 1)).astype(float), np.tile([[vx, vy]], (n, 1)).astype(float), np.zeros(n)


def test_a_front_crossing_ahead_when_the_vehicle_gets_there_closes_the_crossing():
    occ, start = corridor()
    cmap = CrossingMap((0.0, 0.0), CELL, speed=5.0, radius=1.5, tuning=CrossingTuning(window=1.0, lookahead=4.0))
    # The vehicle reaches row 15 (10 m north) in 2 s; a front 10 m east of that
    # cell, heading west at 5 m/s, is there at 2 s too.
    blocked = cmap.blocked(occ, start, *front(30.5, 15.5, -5.0, 0.0))
    assert blocked[15, 20]
    assert not blocked[start]
    # The cells the vehicle reaches long before the front (near the start) stay open.
    assert not blocked[15, 28]
    assert not blocked[8, 20]


def test_a_front_that_passes_long_before_or_after_the_vehicle_blocks_nothing_there():
    occ, start = corridor()
    cmap = CrossingMap((0.0, 0.0), CELL, speed=5.0, radius=1.5, tuning=CrossingTuning(window=0.5, lookahead=4.0))
    # The front needs 4 s to reach column 20 on row 15; the vehicle 2 s.
    late = cmap.blocked(occ, start, *front(40.5, 15.5, -5.0, 0.0))
    assert not late[15, 20]
    # Already past: moving away east from column 20.
    gone = cmap.blocked(occ, start, *front(25.5, 15.5, 5.0, 0.0))
    assert not gone[15, 20]


def test_a_slower_front_chasing_from_behind_leaves_the_street_ahead_open():
    occ, start = corridor()
    cmap = CrossingMap((0.0, 0.0), CELL, speed=5.0, radius=1.5, tuning=CrossingTuning(window=1.0, lookahead=4.0))
    # 5 m behind the vehicle, heading north at 3 m/s: it reaches every cell
    # ahead more than the window after the vehicle.
    occ, start = np.zeros((40, 40), dtype=bool), (8, 20)
    blocked = cmap.blocked(occ, start, *front(20.5, 3.5, 0.0, 3.0))
    assert not blocked[start[0] + 1:, 20].any()
    # But the cells behind the vehicle that it reaches first are closed.
    assert blocked[5, 20]
    # As fast as the vehicle, 3 m behind: it closes the street ahead too.
    assert cmap.blocked(occ, start, *front(20.5, 5.5, 0.0, 5.0))[start[0] + 3, 20]


def test_a_front_slower_than_min_speed_is_left_to_the_motion_inflation():
    occ, start = corridor()
    cmap = CrossingMap((0.0, 0.0), CELL, speed=5.0, radius=1.5, tuning=CrossingTuning(min_speed=0.5))
    assert not cmap.blocked(occ, start, *front(20.5, 10.5, 0.2, 0.0)).any()
    empty = np.zeros((0, 2))
    assert not cmap.blocked(occ, start, empty, empty, np.zeros(0)).any()


def test_arrival_follows_the_way_round_obstacles():
    # A wall between the vehicle and a cell just beyond it: the way round is
    # long, so the front that would meet a straight-line arrival meets nothing.
    occ, start = corridor()
    occ[10, 5:36] = True
    cmap = CrossingMap((0.0, 0.0), CELL, speed=5.0, radius=1.5, tuning=CrossingTuning(window=0.5, lookahead=4.0))
    # Straight north 7 m: 1.4 s; round the wall's end about 3.4 s.
    pts, vel, age = front(30.5, 12.5, -7.0, 0.0)  # at column 20 after ~1.4 s
    blocked = cmap.blocked(occ, start, pts, vel, age)
    assert not blocked[12, 20]
    occ[10, :] = False
    assert cmap.blocked(occ, start, pts, vel, age)[12, 20]


def test_a_front_seen_earlier_is_extrapolated_from_where_it_was_seen():
    occ, start = corridor()
    cmap = CrossingMap((0.0, 0.0), CELL, speed=5.0, radius=1.5, tuning=CrossingTuning(window=1.0, lookahead=4.0))
    now = cmap.blocked(occ, start, *front(30.5, 15.5, -5.0, 0.0))
    pts, vel, _ = front(35.5, 15.5, -5.0, 0.0)  # 1 s ago, 5 m farther east
    np.testing.assert_array_equal(cmap.blocked(occ, start, pts, vel, np.ones(1)), now)


def _reference(cmap, arrive, pts, vel, ages, shape):
    """Cell-by-cell, sampling each front's line finely (the kernel's closed form, checked)."""
    out = np.zeros(shape, dtype=bool)
    rows, cols = np.indices(shape)
    cx, cy = cmap.origin[0] + (cols + 0.5) * cmap.cell, cmap.origin[1] + (rows + 0.5) * cmap.cell
    reached = np.isfinite(arrive)
    arrive = np.where(reached, arrive, 0.0)
    for p, v, a in zip(pts, vel, ages):
        lo = np.maximum(0.0, arrive - cmap.window)
        hi = np.minimum(cmap.lookahead, arrive + cmap.window)
        for s in np.linspace(0.0, 1.0, 801):
            tau = lo + s * (hi - lo)
            x, y = p[0] + v[0] * (a + tau), p[1] + v[1] * (a + tau)
            out |= (hi >= lo) & reached & ((x - cx) ** 2 + (y - cy) ** 2 <= cmap.radius ** 2)
    return out


@pytest.mark.parametrize("seed", [17, 2901, 40417, 655321])
def test_the_kernel_matches_a_sampled_reference_on_random_scenes(seed):
    from planning.grid import Grid
    from planning.search import cost_to_go

    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(8, 30)), int(rng.integers(8, 30)))
    occ = rng.random(shape) < 0.2
    start = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    occ[start] = False
    cmap = CrossingMap((-3.0, 2.0), 0.7, speed=float(rng.uniform(1, 6)), radius=float(rng.uniform(0.5, 3)),
                       tuning=CrossingTuning(window=float(rng.uniform(0.2, 2)), lookahead=float(rng.uniform(1, 5)),
                                             min_speed=0.0))
    m = 6
    # Fronts inside, near and outside the grid (the kernel clips its boxes).
    pts = np.column_stack([rng.uniform(-10, 30, m), rng.uniform(-8, 32, m)])
    vel = rng.normal(0, 4, (m, 2))
    ages = rng.uniform(0, 2, m)
    got = cmap.blocked(occ, start, pts, vel, ages)
    arrive = cost_to_go(Grid(occ), start) * (cmap.cell / cmap.speed)
    want = _reference(cmap, arrive, pts, vel, ages, shape)
    want[start] = False
    # The sampled reference can miss a cell the closed form grazes, never the reverse.
    assert not (want & ~got).any()
    assert (got & ~want).sum() <= max(1, int(0.02 * got.sum()))


@pytest.mark.parametrize("bad", [dict(cell=0.0), dict(speed=-1.0), dict(radius=math.nan)])
def test_bad_parameters_are_refused(bad):
    args = dict(cell=1.0, speed=5.0, radius=1.0) | bad
    with pytest.raises(ValueError, match="CrossingMap"):
        CrossingMap((0.0, 0.0), **args)


@pytest.mark.parametrize("bad", [dict(window=math.inf), dict(lookahead="4"), dict(min_speed=-0.1)])
def test_bad_tuning_is_refused_naming_the_key(bad):
    with pytest.raises(ValueError, match=f"CrossingTuning: .*'{next(iter(bad))}'"):
        CrossingTuning(**bad)


# -- closed loop ---------------------------------------------------------------

GATE_SEEDS = [int(s) for s in np.random.default_rng(8101).integers(2000, 2**31 - 1, 8)]


def _fly_gate(seed, crossing=True):
    from pathlib import Path

    from sim.flight import Mission
    from worlds import load

    with Mission(load(Path(__file__).parent / "data" / "worlds" / "gate.toml"), planner="astar", seed=seed) as m:
        if not crossing:
            m.crossing.blocked = lambda occ, *args: np.zeros(occ.shape, dtype=bool)
        result, log = m.run()
        patrol = log.clearance[:, m.scene.names.index("patrol")]
    return result, float(np.nanmin(patrol))


def test_through_the_gate_the_vehicle_keeps_clear_of_the_patrol_it_will_meet():
    # The patrol crosses the street beyond the gate as the vehicle would: the
    # crossing map routes it behind the patrol, not into the layer's evasion.
    for seed in GATE_SEEDS:
        result, patrol = _fly_gate(seed)
        assert result.arrived and result.min_clearance > 0, (seed, result.reason)
        assert patrol > 3.0, (seed, patrol)
    # Without the map the same flights come closer: the test can fail.
    assert min(_fly_gate(seed, crossing=False)[1] for seed in GATE_SEEDS) < 3.0


@pytest.mark.parametrize("seed", GATE_SEEDS[:3])
def test_with_no_short_way_past_a_crossing_the_vehicle_goes_through_behind_it(seed):
    from pathlib import Path

    from sim.flight import Mission
    from worlds import load

    with Mission(load(Path(__file__).parent / "data" / "worlds" / "gate_lorry.toml"), planner="astar", seed=seed) as m:
        result, log = m.run()
        lorry = log.clearance[:, m.scene.names.index("lorry")]
    assert result.arrived and result.min_clearance > 0, result.reason
    # Through the gate behind the lorry (it slows short of the gate for it),
    # not round the wall's east end, and not by evading it.
    assert log.position[:, 0].max() < 25.0
    assert np.nanmin(lorry) > 1.0
    assert result.evades == 0 and result.reversals == 0
