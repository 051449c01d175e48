"""The flight's video rendered in render processes beside the flight, frames taken in turn.

:class:`VideoProcess` starts (``spawn``, not ``fork``: PyBullet's and
numba's state stay in the parent) ``workers`` render processes, each of
which rebuilds the world (sim/video/replay.py), and an encoder process.
The flight sends every render process one small
:class:`~sim.video.replay.FrameMessage` per frame (poses, the panel's
text, the new rows of the path flown; the map layers and the plan only
when they changed). Render process ``k`` of ``n`` draws frames ``k, k +
n, ...`` into its slots of a shared-memory ring and follows the others
(the map, the chase camera's smoothing) without drawing them; the encoder
hands the slots to ffmpeg in frame order (imageio, with
:class:`~sim.video.render.Recorder`'s settings). Nothing big is pickled: a frame
crosses processes once, through shared memory.

Back-pressure is bounded: at most ``queue_frames`` frames are sent and not
yet encoded; :meth:`VideoProcess.frame` waits only while that many are.

Failure:

- the MP4 is written to ``<name>.partial.mp4`` beside ``path`` and moved
  onto ``path`` by :meth:`VideoProcess.close` only once ffmpeg has finished
  it and the flight says it finished (``close(finished=True)``), so
  ``path`` never holds a half-written or a cut-short video, and an earlier
  video there is kept until a whole new one replaces it;
- a render process or the encoder fails or dies: the next
  :meth:`VideoProcess.frame` or :meth:`VideoProcess.close` raises
  :class:`VideoProcessError` with its own error; the frames encoded so far
  are in the partial file, which stays beside ``path`` (named in the
  message; removed if it holds no frame);
- the flight stops short (``close(finished=False)``: an interrupted or
  failed flight): the frames sent are encoded into the partial file, which
  stays beside ``path``;
- the flight's process dies: the render processes read the end of their
  pipes (or see their parent gone), draw what they were sent and end; the
  encoder writes those frames and finishes the partial file, which stays;
- Ctrl-C or SIGTERM sent to the terminal's process group is the flight's to
  handle: the render and encoder processes start with SIGINT ignored and
  move to their own process group first thing (ffmpeg runs in its own), so
  they never print a traceback of their own; the flight ends them.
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

from sim.video.render import VideoWriter, check_recording
from sim.world.frame import GridFrame
from sim.video.replay import FrameMessage, VehicleLook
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
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while child processes start, so that they start with it ignored: an ignored
    signal stays ignored across exec, and Python then installs no KeyboardInterrupt handler.
    (In a thread other than the main one, signal dispositions cannot be changed: nothing is done.)"""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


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
    """Where an output of an unfinished flight goes: ``<name>.partial<suffix>`` beside ``path``
    (the video until it is finished, ``NAME.partial.mp4``; an interrupted flight's log)."""
    path = Path(path)
    return path.with_name(f"{path.stem}.partial{path.suffix or '.mp4'}")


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
        As for :class:`~sim.video.render.Recorder` (checked here, before any process starts).
        The preset defaults to "ultrafast": the same frames at the same CRF,
        encoded in about a third of superfast's time (the battlefield's
        recorded flight 42 s instead of 48 s on 2 cores) for a file about
        1.6 times larger.
    workers : int
        Render processes, drawing frames in turn (2 keeps both cores of a
        2-core machine busy: one process alone leaves a core idle while it
        reads its image back and draws the panel).
    queue_frames : int
        Frames the flight may run ahead of the encoder before :meth:`frame` waits.
    sink : callable, optional
        Picklable; called in the encoder process, in frame order, with every
        (H, W + H, 3) uint8 frame before it is encoded (the array is reused
        afterwards), e.g. :class:`~sim.video.replay.RawFrameSink`.

    Attributes
    ----------
    frames : int
        Frames sent.
    written : int
        Frames encoded, as of :meth:`close`.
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
        preset: str = "ultrafast",
        workers: int = 2,
        queue_frames: int = 24,
        sink: Callable[[np.ndarray], None] | None = None,
    ):
        self.path, self.fps, (w, h) = check_recording(path, fps, size, camera, quality, preset)
        _check_count("workers", workers)
        _check_count("queue_frames", queue_frames)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        #: Where the video is written until it is finished (and where it stays if it never is).
        self.partial = partial_path(self.path)
        #: Where the video is now: ``path`` once finished, else the partial file or None (no frame encoded).
        self.kept: Path | None = None
        self.frames = self.written = 0
        self.backend = ""
        self.startup_seconds = float("nan")
        self._nothing_sent()
        self._closed = False
        self._t0 = time.time()  # wall clock: the processes report when they were ready on the same clock
        self._processes: list[Any] = []
        self._frames: list[Any] = []
        shape = (h, w + h, 3)
        ctx = mp.get_context("spawn")
        results_out = self._open_ring(ctx, workers, queue_frames, shape)
        try:
            settings = dict(fps=self.fps, size=(w, h), camera=camera, egl=egl)
            spec_bytes = _dump_spec(spec)
            with _main_module_hidden(), _child_environment(), _sigint_ignored():
                news = self._start_renderers(ctx, spec_bytes, frame, look, settings, shape)
                self._start(ctx, _encode, "pdaco-video-encoder",
                            (news, self._free, self._slots, results_out, self._shm.name, shape, str(self.path),
                             str(self.partial), self.fps, quality, preset, sink, self._t0))
                for conn in news:
                    conn.close()
                results_out.close()
        except BaseException:
            self._terminate()
            self._release()
            raise

    def _open_ring(self, ctx: Any, workers: int, queue_frames: int, shape: tuple[int, int, int]) -> Any:
        """Make the shared-memory ring (``SLOTS`` frames of ``shape`` uint8 per render process),
        its semaphores and the encoder's results pipe; returns the pipe's end for the encoder."""
        height, width, _ = shape
        self._shm = SharedMemory(create=True, size=workers * SLOTS * height * width * 3)
        self._slots = ctx.BoundedSemaphore(queue_frames)  # frames sent and not yet encoded
        # Free ring slots per render process; held here until the processes have them (spawn
        # rebuilds a semaphore by name, which is gone once the last reference to it is).
        self._free = [ctx.BoundedSemaphore(SLOTS) for _ in range(workers)]
        self._results, results_out = ctx.Pipe(duplex=False)  # the encoder writes, the flight reads
        return results_out

    def _start_renderers(self, ctx: Any, spec_bytes: bytes, frame: GridFrame, look: VehicleLook,
                         settings: dict[str, Any], shape: tuple[int, int, int]) -> list[Any]:
        """Start a render process per ring part (``self._free``); returns the ends the encoder
        reads their news from, in process order."""
        workers = len(self._free)
        news = []
        for k in range(workers):
            frames_in, frames_out = ctx.Pipe(duplex=False)  # the flight writes, process k reads
            news_in, news_out = ctx.Pipe(duplex=False)  # process k writes, the encoder reads
            self._start(ctx, _serve, f"pdaco-video-{k}", (k, workers, spec_bytes, frame, look, settings,
                                                          frames_in, news_out, self._free[k], self._shm.name, shape))
            frames_in.close()  # each end lives in one process only: EOF means the other is gone
            news_out.close()
            self._frames.append(frames_out)
            news.append(news_in)
        return news

    def _start(self, ctx: Any, target: Callable[..., None], name: str, args: tuple) -> None:
        proc = ctx.Process(target=target, name=f"{name}:{self.path.name}", args=args, daemon=True)
        proc.start()
        self._processes.append(proc)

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
            A render process or the encoder failed.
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
        while not self._slots.acquire(timeout=_POLL):
            self._check()
        self._send(pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL))
        self.frames += 1

    def _nothing_sent(self) -> None:
        """The memory of what the render processes hold already (the deltas below): nothing yet."""
        self._last_occ: np.ndarray | None = None
        self._last_tau: np.ndarray | None = None
        self._last_path: np.ndarray | None = None
        self._path_sent = False
        self._flown_sent = 0
        self._flown_last: np.ndarray | None = None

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
            except OSError:  # BrokenPipeError: render process k is gone
                self._wait_for_news(_POLL * 4)
                self._fail(f"render process {k} is gone (exit code {self._processes[k].exitcode})")

    # -- the encoder's news -----------------------------------------------------------
    def _check(self) -> None:
        """Read the encoder's news; raise if a process failed or is gone."""
        while self._results.poll():
            if self._read_news() in ("closed", "eof"):
                break
        for proc in self._processes:
            if not proc.is_alive():
                self._wait_for_news(_POLL * 4)  # its last words may be on their way
                self._fail(f"{proc.name} ended (exit code {proc.exitcode}) before the flight was over")

    def _read_news(self) -> str:
        try:
            kind, *rest = self._results.recv()
        except EOFError:
            return "eof"
        if kind == "ready":
            self.backend, self.startup_seconds = rest[0], rest[1] - self._t0
        elif kind == "error":
            self._fail(rest[0])
        elif kind == "closed":
            self.written = rest[0]
        return kind

    def _wait_for_news(self, seconds: float) -> str:
        """The next news within ``seconds`` ("" if none); raises on an error."""
        if self._results.poll(seconds):
            return self._read_news()
        return ""

    def _fail(self, why: str) -> None:
        self._closed = True
        self._terminate()
        self._release()
        self.kept = self.partial if self.partial.exists() else None
        where = (f"the frames encoded before the failure are in {self.partial}" if self.kept is not None
                 else "no frame was encoded")
        raise VideoProcessError(
            f"recording {self.path} failed: {why}. Fly without a video (record=None / --no-video), or with "
            f"egl=False if the EGL renderer is the cause; {where}, and {self.path} was left as it was."
        )

    # -- the end --------------------------------------------------------------------
    def close(self, finished: bool = True) -> None:
        """Encode the frames still on their way and finish the MP4; raise if a process failed.

        Parameters
        ----------
        finished : bool
            The flight ran to its end: the finished file replaces ``path``. False (an
            interrupted or failed flight): it stays at :attr:`partial` beside ``path``, and an
            earlier video at ``path`` is kept. :attr:`kept` says where the video is.

        Idempotent.
        """
        if self._closed:
            return
        self._check()
        self._closed = True
        self._send(pickle.dumps(None))
        for conn in self._frames:
            conn.close()  # the render processes end after the frames they have
        deadline = time.perf_counter() + STALL_SECONDS
        try:
            while time.perf_counter() < deadline:
                news = self._wait_for_news(_POLL)
                if news == "closed":
                    self._keep(finished)
                    return
                if news == "eof" or (not news and not self._processes[-1].is_alive()):
                    self._fail(f"the encoder ended (exit code {self._processes[-1].exitcode}) "
                               "without finishing the file")
            self._fail(f"the file was not finished within {STALL_SECONDS:g} s")
        finally:
            self._terminate()
            self._release()

    def _keep(self, finished: bool) -> None:
        """Where the finished file goes: onto ``path`` (a finished flight), else it stays partial."""
        if not self.partial.exists():
            return
        if not finished:
            self.kept = self.partial
            return
        try:
            os.replace(self.partial, self.path)
        except OSError as err:
            self.kept = self.partial
            raise VideoProcessError(f"the video was finished in {self.partial} but could not be moved onto "
                                    f"{self.path} ({err.strerror or err}); it stays in {self.partial}") from None
        self.kept = self.path

    def _terminate(self) -> None:
        """End the processes (after close(), they have ended already)."""
        for conn in self._frames:
            with contextlib.suppress(OSError):
                conn.close()
        for proc in self._processes:
            proc.join(0.0 if proc.is_alive() else 1.0)
            if proc.is_alive():
                proc.terminate()  # the encoder finishes the file on SIGTERM
        for proc in self._processes:
            proc.join(10.0)
            if proc.is_alive():
                proc.kill()
                proc.join()

    def _release(self) -> None:
        with contextlib.suppress(OSError):
            self._results.close()
        with contextlib.suppress(Exception):
            self._shm.close()
            self._shm.unlink()

    def __enter__(self) -> VideoProcess:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close(finished=exc_type is None)

    def __del__(self) -> None:
        if not getattr(self, "_closed", True):
            with contextlib.suppress(Exception):
                self.close(finished=False)  # never closed: the flight did not say it finished


