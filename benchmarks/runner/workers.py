"""The one worker set-up of every pool: Ctrl-C to the parent, quiet stdout,
numba on one thread, and a watchdog that ends the worker with its parent.

A worker whose parent is killed (``kill -9`` gives it no chance to shut its
pool down) would otherwise fly on as an orphan: :func:`watch_parent` checks
every :data:`WATCH_SECONDS` whether the parent is still the one that started
it and ends the process at once when it is not.
"""

from __future__ import annotations

import os
import signal
import threading
import time

__all__ = ["WATCH_SECONDS", "single_numba_thread", "watch_parent", "init_worker"]

#: Seconds between two looks of the watchdog at the parent.
WATCH_SECONDS = 0.5


def single_numba_thread() -> None:
    """numba on one thread in this process (the workers already fill the cores;
    nested threads would only contend)."""
    os.environ["NUMBA_NUM_THREADS"] = "1"
    import numba

    # numba may have been imported (with the machine's thread count) before the
    # environment was set: read it again, or its first compile fails ("Cannot set
    # NUMBA_NUM_THREADS to a different value once the threads have been launched").
    numba.config.reload_config()
    numba.set_num_threads(1)


def _watch(parent: int, seconds: float) -> None:
    while True:
        time.sleep(seconds)
        if os.getppid() != parent:
            os._exit(70)  # the parent is gone: no cleanup can reach anyone


def watch_parent(parent: int, seconds: float = WATCH_SECONDS) -> threading.Thread:
    """Start a daemon thread that ends this process once its parent ``parent`` is gone."""
    t = threading.Thread(target=_watch, args=(int(parent), float(seconds)), name="watch-parent", daemon=True)
    t.start()
    return t


def init_worker(parent: int | None = None) -> None:
    """Set up a pool worker (the ``initializer`` of every process pool).

    Parameters
    ----------
    parent : int, optional
        The pid of the process that owns the pool: the worker ends when it is
        gone. None watches nobody.
    """
    # Ctrl-C is the parent's to handle: it cancels what has not started and
    # waits for the running tasks, so their results are still written.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Tasks report through their results; what C libraries print on stdout
    # (pybullet's banners) would only break up the parent's table. stderr stays.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)
    single_numba_thread()
    if parent is not None:
        watch_parent(parent)
