"""The flight's video drawn again from poses: the recorder side of sim/video_process.py.

A :class:`Replay` holds its own PyBullet DIRECT client with the same bodies,
built in the same order, as the flight's (the EGL plugin first, then
``Scene(spec, client)``, then the vehicle's look), and a
:class:`~sim.render.Recorder` on it. Each :class:`FrameMessage` says where
the threats are (the scene's time), where the vehicle is and what the map
panel shows; :meth:`Replay.frame` poses the bodies, draws the panel with
:func:`~sim.flight_video.flight_panel` and appends the frame to the MP4:
the same calls, on the same numbers, as the in-process recorder, so the
same pixels.

.. important::

   The flight's client must hold no bodies that this one lacks: a body
   added to the flight's world (a marker, a second vehicle) has to be
   added here too, or the video will not show it
   (tests/test_video_process.py compares the two pixel for pixel).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from sim.camera import attach_egl
from sim.flight_video import flight_panel, world_view
from sim.render import Recorder
from sim.scene import Scene
from sim.sensor import GridFrame
from sim.vehicle import Vehicle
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
    Picklable, so a :class:`~sim.video_process.VideoProcess` can take it.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def __call__(self, frame: np.ndarray) -> None:
        with self.path.open("ab") as f:
            f.write(np.ascontiguousarray(frame, dtype=np.uint8).tobytes())


class Replay:
    """The flight's world rebuilt in its own client, recording frames from :class:`FrameMessage`.

    Parameters
    ----------
    spec : WorldSpec
        The world as flown (drawn scenario included).
    frame : GridFrame
        The grid's place in the world (the panel's cells).
    look : VehicleLook
    path : str or Path
        The ``.mp4`` written.
    fps, size, camera, egl, quality, preset
        As for :class:`~sim.render.Recorder`.
    sink : callable, optional
        Called with every (H, W + H, 3) uint8 frame before it is encoded.

    Attributes
    ----------
    backend : {"egl", "tiny"}
    frames : int
        Frames written.
    """

    def __init__(self, spec: WorldSpec, frame: GridFrame, look: VehicleLook, path: str | Path, fps: int = 24,
                 size: Sequence[int] = (640, 480), camera: str = "chase", egl: bool | None = None,
                 quality: float = 7.0, preset: str = "superfast",
                 sink: Callable[[np.ndarray], None] | None = None):
        self.spec, self.grid_frame, self.sink = spec, frame, sink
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
            self.recorder = Recorder(self.client, path, fps=fps, size=size, camera=camera, egl=has_egl,
                                     quality=quality, preset=preset)
        except BaseException:
            self.client.disconnect()
            raise
        self.backend = self.recorder.backend
        self._layers: tuple[np.ndarray, np.ndarray | None] | None = None
        self._path: np.ndarray | None = None
        self._flown = np.zeros((0, 3))
        self._n_flown = 0

    @property
    def frames(self) -> int:
        return self.recorder.frames

    def frame(self, msg: FrameMessage) -> np.ndarray:
        """Pose the world as ``msg`` says, record the frame; returns it ((H, W + H, 3) uint8, reused)."""
        if msg.layers is not None:
            self._layers = msg.layers
        if self._layers is None:
            raise ValueError("the first frame message must carry the map layers (occupancy, pheromone)")
        if msg.path_changed:
            self._path = msg.path
        self._add_flown(msg.flown_from, msg.flown)
        self.scene.update(msg.scene_time)
        self.client.resetBasePositionAndOrientation(self.vehicle.body, msg.position, msg.orientation)
        pos = np.asarray(msg.position, dtype=float)
        panel = flight_panel(self.spec, self.grid_frame, self._layers, self._path, self.goal_cell, msg.t, pos,
                             self._flown[: self._n_flown], msg.replans, msg.status)
        out = self.recorder.frame(pos, np.asarray(msg.velocity, dtype=float), panel, **self._view)
        if self.sink is not None:
            self.sink(out)
        return out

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
        """Finish the MP4 and disconnect. Idempotent."""
        try:
            self.recorder.close()
        finally:
            if self.client.isConnected():
                self.client.disconnect()
