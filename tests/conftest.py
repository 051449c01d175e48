"""Shared fixtures: MovingAI map loading and small random problems."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planning.changes import random_grid
from planning.grid import Grid

DATA = Path(__file__).parent / "data"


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
