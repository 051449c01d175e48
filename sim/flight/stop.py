"""Stopping a flight from outside: SIGINT (Ctrl-C) and SIGTERM as a request the flight loop reads.

:class:`StopRequest` is what ``sim.run`` installs as the handler of both
signals. While the world is being set up (``raising``), a signal raises
:class:`Interrupted` at once, so the set-up unwinds and releases what it
built (sim/flight/builder.py). Once the flight flies, a signal only records
itself: ``Mission.run(stop=request)`` asks it once per control period and
ends the flight there, outcome ``"interrupted"``, with its log; the planner's
thread is asked too (sim/decide/planner_guard.py), so a replan under way is
abandoned within ``STOP_POLL`` rather than waited for (the planner's own
iteration is never cut: it runs on, and its result is dropped). A second
signal changes nothing but the count.
Signals are delivered to the main thread, where this must be installed.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from types import FrameType

__all__ = ["Interrupted", "StopRequest", "exit_status"]


def exit_status(signum: int) -> int:
    """The shell's status of a process ended by signal ``signum``: 128 + its number (SIGINT: 130)."""
    return 128 + int(signum)


class Interrupted(BaseException):
    """A stop signal during the set-up (a BaseException, like KeyboardInterrupt: no ``except
    Exception`` swallows it). ``signum`` is the signal."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = int(signum)


class StopRequest:
    """A flag set by SIGINT or SIGTERM while :meth:`installed`; call it to ask whether to stop.

    Attributes
    ----------
    signum : int or None
        The first signal received (None: none).
    count : int
        Signals received.
    raising : bool
        Raise :class:`Interrupted` from the handler (during the set-up) instead of recording it.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0
        self.raising = True

    def __call__(self) -> bool:
        return self.signum is not None

    @property
    def name(self) -> str:
        """The first signal's name ("SIGINT"), "" if none came."""
        return "" if self.signum is None else signal.Signals(self.signum).name

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        self.count += 1
        if self.signum is None:
            self.signum = signum
        if self.raising:
            raise Interrupted(signum)

    @contextlib.contextmanager
    def installed(self, exiting: bool = False) -> Iterator["StopRequest"]:
        """This request as the handler of SIGINT and SIGTERM (the earlier handlers back afterwards).

        ``exiting``: the process ends when the block does (a command line's ``main``). Then, once
        a signal came, both signals are ignored afterwards instead: a repeated Ctrl-C would
        otherwise raise KeyboardInterrupt during the interpreter's shutdown, a traceback after
        the flight's one line."""
        old = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, signal.SIG_IGN if exiting and self.count else h)
