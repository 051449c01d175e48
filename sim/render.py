"""Seeing the replanning: an off-screen camera, a 2-D map panel and an MP4 writer.

Each video frame is the 3-D view of the PyBullet world (``W x H`` pixels)
with a square map panel (``H x H``) on its right: the sensed occupancy, the
pheromone as a heat map, the planned path (a replan shows as the path
changing), the path flown so far, the threats, the vehicle, the goal and a
text line (time, replans, status).

Rendering goes through PyBullet's EGL plugin (``ER_BULLET_HARDWARE_OPENGL``,
hardware or Mesa's llvmpipe) and falls back to TinyRenderer, with one
warning, where the plugin is missing or fails to load.

.. important::

   The EGL plugin draws only the bodies created *after* it loads. Call
   :func:`attach_egl` on the client before building the scene (the
   :class:`Recorder` then reuses that plugin); a :class:`Recorder` that finds
   bodies already in a client without the plugin falls back to TinyRenderer
   with a warning rather than record an empty world.

Typical use::

    client = BulletClient(connection_mode=pybullet.DIRECT)
    attach_egl(client)                        # before any body exists
    scene = Scene(spec, client)
    with Recorder(client, "videos/flight.mp4", fps=24) as rec:
        while flying:
            ...
            if rec.due(t):
                rec.frame(pos, vel, MapPanel(occupancy=grid.occupied, path=path,
                                             time=t, replans=n), center, extent)

Cells are ``(row, col)`` with row 0 at the top of the panel; the caller
converts metres to cells (sim/sensor.py), nothing here does.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib.util
import math
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from types import TracebackType

import numpy as np
import pybullet as p
from PIL import Image, ImageDraw, ImageFont
from pybullet_utils.bullet_client import BulletClient

__all__ = [
    "CAMERAS",
    "ChaseCamera",
    "MapPanel",
    "OverviewCamera",
    "Recorder",
    "Renderer",
    "attach_egl",
    "cell_to_pixel",
    "compose",
    "detach_egl",
    "egl_available",
    "render_panel",
]

#: Camera names accepted by :class:`Renderer` and :class:`Recorder`.
CAMERAS = ("chase", "overview")

# -- colours of the map panel (RGB) -------------------------------------------
FREE_RGB = (246, 246, 246)
OBSTACLE_RGB = (38, 38, 46)
PATH_RGB = (255, 140, 0)
FLOWN_RGB = (200, 0, 120)
THREAT_RGB = (230, 25, 25)
INACTIVE_RGB = (150, 150, 150)
VEHICLE_RGB = (20, 20, 20)
GOAL_RGB = (0, 170, 60)
BAND_RGB = (28, 28, 34)
TEXT_RGB = (240, 240, 240)
_GRIDLINE_SHADE = 0.88  # cell borders darken the cell colour by this factor
_THREAT_FILL_ALPHA = 70
# Heat map anchors, low to high pheromone: light -> green -> teal -> deep blue,
# cool colours so that the orange path and the red threats stand out on them.
_HEAT_ANCHORS = np.array(
    [[0.0, 246, 246, 246], [0.35, 199, 233, 180], [0.65, 65, 182, 196], [1.0, 34, 94, 168]]
)


def _heat_lut() -> np.ndarray:
    x = np.linspace(0.0, 1.0, 256)
    lut = np.stack([np.interp(x, _HEAT_ANCHORS[:, 0], _HEAT_ANCHORS[:, c]) for c in (1, 2, 3)], axis=1)
    return np.round(lut).astype(np.uint8)


_HEAT_LUT = _heat_lut()


# -- the EGL plugin, shared per physics client ---------------------------------
# physics client id -> [plugin id, reference count]. One plugin per client:
# attach_egl holds one reference, each Renderer using it another; the plugin
# unloads when the last one lets go.
_EGL_PLUGINS: dict[int, list[int]] = {}


def _client_key(client: BulletClient) -> int:
    # BulletClient keeps the physics client id in _client; it names the
    # simulation itself, whichever wrapper object the caller holds.
    return int(getattr(client, "_client", id(client)))


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence C-level stdout (the EGL plugin prints its GL driver banner there)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield  # no real file descriptor behind sys.stdout: nothing to silence
        return
    sys.stdout.flush()
    libc = ctypes.CDLL(None)
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        libc.fflush(None)  # C stdio buffers must empty into /dev/null, not later into fd 1
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def egl_available() -> bool:
    """Whether PyBullet's EGL renderer plugin module is installed (it may still fail to load)."""
    return importlib.util.find_spec("eglRenderer") is not None


