"""The flight's video: :class:`Recorder` composes each frame and writes the MP4.

Each video frame is the 3-D view of the PyBullet world (``W x H`` pixels)
with a square map panel (``H x H``) on its right: the sensed occupancy, the
pheromone as a heat map, the planned path (a replan shows as the path
changing), the path flown so far, the threats, the vehicle, the goal and a
text line (time, replans, status).

The 3-D view is sim/video/camera.py (PyBullet's EGL plugin, hardware or Mesa's
llvmpipe, with a TinyRenderer fallback and one warning), the map panel
sim/video/panel.py (numpy and PIL); this module writes the frames as an MP4 and
re-exports their names a caller needs, so ``from sim.video.render import ...`` keeps working.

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
converts metres to cells (sim/sensing/sensor.py), nothing here does.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from sim.video.camera import CAMERAS, ChaseCamera, OverviewCamera, Renderer, attach_egl, detach_egl, egl_available
from sim.video.camera import check_camera, check_size
from sim.video.panel import MapPanel, cell_to_pixel, compose, render_panel

__all__ = [
    "CAMERAS",
    "ChaseCamera",
    "MapPanel",
    "OverviewCamera",
    "Recorder",
    "Renderer",
    "attach_egl",
    "cell_to_pixel",
    "check_recording",
    "VideoWriter",
    "compose",
    "detach_egl",
    "egl_available",
    "render_panel",
]

_X264_PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow")


# -- the video ----------------------------------------------------------------------
def check_recording(
    path: str | Path, fps: int, size: Sequence[int], camera: str, quality: float, preset: str
) -> tuple[Path, int, tuple[int, int]]:
    """Check a recording's settings (as :class:`Recorder` takes them) before anything starts.

    Returns
    -------
    path : Path
        The ``.mp4`` path.
    fps : int
        Frames per second of video.
    size : (int, int)
        (W, H) of the 3-D view, pixels.

    Raises
    ------
    ValueError
        Naming the setting that is wrong and what it accepts.
    """
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps <= 0:
        raise ValueError(f"fps must be a positive whole number of frames per second, e.g. 24; got {fps!r}")
    if not 1.0 <= quality <= 10.0:
        raise ValueError(f"quality must lie in [1, 10] (imageio's scale), got {quality!r}")
    if preset not in _X264_PRESETS:
        raise ValueError(f"unknown x264 preset {preset!r}; choose one of {', '.join(_X264_PRESETS)}")
    wh = check_size(size)
    check_camera(camera)
    out = Path(path)
    if out.suffix.lower() != ".mp4":
        raise ValueError(f"path must end in .mp4 (the writer makes H.264 MP4), got {str(path)!r}")
    return out, int(fps), wh


class VideoWriter:
    """The H.264 MP4 writer of :class:`Recorder` (imageio's ffmpeg), without a renderer.

    Parameters
    ----------
    path : Path
        Output ``.mp4``; its folder is created.
    fps : int
    quality : float
        imageio's 1-10 quality (7 maps to x264 CRF 15).
    preset : str
        x264 speed preset.

    Notes
    -----
    ffmpeg runs in its own process group and finishes the file when its
    input ends, so even a killed Python leaves a playable MP4.
    """

    def __init__(self, path: Path, fps: int, quality: float = 7.0, preset: str = "superfast"):
        import imageio.v2 as iio

        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = iio.get_writer(
            path,
            format="FFMPEG",
            mode="I",
            fps=fps,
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
            output_params=["-preset", preset, "-threads", "1", "-g", str(fps), "-movflags", "+faststart"],
        )

    def append(self, frame: np.ndarray) -> None:
        """Append one (H, W, 3) uint8 frame (the same size every time)."""
        self._writer.append_data(frame)

    def close(self) -> None:
        """Finish the file (ffmpeg writes the index)."""
        self._writer.close()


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
        self.path, self.fps, (self.width, self.height) = check_recording(path, fps, size, camera, quality, preset)
        self.period = 1.0 / self.fps  # seconds of simulated time per frame
        self.frames = 0
        self._next_t: float | None = None
        self._renderer = Renderer(client, (self.width, self.height), camera, egl, fps=self.fps)
        self.backend = self._renderer.backend
        self._frame = np.zeros((self.height, self.width + self.height, 3), np.uint8)
        self._panel = np.zeros((self.height, self.height, 3), np.uint8)
        try:
            self._writer: VideoWriter | None = VideoWriter(self.path, self.fps, quality, preset)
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
        self._writer.append(self._frame)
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
