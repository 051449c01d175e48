"""The ray-cast sensor against an exact rasterization of the geometry."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pybullet as p
import pytest

import worlds
from planning.grid import Grid
from sim.world.scene import Scene
from sim.world.frame import GridFrame, cell_to_world, world_to_cell
from sim.sensing.sensor import Sensor
from worlds.spec import SensorSpec, loads

HEAD = """
[world]
extent = [{w}, {h}]
cell_size = {cell}
altitude = [2.0, 6.0]
start = [0.3, 0.3]
goal = [{gx}, {gy}]
[sensor]
range = {rng}
samples = 3
margin = 0.0
"""


def _world_text(boxes=(), disks_sphere=(), disks_cyl=(), w=30.0, h=30.0, cell=1.0, rng=100.0, extra=""):
    out = [HEAD.format(w=w, h=h, cell=cell, gx=w - 0.3, gy=h - 0.3, rng=rng)]
    for i, (x0, y0, x1, y1) in enumerate(boxes):
        out.append(f"[[box]]\nname='b{i}'\ncenter=[{(x0 + x1) / 2!r}, {(y0 + y1) / 2!r}]\n"
                   f"size=[{x1 - x0!r}, {y1 - y0!r}]\nheight=10.0\n")
    for i, (x, y, r) in enumerate(disks_sphere):
        out.append(f"[[missile]]\nname='m{i}'\nradius={r!r}\nspeed=0.001\npath=[[{x!r}, {y!r}], [{x + 0.01!r}, {y!r}]]\n")
    for i, (x, y, r) in enumerate(disks_cyl):
        out.append(f"[[radar]]\nname='r{i}'\nposition=[{x!r}, {y!r}]\nradius={r!r}\n")
    return "\n".join(out) + extra


def _random_geometry(seed: int, w=30.0, cell=1.0):
    g = np.random.default_rng(seed)
    lo, hi = 3.0, w - 3.0
    boxes = []
    for _ in range(8):
        sx, sy = g.uniform(0.8, 5.0, 2) * cell
        x0, y0 = g.uniform(lo, hi - sx), g.uniform(lo, hi - sy)
        boxes.append((float(x0), float(y0), float(x0 + sx), float(y0 + sy)))
    spheres = [(float(g.uniform(lo + 3, hi - 3)), float(g.uniform(lo + 3, hi - 3)), float(g.uniform(0.7, 2.5) * cell))
               for _ in range(4)]
    cyls = [(float(g.uniform(lo + 3, hi - 3)), float(g.uniform(lo + 3, hi - 3)), float(g.uniform(0.7, 2.5) * cell))
            for _ in range(4)]
    return boxes, spheres, cyls


def _cell_rects(frame: GridFrame):
    rows, cols = frame.shape
    x0 = frame.origin[0] + np.arange(cols) * frame.cell
    y0 = frame.origin[1] + np.arange(rows) * frame.cell
    X0, Y0 = np.meshgrid(x0, y0)
    return X0, Y0, X0 + frame.cell, Y0 + frame.cell


def _exact(frame: GridFrame, boxes, disks, third: float):
    """Per cell: (any overlap, overlap containing a square wider than ``third``, distance to geometry).

    Distances in metres from the cell's square to the nearest geometry.
    """
    X0, Y0, X1, Y1 = _cell_rects(frame)
    anyo = np.zeros(X0.shape, dtype=bool)
    big = np.zeros_like(anyo)
    dist = np.full(X0.shape, np.inf)
    for (bx0, by0, bx1, by1) in boxes:
        ox = np.minimum(X1, bx1) - np.maximum(X0, bx0)
        oy = np.minimum(Y1, by1) - np.maximum(Y0, by0)
        anyo |= (ox > 1e-9) & (oy > 1e-9)
        big |= (ox > third) & (oy > third)
        dist = np.minimum(dist, np.hypot(np.maximum(-ox, 0), np.maximum(-oy, 0)))
    u = np.linspace(0.0, 1.0, 11)
    for (cx, cy, r) in disks:
        dx = np.maximum.reduce([X0 - cx, np.zeros_like(X0), cx - X1])
        dy = np.maximum.reduce([Y0 - cy, np.zeros_like(Y0), cy - Y1])
        d = np.hypot(dx, dy)
        anyo |= d < r - 1e-9
        dist = np.minimum(dist, np.maximum(d - r, 0.0))
        # Does some square of side `third` fit inside both the cell and the disk?
        s = third
        for a in u:
            for b in u:
                qx = X0 + s / 2 + a * (frame.cell - s)
                qy = Y0 + s / 2 + b * (frame.cell - s)
                far = np.hypot(np.abs(qx - cx) + s / 2, np.abs(qy - cy) + s / 2)  # farthest corner
                big |= far < r
    return anyo, big, dist


@pytest.mark.parametrize("seed, cell", [(1, 1.0), (2, 1.0), (3, 0.5)])
def test_scan_matches_exact_rasterization(seed, cell):
    w = 30.0 if cell == 1.0 else 15.0
    boxes, spheres, cyls = _random_geometry(seed, w=w, cell=cell)
    spec = loads(_world_text(boxes, spheres, cyls, w=w, h=w, cell=cell))
    frame = GridFrame.from_spec(spec)
    third = cell / 3 + 0.02 * cell  # "more than a third", with room for Bullet's tolerance
    anyo, big, dist = _exact(frame, boxes, spheres + cyls, third)
    assert big.sum() > 50
    with Scene(spec) as scene:
        raw = Sensor(scene, inflation=0.0).scan_full().occupied
        # Before inflation: no substantially overlapped cell is free ...
        assert not (big & ~raw).any(), np.argwhere(big & ~raw)
        # ... and at most 2 % of the free cells read occupied.
        assert (raw & ~anyo).sum() <= 0.02 * (~anyo).sum()
        # The same with a ray at every sample (no broadphase shortcut).
        np.testing.assert_array_equal(Sensor(scene, inflation=0.0, exact_boxes=False).scan_full().occupied, raw)
        # After inflation by one sub-cell spacing no overlapped cell is free,
        # and no cell farther than the inflation (plus Bullet's margin) is blocked.
        infl = cell / 3
        s = Sensor(scene, inflation=infl)
        occ = s.scan_full().occupied
        assert not (anyo & ~occ).any(), np.argwhere(anyo & ~occ)
        assert (dist[occ] <= infl + 0.05 * cell).all()
        np.testing.assert_array_equal(s.raw, raw)


def test_default_inflation_blocks_every_touched_cell_on_the_battlefield():
    spec = worlds.load("battlefield")
    frame = GridFrame.from_spec(spec)
    with Scene(spec) as scene:
        scene.update(0.0)
        s = Sensor(scene)
        occ = s.scan_full().occupied
        boxes = [b.bounds for b in spec.boxes if b.height > spec.altitude[0]]
        from sim.world import threats

        disks = [tuple(threats.KINDS["missile"].pose(m, spec, 0.0)[:2]) + (m.radius,) for m in spec.missiles]
        anyo, _, dist = _exact(frame, boxes, disks, 0.5)
        assert not (anyo & ~occ).any()
        assert (dist[occ] <= s.inflation + 0.05).all()
        assert not occ[s.world_to_cell(spec.start)] and not occ[s.world_to_cell(spec.goal)]


#: A missile flying east along y = 10 at 2 m/s, from x = 8 (t = 0) to 32 (t = 12).
MISSILE_M = """
[[missile]]
name = "m"
radius = 1.5
speed = 2.0
path = [[8.0, 10.0], [32.0, 10.0]]
mode = "pingpong"
"""


def _missile_world(radar: str = """
[[radar]]
name = "pop"
position = [20.0, 4.0]
radius = 2.0
appear = 3.0
disappear = 6.0
""", boxes=()):
    return loads(_world_text(boxes=boxes, w=40.0, h=20.0, extra=MISSILE_M + radar))


def test_moving_missile_cells_move_and_radar_pops():
    spec = _missile_world()
    with Scene(spec) as scene:
        s = Sensor(scene, inflation=0.0)
        centres = []
        for t in (0.0, 5.0):
            scene.update(t)
            g = s.scan_full()
            cells = np.argwhere(g.occupied & (np.arange(g.rows)[:, None] >= 6))  # the missile's rows
            centres.append(s.cell_to_world(cells).mean(axis=0))
        np.testing.assert_allclose(centres[1] - centres[0], [10.0, 0.0], atol=0.2)
        radar_cell = s.world_to_cell((20.0, 4.0))
        for t, up in ((2.9, False), (3.0, True), (5.9, True), (6.0, False)):
            scene.update(t)
            assert s.scan((20.0, 10.0)).occupied[radar_cell] == up


def test_only_cells_in_range_are_observed():
    spec = _missile_world()
    with Scene(spec) as scene:
        s = Sensor(scene, sensor=SensorSpec(range=6.0), inflation=0.0)
        far = s.world_to_cell((8.0, 10.0))  # the missile at t = 0
        g = s.scan((30.0, 10.0))
        assert not g.occupied[far] and not s.observed[far]  # unknown counts as free
        centres = s.cell_to_world(np.argwhere(s.last_observed))
        assert (np.hypot(*(centres - [30.0, 10.0]).T) <= 6.0).all()
        assert s.last_observed.sum() == pytest.approx(math.pi * 36, rel=0.1)
        assert s.scan((8.0, 10.0)).occupied[far]
        scene.update(5.0)  # the missile moved 10 m east, to (18, 10)
        new = s.world_to_cell((18.0, 10.0))
        g = s.scan((30.0, 10.0))
        assert g.occupied[far] and not g.occupied[new]  # both out of range: the last observed state
        g = s.scan((6.0, 10.0))
        assert not g.occupied[far] and not g.occupied[new]  # old place seen empty, new one not yet seen
        assert s.scan((18.0, 10.0)).occupied[new]


def test_dropout_keeps_previous_values():
    boxes, spheres, cyls = _random_geometry(5)
    spec = loads(_world_text(boxes, spheres, cyls))
    with Scene(spec) as scene:
        truth = Sensor(scene).scan_full().occupied
        s = Sensor(scene, dropout=0.5, rng=1)
        first = s.scan_full().occupied
        assert (first <= truth).all() and first.sum() < truth.sum()  # nothing invented, some unseen
        for _ in range(12):
            g = s.scan_full()
        np.testing.assert_array_equal(g.occupied, truth)
        # With everything known, dropped rays change nothing.
        np.testing.assert_array_equal(s.scan_full().occupied, truth)
        # Same seed, same scans.
        a, b = Sensor(scene, dropout=0.3, rng=7), Sensor(scene, dropout=0.3, rng=7)
        np.testing.assert_array_equal(a.scan_full().occupied, b.scan_full().occupied)


def test_vehicle_body_is_not_sensed():
    spec = _missile_world()
    with Scene(spec) as scene:
        c = scene.client
        before = Sensor(scene).scan_full().occupied
        col = c.createCollisionShape(p.GEOM_SPHERE, radius=0.25)
        c.createMultiBody(1.0, col, basePosition=[4.0, 4.0, 4.0])
        np.testing.assert_array_equal(Sensor(scene).scan_full().occupied, before)


def test_static_world_is_the_paper_grid():
    spec = worlds.load("static")
    with Scene(spec) as scene:
        s = Sensor(scene)
        g = s.scan_full()
        np.testing.assert_array_equal(g.occupied, s.raw)  # inflation stays inside the cells
        assert 0.24 <= g.occupied.mean() <= 0.26
        assert s.world_to_cell(spec.start) == (0, 0) and s.world_to_cell(spec.goal) == (19, 19)
        assert isinstance(g, Grid) and g.is_free((0, 0)) and g.is_free((19, 19))


def test_bare_client_needs_spec():
    spec = worlds.load("static")
    with Scene(spec) as scene:
        with pytest.raises(ValueError, match="needs the WorldSpec"):
            Sensor(scene.client)
        s = Sensor(scene.client, spec)
        np.testing.assert_array_equal(s.scan_full().occupied, Sensor(scene).scan_full().occupied)


# -- cells <-> metres ---------------------------------------------------------
def test_frame_round_trip_and_convention():
    f = GridFrame((10.0, -5.0), 0.5, (6, 8))
    cells = np.argwhere(np.ones(f.shape, dtype=bool))
    xy = cell_to_world(f, cells)
    assert xy.shape == (48, 2)
    np.testing.assert_array_equal(world_to_cell(f, xy), cells)
    np.testing.assert_allclose(f.cell_to_world((0, 0)), [10.25, -4.75])
    np.testing.assert_allclose(f.cell_to_world((1, 2)), [11.25, -4.25])  # row follows y, col follows x
    assert f.world_to_cell((10.0, -5.0)) == (0, 0)
    assert f.world_to_cell((14.0, -2.0, 3.0)) == (5, 7)  # the far corner belongs to the last cell
    g = np.random.default_rng(0)
    pts = np.column_stack([g.uniform(10, 14, 200), g.uniform(-5, -2, 200)])
    back = f.cell_to_world(f.world_to_cell(pts))
    assert (np.abs(back - pts) <= 0.25 + 1e-12).all()
    with pytest.raises(ValueError, match="outside the grid"):
        f.world_to_cell((9.9, 0.0))
    assert f.world_to_cell((9.0, 100.0), clip=True) == (5, 0)
    assert f.extent == (10.0, 14.0, -5.0, -2.0)
    with pytest.raises(ValueError, match="shape"):
        f.cell_to_world([1, 2, 3])


def test_sensor_mapping_matches_spec():
    spec = dataclasses.replace(worlds.load("battlefield"))
    f = GridFrame.from_spec(spec)
    assert f.shape == (100, 100) and f.cell == 1.0
    assert f.world_to_cell(spec.start) == (4, 4)


def test_benchmark_cli(capsys, tmp_path):
    from benchmarks.sensor import main

    assert main(["--world", "nowhere"]) == 2
    assert "no shipped world named 'nowhere'" in capsys.readouterr().err
    out = tmp_path / "scan.png"
    assert main(["--world", "static", "--repeats", "1", "--out", str(out)]) == 0
    assert out.exists() and "full grid" in capsys.readouterr().out


@pytest.mark.parametrize("samples", [1, 2, 3, 5])
@pytest.mark.parametrize("inflation", [0.0, 0.3, 0.7, 1.6])
def test_inflation_kernel_equals_numpys_level_by_level_rasterization(samples, inflation):
    spec = loads(_world_text(w=24.0, h=17.0, cell=1.0).replace("samples = 3", f"samples = {samples}"))
    rng = np.random.default_rng(int(1e6 * inflation) + 31 * samples + 7)
    with Scene(spec) as scene:
        sensor = Sensor(scene, inflation=inflation)
        rows, cols = sensor.frame.shape
        for _ in range(12):
            sensor.fine[:] = rng.random(sensor.fine.shape) < rng.uniform(0.002, 0.05)
            r0, c0 = int(rng.integers(0, rows)), int(rng.integers(0, cols))
            window = (r0, int(rng.integers(r0 + 1, rows + 1)), c0, int(rng.integers(c0 + 1, cols + 1)))
            if not sensor._levels:
                continue
            want = sensor._rasterize_numpy(window)
            sensor._rasterize(window)
            p = sensor._pad_cells
            ur0, uc0 = max(0, window[0] - p), max(0, window[2] - p)
            got = sensor.occupied[ur0:ur0 + want.shape[0], uc0:uc0 + want.shape[1]]
            np.testing.assert_array_equal(got, want)


def test_a_missile_inside_a_radar_cylinder_shows_in_the_opaque_view():
    # A radar's cylinder is a detection volume, not an object: the sensor
    # reports it in raw (the planner avoids it) and sees the missile inside it
    # in raw_opaque (the threat tracker's view), where the cylinder is not.
    spec = _missile_world(radar="""
