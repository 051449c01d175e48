import numpy as np
import pytest

from sim.prediction import MotionInflator, disk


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
    inf = MotionInflator(1.0, 1.0)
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
    inf = MotionInflator(1.0, 1.0)
    inf.update(np.zeros(shape, bool), seen, 0.0)
    new = blob(shape, (15, 20), 2)  # outside the area seen both times
    assert not inf.update(new, np.ones(shape, bool), 0.5).any()


def test_bad_parameters():
    with pytest.raises(ValueError, match="cell_size"):
        MotionInflator(0.0, 1.0)
    assert disk(2).sum() == 13
