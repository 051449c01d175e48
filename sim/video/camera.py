"""The off-screen 3-D view: PyBullet's EGL plugin, the cameras and a renderer.

Rendering goes through PyBullet's EGL plugin (``ER_BULLET_HARDWARE_OPENGL``,
hardware or Mesa's llvmpipe), found with ``importlib.util.find_spec
("eglRenderer")``, and falls back to TinyRenderer, with one warning, where
the plugin is missing or fails to load.

.. important::

   The EGL plugin draws only the bodies created *after* it loads. Call
   :func:`attach_egl` on the client before building the scene.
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

import numpy as np
import pybullet as p
from pybullet_utils.bullet_client import BulletClient

__all__ = ["CAMERAS", "ChaseCamera", "OverviewCamera", "Renderer", "attach_egl", "detach_egl", "egl_available"]

#: Camera names accepted by :class:`Renderer` and :class:`Recorder`.
CAMERAS = ("chase", "overview")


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
def check_size(size: Sequence[int]) -> tuple[int, int]:
    """``size`` as (width, height) pixels, multiples of 16; ValueError otherwise."""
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


def check_camera(camera: str) -> str:
    """``camera`` if it names one of :data:`CAMERAS`; ValueError otherwise."""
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
        self.width, self.height = check_size(size)
        self.camera_name = check_camera(camera)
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
                "sim.video.camera.attach_egl(client) before building the scene"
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

    def advance(self, vehicle_pos: Sequence[float], vehicle_vel: Sequence[float]) -> None:
        """Move the camera on by one frame as :meth:`render` would, without rendering.

        A renderer that draws every n-th frame of a video calls this for the
        others, so its chase camera's smoothing sees every frame.

        Parameters
        ----------
        vehicle_pos : (3,) array, metres
        vehicle_vel : (3,) array, metres per second
        """
        if isinstance(self.camera, ChaseCamera):
            self.camera.view_matrix(np.asarray(vehicle_pos, dtype=float), np.asarray(vehicle_vel, dtype=float))

    def close(self) -> None:
        """Let go of the EGL plugin (unloaded when no one else uses it). Idempotent."""
        if self._holds_egl and self.client is not None:
            _release_egl(self.client)
        self._holds_egl = False
        self.client = None  # type: ignore[assignment]