def _load_egl(client: BulletClient) -> tuple[int, str]:
    """Load the plugin into ``client``: (plugin id, "") or (-1, why not)."""
    spec = importlib.util.find_spec("eglRenderer")
    if spec is None or spec.origin is None:
        return -1, "PyBullet's eglRenderer module is not installed"
    with _quiet_stdout():
        plugin = client.loadPlugin(spec.origin, "_eglRendererPlugin")
    if plugin < 0:
        return -1, f"loading the EGL plugin {spec.origin} failed (no EGL device or driver?)"
    return int(plugin), ""


def attach_egl(client: BulletClient) -> bool:
    """Load the EGL renderer plugin into ``client``, before any body is created.

    The plugin only draws bodies created after it loads, so call this right
    after connecting. A :class:`Recorder` or :class:`Renderer` made later on
    the same client uses this plugin. Calling it twice is harmless.

    Parameters
    ----------
    client : BulletClient
        A DIRECT (or GUI) client, ideally still empty.

    Returns
    -------
    bool
        True where the plugin is loaded; False (with one warning) where EGL is
        unavailable, in which case renderers fall back to TinyRenderer.
    """
    key = _client_key(client)
    if key in _EGL_PLUGINS:
        return True
    if client.getNumBodies() > 0:
        warnings.warn(
            f"attach_egl: the client already holds {client.getNumBodies()} bodies, which the EGL "
            "plugin will not draw; call attach_egl(client) before building the scene",
            RuntimeWarning,
            stacklevel=2,
        )
    plugin, why = _load_egl(client)
    if plugin < 0:
        warnings.warn(f"{why}; rendering will use TinyRenderer (slower)", RuntimeWarning, stacklevel=2)
        return False
    _EGL_PLUGINS[key] = [plugin, 1]
    return True


def _release_egl(client: BulletClient) -> None:
    key = _client_key(client)
    entry = _EGL_PLUGINS.get(key)
    if entry is None:
        return
    entry[1] -= 1
    if entry[1] <= 0:
        del _EGL_PLUGINS[key]
        if client.isConnected():  # a disconnected client has already dropped its plugins
            with _quiet_stdout():
                client.unloadPlugin(entry[0])


def detach_egl(client: BulletClient) -> None:
    """Release the reference :func:`attach_egl` took; the plugin unloads once no renderer uses it."""
    _release_egl(client)