def _check_count(name: str, v: object) -> None:
    """Raise ValueError unless ``v`` is a whole number >= 1 (a bool is not)."""
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ValueError(f"{name} must be a whole number >= 1, got {v!r}")


def _floats(v: Sequence[float], n: int) -> tuple[float, ...]:
    out = tuple(float(x) for x in v)
    if len(out) != n:
        raise ValueError(f"expected {n} numbers, got {len(out)}: {v!r}")
    return out


# -- the encoder process --------------------------------------------------------------
def _stop_on_signal(signum: int, _frame: object) -> None:
    """SIGTERM in a child: leave through SystemExit, so its finally blocks close the files."""
    raise SystemExit(f"signal {signum}")


def _deaf() -> None:
    """The child's work is over and it is cleaning up: a SIGTERM from now on would only cut the
    clean-up short (or raise during the interpreter's shutdown, a traceback on the flight's
    terminal), so it is ignored; a child that hangs is killed by the flight after 10 s."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _own_group() -> None:
    """Leave the flight's process group: a Ctrl-C or a SIGTERM sent to the terminal's group is the
    flight's to handle (it finishes or abandons the video); the flight ends this process itself."""
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)


def _teller(conn: Any) -> Callable[..., None]:
    """A function sending its arguments as one tuple on ``conn``, silent when the other end is gone
    (a flight that died reads nothing)."""

    def tell(*what: object) -> None:
        with contextlib.suppress(OSError):
            conn.send(what)

    return tell


