"""World files: the shipped worlds load and keep their promises; broken files fail clearly."""

from __future__ import annotations

import dataclasses
import math
from collections import deque

import numpy as np
import pytest

import worlds
from worlds.spec import WorldError, loads, nominal_position

BASE = """
[world]
name = "t"
extent = [20.0, 10.0]
cell_size = 1.0
altitude = [2.0, 6.0]
start = [1.5, 1.5]
goal = [18.5, 8.5]

[[box]]
name = "b"
center = [10.0, 5.0]
size = [2.0, 2.0]
height = 10.0

[[missile]]
name = "m"
radius = 1.0
speed = 1.0
path = [[5.0, 8.0], [15.0, 8.0]]

[[radar]]
name = "r"
position = [15.0, 3.0]
radius = 1.5
appear = 2.0
"""


def test_base_loads():
    w = loads(BASE, "base.toml")
    assert w.shape == (10, 20)
    assert w.vehicle.altitude == 4.0 and w.missiles[0].altitude == 4.0
    assert w.radars[0].disappear == math.inf
    assert w.inflation == pytest.approx(0.5)


# (description, edit of BASE as (old, new) or a whole text, substrings the message must hold)
BROKEN = [
    ("syntax", ("[world]", "[world"), ["TOML syntax error", "line"]),
    ("unknown table", ("[[box]]", "[[boxes]]"), ["unknown table or key 'boxes'", "did you mean 'box'"]),
    ("unknown key", ("cell_size = 1.0", "cell = 1.0"), ["[world]", "unknown key 'cell'", "cell_size"]),
    ("number type", ("cell_size = 1.0", 'cell_size = "1"'), ["'cell_size' must be a number"]),
    ("bool as number", ("cell_size = 1.0", "cell_size = true"), ["'cell_size' must be a number"]),
    ("zero cell", ("cell_size = 1.0", "cell_size = 0.0"), ["'cell_size' must be positive"]),
    ("extent length", ("extent = [20.0, 10.0]", "extent = [20.0]"), ["'extent' must be a list of 2 numbers"]),
    ("extent negative", ("extent = [20.0, 10.0]", "extent = [20.0, -10.0]"), ["'extent' must hold positive"]),
    ("extent not whole", ("extent = [20.0, 10.0]", "extent = [20.5, 10.0]"), ["whole number of cells"]),
    ("band order", ("altitude = [2.0, 6.0]", "altitude = [6.0, 2.0]"), ["'altitude'", "low <= high"]),
    ("band at ground", ("altitude = [2.0, 6.0]", "altitude = [0.0, 6.0]"), ["0 < z_min < z_max"]),
    ("start outside", ("start = [1.5, 1.5]", "start = [-1.0, 1.5]"), ["'start' (-1, 1.5) is outside the extent"]),
    ("goal outside", ("goal = [18.5, 8.5]", "goal = [18.5, 12.0]"), ["'goal' (18.5, 12) is outside the extent"]),
    ("start in box", ("start = [1.5, 1.5]", "start = [10.0, 5.5]"), ["'start'", "inside box 'b'"]),
    ("goal in missile", ("goal = [18.5, 8.5]", "goal = [5.5, 8.0]"), ["'goal'", "inside missile 'm'"]),
    ("one point path", ("path = [[5.0, 8.0], [15.0, 8.0]]", "path = [[5.0, 8.0]]"),
     ["[[missile]] #1 'm'", "'path' needs at least two points, got 1"]),
    ("path point outside", ("path = [[5.0, 8.0], [15.0, 8.0]]", "path = [[5.0, 8.0], [25.0, 8.0]]"),
     ["'path point 2' (25, 8) is outside"]),
    ("bad mode", ("speed = 1.0\n", 'speed = 1.0\nmode = "circle"\n'), ["'mode' must be one of loop, pingpong"]),
    ("negative radius", ("radius = 1.0\n", "radius = -1.0\n"), ["[[missile]] #1 'm'", "'radius' must be positive"]),
    ("missing speed", ("speed = 1.0\n", ""), ["missing required key 'speed'"]),
    ("zero box size", ("size = [2.0, 2.0]", "size = [0.0, 2.0]"), ["[[box]] #1 'b'", "'size' must hold positive"]),
    ("radar window", ("appear = 2.0", "appear = 2.0\ndisappear = 1.0"), ["'disappear' 1 must be later than 'appear' 2"]),
    ("radar typo", ("appear = 2.0", "apear = 2.0"), ["[[radar]] #1 'r'", "unknown key 'apear'", "did you mean 'appear'"]),
    ("dropout", None, ["[sensor]", "'dropout' must be below 1"]),
    ("samples type", None, ["[sensor]", "'samples' must be an integer"]),
    ("cruise too fast", None, ["[vehicle]", "'cruise_speed' 9 exceeds 'max_speed' 8"]),
    ("duplicate name", ('name = "r"', 'name = "b"'), ["name 'b' is used twice"]),
    ("field impossible", None, ["[[radar_field]] #1", "could not place 5 radars"]),
    ("missing world", "[[box]]\nname='x'\ncenter=[1.0,1.0]\nsize=[1.0,1.0]\nheight=1.0\n", ["missing the [world] table"]),
    ("seed type", None, ["[mission]", "'seed' must be an integer"]),
    ("params type", None, ["[planner]", "'params' must be a table"]),
    ("missile above band", ("speed = 1.0\n", "speed = 1.0\naltitude = 9.0\n"), ["'altitude' 9 must lie in the flight band"]),
]
EXTRA = {
    "dropout": "\n[sensor]\ndropout = 1.5\n",
    "samples type": "\n[sensor]\nsamples = 2.5\n",
    "cruise too fast": "\n[vehicle]\ncruise_speed = 9.0\n",
    "field impossible": "\n[[radar_field]]\ncount = 5\nradius = [1.0, 2.0]\nappear = [0.0, 5.0]\nkeep_clear = 50.0\n",
    "seed type": "\n[mission]\nseed = true\n",
    "params type": "\n[planner]\nparams = 3\n",
    "blank planner": "\n[planner]\nname = \"  \"\n",
}