# -- cameras --------------------------------------------------------------------
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class ChaseCamera:
    """Behind and above the vehicle, looking along its (smoothed) horizontal velocity.

    Parameters
    ----------
    back, up, ahead : float
        Eye distance behind and above the vehicle and the look-at point ahead
        of it, metres.
    tau : float
        Time constant of the heading smoothing, seconds (a replan's sharp turn
        swings the camera round over about ``3 tau``).
    dt : float
        Time between frames, seconds.
    min_speed : float
        Below this speed (m/s) the heading holds, so hovering does not spin
        the camera.
    """

    def __init__(
        self,
        back: float = 6.0,
        up: float = 3.0,
        ahead: float = 6.0,
        tau: float = 0.5,
        dt: float = 1.0 / 24.0,
        min_speed: float = 0.3,
    ):
        for name, v in (("back", back), ("up", up), ("ahead", ahead), ("tau", tau), ("dt", dt)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ChaseCamera {name} must be a positive finite number, got {v!r}")
        self.back, self.up, self.ahead = float(back), float(up), float(ahead)
        self.alpha = 1.0 - math.exp(-dt / tau)  # first-order lag per frame
        self.min_speed = float(min_speed)
        self.yaw: float | None = None

    def reset(self) -> None:
        """Forget the heading (the next frame snaps to the velocity)."""
        self.yaw = None

    def view_matrix(self, pos: np.ndarray, vel: np.ndarray) -> Sequence[float]:
        """The 4 x 4 view matrix (16 floats, column-major) for this frame; advances the smoothing.

        Parameters
        ----------
        pos : (3,) array, metres
        vel : (3,) array, metres per second
        """
        vx, vy = float(vel[0]), float(vel[1])
        if math.hypot(vx, vy) >= self.min_speed:
            target_yaw = math.atan2(vy, vx)
            # Smooth the angle, not the vector: a U-turn then swings round
            # instead of collapsing through a zero-length heading.
            self.yaw = target_yaw if self.yaw is None else _wrap(self.yaw + self.alpha * _wrap(target_yaw - self.yaw))
        elif self.yaw is None:
            self.yaw = 0.0
        cx, cy = math.cos(self.yaw), math.sin(self.yaw)
        x, y, z = float(pos[0]), float(pos[1]), float(pos[2])
        eye = (x - self.back * cx, y - self.back * cy, z + self.up)
        target = (x + self.ahead * cx, y + self.ahead * cy, z)
        return p.computeViewMatrix(eye, target, (0.0, 0.0, 1.0))


class OverviewCamera:
    """Fixed, high and oblique, looking at the world centre.

    Parameters
    ----------
    fov_deg : float
        Vertical field of view of the projection it is used with, degrees.
    pitch_deg : float
        Elevation of the eye above the horizon seen from the centre, degrees.
    yaw_deg : float
        Azimuth of the eye around the centre (0 = on +x), degrees; the
        default sits off the (0, 0) corner so that the world's x and y axes
        run away from the viewer.
    """

    def __init__(self, fov_deg: float = 60.0, pitch_deg: float = 55.0, yaw_deg: float = -135.0):
        if not 0.0 < pitch_deg < 90.0:
            raise ValueError(f"OverviewCamera pitch_deg must lie in (0, 90) degrees, got {pitch_deg!r}")
        self.fov = math.radians(fov_deg)
        self.pitch = math.radians(pitch_deg)
        self.yaw = math.radians(yaw_deg)
        self._key: tuple[float, ...] | None = None
        self._view: Sequence[float] = ()

    def reset(self) -> None:
        """Nothing to forget (the camera is fixed); present for symmetry with ChaseCamera."""

    def view_matrix(self, center: Sequence[float], extent: float) -> Sequence[float]:
        """The view matrix for a world of ``extent`` metres around ``center`` (cached while they hold)."""
        key = (float(center[0]), float(center[1]), float(center[2]), float(extent))
        if key != self._key:
            # Far enough that a disc of the extent's diameter fills the vertical field of view.
            dist = 0.75 * key[3] / math.tan(self.fov / 2.0)
            cp = math.cos(self.pitch)
            eye = (
                key[0] + dist * cp * math.cos(self.yaw),
                key[1] + dist * cp * math.sin(self.yaw),
                key[2] + dist * math.sin(self.pitch),
            )
            self._view = p.computeViewMatrix(eye, key[:3], (0.0, 0.0, 1.0))
            self._key = key
        return self._view


# -- the 3-D view ---------------------------------------------------------------
def _check_size(size: Sequence[int]) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height) in pixels, e.g. (640, 480), got {size!r}") from None
    if (w, h) != tuple(size) or w <= 0 or h <= 0 or w % 16 or h % 16 or h < 64:
        raise ValueError(
            f"size must be (width, height) in whole pixels, multiples of 16 (H.264 macroblocks, "
            f"so the video is not rescaled) with height >= 64, e.g. (640, 480) or (320, 240); got {size!r}"
        )
    return w, h


def _check_camera(camera: str) -> str:
    if camera not in CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; choose one of {', '.join(CAMERAS)}")
    return camera


