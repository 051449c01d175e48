"""The flight's video rendered and encoded in a second process, beside the flight.

:class:`VideoProcess` starts (``spawn``, not ``fork``: PyBullet's and
numba's state stay in the parent) a process that rebuilds the world
(sim/video_replay.py) and records it; the flight sends it one small
:class:`~sim.video_replay.FrameMessage` per frame (poses, the panel's
text, the new rows of the path flown, the map layers and the plan only
when they changed) through a pipe, with a semaphore of ``queue_frames``
slots: the flight waits only when that many frames are waiting to be
drawn (bounded back-pressure), so rendering and encoding overlap the
simulation.

Failure:

- the render process fails: the next :meth:`VideoProcess.frame` or
  :meth:`VideoProcess.close` raises :class:`VideoProcessError` with the
  process's own error;
- the flight's process dies: the render process reads the end of its
  pipe (or sees its parent gone), finishes the file and ends (it is also
  a daemon);
- the MP4 is written to a hidden file beside ``path`` and moved onto
  ``path`` only once ffmpeg has finished it, so ``path`` never holds a
  half-written video.
"""

from __future__ import annotations

import contextlib
import copyreg
import io
import multiprocessing as mp
import os
import pickle
import signal
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import Any

import numpy as np

from sim.render import check_recording
from sim.sensor import GridFrame
from sim.video_replay import FrameMessage, VehicleLook
from worlds.spec import WorldSpec

__all__ = ["VideoProcess", "VideoProcessError"]

#: Seconds the flight waits at most for the render process to start and
#: to finish the file (a stalled process is killed and reported after it).
STALL_SECONDS = 120.0
_POLL = 0.25  # s between liveness checks while waiting


class VideoProcessError(RuntimeError):
    """The render process failed; the message says why and what to do."""


# -- the world across the process boundary ----------------------------------------
def _mapping_proxy(d: dict) -> MappingProxyType:
    return MappingProxyType(d)


def _dump_spec(spec: WorldSpec) -> bytes:
    """``spec`` pickled; its read-only mappings (MappingProxyType) travel as dicts and come back read-only."""
    buf = io.BytesIO()
    pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dispatch_table = copyreg.dispatch_table.copy()
    pickler.dispatch_table[MappingProxyType] = lambda m: (_mapping_proxy, (dict(m),))
    pickler.dump(spec)
    return buf.getvalue()


def _partial_path(path: Path) -> Path:
    return path.with_name(f".{path.stem}.{os.getpid()}.partial.mp4")


