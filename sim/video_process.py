"""The flight's video rendered in render processes beside the flight, frames taken in turn.

:class:`VideoProcess` starts ``workers`` render processes (``spawn``, not
``fork``: PyBullet's and numba's state stay in the parent), each of which
rebuilds the world (sim/video_replay.py). The flight sends every process
one small :class:`~sim.video_replay.FrameMessage` per frame (poses, the
panel's text, the new rows of the path flown; the map layers and the plan
only when they changed); process ``k`` of ``n`` draws frames ``k, k + n,
...`` into slots of a shared-memory ring and follows the others (the map,
the chase camera's smoothing) without drawing them. A thread of the
flight's process hands the slots to ffmpeg in order (imageio, as
:class:`~sim.render.Recorder` does), so encoding overlaps too.

Back-pressure is bounded: at most ``queue_frames`` frames are sent and not
yet encoded; :meth:`VideoProcess.frame` waits only while that many are.

Failure:

- a render process fails or dies: the next :meth:`VideoProcess.frame` or
  :meth:`VideoProcess.close` raises :class:`VideoProcessError` with its
  own error;
- the flight's process dies: the render processes read the end of their
  pipe (or see their parent gone) and end; ffmpeg finishes the file of
  the frames it has;
- the MP4 is written to ``<name>.partial.mp4`` beside ``path`` and moved
  onto ``path`` once ffmpeg has finished it, so ``path`` never holds a
  half-written video.
"""

from __future__ import annotations

import collections
import contextlib
import copyreg
import io
import multiprocessing as mp
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from multiprocessing import connection
from multiprocessing.shared_memory import SharedMemory
from pathlib import Path
from types import MappingProxyType, TracebackType
from typing import Any

import numpy as np

from sim.render import VideoWriter, check_recording
from sim.sensor import GridFrame
from sim.video_replay import FrameMessage, VehicleLook
from worlds.spec import WorldSpec

__all__ = ["VideoProcess", "VideoProcessError"]

#: Seconds without any news from the render processes after which the
#: flight gives up on them (start-up, a frame, the end of the file).
STALL_SECONDS = 120.0
#: Shared-memory frame slots per render process.
SLOTS = 2
_POLL = 0.25  # s between liveness checks while waiting


class VideoProcessError(RuntimeError):
    """A render process failed; the message says why and what to do."""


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


@contextlib.contextmanager
def _main_module_hidden() -> Iterator[None]:
    """Start a spawned process without it running the caller's ``__main__`` again.

    ``spawn`` re-imports the parent's main script in the child so that its
    functions can be targets; ours (``_serve``) lives in this module, and a
    script that makes a Mission at top level (no ``if __name__ ==
    "__main__"`` guard) would otherwise fly again in the render process.
    """
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__spec__", "__file__") if main is not None and k in main.__dict__}
    try:
        if main is not None:
            main.__dict__.pop("__file__", None)
            main.__spec__ = None
        yield
    finally:
        if main is not None:
            main.__dict__.pop("__spec__", None)
            main.__dict__.update(saved)


