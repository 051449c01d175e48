"""Every registered planner through the same checks, as OMPL's TestPlanner does.

Parametrised over :func:`planning.api.registered` (the project's planners and
any installed through the entry point) and the planner from outside the
project in tests/data/ext_planners/mymod.py, so a new planner is checked by
registering it, with no test to write: a valid path on random grids, never
shorter than A*, the same answer from the same seed, and a valid path after
a change of grid and after a change of start.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from planning._params import Param
from planning.api import PANELS, PLANNERS, Planner, make_planner, planner_class, registered
from planning.changes import random_grid
from planning.grid import Grid, is_valid_path
from planning.search import astar

EXT = Path(__file__).resolve().parent / "data" / "ext_planners"
sys.path.insert(0, str(EXT))  # where "mymod:MyPlanner" comes from, as PYTHONPATH would give it

NAMES = sorted(registered()) + ["mymod:MyPlanner"]
#: Map seeds drawn from a wide range (each a different map).
SEEDS = (48_213_907, 1_902_771_455, 3_377_004_161)
SIZE, DENSITY = 14, 0.25
GOAL = (SIZE - 1, SIZE - 1)
#: Iterations an iterative planner gets per problem (enough for each to find a path on 14 x 14).
ITERATIONS = 40


def _grid(seed: int) -> Grid:
    return random_grid(SIZE, SIZE, DENSITY, np.random.default_rng(seed), protected=[(0, 0), GOAL], solvable=True)


def _iterations(name: str) -> int:
    return 1 if planner_class(name).one_shot else ITERATIONS


def _run(planner: Planner, n: int, grid: Grid | None = None, start=None) -> list[float]:
    """n iterations, the first handed ``grid``/``start``; the lengths they return."""
    out = [planner.iterate(grid, start)]
    out += [planner.iterate() for _ in range(n - 1)]
    return out


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("seed", SEEDS)
def test_a_valid_path_never_shorter_than_astar(name, seed):
    grid = _grid(seed)
    p = make_planner(name, seed=seed)
    p.reset(grid, (0, 0), GOAL)
    _run(p, _iterations(name))
    assert p.best is not None, f"{name} found no path in {_iterations(name)} iterations on map {seed}"
    assert is_valid_path(grid, p.best, (0, 0), GOAL)
    assert p.best_length >= astar(grid, (0, 0), GOAL)[1] - 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_the_same_seed_gives_the_same_answers(name):
    grid, new = _grid(SEEDS[0]), _grid(SEEDS[1])
    runs = []
    for _ in range(2):
        p = make_planner(name, seed=911_382_117)
        p.reset(grid, (0, 0), GOAL)
        lengths = _run(p, _iterations(name)) + _run(p, _iterations(name), grid=new)
        runs.append((lengths, None if p.best is None else p.best.tolist()))
    assert runs[0] == runs[1]


@pytest.mark.parametrize("name", NAMES)
def test_a_change_of_grid_gives_a_valid_path_on_the_new_grid(name):
    old, new = _grid(SEEDS[1]), _grid(SEEDS[2])
    p = make_planner(name, seed=2_044_897_263)
    p.reset(old, (0, 0), GOAL)
    _run(p, _iterations(name))
    _run(p, _iterations(name), grid=new)
    assert p.period_iteration == _iterations(name)  # the change began a new period
    assert p.best is not None and is_valid_path(new, p.best, (0, 0), GOAL)
    assert p.best_length >= astar(new, (0, 0), GOAL)[1] - 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_a_change_of_start_gives_a_path_from_the_new_start(name):
    grid = _grid(SEEDS[2])
    free = np.argwhere(~grid.occupied)
    # A free cell the goal can be reached from, away from the old start.
    start = next(tuple(int(x) for x in c) for c in free[len(free) // 3:]
                 if np.isfinite(astar(grid, tuple(c), GOAL)[1]))
    p = make_planner(name, seed=1_570_224_981)
    p.reset(grid, (0, 0), GOAL)
    _run(p, _iterations(name))
    _run(p, _iterations(name), start=start)
    assert p.start == start
    assert p.best is not None and is_valid_path(grid, p.best, start, GOAL)
    assert p.best_length >= astar(grid, start, GOAL)[1] - 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_the_declared_facts_are_complete_and_consistent(name):
    cls = planner_class(name)
    assert cls.name and cls.label and cls.panel in PANELS
    assert isinstance(cls.one_shot, bool)
    assert all(isinstance(p, Param) for p in cls.parameters)
    names = [p.name for p in cls.parameters]
    assert len(set(names)) == len(names)
    assert cls.period_param is None or cls.period_param in names
    # Every declared default is what the planner takes when given nothing,
    # and giving the defaults explicitly builds the same planner.
    built = make_planner(name, seed=0)
    assert set(built.params) == set(names)
    explicit = make_planner(name, seed=0, **{p.name: p.default for p in cls.parameters})
    assert explicit.params == built.params
    # --help-planner prints every parameter.
    text = cls.describe()
    assert all(f"{n}:" in text for n in names)
    # A parameter the planner does not declare is refused, naming the known ones.
    with pytest.raises(ValueError, match="unknown parameter 'no_such_parameter'"):
        make_planner(name, seed=0, no_such_parameter=1)


def test_the_project_planners_have_distinct_labels_and_colours():
    classes = [planner_class(n) for n in PLANNERS]
    labels = [c.label for c in classes]
    colours = [c.colour for c in classes]
    assert len(set(labels)) == len(labels)
    assert all(colours) and len(set(colours)) == len(colours)
