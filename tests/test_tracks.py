"""The body tracks (sim/sensing/tracks.py) and their Kalman filter (sim/sensing/kalman.py), on plain grids."""

from __future__ import annotations

import numpy as np
import pytest

from sim.sensing import kalman
from sim.sensing.tracks import BodyTracker
from worlds.tuning import TrackTuning

SHAPE = (40, 60)
PERIOD = 0.5  # s between scans


def _scan(blocks, shape=SHAPE):
    """(raw, seen): the cells of each (row0, col0, rows, cols) block occupied, everything observed."""
    raw = np.zeros(shape, dtype=bool)
    for r0, c0, h, w in blocks:
        r0, c0 = int(np.floor(r0)), int(np.floor(c0))
        raw[max(r0, 0):max(r0 + h, 0), max(c0, 0):max(c0 + w, 0)] = True
    return raw, np.ones(shape, dtype=bool)


def test_the_filter_with_no_process_noise_and_a_diffuse_prior_is_the_least_squares_line():
    rng = np.random.default_rng(4)
    t = np.arange(12) * 0.5
    truth = np.stack([3.0 + 1.7 * t, -2.0 - 0.6 * t], axis=1)
    z = truth + rng.normal(0.0, 0.4, truth.shape)
    x = np.zeros((1, 4))
    p = np.eye(4)[None] * 1e10
    for k in range(len(t)):
        if k:
            x, p = kalman.predict(x, p, t[k] - t[k - 1], 0.0)
        x, p = kalman.update(x, p, z[k][None], 0.4)
    for axis in range(2):
        slope, intercept = np.polyfit(t, z[:, axis], 1)
        assert x[0, axis] == pytest.approx(intercept + slope * t[-1], abs=1e-6)
        assert x[0, 2 + axis] == pytest.approx(slope, abs=1e-6)
    # The velocity's variance is the least-squares slope's: sigma^2 / sum (t - mean t)^2.
    assert p[0, 2, 2] == pytest.approx(0.4 ** 2 / np.sum((t - t.mean()) ** 2), rel=1e-6)


def test_the_covariance_stays_symmetric_and_positive_definite():
    x = np.zeros((3, 4))
    p = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()
    for _ in range(50):
        x, p = kalman.predict(x, p, 0.5, 2.0)
        x, p = kalman.update(x, p, np.ones((3, 2)), 0.5)
    assert np.allclose(p, np.transpose(p, (0, 2, 1)))
    assert (np.linalg.eigvalsh(p) > 0).all()


def test_a_prediction_backwards_in_time_is_refused():
    with pytest.raises(ValueError, match="forward in time"):
        kalman.predict(np.zeros((1, 4)), np.eye(4)[None], -0.1, 1.0)


def test_a_moving_block_is_one_confirmed_mover_with_its_velocity_and_a_building_is_none():
    tracker = BodyTracker((0.0, 0.0), 1.0)
    building = (30, 40, 5, 6)  # never seen free: never a body
    for k in range(16):
        t = k * PERIOD
        block = (10 + 0.8 * t, 5 + 2.0 * t, 4, 4)  # 2 m/s east, 0.8 m/s north (cells are 1 m)
        tracker.update(*_scan([block, building]), t)
    assert len(tracker) == 1 and tracker.movers.all()
    vx, vy = tracker.states[0, 2:]
    # The block moves by whole cells (0.8 m/s north is a cell every 2.5 scans): the filter's few
    # seconds of memory see that staircase, not the straight line.
    assert vx == pytest.approx(2.0, abs=0.4) and vy == pytest.approx(0.8, abs=0.4)
    raw, _ = _scan([block])
    assert (tracker.moving_cells == raw).all()  # the block's cells, not the building's
    pts = tracker.threats.points
    assert len(pts) == raw.sum() and np.allclose(tracker.threats.velocities, tracker.states[0, 2:])
    assert not tracker.over_bound


def test_two_blocks_passing_each_other_keep_their_tracks():
    tracker = BodyTracker((0.0, 0.0), 1.0)
    ids = None
    for k in range(20):
        t = k * PERIOD
        east = (8, 5 + 2.0 * t, 3, 3)
        west = (14, 45 - 2.0 * t, 3, 3)  # a lane three cells north: never merged
        tracker.update(*_scan([east, west]), t)
        if k == 5:
            ids = {int(i): np.sign(tracker.states[j, 2]) for j, i in enumerate(tracker.ids)}
    assert len(tracker) == 2
    for j, i in enumerate(tracker.ids):
        assert ids[int(i)] == np.sign(tracker.states[j, 2]) != 0  # each id keeps its direction


def test_a_track_unseen_for_longer_than_lost_is_dropped():
    tune = TrackTuning(lost=1.0)
    tracker = BodyTracker((0.0, 0.0), 1.0, tune)
    for k in range(8):
        tracker.update(*_scan([(10, 5 + 2.0 * k * PERIOD, 3, 3)]), k * PERIOD)
    assert len(tracker) == 1
    seen = 7 * PERIOD
    for t in (seen + 0.5, seen + 1.0):
        tracker.update(*_scan([]), t)
        assert len(tracker) == 1 and tracker.misses[0] >= 1  # coasting
    tracker.update(*_scan([]), seen + 1.25)
    assert len(tracker) == 0


@pytest.mark.parametrize("speed, broken", [(3.0, False), (8.0, True)])
def test_a_track_faster_than_the_bound_is_recorded_as_breaking_it(speed, broken):
    tune = TrackTuning(speed_bound=5.0)
    tracker = BodyTracker((0.0, 0.0), 1.0, tune)
    for k in range(12):
        t = k * 0.25
        tracker.update(*_scan([(10, 2 + speed * t, 3, 3)]), t)
    assert bool(tracker.over_bound) is broken
    assert tracker.fastest == pytest.approx(speed, abs=1.0)
    if broken:
        t_broke, tid, seen_speed = tracker.over_bound[0]
        assert seen_speed > tune.speed_bound and tid == int(tracker.ids[0])


def test_scans_out_of_time_order_are_refused():
    tracker = BodyTracker((0.0, 0.0), 1.0)
    tracker.update(*_scan([]), 1.0)
    with pytest.raises(ValueError, match="time order"):
        tracker.update(*_scan([]), 0.5)


def test_bad_tuning_is_refused_where_it_enters():
    with pytest.raises(ValueError, match="speed_bound"):
        TrackTuning(speed_bound=-1.0)
    with pytest.raises(ValueError):
        BodyTracker((0.0, 0.0), 0.0)
