"""The pictures of a flight: its frame clock, its map panel and frames without a file.

:class:`FrameClock` says when a video frame is due in simulated time (the
recorder's clock, kept by the flight); :func:`flight_panel` draws what the
planner knows onto a :class:`~sim.video.panel.MapPanel`; :class:`FrameMaker`
renders the same frame a :class:`~sim.video.render.Recorder` writes, without
writing it (Gymnasium's ``render_mode="rgb_array"``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from sim.video.camera import Renderer
from sim.video.panel import MapPanel, compose, render_panel
from sim.world.frame import GridFrame
from sim.world.threats import threat_states
from worlds.spec import WorldSpec


class FrameClock:
    """Frames at whole multiples of ``1 / fps`` seconds of simulated time.

    The first call to :meth:`due` is a frame; after it, one frame per period
    (a caller stepping more slowly than the frame rate gets one per call).
    """

    def __init__(self, fps: int):
        if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps <= 0:
            raise ValueError(f"fps must be a positive whole number of frames per second, got {fps!r}")
        self.period = 1.0 / int(fps)  # s
        self._next = 0.0

    def due(self, t: float) -> bool:
        """Whether a frame is due at ``t`` (s); if so, the clock moves on one period."""
        if t >= self._next - 1e-9:
            self._next += self.period
            return True
        return False


def world_view(frame: GridFrame) -> dict[str, object]:
    """The centre (m, (3,)) and the largest side (m) of the mapped world, for the overview camera."""
    x0, x1, y0, y1 = frame.extent
    return {"world_center": (0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.0), "world_extent": max(x1 - x0, y1 - y0)}


def flight_panel(
    spec: WorldSpec,
    frame: GridFrame,
    layers: tuple[np.ndarray, np.ndarray | None],
    path_cells: np.ndarray | None,
    goal_cell: tuple[int, int],
    t: float,
    position: np.ndarray,
    flown: np.ndarray,
    replans: int,
    status: str,
) -> MapPanel:
    """The map panel of one frame, north up.

    Parameters
    ----------
    spec, frame
        The world and its grid frame.
    layers : (occupancy, pheromone or None)
        (rows, cols) maps already mirrored north up.
    path_cells : (m, 2) cells or None
        The current plan.
    goal_cell : (row, col)
    t : float
        Seconds.
    position : (3,) m
    flown : (k, 3) m
        Positions flown (a subsample is enough).
    replans : int
    status : str
        The text after the time and replans.
    """
    top = frame.shape[0] - 1.0  # the panel puts row 0 at the top; our rows grow north

    def north_up(rc: np.ndarray) -> np.ndarray:
        out = np.asarray(rc, dtype=float).copy()
        out[..., 0] = top - out[..., 0]
        return out

    threats = []
    for s in threat_states(spec, t):
        r, c = frame.world_to_fractional(s.position[:2])
        threats.append((top - float(r), float(c), s.radius / spec.cell_size, s.active))
    return MapPanel(
        occupancy=layers[0],
        pheromone=layers[1],
        path=None if path_cells is None else north_up(path_cells),
        flown=north_up(frame.world_to_fractional(flown[:, :2])) if len(flown) > 1 else None,
        threats=threats,
        vehicle=tuple(north_up(frame.world_to_fractional(position[:2]))),
        goal=(top - goal_cell[0], float(goal_cell[1])),
        time=t,
        replans=replans,
        status=status,
    )


class FrameMaker:
    """Renders the frames a :class:`~sim.video.render.Recorder` of the same size and camera writes, without a file.

    Parameters
    ----------
    client : BulletClient
        Attach EGL (sim.video.camera.attach_egl) before the scene is built, as for a Recorder.
    size : (W, H)
        Pixels of the 3-D view; the frame is ``(W + H) x H``.
    camera : {"chase", "overview"}
    egl : bool or None
        As for :class:`~sim.video.render.Recorder`.
    fps : int
        The frame rate the chase camera smooths for.
    """

    def __init__(self, client: BulletClient, size: Sequence[int] = (640, 480), camera: str = "chase",
                 egl: bool | None = None, fps: int = 24):
        self._renderer = Renderer(client, size, camera, egl, fps=fps)
        self.width, self.height = self._renderer.width, self._renderer.height
        self._frame = np.zeros((self.height, self.width + self.height, 3), np.uint8)
        self._panel = np.zeros((self.height, self.height, 3), np.uint8)

    @property
    def backend(self) -> str:
        """The renderer drawing the 3-D view ("egl" or "tiny")."""
        return self._renderer.backend

    def frame(self, vehicle_pos: Sequence[float], vehicle_vel: Sequence[float], panel: MapPanel,
              world_center: Sequence[float] | None = None, world_extent: float | None = None) -> np.ndarray:
        """The (H, W + H, 3) uint8 frame: the 3-D view with ``panel`` on its right (a new array)."""
        view = self._renderer.render(vehicle_pos, vehicle_vel, world_center, world_extent)
        render_panel(
            panel.occupancy, panel.pheromone, panel.path, panel.flown, panel.threats, panel.vehicle,
            panel.goal, panel.time, panel.replans, panel.status, size=self.height, out=self._panel,
        )
        return compose(view, self._panel, out=self._frame).copy()

    def close(self) -> None:
        """Let go of the renderer (and its EGL plugin share)."""
        self._renderer.close()