#: Environment of the render processes where the caller has not set these:
#: one llvmpipe thread and one BLAS thread each. Two processes each drawing
#: on one thread keep two cores busy; llvmpipe's default (a thread per
#: core, per process) oversubscribes them (0.8x against 1.0-1.3x real time
#: on the battlefield here).
CHILD_ENV = {"LP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@contextlib.contextmanager
def _child_environment() -> Iterator[None]:
    """``os.environ`` with :data:`CHILD_ENV` (where unset) while the render processes start."""
    added = {k: v for k, v in CHILD_ENV.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def partial_path(path: Path) -> Path:
    """Where the video is written until it is finished: ``<name>.partial.mp4`` beside ``path``."""
    return path.with_name(f"{path.stem}.partial.mp4")


# -- the flight's side ------------------------------------------------------------
class VideoProcess:
    """Records the flight in render processes: the flight sends poses, not pixels.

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
        As for :class:`~sim.render.Recorder` (checked here, before any process starts).
    workers : int
        Render processes, drawing frames in turn (2 keeps both cores of a
        2-core machine busy: one process alone leaves a core idle while it
        reads its image back and draws the panel).
    queue_frames : int
        Frames the flight may run ahead of the encoder before :meth:`frame` waits.
    sink : callable, optional
        Called (in this process, in frame order) with every (H, W + H, 3)
        uint8 frame before it is encoded; the array is reused afterwards.

    Attributes
    ----------
    frames : int
        Frames sent.
    written : int
        Frames encoded.
    backend : {"egl", "tiny", ""}
        The render processes' renderer, once they have started ("" before).
    startup_seconds : float
        Wall seconds from the start to the last render process being ready (nan before).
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
        workers: int = 2,
        queue_frames: int = 24,
        sink: Callable[[np.ndarray], None] | None = None,
    ):
        self.path, self.fps, (w, h) = check_recording(path, fps, size, camera, quality, preset)
        for name, v, low in (("workers", workers, 1), ("queue_frames", queue_frames, 1)):
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"{name} must be a whole number >= {low}, got {v!r}")
        self.frames = self.written = 0
        self.backend = ""
        self.startup_seconds = float("nan")
        self._n = workers
        self._shape = (h, w + h, 3)
        self._nbytes = h * (w + h) * 3
        self._sink = sink
        self._last_occ: np.ndarray | None = None
        self._last_tau: np.ndarray | None = None
        self._last_path: np.ndarray | None = None
        self._path_sent = False
        self._flown_sent = 0
        self._flown_last: np.ndarray | None = None
        self._closed = False
        self._error: str | None = None
        self._total: int | None = None  # frames to encode, known at close
        self._ready = 0
        self._t0 = time.time()  # wall clock: the processes report when they were ready on the same clock
        self._partial = partial_path(self.path)
        self._processes: list[Any] = []
        self._frames: list[Any] = []
        self._news: list[Any] = []
        self._shm = SharedMemory(create=True, size=workers * SLOTS * self._nbytes)
        ctx = mp.get_context("spawn")
        self._slots = threading.BoundedSemaphore(queue_frames)  # sent and not yet encoded
        self._free = [ctx.BoundedSemaphore(SLOTS) for _ in range(workers)]  # free ring slots per process
        try:
            self._writer: VideoWriter | None = VideoWriter(self._partial, self.fps, quality, preset)
            settings = dict(fps=self.fps, size=(w, h), camera=camera, egl=egl)
            spec_bytes = _dump_spec(spec)
            with _main_module_hidden(), _child_environment():
                for k in range(workers):
                    frames_in, frames_out = ctx.Pipe(duplex=False)  # the flight writes, process k reads
                    news_in, news_out = ctx.Pipe(duplex=False)  # process k writes, the encoder thread reads
                    proc = ctx.Process(
                        target=_serve, name=f"pdaco-video-{k}:{self.path.name}", daemon=True,
                        args=(k, workers, spec_bytes, frame, look, settings, frames_in, news_out, self._free[k],
                              self._shm.name, self._shape),
                    )
                    proc.start()
                    frames_in.close()  # each end lives in one process only: EOF means the other is gone
                    news_out.close()
                    self._processes.append(proc)
                    self._frames.append(frames_out)
                    self._news.append(news_in)
        except BaseException:
            self._stop()
            raise
        self._encoder = threading.Thread(target=self._encode, name="pdaco-video-encoder", daemon=True)
        self._encoder.start()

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
        """Send one frame; waits only while ``queue_frames`` frames are sent and not yet encoded.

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
            A render process (or the encoder) failed.
        RuntimeError
            After :meth:`close`.
        """
        if self._closed:
            raise RuntimeError(f"this VideoProcess is closed ({self.path}); make a new one to record again")
        self._raise_if_failed()
        msg = FrameMessage(
            float(t), float(scene_time), _floats(position, 3), _floats(orientation, 4), _floats(velocity, 3),
            int(replans), str(status), *self._flown_delta(flown), self._layers_delta(layers), *self._path_delta(path),
        )
        while not self._slots.acquire(timeout=_POLL):
            self._raise_if_failed()
        self._send(pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL))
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
        """(index of the first new row, the new rows): the rows sent before are kept by the processes."""
        n = len(flown)
        start = self._flown_sent
        if n < start or (start and not np.array_equal(flown[start - 1], self._flown_last)):
            start = 0  # not the same growing prefix: send it all again
        rows = np.array(flown[start:n], dtype=float).reshape(-1, 3)
        self._flown_sent = n
        self._flown_last = np.array(flown[n - 1], dtype=float) if n else None
        return start, rows

    def _send(self, data: bytes) -> None:
        for k, conn in enumerate(self._frames):
            try:
                conn.send_bytes(data)
            except OSError:  # BrokenPipeError: process k is gone
                time.sleep(_POLL)  # let the encoder thread read its last words
                self._raise_if_failed()
                self._fail(f"render process {k} is gone (exit code {self._processes[k].exitcode})")

    # -- the encoder thread: slots to ffmpeg, in frame order -------------------------
    def _encode(self) -> None:
        waiting: list[collections.deque] = [collections.deque() for _ in range(self._n)]
        listening = list(self._news)  # the pipes of processes that have not said they are done
        last_news = time.perf_counter()
        try:
            while self._total is None or self.written < self._total:
                k = self.written % self._n
                if waiting[k]:
                    i, slot = waiting[k].popleft()
                    assert i == self.written, (i, self.written)
                    offset = (k * SLOTS + slot) * self._nbytes
                    frame = np.ndarray(self._shape, np.uint8, buffer=self._shm.buf, offset=offset)
                    if self._sink is not None:
                        self._sink(frame)
                    self._writer.append(frame)
                    del frame  # no view of the shared memory may outlive it
                    self._free[k].release()
                    self._slots.release()
                    self.written += 1
                    continue
                ready = connection.wait(listening, timeout=_POLL) if listening else []
                for conn in ready:
                    j = self._news.index(conn)
                    try:
                        news = conn.recv()
                    except EOFError:
                        self._news_gone(j)
                        return
                    last_news = time.perf_counter()
                    if news[0] == "closed":
                        listening.remove(conn)  # its frames came before this
                    elif news[0] == "frame":
                        waiting[j].append(news[1:])
                    elif news[0] == "ready":
                        self._ready += 1
                        self.backend = news[1]
                        if self._ready == self._n:
                            self.startup_seconds = news[2] - self._t0
                    elif news[0] == "error":
                        self._error = f"render process {j} failed: {news[1]} (its traceback ends: {news[2]})"
                        return
                if not listening and not waiting[k]:
                    self._error = f"render process {k} ended without frame {self.written}"
                    return
                if not ready and time.perf_counter() - last_news > STALL_SECONDS:
                    self._error = f"the render processes sent nothing for {STALL_SECONDS:g} s"
                    return
        except BaseException as err:  # noqa: BLE001 - reported to the flight, which raises
            self._error = f"the encoder failed: {type(err).__name__}: {err}"
        finally:
            if self._error is not None:
                with contextlib.suppress(ValueError):  # every slot already free
                    self._slots.release()  # wake a waiting frame() so that it sees the error
                self._terminate()

    def _news_gone(self, j: int) -> None:
        proc = self._processes[j]
        proc.join(1.0)
        self._error = f"render process {j} ended (exit code {proc.exitcode}) before the flight was over"

    def _raise_if_failed(self) -> None:
        if self._error is not None:
            self._fail(self._error)

    def _fail(self, why: str) -> None:
        self._closed = True
        self._stop()
        raise VideoProcessError(
            f"recording {self.path} failed: {why}. Fly without a video (record=None / --no-video), or with "
            "egl=False if the EGL renderer is the cause; the frames encoded before the failure, if any, are in "
            f"{self.path}."
        )

    # -- the end --------------------------------------------------------------------
    def close(self) -> None:
        """Encode the frames still on their way, finish the MP4 at ``path``; raise if a process failed.

        Idempotent.
        """
        if self._closed:
            return
        self._closed = True
        self._raise_if_failed()
        self._total = self.frames
        try:
            self._send(pickle.dumps(None))
        except VideoProcessError:
            raise
        self._encoder.join(STALL_SECONDS + 10.0)
        if self._encoder.is_alive():
            self._error = self._error or "the encoder did not finish"
        self._raise_if_failed()
        self._stop()

    def _terminate(self) -> None:
        for conn in self._frames:
            with contextlib.suppress(OSError):
                conn.close()
        for proc in self._processes:
            if proc.is_alive():
                proc.terminate()
        for proc in self._processes:
            proc.join(10.0)
            if proc.is_alive():
                proc.kill()
                proc.join()

    def _stop(self) -> None:
        """End the processes and the encoder, finish the file and move it into place (if it has frames)."""
        self._terminate()
        if getattr(self, "_encoder", None) is not None and self._encoder is not threading.current_thread():
            self._total = self.written  # an encoder still waiting stops now
            self._encoder.join(STALL_SECONDS)
        writer, self._writer = getattr(self, "_writer", None), None
        try:
            if writer is not None:
                writer.close()
                if self.written:
                    os.replace(self._partial, self.path)
        finally:
            with contextlib.suppress(OSError):
                self._partial.unlink()
            for conn in self._news:
                conn.close()
            self._news = []
            with contextlib.suppress(Exception):
                self._shm.close()
                self._shm.unlink()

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


# -- a render process ----------------------------------------------------------------
def _serve(k: int, n: int, spec_bytes: bytes, frame: GridFrame, look: VehicleLook, settings: dict[str, Any],
           frames: Any, news: Any, free: Any, shm_name: str, shape: tuple[int, int, int]) -> None:
    """Render process ``k`` of ``n``: follow every message, draw frames ``k, k + n, ...`` into the ring."""

    def _stop(signum: int, _frame: object) -> None:
        raise SystemExit(f"signal {signum}")

    def _tell(*what: object) -> None:
        with contextlib.suppress(OSError):  # a flight that is gone reads nothing
            news.send(what)

    signal.signal(signal.SIGTERM, _stop)
    parent = mp.parent_process()
    replay = shm = None
    nbytes = shape[0] * shape[1] * shape[2]
    try:
        from sim.video_replay import Replay  # here, so that a failing import is reported, not lost

        shm = SharedMemory(name=shm_name)  # the flight's process owns (and unlinks) it; one resource tracker
        replay = Replay(pickle.loads(spec_bytes), frame, look, **settings)
        _tell("ready", replay.backend, time.time())
        i = drawn = 0
        while True:
            if not frames.poll(1.0):
                if parent is not None and not parent.is_alive():
                    break
                continue
            try:
                msg = pickle.loads(frames.recv_bytes())
            except EOFError:
                break  # the flight is gone
            if msg is None:
                break
            if i % n == k:
                while not free.acquire(timeout=1.0):
                    if parent is not None and not parent.is_alive():
                        raise SystemExit("the flight is gone")
                slot = drawn % SLOTS
                out = np.ndarray(shape, np.uint8, buffer=shm.buf, offset=(k * SLOTS + slot) * nbytes)
                replay.frame(msg, out=out)
                del out
                _tell("frame", i, slot)
                drawn += 1
            else:
                replay.frame(msg, draw=False)
            i += 1
        _tell("closed", i)
    except BaseException as err:  # noqa: BLE001 - reported to the flight, which raises
        _tell("error", f"{type(err).__name__}: {err}", traceback.format_exc().strip().splitlines()[-1])
    finally:
        with contextlib.suppress(BaseException):
            if replay is not None:
                replay.close()
        with contextlib.suppress(BaseException):
            if shm is not None:
                shm.close()
