"""sim.video.panel, sim.video.camera and sim.video.render: the map panel, the MP4 recorder on both renderers, bad arguments."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data
import pytest
from pybullet_utils import bullet_client

from sim.video import camera
from sim.video.camera import Renderer
from sim.video.panel import (
    FLOWN_RGB,
    FREE_RGB,
    GOAL_RGB,
    OBSTACLE_RGB,
    PATH_RGB,
    VEHICLE_RGB,
    MapPanel,
    cell_to_pixel,
    compose,
    render_panel,
)
from sim.video.render import Recorder

iio = pytest.importorskip("imageio.v3")

SIZE = (160, 128)  # small view: fast tests; multiples of 16
SHAPE = (20, 20)


def _px(panel: np.ndarray, cell: tuple[float, float], size: int) -> np.ndarray:
    x, y = cell_to_pixel(cell[0], cell[1], SHAPE, size)
    return panel[int(y), int(x)].astype(int)


def _near(a: np.ndarray, rgb: tuple[int, int, int], tol: int = 12) -> bool:
    return bool(np.abs(np.asarray(a, int) - np.asarray(rgb)).max() <= tol)


@pytest.fixture
def occupancy() -> np.ndarray:
    occ = np.zeros(SHAPE, bool)
    occ[5:8, 10:14] = True
    return occ


def _world() -> bullet_client.BulletClient:
    return bullet_client.BulletClient(connection_mode=p.DIRECT)


def _build(c: bullet_client.BulletClient) -> None:
    """A plane, three boxes and a sphere around the origin."""
    c.setAdditionalSearchPath(pybullet_data.getDataPath())
    c.loadURDF("plane.urdf")
    for i, (x, y) in enumerate([(4.0, 0.0), (4.0, 4.0), (-3.0, 3.0)]):
        col = c.createCollisionShape(p.GEOM_BOX, halfExtents=[1.0, 1.0, 2.0])
        vis = c.createVisualShape(p.GEOM_BOX, halfExtents=[1.0, 1.0, 2.0], rgbaColor=[0.3 + 0.2 * i, 0.4, 0.7, 1])
        c.createMultiBody(0, col, vis, [x, y, 2.0])
    col = c.createCollisionShape(p.GEOM_SPHERE, radius=0.5)
    vis = c.createVisualShape(p.GEOM_SPHERE, radius=0.5, rgbaColor=[0.9, 0.2, 0.1, 1])
    c.createMultiBody(0, col, vis, [0.0, 0.0, 2.0])


def _fly(rec: Recorder, n: int, occupancy: np.ndarray) -> None:
    path = np.array([[r, r] for r in range(20)])
    for i in range(n):
        t = i / rec.fps
        pos = np.array([-8.0 + 2.0 * t, -6.0 + 1.0 * t, 2.0])
        rec.frame(
            pos,
            np.array([2.0, 1.0, 0.0]),
            MapPanel(occupancy, path=path[i % 5 :], vehicle=path[i % 5], goal=(19, 19), time=t, replans=i // 5),
            world_center=(0.0, 0.0, 0.0),
            world_extent=20.0,
        )


# -- the panel -------------------------------------------------------------------
def test_panel_draws_obstacles_path_threats_where_expected(occupancy):
    size = 240
    pher = np.full(SHAPE, 1.0)
    pher[15, 2] = 100.0  # one hot cell, far from everything else drawn
    path = np.array([[0, 0], [0, 5], [3, 8]])
    flown = np.array([[18.0, 0.0], [18.0, 6.0]])
    threats = [(12.0, 14.0, 2.0, True), (15.0, 15.0, 1.5, False)]
    panel = render_panel(
        occupancy, pher, path, flown, threats, vehicle=(10.0, 3.0), goal=(19, 19),
        time=3.5, replans=2, status="replanning", size=size,
    )
    assert panel.shape == (size, size, 3) and panel.dtype == np.uint8
    assert _near(_px(panel, (6, 11), size), OBSTACLE_RGB, 2)
    assert _near(_px(panel, (0, 3), size), PATH_RGB, 2)  # on the first leg of the path
    assert _near(_px(panel, (18, 3), size), FLOWN_RGB, 30)
    assert _near(_px(panel, (10, 3), size), VEHICLE_RGB, 2)
    assert _near(_px(panel, (19, 19), size), GOAL_RGB, 2)
    active = _px(panel, (12, 14), size)
    assert active[0] > active[1] + 40 and active[0] > active[2] + 40, f"active threat not red: {active}"
    inactive = _px(panel, (15, 15), size)  # its inside is not filled
    assert _near(inactive, FREE_RGB, 2)
    # The hot cell is much darker than a free cell at the minimum pheromone.
    assert _px(panel, (15, 2), size).sum() < _px(panel, (2, 17), size).sum() - 150
    assert _near(_px(panel, (2, 17), size), FREE_RGB, 2)
    # Text band at the top: dark with some light text pixels.
    band = panel[:8]
    assert band.mean() < 80 and band.max() > 150


def test_panel_row_zero_at_top_and_shape_checks(occupancy):
    occ = np.zeros((10, 30), bool)
    occ[0, 0] = True
    panel = render_panel(occ, size=128)
    x0, y0 = cell_to_pixel(0, 0, occ.shape, 128)
    x1, y1 = cell_to_pixel(9, 29, occ.shape, 128)
    assert y0 < y1 and x0 < x1
    assert _near(panel[int(y0), int(x0)], OBSTACLE_RGB, 2)
    assert _near(panel[int(y1), int(x1)], FREE_RGB, 2)
    with pytest.raises(ValueError, match="pheromone"):
        render_panel(occ, pheromone=np.ones((3, 3)))
    with pytest.raises(ValueError, match=r"\(k, 2\)"):
        render_panel(occ, path=np.zeros((4, 3)))
    with pytest.raises(ValueError, match="occupancy"):
        render_panel(np.zeros(5, bool))
    with pytest.raises(ValueError, match="threat"):
        render_panel(occ, threats=[(1, 2)])


def test_panel_changes_when_the_path_changes(occupancy):
    a = render_panel(occupancy, path=np.array([[0, 0], [19, 0]]), size=128)
    b = render_panel(occupancy, path=np.array([[0, 0], [0, 19]]), size=128)
    assert (a != b).any(axis=2).sum() > 100


def test_compose_puts_panel_on_the_right():
    view = np.full((32, 48, 3), 10, np.uint8)
    panel = np.full((32, 32, 3), 200, np.uint8)
    out = compose(view, panel)
    assert out.shape == (32, 80, 3)
    assert (out[:, :48] == 10).all() and (out[:, 48:] == 200).all()
    with pytest.raises(ValueError, match="same H"):
        compose(view, np.zeros((16, 16, 3), np.uint8))


# -- the recorder ----------------------------------------------------------------
def _read(path: Path) -> np.ndarray:
    return iio.imread(path, plugin="pyav") if importlib.util.find_spec("av") else iio.imread(path)


def test_tiny_recorder_writes_a_readable_nonblank_mp4(tmp_path, occupancy):
    c = _world()
    _build(c)
    out = tmp_path / "sub" / "tiny.mp4"
    n = 12
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # egl=False must not warn
        with Recorder(c, out, fps=24, size=SIZE, camera="chase", egl=False) as rec:
            assert rec.backend == "tiny"
            _fly(rec, n, occupancy)
    c.disconnect()
    frames = _read(out)
    w, h = SIZE
    assert frames.shape == (n, h, w + h, 3)
    assert frames[:, :, :w].std() > 10, "3-D view is blank"
    assert frames[:, :, w:].std() > 10, "map panel is blank"


def test_recorder_closes_the_file_when_the_flight_raises(tmp_path, occupancy):
    c = _world()
    _build(c)
    out = tmp_path / "crash.mp4"
    with pytest.raises(RuntimeError, match="boom"):
        with Recorder(c, out, fps=24, size=SIZE, camera="overview", egl=False) as rec:
            _fly(rec, 5, occupancy)
            raise RuntimeError("boom")
    c.disconnect()
    assert _read(out).shape[0] == 5


def test_killed_process_leaves_a_playable_mp4(tmp_path):
    """ffmpeg finishes the file when a killed Python's pipe closes."""
    out = tmp_path / "killed.mp4"
    code = f"""
import os, numpy as np, pybullet as p
from pybullet_utils import bullet_client
from sim.video.render import Recorder
c = bullet_client.BulletClient(connection_mode=p.DIRECT)
rec = Recorder(c, {str(out)!r}, fps=24, size=(64, 64), egl=False)
for i in range(6):
    rec.frame([0, 0, 1], [1, 0, 0], occupancy=np.eye(8, dtype=bool), time=i / 24)
os._exit(3)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=60)
    assert r.returncode == 3, r.stderr.decode()[-2000:]
    for _ in range(50):  # ffmpeg, in its own process group, may still be writing the index
        try:
            frames = _read(out)
            break
        except Exception:  # noqa: BLE001 - any read failure means "not finished yet"
            import time

            time.sleep(0.1)
    else:
        pytest.fail("the MP4 of a killed process never became readable")
    assert frames.shape[0] == 6


@pytest.mark.skipif(importlib.util.find_spec("eglRenderer") is None, reason="PyBullet's eglRenderer module is not installed")
def test_egl_recorder(tmp_path, occupancy):
    c = _world()
    assert camera.attach_egl(c)  # before the bodies: EGL draws only later bodies
    _build(c)
    out = tmp_path / "egl.mp4"
    with Recorder(c, out, fps=24, size=SIZE, camera="chase", egl=True) as rec:
        assert rec.backend == "egl"
        _fly(rec, 6, occupancy)
    camera.detach_egl(c)
    assert camera._client_key(c) not in camera._EGL_PLUGINS, "plugin not unloaded"
    c.disconnect()
    frames = _read(out)
    w, h = SIZE
    assert frames.shape == (6, h, w + h, 3)
    assert frames[:, :, :w].std() > 10


@pytest.mark.skipif(importlib.util.find_spec("eglRenderer") is None, reason="PyBullet's eglRenderer module is not installed")
def test_egl_renders_the_scene_and_unloads(occupancy):
    c = _world()
    r = Renderer(c, size=SIZE, camera="overview", egl=True)  # loads the plugin into the empty client
    _build(c)
    img = r.render([0, 0, 2], [1, 0, 0], world_center=(0, 0, 0), world_extent=16.0)
    assert img.shape == (SIZE[1], SIZE[0], 3)
    # The red sphere at the centre shows: the bodies were drawn, not just the sky.
    red = (img[:, :, 0].astype(int) - img[:, :, 2]) > 80
    assert red.sum() > 5
    r.close()
    assert camera._client_key(c) not in camera._EGL_PLUGINS
    c.disconnect()


def test_egl_after_bodies_falls_back_with_one_warning():
    c = _world()
    _build(c)
    with pytest.warns(RuntimeWarning, match="TinyRenderer") as rec:
        r = Renderer(c, size=SIZE, egl=None)
    assert len(rec) == 1
    assert r.backend == "tiny"
    if importlib.util.find_spec("eglRenderer") is not None:
        with pytest.raises(RuntimeError, match="attach_egl"):
            Renderer(c, size=SIZE, egl=True)
    r.close()
    c.disconnect()


def test_missing_egl_falls_back(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        camera.importlib.util, "find_spec", lambda name, *a: None if name == "eglRenderer" else real(name, *a)
    )
    c = _world()
    with pytest.warns(RuntimeWarning, match="not installed"):
        r = Renderer(c, size=SIZE)
    assert r.backend == "tiny"
    with pytest.raises(RuntimeError, match="egl=True"):
        Renderer(c, size=SIZE, egl=True)
    c.disconnect()


def test_due_keeps_fps_in_sim_time(tmp_path):
    c = _world()
    with Recorder(c, tmp_path / "d.mp4", fps=24, size=(64, 64), egl=False) as rec:
        dt = 1.0 / 240.0
        hits = sum(rec.due(k * dt) for k in range(240))
    c.disconnect()
    assert hits == 24


# -- bad arguments -----------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fps": 0}, "fps"),
        ({"fps": -5}, "fps"),
        ({"fps": 2.5}, "fps"),
        ({"size": (641, 480)}, "multiples of 16"),
        ({"size": (640, 0)}, "multiples of 16"),
        ({"size": (0, 0)}, "multiples of 16"),
        ({"size": (640,)}, "width, height"),
        ({"camera": "drone"}, "chase, overview"),
        ({"preset": "warp"}, "preset"),
    ],
)
def test_bad_arguments_raise_valueerror(tmp_path, kwargs, match):
    c = _world()
    try:
        with pytest.raises(ValueError, match=match):
            Recorder(c, tmp_path / "x.mp4", egl=False, **kwargs)
        assert not (tmp_path / "x.mp4").exists()
    finally:
        c.disconnect()


def test_bad_frame_arguments(tmp_path, occupancy):
    c = _world()
    with Recorder(c, tmp_path / "f.mp4", size=(64, 64), camera="overview", egl=False) as rec:
        with pytest.raises(ValueError, match="world_extent"):
            rec.frame([0, 0, 1], [0, 0, 0], occupancy=occupancy)
        with pytest.raises(ValueError, match="MapPanel"):
            rec.frame([0, 0, 1], [0, 0, 0], world_center=(0, 0, 0), world_extent=10.0)
        with pytest.raises(ValueError, match=r"\(3,\)"):
            rec.frame([0, 0], [0, 0, 0], occupancy=occupancy, world_center=(0, 0, 0), world_extent=10.0)
    with pytest.raises(RuntimeError, match="closed"):
        rec.frame([0, 0, 1], [0, 0, 0], occupancy=occupancy, world_center=(0, 0, 0), world_extent=10.0)
    with pytest.raises(ValueError, match=".mp4"):
        Recorder(c, tmp_path / "f.avi", egl=False)
    c.disconnect()
