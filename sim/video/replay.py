"""The flight's video drawn again from poses: the recorder side of sim/video/process.py.

A :class:`Replay` holds its own PyBullet DIRECT client with the same bodies,
built in the same order, as the flight's (the EGL plugin first, then
``Scene(spec, client)``, then the vehicle's look), and a
:class:`~sim.video.camera.Renderer` on it. Each :class:`FrameMessage` says where
the threats are (the scene's time), where the vehicle is and what the map
panel shows; :meth:`Replay.frame` poses the bodies, renders the view, draws
the panel (:func:`~sim.video.frames.flight_panel`,
:func:`~sim.video.panel.render_panel`) and composes the frame: the same calls, on
the same numbers, as :class:`~sim.video.render.Recorder` in the flight's
process, so the same pixels.

.. important::

   The flight's client must hold no bodies that this one lacks: a body
   added to the flight's world (a marker, a second vehicle) has to be
   added here too, or the video will not show it
   (tests/test_video_process.py compares the two pixel for pixel).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from sim.video.camera import Renderer, attach_egl
from sim.video.frames import flight_panel, world_view
from sim.video.panel import compose, render_panel
from sim.world.scene import Scene
from sim.world.frame import GridFrame
from sim.world.vehicle import Vehicle
from worlds.spec import WorldSpec

__all__ = ["FrameMessage", "RawFrameSink", "Replay", "VehicleLook"]


@dataclass(frozen=True)
class VehicleLook:
    """What the vehicle's body is built from (its look follows from the radius).

    Attributes
    ----------
    position : (3,) m
        Where it is built (each frame then poses it).
    radius : float, m
    mass : float, kg
    physics_hz, control_hz : int
        Rates its constructor checks.
    """

    position: tuple[float, float, float]
    radius: float
    mass: float
    physics_hz: int
    control_hz: int

    @classmethod
    def of(cls, vehicle: Vehicle, position: Sequence[float]) -> "VehicleLook":
        """The look of ``vehicle`` as built at ``position`` (3,) m."""
        x, y, z = (float(v) for v in position)
        return cls((x, y, z), vehicle.radius, vehicle.mass, vehicle.physics_hz, vehicle.control_hz)


class FrameMessage(NamedTuple):
    """One video frame, as the flight sends it (small: no map unless it changed).

    Attributes
    ----------
    t : float, s
        Mission time (the panel's clock and its threats).
    scene_time : float, s
        The time the scene's bodies were last moved to (``Scene.time``).
    position : (3,) m
    orientation : (4,) quaternion (x, y, z, w)
        The vehicle body's pose.
    velocity : (3,) m/s
        For the chase camera.
    replans : int
    status : str
        The panel's text after the time and replans.
    flown_from : int
        Index of the first row of ``flown`` in the whole flown subsample;
        0 starts it again.
    flown : (k, 3) float array, m
        New rows of the flown subsample (positions).
    layers : (occupancy, pheromone or None) or None
        The panel's (rows, cols) maps, north up; None: unchanged since the last frame.
    path_changed : bool
    path : (m, 2) cells or None
        The current plan, when ``path_changed``.
    """

    t: float
    scene_time: float
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    velocity: tuple[float, float, float]
    replans: int
    status: str
    flown_from: int
    flown: np.ndarray
    layers: tuple[np.ndarray, np.ndarray | None] | None
    path_changed: bool
    path: np.ndarray | None


class RawFrameSink:
    """Appends each frame's raw RGB bytes to a file (for tests and debugging).

    Read it back with ``np.fromfile(path, np.uint8).reshape(-1, H, W + H, 3)``.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def __call__(self, frame: np.ndarray) -> None:
        with self.path.open("ab") as f:
            f.write(np.ascontiguousarray(frame, dtype=np.uint8).tobytes())


class Replay:
    """The flight's world rebuilt in its own client, drawing frames from :class:`FrameMessage`.

    Parameters
    ----------
    spec : WorldSpec
        The world as flown (drawn scenario included).
    frame : GridFrame
        The grid's place in the world (the panel's cells).
    look : VehicleLook
    size, camera, egl, fps
        As for :class:`~sim.video.frames.FrameMaker` (the same frames).

    Attributes
    ----------
    backend : {"egl", "tiny"}
    """

    def __init__(self, spec: WorldSpec, frame: GridFrame, look: VehicleLook, size: Sequence[int] = (640, 480),
                 camera: str = "chase", egl: bool | None = None, fps: int = 24):
        self.spec, self.grid_frame = spec, frame
        self.goal_cell = tuple(int(x) for x in frame.world_to_cell(spec.goal))
        self._view = world_view(frame)
        self.client = BulletClient(connection_mode=pybullet.DIRECT)
        try:
            # The same bodies in the same order as the flight's client: EGL first
            # (it draws only bodies created after it), the scene, the vehicle.
            has_egl = attach_egl(self.client) if egl is not False else False
            if egl is True and not has_egl:
                raise RuntimeError("EGL rendering was required (egl=True) but the eglRenderer plugin could not be "
                                   "loaded; record with egl=None (TinyRenderer fallback) or egl=False")
            self.scene = Scene(spec, self.client)
            self.vehicle = Vehicle(self.client, look.position, radius=look.radius, mass=look.mass,
                                   physics_hz=look.physics_hz, control_hz=look.control_hz)
            self.renderer = Renderer(self.client, size, camera, egl=has_egl, fps=fps)
        except BaseException:
            self.client.disconnect()
            raise
        self.backend = self.renderer.backend
        h = self.renderer.height
        self.shape = (h, self.renderer.width + h, 3)
        self._panel = np.zeros((h, h, 3), np.uint8)
        self._layers: tuple[np.ndarray, np.ndarray | None] | None = None
        self._path: np.ndarray | None = None
        self._flown = np.zeros((0, 3))
        self._n_flown = 0

    def frame(self, msg: FrameMessage, out: np.ndarray | None = None, draw: bool = True) -> np.ndarray | None:
        """Take in ``msg``; if ``draw``, draw its frame (what a Recorder writes) into ``out``.

        Parameters
        ----------
        msg : FrameMessage
        out : (H, W + H, 3) uint8 array, optional
            Where to draw; a new array by default.
        draw : bool
            False: only follow the flight (the map, the path flown, the chase
            camera's smoothing), for a frame another renderer draws.

        Returns
        -------
        (H, W + H, 3) uint8 array or None
            ``out`` (or the new frame); None when not ``draw``.
        """
        if msg.layers is not None:
            self._layers = msg.layers
        if self._layers is None:
            raise ValueError("the first frame message must carry the map layers (occupancy, pheromone)")
        if msg.path_changed:
            self._path = msg.path
        self._add_flown(msg.flown_from, msg.flown)
        pos, vel = np.asarray(msg.position, dtype=float), np.asarray(msg.velocity, dtype=float)
        if not draw:
            self.renderer.advance(pos, vel)
            return None
        # The same calls, on the same numbers, as Recorder.frame in the flight's process.
        self.scene.update(msg.scene_time)
        self.client.resetBasePositionAndOrientation(self.vehicle.body, msg.position, msg.orientation)
        panel = flight_panel(self.spec, self.grid_frame, self._layers, self._path, self.goal_cell, msg.t, pos,
                             self._flown[: self._n_flown], msg.replans, msg.status)
        view = self.renderer.render(pos, vel, **self._view)
        render_panel(panel.occupancy, panel.pheromone, panel.path, panel.flown, panel.threats, panel.vehicle,
                     panel.goal, panel.time, panel.replans, panel.status, size=self.shape[0], out=self._panel)
        return compose(view, self._panel, out=out)

    def _add_flown(self, start: int, rows: np.ndarray) -> None:
        """Append ``rows`` ((k, 3) m) at index ``start`` of the flown subsample (amortised growth)."""
        if start != 0 and start != self._n_flown:
            raise ValueError(f"flown rows from {start} do not follow the {self._n_flown} held")
        n = start + len(rows)
        if n > len(self._flown):
            grown = np.zeros((max(n, 2 * len(self._flown), 256), 3))
            grown[:start] = self._flown[:start]
            self._flown = grown
        self._flown[start:n] = rows
        self._n_flown = n

    def close(self) -> None:
        """Let go of the renderer and disconnect. Idempotent."""
        try:
            self.renderer.close()
        finally:
            if self.client.isConnected():
                self.client.disconnect()
