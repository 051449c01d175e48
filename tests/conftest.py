"""Shared fixtures and helpers: MovingAI maps, small random problems, planners iterated until
they hold a path, and the checks of a closed-loop flight's safe arrival."""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest

from planning.changes import random_grid
from planning.grid import Grid

DATA = Path(__file__).parent / "data"


# The tests that Ctrl-C a child process need SIGINT not ignored in it. A suite started in the
# background of a non-interactive shell (``make test &``) starts with SIGINT ignored (POSIX), and
# an ignored signal stays ignored across exec: the child would fly on and exit 0. A handler is
# not inherited, so the children start with the default and Python's own Ctrl-C.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def iterate_until_found(planner, at_least: int, cap: int, check=None) -> int:
    """Iterate ``planner`` at least ``at_least`` times and on until it holds a path, at most
    ``cap`` times; ``check(length)`` sees every iteration's length. Returns the iterations run."""
    for i in range(1, cap + 1):
        length = planner.iterate()
        if check is not None:
            check(length)
        if i >= at_least and planner.best is not None:
            return i
    return cap


def load_movingai_map(path: Path) -> Grid:
    """Read a MovingAI ``.map``: '.', 'G' and 'S' passable, anything else blocked."""
    lines = path.read_text().splitlines()
    height = int(lines[1].split()[1])
    rows = lines[4 : 4 + height]
    return Grid(np.array([[ch not in ".GS" for ch in row] for row in rows]))


def load_scenarios(path: Path) -> list[tuple[tuple[int, int], tuple[int, int], float]]:
    """(start, goal, optimal length) per scenario, cells as (row, col)."""
    out = []
    for line in path.read_text().splitlines()[1:]:
        if line.strip():
            f = line.split("\t")
            sx, sy, gx, gy = map(int, f[4:8])
            out.append(((sy, sx), (gy, gx), float(f[8])))
    return out


@pytest.fixture(scope="session")
def arena() -> Grid:
    return load_movingai_map(DATA / "arena.map")


@pytest.fixture(scope="session")
def arena_scenarios():
    return load_scenarios(DATA / "arena.map.scen")


@pytest.fixture
def grid20() -> Grid:
    rng = np.random.default_rng(7)
    return random_grid(20, 20, 0.25, rng, protected=[(0, 0), (19, 19)], solvable=True)


# -- closed-loop flights -------------------------------------------------------

def counted_clearance(log) -> np.ndarray:
    """The logged clearances, with each ambush (a radar switching on around the
    vehicle) masked from its start until the vehicle is first clear of it."""
    c = log.clearance.astype(float).copy()
    for t, name, _ in log.ambushes:
        j = log.names.index(name)
        k = int(np.searchsorted(log.t, t - 0.01))  # logged times are rounded to 1e-4 s
        clear = np.flatnonzero(c[k:, j] > 0)
        end = k + (clear[0] if len(clear) else len(c) - k)
        c[k:end, j] = np.inf
    return c


def assert_safe_arrival(result, log) -> None:
    """The flight arrived and never touched anything (ambushes masked), as its result and its log say."""
    assert result.arrived, result.reason
    assert result.flight_time == pytest.approx(float(log.t[-1]))  # the books and the log agree
    assert np.isfinite(log.clearance).any()
    c = counted_clearance(log)
    assert float(c.min()) > 0.0, f"touched {log.names[int(np.argmin(c.min(axis=0)))]}"
    assert result.min_clearance > 0.0
    assert result.min_clearance == pytest.approx(float(c.min()), abs=1e-5)
