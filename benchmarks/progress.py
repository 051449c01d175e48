"""The progress bar of the benchmark CLIs: tqdm on stderr.

Usage::

    with Progress(total=40, label="fig7") as bar:
        for task in tasks:
            ...
            bar.update()

tqdm redraws the bar in place on a terminal; on a stream that is not one (a
CI log, a file) it redraws at most every :data:`PLAIN_INTERVAL` seconds, so
a log gets a few lines of status, not thousands.
"""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm

#: Seconds between redraws on a stream that is not a terminal.
PLAIN_INTERVAL = 10.0


def _is_tty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class Progress(tqdm):
    """A tqdm bar ``label |#####     | done/total [elapsed<eta]``.

    Parameters
    ----------
    total : int
        Number of steps (at least 0).
    label : str
        Text before the bar; :attr:`label` may be set while it runs.
    stream : text stream, default sys.stderr
    min_interval : float, default 0.2
        Seconds between redraws on a terminal (the last step always draws).
    """

    def __init__(self, total: int, label: str = "", stream: TextIO | None = None, min_interval: float = 0.2):
        if isinstance(total, bool) or int(total) != total or total < 0:
            raise ValueError(f"total must be a whole number >= 0, got {total!r}")
        stream = stream if stream is not None else sys.stderr
        interval = float(min_interval) if _is_tty(stream) else max(float(min_interval), PLAIN_INTERVAL)
        super().__init__(total=int(total), desc=label, file=stream, mininterval=interval, ascii=not _is_tty(stream),
                         dynamic_ncols=True)
        #: The stream it writes to (the caller's to close).
        self.stream = stream

    @property
    def label(self) -> str:
        """The text before the bar."""
        return self.desc

    @label.setter
    def label(self, text: str) -> None:
        self.set_description_str(text, refresh=False)

    @property
    def done(self) -> int:
        """Steps done so far."""
        return int(self.n)