def _slot_view(shm: SharedMemory, shape: tuple[int, int, int], k: int, slot: int) -> np.ndarray:
    """The (H, W + H, 3) uint8 frame in slot ``slot`` of render process ``k``'s part of the ring
    (a view of the shared memory: none may outlive it)."""
    nbytes = shape[0] * shape[1] * shape[2]
    return np.ndarray(shape, np.uint8, buffer=shm.buf, offset=(k * SLOTS + slot) * nbytes)


class _Inbox:
    """The encoder's side of the render processes' news pipes.

    Parameters
    ----------
    news : list of Connection
        Render process ``k``'s news, at ``k``.
    tell : callable
        Sends the flight its news (:func:`_teller`).

    Attributes
    ----------
    waiting : list of deque of (int, int)
        Per render process, its drawn frames not yet encoded: (frame index, slot), in order.
    listening : list of Connection
        The pipes of render processes that have not said they are done.
    """

    def __init__(self, news: list[Any], tell: Callable[..., None]):
        self.news = news
        self.tell = tell
        self.waiting: list[collections.deque] = [collections.deque() for _ in range(len(news))]
        self.listening = list(news)
        self.ready = 0
        self.last_news = time.perf_counter()

    def take(self, timeout: float) -> None:
        """Read what the render processes said within ``timeout`` s; raise RuntimeError on a
        failure, a process gone without a word, or :data:`STALL_SECONDS` without any news."""
        n = len(self.news)
        for conn in connection.wait(self.listening, timeout=timeout):
            j = self.news.index(conn)
            try:
                what = conn.recv()
            except EOFError:
                raise RuntimeError(f"render process {j} ended without a word (killed?)") from None
            self.last_news = time.perf_counter()
            if what[0] == "closed":
                self.listening.remove(conn)  # its frames came before this
            elif what[0] == "frame":
                self.waiting[j].append(what[1:])
            elif what[0] == "ready":
                self.ready += 1
                if self.ready == n:
                    self.tell("ready", what[1], what[2])
            elif what[0] == "error":
                raise RuntimeError(f"render process {j} failed: {what[1]} (its traceback ends: {what[2]})")
        if time.perf_counter() - self.last_news > STALL_SECONDS:
            raise RuntimeError(f"the render processes sent nothing for {STALL_SECONDS:g} s")