@pytest.mark.parametrize("label, edit, needles", BROKEN, ids=[b[0] for b in BROKEN])
def test_broken_files_give_one_clear_error(tmp_path, label, edit, needles):
    if isinstance(edit, str):
        text = edit
    elif edit is None:
        text = BASE + EXTRA[label]
    else:
        assert edit[0] in BASE, edit
        text = BASE.replace(edit[0], edit[1], 1)
    path = tmp_path / f"{label.replace(' ', '_')}.toml"
    path.write_text(text)
    with pytest.raises(WorldError) as e:
        worlds.load(path)
    msg = str(e.value)
    assert str(path) in msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"
    assert "\n" not in msg.strip()


def test_at_least_twenty_broken_files():
    assert len(BROKEN) >= 20


def test_missing_and_misspelt_world_names(tmp_path):
    with pytest.raises(WorldError, match="did you mean 'battlefield'"):
        worlds.load("battlefeld")
    with pytest.raises(WorldError, match="not found"):
        worlds.load(tmp_path / "nothing.toml")


def test_shipped_worlds_load():
    assert {"battlefield", "static", "convoy", "popup"} <= set(worlds.available())
    for name in worlds.available():
        w = worlds.load(name)
        assert w.name == name
        assert w.vehicle.radius == 0.25
        assert w.mission.time_limit > 0


def _reachable(occ: np.ndarray, start, goal) -> bool:
    from planning.grid import Grid

    g = Grid(occ)
    if g.occupied[start] or g.occupied[goal]:
        return False
    seen = np.zeros(g.shape, dtype=bool)
    seen[start] = True
    q = deque([start])
    while q:
        c = q.popleft()
        if c == goal:
            return True
        for nb, _ in g.neighbours(c):
            if not seen[nb]:
                seen[nb] = True
                q.append(nb)
    return False


def test_battlefield_promises():
    w = worlds.load("battlefield")
    assert w.shape == (100, 100) and w.cell_size == 1.0
    assert len(w.boxes) >= 20 and len(w.missiles) >= 2 and len(w.radars) >= 2
    assert all(1.0 <= m.path.speed <= 3.0 for m in w.missiles)
    for r in w.radars:
        for p in (w.start, w.goal):
            assert math.dist(r.position, p) - r.radius >= 10.0
        assert r.appear > 0  # they pop up during the flight
        # Not on top of the vehicle's likely (straight-line) position when it appears.
        pos = nominal_position(w.start, w.goal, w.vehicle.cruise_speed, r.appear)
        assert math.dist(pos, r.position) - r.radius > 3.0
    # Some radar sits on the straight start-goal line.
    s, g = np.array(w.start), np.array(w.goal)
    u = (g - s) / np.linalg.norm(g - s)

    def off_line(p):
        d = np.array(p) - s
        return abs(d[0] * u[1] - d[1] * u[0])

    assert any(off_line(r.position) < r.radius for r in w.radars)


def test_battlefield_corridors_at_least_4m():
    """Buildings alone leave the goal reachable for a 4 m wide body."""
    from sim.world.scene import Scene
    from sim.sensing.sensor import Sensor

    w = worlds.load("battlefield")
    w = dataclasses.replace(w, missiles=(), radars=())
    with Scene(w) as scene:
        sensor = Sensor(scene, inflation=1.9)  # 2 x 1.9 m plus the cell rounding ~ 4 m
        sensor.scan_full()
        assert _reachable(sensor.occupied, sensor.world_to_cell(w.start), sensor.world_to_cell(w.goal))


def test_popup_field_expands_deterministically():
    a, b = worlds.load("popup"), worlds.load("popup")
    assert a.radars == b.radars and len(a.radars) == 30
    assert len({r.appear for r in a.radars}) == 30
    for r in a.radars:
        assert r.name.startswith("popup_")
        assert 2.0 <= r.radius <= 4.5 and 0.0 <= r.appear <= 30.0
        assert 4.0 <= r.disappear - r.appear <= 15.0
        for p in (a.start, a.goal):
            assert math.dist(r.position, p) - r.radius >= 10.0
        pos = nominal_position(a.start, a.goal, a.vehicle.cruise_speed, r.appear)
        assert math.dist(pos, r.position) - r.radius >= 3.0
    # Another seed gives another field.
    text = (worlds.spec.world_dir() / "popup.toml").read_text().replace("seed = 11", "seed = 12")
    assert loads(text).radars != a.radars


def test_convoy_movers_and_static_density():
    c = worlds.load("convoy")
    assert len(c.movers) >= 6 and all(m.path.mode == "pingpong" for m in c.movers)
    s = worlds.load("static")
    assert s.shape == (20, 20) and not s.missiles and not s.radars and not s.movers
    area = sum(b.size[0] * b.size[1] for b in s.boxes)
    assert area > 0