# -- the flight's side ------------------------------------------------------------
class VideoProcess:
    """Records the flight in a second process: the flight sends poses, not pixels.

    Parameters
    ----------
    spec : WorldSpec
        The world as flown (drawn scenario included).
    path : str or Path
        Output ``.mp4``; its folder is created.
    frame : GridFrame
        The grid's place in the world.
    look : VehicleLook
        How the vehicle's body is built.
    fps, size, camera, egl, quality, preset
        As for :class:`~sim.render.Recorder` (checked here, before the process starts).
    queue_frames : int
        Frames the flight may run ahead of the video before :meth:`frame` waits.
    sink : callable, optional
        Picklable; called in the render process with every (H, W + H, 3)
        uint8 frame before it is encoded (e.g. :class:`~sim.video_replay.RawFrameSink`).

    Attributes
    ----------
    frames : int
        Frames sent.
    backend : {"egl", "tiny", ""}
        The render process's renderer, once it has started ("" before).
    startup_seconds : float
        Wall seconds from the start to the render process being ready (nan before).
    """

    def __init__(
        self,
        spec: WorldSpec,
        path: str | Path,
        frame: GridFrame,
        look: VehicleLook,
        fps: int = 24,
        size: Sequence[int] = (640, 480),
        camera: str = "chase",
        egl: bool | None = None,
        quality: float = 7.0,
        preset: str = "superfast",
        queue_frames: int = 24,
        sink: Callable[[np.ndarray], None] | None = None,
    ):
        self.path, self.fps, self.size = check_recording(path, fps, size, camera, quality, preset)
        if isinstance(queue_frames, bool) or not isinstance(queue_frames, int) or queue_frames < 1:
            raise ValueError(f"queue_frames must be a whole number of frames >= 1, got {queue_frames!r}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.frames = 0
        self.backend = ""
        self.startup_seconds = float("nan")
        self._last_occ: np.ndarray | None = None
        self._last_tau: np.ndarray | None = None
        self._last_path: np.ndarray | None = None
        self._path_sent = False
        self._flown_sent = 0
        self._flown_last: np.ndarray | None = None
        self._closed = False
        ctx = mp.get_context("spawn")
        frames_in, self._frames = ctx.Pipe(duplex=False)  # the flight writes, the process reads
        self._slots = ctx.BoundedSemaphore(queue_frames)  # frames sent and not yet drawn
        self._results, child_end = ctx.Pipe(duplex=False)
        settings = dict(fps=self.fps, size=self.size, camera=camera, egl=egl, quality=quality, preset=preset, sink=sink)
        self._t0 = time.perf_counter()
        self._process = ctx.Process(
            target=_serve, name=f"pdaco-video:{self.path.name}", daemon=True,
            args=(_dump_spec(spec), frame, look, str(self.path), str(_partial_path(self.path)), settings,
                  frames_in, self._slots, child_end),
        )
        self._process.start()
        frames_in.close()  # the child holds these ends: EOF on either side means the other is gone
        child_end.close()

    # -- per frame --------------------------------------------------------------
    def frame(
        self,
        t: float,
        scene_time: float,
        position: Sequence[float],
        orientation: Sequence[float],
        velocity: Sequence[float],
        layers: tuple[np.ndarray, np.ndarray | None],
        path: np.ndarray | None,
        flown: np.ndarray,
        replans: int,
        status: str,
    ) -> None:
        """Send one frame; waits only while ``queue_frames`` frames are already waiting.

        Parameters
        ----------
        t : float, s
            Mission time.
        scene_time : float, s
            ``Scene.time``: when the threats were last moved to.
        position : (3,) m
        orientation : (4,) quaternion (x, y, z, w)
        velocity : (3,) m/s
        layers : (occupancy, pheromone or None)
            (rows, cols) maps, north up; sent only when their content changed.
        path : (m, 2) cells or None
            The current plan; sent only when it changed.
        flown : (k, 3) m
            The flown subsample so far (a growing prefix); only new rows are sent.
        replans : int
        status : str

        Raises
        ------
        VideoProcessError
            The render process failed or ended.
        RuntimeError
            After :meth:`close`.
        """
        if self._closed:
            raise RuntimeError(f"this VideoProcess is closed ({self.path}); make a new one to record again")
        self._check()
        msg = FrameMessage(
            float(t), float(scene_time), _floats(position, 3), _floats(orientation, 4), _floats(velocity, 3),
            int(replans), str(status), *self._flown_delta(flown), self._layers_delta(layers), *self._path_delta(path),
        )
        self._put(msg)
        self.frames += 1

    def _layers_delta(self, layers: tuple[np.ndarray, np.ndarray | None]) -> tuple[np.ndarray, np.ndarray | None] | None:
        occ, tau = layers
        same = self._last_occ is not None and np.array_equal(occ, self._last_occ) and (
            (tau is None and self._last_tau is None)
            or (tau is not None and self._last_tau is not None and np.array_equal(tau, self._last_tau, equal_nan=True))
        )
        if same:
            return None
        self._last_occ = np.array(occ, dtype=bool)
        self._last_tau = None if tau is None else np.array(tau, dtype=float)
        return self._last_occ, self._last_tau

    def _path_delta(self, path: np.ndarray | None) -> tuple[bool, np.ndarray | None]:
        if self._path_sent and (
            (path is None and self._last_path is None)
            or (path is not None and self._last_path is not None and np.array_equal(path, self._last_path))
        ):
            return False, None
        self._path_sent = True
        self._last_path = None if path is None else np.array(path)
        return True, self._last_path

    def _flown_delta(self, flown: np.ndarray) -> tuple[int, np.ndarray]:
        """(index of the first new row, the new rows): the rows sent before are kept by the process."""
        n = len(flown)
        start = self._flown_sent
        if n < start or (start and not np.array_equal(flown[start - 1], self._flown_last)):
            start = 0  # not the same growing prefix: send it all again
        rows = np.array(flown[start:n], dtype=float).reshape(-1, 3)
        self._flown_sent = n
        self._flown_last = np.array(flown[n - 1], dtype=float) if n else None
        return start, rows

    def _put(self, msg: FrameMessage | None) -> None:
        """Send ``msg`` once a slot is free (None, the end, needs none)."""
        t_wait = time.perf_counter()
        while msg is not None and not self._slots.acquire(timeout=_POLL):
            self._check()
            if not self.backend and time.perf_counter() - t_wait > STALL_SECONDS:
                self._closed = True
                self._kill()
                raise VideoProcessError(
                    f"the video process for {self.path} did not start within {STALL_SECONDS:g} s; "
                    "check that `python -c 'import sim.video_replay'` runs, or record with egl=False"
                )
        try:
            self._frames.send(msg)
        except OSError:  # BrokenPipeError: the process is gone
            self._check()
            self._fail("its end of the pipe is closed", "")

    # -- the render process's news ------------------------------------------------
    def _check(self) -> None:
        """Read what the render process reported; raise if it failed or is gone."""
        while self._results.poll():
            try:
                kind, *rest = self._results.recv()
            except EOFError:
                break
            if kind == "ready":
                self.backend, self.startup_seconds = rest[0], time.perf_counter() - self._t0
            elif kind == "error":
                self._fail(rest[0], rest[1])
            elif kind == "closed":
                return
        if not self._process.is_alive():
            code = self._process.exitcode
            self._fail(f"it ended with exit code {code} before the flight was over", "")

    def _fail(self, why: str, detail: str) -> None:
        self._closed = True
        self._kill()
        raise VideoProcessError(
            f"recording {self.path} failed in the video process: {why}. "
            f"{'Its traceback ends: ' + detail.strip().splitlines()[-1] + '. ' if detail else ''}"
            "Fly without a video (record=None / --no-video), or with egl=False if the EGL renderer is the cause; "
            f"the frames rendered before the failure, if any, are in {self.path}."
        )

    def _kill(self) -> None:
        with contextlib.suppress(OSError):
            self._frames.close()
        if self._process.is_alive():
            self._process.terminate()  # the process finishes the file on SIGTERM
            self._process.join(10.0)
            if self._process.is_alive():
                self._process.kill()
                self._process.join()

    # -- the end --------------------------------------------------------------------
    def close(self) -> None:
        """Render the frames still queued, finish the MP4 at ``path``; raise if the process failed. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self._put(None)
            deadline = time.perf_counter() + STALL_SECONDS
            while time.perf_counter() < deadline:
                if self._results.poll(_POLL):
                    try:
                        kind, *rest = self._results.recv()
                    except EOFError:
                        break
                    if kind == "closed":
                        self._process.join(STALL_SECONDS)
                        return
                    if kind == "error":
                        self._fail(rest[0], rest[1])
                    if kind == "ready":
                        self.backend, self.startup_seconds = rest[0], time.perf_counter() - self._t0
                elif not self._process.is_alive():
                    break
            self._fail("it did not finish the file" + (" in time" if self._process.is_alive() else ""), "")
        finally:
            self._kill()
            self._results.close()

    def __enter__(self) -> VideoProcess:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            with contextlib.suppress(Exception):
                self.close()


def _floats(v: Sequence[float], n: int) -> tuple[float, ...]:
    out = tuple(float(x) for x in v)
    if len(out) != n:
        raise ValueError(f"expected {n} numbers, got {len(out)}: {v!r}")
    return out


# -- the render process's side ------------------------------------------------------
def _tell(results: Any, *news: object) -> None:
    """Report to the flight; a flight that is gone (broken pipe) does not stop the video being finished."""
    with contextlib.suppress(OSError):
        results.send(news)


def _serve(spec_bytes: bytes, frame: GridFrame, look: VehicleLook, path: str, partial: str,
           settings: dict[str, Any], frames: Any, slots: Any, results: Any) -> None:
    """The render process: build the world, record every message until None, move the file into place."""

    def _stop(signum: int, _frame: object) -> None:
        raise SystemExit(f"signal {signum}")

    signal.signal(signal.SIGTERM, _stop)
    replay = None
    parent = mp.parent_process()
    try:
        from sim.video_replay import Replay  # here, so that a failing import is reported, not lost

        replay = Replay(pickle.loads(spec_bytes), frame, look, partial, **settings)
        _tell(results, "ready", replay.backend)
        while True:
            if not frames.poll(1.0):
                if parent is not None and not parent.is_alive():
                    break  # the flight is gone: finish what we have
                continue
            try:
                msg = frames.recv()
            except EOFError:
                break  # the flight is gone (or closed its end): finish what we have
            if msg is None:
                break
            replay.frame(msg)
            slots.release()
        replay.close()
        os.replace(partial, path)
        _tell(results, "closed", replay.frames)
    except BaseException as err:  # noqa: BLE001 - reported to the flight, which raises
        with contextlib.suppress(BaseException):
            if replay is not None:
                replay.close()
                if replay.frames:
                    os.replace(partial, path)  # what was rendered plays
        _tell(results, "error", f"{type(err).__name__}: {err}", traceback.format_exc())
    finally:
        with contextlib.suppress(OSError):
            os.unlink(partial)