def _encode(news: list[Any], free: list[Any], slots: Any, results: Any, shm_name: str, shape: tuple[int, int, int],
            path: str, partial: str, fps: int, quality: float, preset: str,
            sink: Callable[[np.ndarray], None] | None, t0: float) -> None:
    """The encoder: hand the render processes' slots to ffmpeg in frame order into ``partial``
    (the flight moves it onto ``path`` if it finished).

    It ends when every render process has said it is done (after the flight's
    end, or its death) and their frames are written; a render process's
    error is passed on to the flight and ends the file where it is.
    """

    _tell = _teller(results)
    _own_group()
    signal.signal(signal.SIGTERM, _stop_on_signal)
    n = len(news)
    written = 0
    writer = shm = None
    try:
        shm = SharedMemory(name=shm_name)  # the flight's process owns (and unlinks) it; one resource tracker
        writer = VideoWriter(Path(partial), fps, quality, preset)
        inbox = _Inbox(news, _tell)
        while True:
            k = written % n
            if inbox.waiting[k]:
                i, slot = inbox.waiting[k].popleft()
                assert i == written, (i, written)
                _write_slot(writer, shm, shape, k, slot, sink)
                free[k].release()
                slots.release()
                written += 1
                continue
            if not inbox.listening:
                break  # every render process is done and its frames are written
            inbox.take(timeout=1.0)
        writer.close()
        writer = None
        _tell("closed", written)
    except BaseException as err:  # noqa: BLE001 - reported to the flight, which raises
        _tell("error", f"{type(err).__name__}: {err}" if not isinstance(err, RuntimeError) else str(err))
    finally:
        _deaf()
        _finish_file(writer, written, partial, path)
        with contextlib.suppress(BaseException):
            if shm is not None:
                shm.close()