class Renderer:
    """Renders the 3-D view of a PyBullet client with the chase or overview camera.

    Parameters
    ----------
    client : BulletClient
    size : (int, int)
        (width, height) of the view, pixels; multiples of 16.
    camera : {"chase", "overview"}
    egl : bool or None
        None: use EGL where it works, else TinyRenderer with one warning.
        True: require EGL (RuntimeError where it cannot be had). False: force
        TinyRenderer.
    fps : float
        Frame rate, frames per second (the chase camera's smoothing step).
    fov_deg : float
        Vertical field of view, degrees.

    Attributes
    ----------
    backend : {"egl", "tiny"}
        The renderer actually in use.
    """

    def __init__(
        self,
        client: BulletClient,
        size: Sequence[int] = (640, 480),
        camera: str = "chase",
        egl: bool | None = None,
        fps: float = 24.0,
        fov_deg: float = 60.0,
    ):
        self.width, self.height = _check_size(size)
        self.camera_name = _check_camera(camera)
        if not (math.isfinite(fps) and fps > 0):
            raise ValueError(f"fps must be a positive number of frames per second, got {fps!r}")
        self.client = client
        self.camera: ChaseCamera | OverviewCamera = (
            ChaseCamera(dt=1.0 / fps) if camera == "chase" else OverviewCamera(fov_deg=fov_deg)
        )
        self._fov = float(fov_deg)
        self._proj_cache: dict[float, Sequence[float]] = {}
        self._view = np.zeros((self.height, self.width, 3), np.uint8)
        self._holds_egl = False
        self._first = True
        self.backend = "tiny"
        if egl is not False:
            self._acquire_egl(required=egl is True)
        self._renderer = p.ER_BULLET_HARDWARE_OPENGL if self.backend == "egl" else p.ER_TINY_RENDERER

    def _acquire_egl(self, required: bool) -> None:
        key = _client_key(self.client)
        entry = _EGL_PLUGINS.get(key)
        why = ""
        if entry is not None:
            entry[1] += 1
        elif self.client.getNumBodies() > 0:
            why = (
                f"the client already holds {self.client.getNumBodies()} bodies, which the EGL plugin "
                "would not draw (it sees only bodies created after it loads); call "
                "sim.render.attach_egl(client) before building the scene"
            )
        else:
            plugin, why = _load_egl(self.client)
            if plugin >= 0:
                _EGL_PLUGINS[key] = [plugin, 1]
        if why:
            if required:
                raise RuntimeError(f"EGL rendering was required (egl=True) but {why}")
            warnings.warn(f"{why}; falling back to TinyRenderer (slower)", RuntimeWarning, stacklevel=3)
            return
        self._holds_egl = True
        self.backend = "egl"

    def _projection(self, far: float) -> Sequence[float]:
        # One matrix per far plane, so only a world of a new size computes a new one.
        proj = self._proj_cache.get(far)
        if proj is None:
            proj = p.computeProjectionMatrixFOV(self._fov, self.width / self.height, 0.1, far)
            self._proj_cache[far] = proj
        return proj

    def render(
        self,
        vehicle_pos: Sequence[float],
        vehicle_vel: Sequence[float],
        world_center: Sequence[float] | None = None,
        world_extent: float | None = None,
    ) -> np.ndarray:
        """Render one view.

        Parameters
        ----------
        vehicle_pos : (3,) array, metres
        vehicle_vel : (3,) array, metres per second
        world_center : (3,) array, metres
            Centre of the world (the overview camera looks at it).
        world_extent : float, metres
            Size of the world (largest side); sets the overview distance and
            the far plane. Required by the overview camera.

        Returns
        -------
        (H, W, 3) uint8 array
            RGB, row 0 at the top. A buffer reused by the next call: copy it to keep it.
        """
        if self.client is None:
            raise RuntimeError("this Renderer is closed; make a new one")
        pos = np.asarray(vehicle_pos, dtype=float)
        vel = np.asarray(vehicle_vel, dtype=float)
        if pos.shape != (3,) or vel.shape != (3,):
            raise ValueError(f"vehicle_pos and vehicle_vel must be (3,) arrays in metres, got {pos.shape} and {vel.shape}")
        if world_extent is not None and not (math.isfinite(world_extent) and world_extent > 0):
            raise ValueError(f"world_extent must be a positive size in metres, got {world_extent!r}")
        if isinstance(self.camera, ChaseCamera):
            view = self.camera.view_matrix(pos, vel)
        else:
            if world_center is None or world_extent is None:
                raise ValueError("the overview camera needs world_center (3,) and world_extent (metres)")
            view = self.camera.view_matrix(world_center, world_extent)
        # The far plane takes in the whole world from any eye; rounded up to
        # 50 m so that the projection cache holds a few matrices at most.
        far = 50.0 * math.ceil(2.5 * (world_extent if world_extent is not None else 200.0) / 50.0)
        with _quiet_stdout() if self._first else contextlib.nullcontext():
            # The EGL plugin prints its GL vendor on the first image only.
            img = self.client.getCameraImage(
                self.width,
                self.height,
                view,
                self._projection(far),
                renderer=self._renderer,
                # No segmentation mask (the plugin renders it in a second pass)
                # and no shadow-map pass: together about a third of EGL's time.
                flags=p.ER_NO_SEGMENTATION_MASK,
                shadow=0,
            )
        self._first = False
        rgba = img[2]
        if not isinstance(rgba, np.ndarray):  # pybullet built without numpy returns a flat tuple
            rgba = np.asarray(rgba, dtype=np.uint8)
        np.copyto(self._view, rgba.reshape(self.height, self.width, 4)[:, :, :3])
        return self._view

    def close(self) -> None:
        """Let go of the EGL plugin (unloaded when no one else uses it). Idempotent."""
        if self._holds_egl and self.client is not None:
            _release_egl(self.client)
        self._holds_egl = False
        self.client = None  # type: ignore[assignment]


# -- the map panel ----------------------------------------------------------------
@dataclass
class MapPanel:
    """What the map panel shows; cells are (row, col), row 0 at the top.

    Attributes
    ----------
    occupancy : (rows, cols) bool array
        Sensed occupancy, True for an obstacle.
    pheromone : (rows, cols) float array or None
        Drawn log-scaled and normalised as a heat map on free cells.
    path : (k, 2) array of (row, col) or None
        The current planned path, cells.
    flown : (n, 2) float array of (row, col) or None
        The path flown so far, in (fractional) cells.
    threats : sequence of (row, col, radius_cells, active)
        Circles, in cells; active ones red, inactive ones faint.
    vehicle : (row, col) or None
        The vehicle, in (fractional) cells.
    goal : (row, col) or None
    time : float or None
        Mission time, seconds.
    replans : int or None
    status : str
    """

    occupancy: np.ndarray
    pheromone: np.ndarray | None = None
    path: np.ndarray | None = None
    flown: np.ndarray | None = None
    threats: Sequence[tuple[float, float, float, bool]] = field(default_factory=tuple)
    vehicle: Sequence[float] | None = None
    goal: Sequence[float] | None = None
    time: float | None = None
    replans: int | None = None
    status: str = ""

    def text(self) -> str:
        """The panel's top line."""
        parts = []
        if self.time is not None:
            parts.append(f"t {self.time:6.1f} s")
        if self.replans is not None:
            parts.append(f"replans {self.replans}")
        if self.status:
            parts.append(str(self.status))
        return "   ".join(parts)