[[radar]]
name = "zone"
position = [20.0, 10.0]
radius = 6.0
""", boxes=[(2.0, 2.0, 6.0, 6.0)])
    with Scene(spec) as scene:
        s = Sensor(scene, inflation=0.0)
        scene.update(6.0)  # the missile at x = 20, in the cylinder's middle
        s.scan_full()
        radar = s.world_to_cell((20.0, 15.0))
        missile = s.world_to_cell((20.0, 10.0))
        building = s.world_to_cell((4.0, 4.0))
        assert s.raw[radar] and s.raw[missile] and s.raw[building]
        assert s.raw_opaque[missile] and s.raw_opaque[building] and not s.raw_opaque[radar]
        assert np.all(s.raw_opaque <= s.raw)
        scene.update(12.0)  # out of the cylinder at x = 32: the opaque view follows it there
        s.scan_full()
        assert s.raw_opaque[s.world_to_cell((32.0, 10.0))] and not s.raw_opaque[missile] and s.raw[missile]


def test_without_transparent_bodies_the_opaque_view_is_raw():
    spec = _missile_world()  # a missile and a radar
    with Scene(spec) as scene:
        assert Sensor(scene).raw_opaque is not Sensor(scene).raw
    spec = loads(_world_text(boxes=[(2.0, 2.0, 6.0, 6.0)], disks_sphere=[(15.0, 15.0, 2.0)]))
    with Scene(spec) as scene:
        s = Sensor(scene)
        s.scan_full()
        assert s.raw_opaque is s.raw and s.raw.any()
