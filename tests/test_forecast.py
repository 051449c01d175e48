"""The forecast planners may read (planning/forecast.py, sim/sensing/forecast.py): the tracked movers, in cells."""

from __future__ import annotations

import numpy as np
import pytest

from planning.api import Planner
from planning.forecast import Forecast
from planning.grid import Grid
from planning.search import AStarPlanner, astar
from sim.flight import Mission
from worlds import load


def _one(centre=(5.0, 2.0), velocity=(0.0, 1.0), radius=1.0, pos_std=0.0, vel_std=0.0) -> Forecast:
    return Forecast(0.0, np.array([centre]), np.array([velocity]), np.array([radius]), np.array([pos_std]),
                    np.array([vel_std]))


def test_discs_move_at_constant_velocity_and_grow_with_their_uncertainty():
    f = _one(pos_std=0.5, vel_std=0.2)
    centres, radii = f.discs(tick=0.5, steps=4, z=2.0)
    assert centres.shape == (5, 1, 2) and np.allclose(centres[:, 0, 1], [2.0, 2.5, 3.0, 3.5, 4.0])
    assert radii[0, 0] == pytest.approx(1.0 + 2 * 0.5)
    assert radii[4, 0] == pytest.approx(1.0 + 2 * np.hypot(0.5, 0.2 * 2.0))
    unsafe = f.unsafe(Grid(np.zeros((10, 10), bool)), tick=0.5, steps=4, z=0.0)
    assert unsafe[0, 5, 2] and not unsafe[0, 5, 4] and unsafe[4, 5, 4] and not unsafe[4, 5, 2]
    assert len(Forecast.empty()) == 0 and Forecast.empty().discs(1.0, 3)[0].shape == (4, 0, 2)


@pytest.mark.parametrize("kw, needle", [
    (dict(radius=-1.0), "radii must not be negative"),
    (dict(velocity=(np.nan, 0.0)), "velocities must be a finite array"),
])
def test_a_bad_forecast_is_refused(kw, needle):
    with pytest.raises(ValueError, match=needle):
        _one(**kw)
    with pytest.raises(ValueError, match="tick > 0"):
        _one().discs(0.0, 3)
    with pytest.raises(ValueError, match="cruise must be a positive speed"):
        Forecast.empty(cruise=0.0)


class _Recorder(AStarPlanner):
    """A* that reads the forecast and keeps each one it was handed."""

    name = "forecast-recorder"
    reads_forecast = True

    def __init__(self, seed=0, **params):
        super().__init__(seed, **params)
        self.seen: list[Forecast] = []

    def _iterate(self):
        self.seen.append(self.forecast)
        return astar(self.grid, self.start, self.goal)[0]


def test_a_planner_that_reads_the_forecast_gets_the_trucks_and_one_that_does_not_gets_none():
    spec = load("convoy")
    with Mission(spec, planner=_Recorder(seed=1), seed=5, dropout=0.1) as m:
        res, log = m.run(max_time=12.0)
        seen = m.planner.seen
    assert len(seen) == len(log.replans) and all(isinstance(f, Forecast) for f in seen)
    moving = [f for f in seen if len(f)]
    assert moving, "no truck was forecast in 12 s of the convoy"
    speeds = np.concatenate([np.hypot(*f.velocities.T) for f in moving[-5:]]) * spec.cell_size
    trucks = [mv.path.speed for mv in m.spec.movers]
    assert speeds.max() <= 2.0 * max(trucks) and speeds.max() >= 0.3 * min(trucks)  # trucks' speeds, m/s
    assert all((f.radii > 0).all() for f in moving)
    with Mission(spec, planner="astar", seed=5, dropout=0.1) as m:
        m.run(max_time=3.0)
        assert m.planner.forecast is None and not type(m.planner).reads_forecast


def test_reads_forecast_is_a_declared_fact_of_every_planner():
    from planning.api import PLANNERS, planner_class

    assert Planner.reads_forecast is False and Planner.plans_in_time is False
    readers = {n for n in PLANNERS if planner_class(n).reads_forecast}
    assert readers == {"sipp", "space-time-astar"}  # the planners that plan in time, and only they