def _band_height(size: int) -> int:
    return max(14, size // 24)


def _layout(shape: tuple[int, int], size: int) -> tuple[float, float, float]:
    """(x0, y0, pixels per cell) of the map inside a panel of ``size`` pixels."""
    rows, cols = shape
    band = _band_height(size)
    s = min((size - band) / rows, size / cols)
    x0 = (size - cols * s) / 2.0
    y0 = band + (size - band - rows * s) / 2.0
    return x0, y0, s


def cell_to_pixel(
    row: float, col: float, shape: tuple[int, int], size: int = 480
) -> tuple[float, float]:
    """Where the centre of cell ``(row, col)`` lands in the panel.

    Parameters
    ----------
    row, col : float
        Cell coordinates (fractional allowed).
    shape : (rows, cols)
        Shape of the occupancy grid.
    size : int
        Panel side, pixels.

    Returns
    -------
    (x, y) : float, pixels
        Column and row of the panel image (``panel[int(y), int(x)]``).
    """
    x0, y0, s = _layout(shape, size)
    return x0 + (col + 0.5) * s, y0 + (row + 0.5) * s


class _PanelPainter:
    """Per (grid shape, panel size): index maps and buffers reused every frame."""

    def __init__(self, shape: tuple[int, int], size: int):
        self.shape, self.size = shape, size
        rows, cols = shape
        self.band = _band_height(size)
        self.x0, self.y0, self.s = _layout(shape, size)
        # Pixel block of the map and, per pixel, the cell it shows.
        self.px0, self.px1 = int(round(self.x0)), int(round(self.x0 + cols * self.s))
        self.py0, self.py1 = int(round(self.y0)), int(round(self.y0 + rows * self.s))
        xs = (np.arange(self.px0, self.px1) + 0.5 - self.x0) / self.s
        ys = (np.arange(self.py0, self.py1) + 0.5 - self.y0) / self.s
        ci = np.clip(xs.astype(np.int64), 0, cols - 1)
        ri = np.clip(ys.astype(np.int64), 0, rows - 1)
        self.index = (ri[:, None] * cols + ci[None, :]).astype(np.intp)
        # Cell borders, drawn only where cells are large enough to tell apart.
        if self.s >= 6.0:
            self.border_rows = np.flatnonzero(np.diff(ri, prepend=-1) != 0)
            self.border_cols = np.flatnonzero(np.diff(ci, prepend=-1) != 0)
        else:
            self.border_rows = self.border_cols = np.zeros(0, np.intp)
        self.cells = np.empty((rows * cols, 3), np.uint8)
        self.map = np.empty((self.py1 - self.py0, self.px1 - self.px0, 3), np.uint8)
        self.panel = np.empty((size, size, 3), np.uint8)
        self.font = _font(max(10, self.band - 6))
        self._last_occ: np.ndarray | None = None
        self._last_tau: np.ndarray | None = None

    def xy(self, cells: np.ndarray) -> list[tuple[float, float]]:
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        x = self.x0 + (cells[:, 1] + 0.5) * self.s
        y = self.y0 + (cells[:, 0] + 0.5) * self.s
        return list(zip(x.tolist(), y.tolist()))

    def base(self, occupancy: np.ndarray, pheromone: np.ndarray | None) -> None:
        # The map changes only at replans, so most frames reuse the coloured
        # map; comparing with a copy (microseconds) beats colouring (milliseconds).
        same_tau = (pheromone is None and self._last_tau is None) or (
            pheromone is not None and self._last_tau is not None and np.array_equal(pheromone, self._last_tau)
        )
        if same_tau and self._last_occ is not None and np.array_equal(occupancy, self._last_occ):
            self._paint_panel()
            return
        self._last_occ = np.array(occupancy, dtype=bool)
        self._last_tau = None if pheromone is None else np.array(pheromone, dtype=float)
        occ = occupancy.reshape(-1)
        cells = self.cells
        if pheromone is None:
            cells[:] = FREE_RGB
        else:
            tau = np.asarray(pheromone, dtype=float).reshape(-1)
            free = ~occ & np.isfinite(tau) & (tau > 0)
            heat = np.zeros(tau.shape, np.intp)
            if free.any():
                lt = np.log(tau[free])
                lo, hi = float(lt.min()), float(lt.max())
                if hi > lo:  # a uniform pheromone shows as no preference at all
                    heat[free] = np.round((lt - lo) * (255.0 / (hi - lo))).astype(np.intp)
            np.take(_HEAT_LUT, heat, axis=0, out=cells)
        cells[occ] = OBSTACLE_RGB
        np.take(cells, self.index, axis=0, out=self.map)
        if self.border_rows.size:
            m = self.map
            m[self.border_rows] = (m[self.border_rows] * _GRIDLINE_SHADE).astype(np.uint8)
            m[:, self.border_cols] = (m[:, self.border_cols] * _GRIDLINE_SHADE).astype(np.uint8)
        self._paint_panel()

    def _paint_panel(self) -> None:
        self.panel[:] = FREE_RGB
        self.panel[: self.band] = BAND_RGB
        self.panel[self.py0 : self.py1, self.px0 : self.px1] = self.map


@lru_cache(maxsize=8)
def _font(px: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(px)
    except (TypeError, OSError):  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


@lru_cache(maxsize=8)
def _painter(shape: tuple[int, int], size: int) -> _PanelPainter:
    return _PanelPainter(shape, size)


def _as_cells(name: str, a: object, shape: tuple[int, int]) -> np.ndarray | None:
    if a is None:
        return None
    arr = np.asarray(a, dtype=float)
    if arr.size == 0:
        return None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must be a (k, 2) array of (row, col) cells, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} holds non-finite cells; pass (row, col) in cells, not NaN/inf")
    return arr


def render_panel(
    occupancy: np.ndarray,
    pheromone: np.ndarray | None = None,
    path: np.ndarray | None = None,
    flown: np.ndarray | None = None,
    threats: Sequence[tuple[float, float, float, bool]] = (),
    vehicle: Sequence[float] | None = None,
    goal: Sequence[float] | None = None,
    time: float | None = None,
    replans: int | None = None,
    status: str = "",
    size: int = 480,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Draw the 2-D map panel (needs no pybullet).

    Parameters
    ----------
    occupancy : (rows, cols) bool array
        Obstacles (True) drawn dark.
    pheromone : (rows, cols) float array, optional
        Heat map on free cells, log-scaled and normalised to its range there.
    path : (k, 2) array of (row, col), optional
        Planned path, a bright orange line.
    flown : (n, 2) float array of (row, col), optional
        Path flown so far, a thin magenta line.
    threats : sequence of (row, col, radius_cells, active)
        Circles: active filled translucent red with a red rim, inactive a faint grey rim.
    vehicle : (row, col), optional
        A dark dot with a white rim.
    goal : (row, col), optional
        A green diamond.
    time : float, optional
        Seconds, shown in the text line at the top.
    replans : int, optional
    status : str
    size : int
        Panel side, pixels (the video's height).
    out : (size, size, 3) uint8 array, optional
        Where to write; a new array by default.

    Returns
    -------
    (size, size, 3) uint8 array
        RGB, row 0 of the grid at the top; cell (r, c) is centred at
        :func:`cell_to_pixel` ``(r, c, occupancy.shape, size)``.
    """
    occ = np.asarray(occupancy)
    if occ.ndim != 2 or occ.size == 0:
        raise ValueError(f"occupancy must be a non-empty (rows, cols) bool array, got shape {occ.shape}")
    occ = occ.astype(bool, copy=False)
    shape = (int(occ.shape[0]), int(occ.shape[1]))
    if int(size) != size or size < 64:
        raise ValueError(f"size must be a whole number of pixels >= 64, got {size!r}")
    size = int(size)
    if pheromone is not None and np.shape(pheromone) != shape:
        raise ValueError(f"pheromone must have the occupancy's shape {shape}, got {np.shape(pheromone)}")
    if out is not None and (out.shape != (size, size, 3) or out.dtype != np.uint8):
        raise ValueError(f"out must be a ({size}, {size}, 3) uint8 array, got {out.shape} {out.dtype}")
    path_a = _as_cells("path", path, shape)
    flown_a = _as_cells("flown", flown, shape)

    pt = _painter(shape, size)
    pt.base(occ, pheromone)
    im = Image.fromarray(pt.panel)
    draw = ImageDraw.Draw(im, "RGBA")  # RGBA colours blend onto the RGB image
    s = pt.s

    for threat in threats:
        try:
            r, c, rad, active = threat
        except (TypeError, ValueError):
            raise ValueError(f"a threat must be (row, col, radius_cells, active), got {threat!r}") from None
        (x, y), = pt.xy(np.array([[r, c]]))
        rp = float(rad) * s
        box = (x - rp, y - rp, x + rp, y + rp)
        if active:
            draw.ellipse(box, fill=THREAT_RGB + (_THREAT_FILL_ALPHA,), outline=THREAT_RGB + (255,), width=2)
        else:
            draw.ellipse(box, outline=INACTIVE_RGB + (150,), width=1)

    if flown_a is not None and len(flown_a) >= 2:
        draw.line(pt.xy(flown_a), fill=FLOWN_RGB, width=max(1, int(round(s * 0.12))), joint="curve")
    if path_a is not None:
        pts = pt.xy(path_a)
        wpath = max(3, int(round(s * 0.3)))
        if len(pts) >= 2:
            draw.line(pts, fill=PATH_RGB, width=wpath, joint="curve")
        else:
            x, y = pts[0]
            draw.ellipse((x - wpath, y - wpath, x + wpath, y + wpath), fill=PATH_RGB)
    if goal is not None:
        (x, y), = pt.xy(np.asarray(goal, dtype=float))
        g = max(7.0, 0.6 * s)
        draw.polygon([(x, y - g), (x + g, y), (x, y + g), (x - g, y)], fill=GOAL_RGB, outline=(255, 255, 255))
    if vehicle is not None:
        (x, y), = pt.xy(np.asarray(vehicle, dtype=float))
        v = max(5.0, 0.45 * s)
        draw.ellipse((x - v, y - v, x + v, y + v), fill=VEHICLE_RGB, outline=(255, 255, 255), width=2)

    text = MapPanel(occ, time=time, replans=replans, status=status).text()
    if text:
        draw.text((6, pt.band / 2.0), text, fill=TEXT_RGB, font=pt.font, anchor="lm")

    result = out if out is not None else np.empty((size, size, 3), np.uint8)
    result[...] = np.asarray(im)
    return result


def compose(view: np.ndarray, panel: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Put the map panel on the right of the 3-D view.

    Parameters
    ----------
    view : (H, W, 3) uint8 array
    panel : (H, H, 3) uint8 array
    out : (H, W + H, 3) uint8 array, optional
        Where to write; a new array by default.

    Returns
    -------
    (H, W + H, 3) uint8 array
    """
    if view.ndim != 3 or view.shape[2] != 3 or panel.shape != (view.shape[0], view.shape[0], 3):
        raise ValueError(
            f"compose needs view (H, W, 3) and panel (H, H, 3) of the same H, got {view.shape} and {panel.shape}"
        )
    h, w = view.shape[:2]
    if out is None:
        out = np.empty((h, w + h, 3), np.uint8)
    elif out.shape != (h, w + h, 3):
        raise ValueError(f"out must have shape {(h, w + h, 3)}, got {out.shape}")
    out[:, :w] = view
    out[:, w:] = panel
    return out


_X264_PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow")


# -- the video ----------------------------------------------------------------------
class Recorder:
    """Records the flight as an H.264 MP4 (yuv420p, plays in a browser).

    Parameters
    ----------
    client : BulletClient
    path : str or Path
        Output ``.mp4``; its folder is created.
    fps : int
        Frames per second of video, which the caller should also keep in
        simulated time (call :meth:`frame` when :meth:`due`); 24 or more for
        smooth motion.
    size : (int, int)
        (W, H) of the 3-D view, pixels, multiples of 16; the frame is
        ``(W + H) x H`` with the map panel on the right.
    camera : {"chase", "overview"}
    egl : bool or None
        None: EGL where it works, else TinyRenderer with one warning; True:
        require EGL; False: force TinyRenderer.
    quality : float
        imageio's 1-10 quality (7 maps to x264 CRF 15).
    preset : str
        x264 speed preset; "superfast" keeps encoding a few ms per frame on
        one thread, "ultrafast" is faster with files twice as large,
        "medium" is smaller and slower.

    Attributes
    ----------
    frames : int
        Frames written so far.
    backend : {"egl", "tiny"}

    Notes
    -----
    Use it as a context manager: an exception in the flight still closes the
    file, so the partial MP4 plays. ffmpeg runs in its own process group and
    finishes the file when its input ends, so even a killed Python leaves a
    playable MP4.
    """

    def __init__(
        self,
        client: BulletClient,
        path: str | Path,
        fps: int = 24,
        size: Sequence[int] = (640, 480),
        camera: str = "chase",
        egl: bool | None = None,
        quality: float = 7.0,
        preset: str = "superfast",
    ):
        if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps <= 0:
            raise ValueError(f"fps must be a positive whole number of frames per second, e.g. 24; got {fps!r}")
        if not 1.0 <= quality <= 10.0:
            raise ValueError(f"quality must lie in [1, 10] (imageio's scale), got {quality!r}")
        if preset not in _X264_PRESETS:
            raise ValueError(f"unknown x264 preset {preset!r}; choose one of {', '.join(_X264_PRESETS)}")
        self.width, self.height = _check_size(size)
        _check_camera(camera)
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ValueError(f"path must end in .mp4 (the writer makes H.264 MP4), got {str(path)!r}")
        self.fps = int(fps)
        self.period = 1.0 / self.fps  # seconds of simulated time per frame
        self.frames = 0
        self._next_t: float | None = None
        self._renderer = Renderer(client, (self.width, self.height), camera, egl, fps=self.fps)
        self.backend = self._renderer.backend
        self._frame = np.zeros((self.height, self.width + self.height, 3), np.uint8)
        self._panel = np.zeros((self.height, self.height, 3), np.uint8)
        try:
            import imageio.v2 as iio

            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = iio.get_writer(
                self.path,
                format="FFMPEG",
                mode="I",
                fps=self.fps,
                codec="libx264",
                pixelformat="yuv420p",
                quality=quality,
                macro_block_size=16,
                ffmpeg_log_level="error",
                # faststart puts the index first so a browser plays it while loading;
                # a keyframe a second keeps seeking cheap.
                # One encoder thread: llvmpipe renders on every core, and a
                # single x264 thread overlaps with our Python instead of
                # fighting the renderer (0.9x against 0.75-0.8x real time here).
                output_params=["-preset", preset, "-threads", "1", "-g", str(self.fps), "-movflags", "+faststart"],
            )
        except BaseException:
            self._renderer.close()
            raise

    @property
    def camera(self) -> ChaseCamera | OverviewCamera:
        """The camera object (e.g. to tune ``back``/``up`` of the chase camera)."""
        return self._renderer.camera

    def due(self, t: float) -> bool:
        """Whether a frame is due at simulated time ``t`` (seconds); True at the first call.

        Calling :meth:`frame` whenever this is True keeps ``fps`` frames per
        simulated second, however fast the simulation steps.
        """
        if self._next_t is None:
            self._next_t = t
        if t + 1e-9 >= self._next_t:
            # Advance by whole periods, so a slow caller drops frames instead of bunching them.
            self._next_t += self.period * max(1, math.floor((t - self._next_t) / self.period + 1e-9) + 1)
            return True
        return False

    def frame(
        self,
        vehicle_pos: Sequence[float],
        vehicle_vel: Sequence[float],
        panel: MapPanel | None = None,
        world_center: Sequence[float] | None = None,
        world_extent: float | None = None,
        **map_args: object,
    ) -> np.ndarray:
        """Render one frame and append it to the video.

        Parameters
        ----------
        vehicle_pos : (3,) array, metres
        vehicle_vel : (3,) array, metres per second
        panel : MapPanel, optional
            What the map shows; or pass :func:`render_panel`'s arguments
            (``occupancy=..., path=..., ...``) as keywords instead.
        world_center : (3,) array, metres
            Centre of the world (overview camera target).
        world_extent : float, metres
            Largest side of the world; required by the overview camera.

        Returns
        -------
        (H, W + H, 3) uint8 array
            The frame written (a buffer reused by the next call).
        """
        if self._writer is None:
            raise RuntimeError(f"this Recorder is closed ({self.path}); make a new one to record again")
        if panel is None:
            if "occupancy" not in map_args:
                raise ValueError("frame() needs a MapPanel or the map arguments (at least occupancy=...)")
            panel = MapPanel(**map_args)  # type: ignore[arg-type]
        elif map_args:
            raise ValueError(f"pass either a MapPanel or map keywords, not both (got {sorted(map_args)})")
        view = self._renderer.render(vehicle_pos, vehicle_vel, world_center, world_extent)
        render_panel(
            panel.occupancy,
            panel.pheromone,
            panel.path,
            panel.flown,
            panel.threats,
            panel.vehicle,
            panel.goal,
            panel.time,
            panel.replans,
            panel.status,
            size=self.height,
            out=self._panel,
        )
        compose(view, self._panel, out=self._frame)
        self._writer.append_data(self._frame)
        self.frames += 1
        return self._frame

    def close(self) -> None:
        """Finish the MP4 and let go of the renderer. Idempotent."""
        writer, self._writer = self._writer, None
        try:
            if writer is not None:
                writer.close()
        finally:
            self._renderer.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        # A Recorder dropped without close() still finishes its file.
        if getattr(self, "_writer", None) is not None:
            with contextlib.suppress(Exception):
                self.close()
