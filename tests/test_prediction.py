import math

import numpy as np
import pytest

from sim.sensing.prediction import MotionInflator, disk


def blob(shape, centre, radius):
    r, c = np.indices(shape)
    return (r - centre[0]) ** 2 + (c - centre[1]) ** 2 <= radius**2


def test_a_moving_blob_is_grown_by_its_speed_times_the_horizon():
    shape = (60, 60)
    seen = np.ones(shape, bool)
    inf = MotionInflator(cell_size=1.0, horizon=1.0, max_speed=10.0)
    assert not inf.update(blob(shape, (30, 20), 3), seen, 0.0).any()  # first scan: nothing to compare
    extra = inf.update(blob(shape, (30, 22), 3), seen, 0.5)  # 2 cells in 0.5 s: 4 m/s
    assert inf.speeds and max(inf.speeds) == pytest.approx(4.0, abs=2.1)
    # Grown ahead of the blob by at least the distance covered in the horizon.
    assert extra[30, 22 + 3 + 3]
    assert not extra[30, 22 + 3 + 8]


def test_static_obstacles_are_never_grown():
    shape = (40, 40)
    seen = np.ones(shape, bool)
    wall = np.zeros(shape, bool)
    wall[10:30, 20] = True
    inf = MotionInflator(1.0, 1.0, max_speed=5.0)
    for t in (0.0, 0.5, 1.0):
        assert not inf.update(wall, seen, t).any()


def test_a_popup_is_not_mistaken_for_a_fast_mover():
    shape = (40, 40)
    seen = np.ones(shape, bool)
    wall = np.zeros(shape, bool)
    wall[0, :] = True
    inf = MotionInflator(1.0, 1.0, max_speed=5.0)
    inf.update(wall, seen, 0.0)
    extra = inf.update(wall | blob(shape, (30, 20), 3), seen, 0.5)
    assert not extra.any() and inf.speeds == [0.0]


def test_cells_not_seen_twice_are_left_alone():
    shape = (30, 30)
    seen = np.zeros(shape, bool)
    seen[:, :15] = True
    inf = MotionInflator(1.0, 1.0, max_speed=5.0)
    inf.update(np.zeros(shape, bool), seen, 0.0)
    new = blob(shape, (15, 20), 2)  # outside the area seen both times
    assert not inf.update(new, np.ones(shape, bool), 0.5).any()


def test_bad_parameters():
    with pytest.raises(ValueError, match="cell_size"):
        MotionInflator(0.0, 1.0, max_speed=5.0)
    assert disk(2).sum() == 13


def _full_map_extra(inflator, raw, prev, seen, prev_seen, dt):
    """The inflator's cells computed by dilating each group over the whole map (the reference)."""
    from scipy import ndimage

    from sim.sensing.prediction import _EIGHT, disk

    extra = np.zeros(raw.shape, dtype=bool)
    new = raw & ~prev & seen & prev_seen
    if not new.any():
        return extra
    labels, n = ndimage.label(new, structure=_EIGHT)
    dist = ndimage.distance_transform_edt(~prev) if prev.any() else None
    fronts = np.atleast_1d(ndimage.maximum(dist, labels, np.arange(1, n + 1)) if dist is not None else np.full(n, np.inf))
    reach = inflator.max_speed * dt / inflator.cell_size + 1.0
    for i, front in enumerate(fronts, start=1):
        if front > reach:
            continue
        speed = min(float(front) * inflator.cell_size / dt, inflator.max_speed)
        grow = math.ceil(speed * inflator.horizon / inflator.cell_size)
        if grow > 0:
            extra |= ndimage.binary_dilation(labels == i, structure=disk(grow))
    return extra


@pytest.mark.parametrize("seed", [5, 8_191, 123_456_789])
def test_dilating_in_each_groups_window_equals_dilating_the_whole_map(seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):
        shape = (int(rng.integers(5, 60)), int(rng.integers(5, 60)))
        inf = MotionInflator(cell_size=float(rng.uniform(0.5, 2.0)), horizon=float(rng.uniform(0.2, 3.0)),
                             max_speed=float(rng.uniform(1.0, 30.0)))
        prev = rng.random(shape) < rng.uniform(0.0, 0.2)
        raw = prev.copy()
        raw |= np.roll(prev, int(rng.integers(-2, 3)), axis=int(rng.integers(0, 2))) & (rng.random(shape) < 0.8)
        seen, prev_seen = rng.random(shape) < 0.95, rng.random(shape) < 0.95
        inf.update(prev, prev_seen, 0.0)
        got = inf.update(raw, seen, 0.5)
        np.testing.assert_array_equal(got, _full_map_extra(inf, raw, prev, seen, prev_seen, 0.5))
