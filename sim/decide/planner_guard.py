"""Planner code run where the flight can stop waiting for it, and what counts as the planner's fault.

The flight calls planner code (its warm-up, ``reset``, ``iterate``, the best
path read back) only through a :class:`PlannerWorker`: one daemon thread per
planner runs the calls one at a time, and the caller waits for each at most
``limit`` wall seconds.

- What planner code raises there, ``SystemExit``, ``KeyboardInterrupt`` and
  ``GeneratorExit`` included, comes back as one :class:`PlannerFault`, whose
  text is one line: the planner's name, where it failed and the exception.
  A real Ctrl-C is delivered to the caller's thread, which waits
  interruptibly, and goes on as ``KeyboardInterrupt``: only what planner
  code raises is converted.
- A call still running at the limit is abandoned: :meth:`PlannerWorker.call`
  returns ``(False, None)``, the thread goes on, and the worker is
  :attr:`~PlannerWorker.busy` (it takes no call) until the call returns.
  Its late value is dropped; a late exception is the fault of the next call
  (the planner's state is then past trusting).

The thread is a daemon (a planner that never returns does not keep the
process alive) and blocks SIGINT (the kernel hands a Ctrl-C to the caller's thread). numba's thread count is the caller's (it is per thread).
The hand-off costs tens of microseconds a call (CHANGELOG.md, issue 28's
measurement), against replans of milliseconds.
"""

from __future__ import annotations

import math
import queue
import signal
import sys
import threading
import time
from typing import Any, Callable

__all__ = ["MAX_LIMIT", "PlannerFault", "PlannerWorker", "check_limit"]

#: The longest replan limit a setting may ask for, wall seconds.
MAX_LIMIT = 3600.0
#: Characters of the exception's text a fault keeps (its line stays a line).
FAULT_TEXT = 300


class PlannerFault(Exception):
    """The planner failed: it raised, or answered with something the protocol does not allow.

    Parameters
    ----------
    planner : str
        The planner's name.
    where : str
        What it was doing ("reset", "iterate", "warm-up", "best path", ...).
    error : BaseException or str
        What it raised, or what is wrong with its answer.

    Attributes
    ----------
    planner, where : str
    error : BaseException or str
    """

    def __init__(self, planner: str, where: str, error: BaseException | str):
        self.planner, self.where, self.error = planner, where, error
        detail = error if isinstance(error, str) else f"{type(error).__name__}: {error}".rstrip(": ")
        text = " ".join(str(detail).split())
        if len(text) > FAULT_TEXT:
            text = text[: FAULT_TEXT - 3] + "..."
        super().__init__(f"planner {planner} failed in {where}: {text}")


def check_limit(limit: Any, what: str = "replan_limit") -> float | None:
    """``limit`` as positive finite seconds up to :data:`MAX_LIMIT`, or None (no limit); ValueError otherwise."""
    if limit is None:
        return None
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not (math.isfinite(limit) and 0 < limit
                                                                               <= MAX_LIMIT):
        raise ValueError(f"{what} must be wall seconds in (0, {MAX_LIMIT:g}] or None, got {limit!r}")
    return float(limit)


class _Call:
    """One call of planner code: ``fn(*args)``, its value or what it raised, and when it is done."""

    __slots__ = ("fn", "args", "where", "done", "value", "error")

    def __init__(self, fn: Callable[..., Any], args: tuple[Any, ...], where: str | Callable[[], str]):
        self.fn, self.args, self.where = fn, args, where
        self.done = threading.Event()
        self.value: Any = None
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.value = self.fn(*self.args)
        except BaseException as err:  # noqa: BLE001 - planner code: SystemExit and KeyboardInterrupt are its faults
            self.error = err
        finally:
            self.done.set()

    def fault(self, planner: str, late: bool = False) -> PlannerFault:
        where = self.where() if callable(self.where) else self.where
        return PlannerFault(planner, where + (" (a call abandoned at the limit)" if late else ""), self.error)


def _serve(jobs: queue.SimpleQueue, threads: int | None) -> None:
    """The worker thread: run the calls handed over until told to stop (None)."""
    if hasattr(signal, "pthread_sigmask"):  # Ctrl-C goes to the caller's thread, which waits interruptibly
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    if threads is not None:
        import numba

        numba.set_num_threads(threads)
    while True:
        job = jobs.get()
        if job is None:
            return
        job.run()


def _numba_threads() -> int | None:
    """The calling thread's numba thread count, if numba is loaded (planners' parallel kernels use it)."""
    numba = sys.modules.get("numba")
    return None if numba is None else int(numba.get_num_threads())


#: Wall seconds between two looks at a stop request while a call is waited for: a Ctrl-C ends a
#: flight waiting on a hung planner within this (well under a person's patience), at one
#: wake-up of the waiting thread per look.
STOP_POLL = 0.05


class PlannerWorker:
    """Runs a planner's calls on its own daemon thread, waiting for each at most ``limit`` seconds.

    Parameters
    ----------
    name : str
        The planner's name (for faults).
    limit : float or None
        Wall seconds a call may run before it is abandoned; None waits as long as it takes.
    """

    def __init__(self, name: str, limit: float | None):
        self.name = str(name)
        self.limit = check_limit(limit)
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._current: _Call | None = None  # the last call, until its value is taken
        #: Asked while a call is waited for (None: never): once true, the call is abandoned as at
        #: the limit, so a stop request (Ctrl-C, sim/flight/stop.py) is not held up by a slow planner.
        self.stop: Callable[[], bool] | None = None

    @property
    def busy(self) -> bool:
        """Whether an abandoned call is still running (no call is taken until it returns)."""
        return self._current is not None and not self._current.done.is_set()

    def call(self, fn: Callable[..., Any], *args: Any, where: str | Callable[[], str] = "a call") -> tuple[bool, Any]:
        """Run ``fn(*args)`` on the thread: ``(True, its value)``, or ``(False, None)`` when abandoned at the limit.

        ``where`` (text, or a function giving it when the call fails) names what
        the planner was doing in a fault.

        Raises
        ------
        PlannerFault
            What the call raised (or a late exception of the call abandoned before it).
        RuntimeError
            When called while :attr:`busy`.
        """
        if self.busy:
            raise RuntimeError(f"planner {self.name} still runs an abandoned call; check busy first")
        last, self._current = self._current, None
        if last is not None and last.error is not None:
            raise last.fault(self.name, late=True) from last.error
        job = _Call(fn, args, where)
        self._current = job
        if self._thread is None:
            self._thread = threading.Thread(target=_serve, args=(self._jobs, _numba_threads()),
                                            name=f"planner-{self.name}", daemon=True)
            self._thread.start()
        self._jobs.put(job)
        if not self._wait(job):
            return False, None
        self._current = None
        if job.error is not None:
            raise job.fault(self.name) from job.error
        return True, job.value

    def _wait(self, job: _Call) -> bool:
        """Wait for ``job`` until the limit or a stop request; whether it is done."""
        if self.stop is None:
            return job.done.wait(self.limit)
        deadline = None if self.limit is None else time.monotonic() + self.limit
        while not self.stop():
            left = STOP_POLL if deadline is None else min(STOP_POLL, deadline - time.monotonic())
            if job.done.wait(max(left, 0.0)):
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
        return job.done.is_set()

    def close(self) -> None:
        """Let the thread end once its call (if any) returns; a hung one stays a daemon."""
        if self._thread is not None:
            self._jobs.put(None)
            self._thread = None