def _write_slot(writer: VideoWriter, shm: SharedMemory, shape: tuple[int, int, int], k: int, slot: int,
                sink: Callable[[np.ndarray], None] | None) -> None:
    """Hand the frame in slot ``slot`` of render process ``k`` to ``sink`` (if any), then to ffmpeg."""
    frame = _slot_view(shm, shape, k, slot)
    if sink is not None:
        sink(frame)
    writer.append(frame)
    del frame  # no view of the shared memory may outlive it


def _finish_file(writer: VideoWriter | None, written: int, partial: str, path: str) -> None:
    """After a failure (``writer`` still open): close it, so that what was encoded plays; the
    ``partial`` file stays beside ``path`` (never moved onto it) if it holds a frame, else it goes."""
    with contextlib.suppress(BaseException):
        if writer is not None:
            writer.close()  # what was encoded plays
    if not written:
        with contextlib.suppress(OSError):
            os.unlink(partial)


# -- a render process ----------------------------------------------------------------
def _serve(k: int, n: int, spec_bytes: bytes, frame: GridFrame, look: VehicleLook, settings: dict[str, Any],
           frames: Any, news: Any, free: Any, shm_name: str, shape: tuple[int, int, int]) -> None:
    """Render process ``k`` of ``n``: follow every message, draw frames ``k, k + n, ...`` into the ring."""

    _tell = _teller(news)
    _own_group()
    signal.signal(signal.SIGTERM, _stop_on_signal)
    parent = mp.parent_process()
    replay = shm = None
    try:
        from sim.video.replay import Replay  # here, so that a failing import is reported, not lost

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
                out = _slot_view(shm, shape, k, slot)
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
        _deaf()
        with contextlib.suppress(BaseException):
            if replay is not None:
                replay.close()
        with contextlib.suppress(BaseException):
            if shm is not None:
                shm.close()
