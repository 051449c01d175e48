"""A tiny dependency-free progress bar on stderr for the benchmark CLIs.

Usage::

    with Progress(total=40, label="fig7") as bar:
        for task in tasks:
            ...
            bar.update()
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Text bar ``label [#####.....] done/total elapsed eta`` redrawn in place.

    Parameters
    ----------
    total : int
        Number of steps.
    label : str
    stream : text stream, default sys.stderr
    width : int, default 30
        Bar width in characters.
    min_interval : float, default 0.2
        Seconds between redraws (the last step always draws).
    """

    def __init__(self, total: int, label: str = "", stream: TextIO | None = None, width: int = 30, min_interval: float = 0.2):
        if total < 0:
            raise ValueError(f"total must be >= 0, got {total}")
        self.total = int(total)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = int(width)
        self.min_interval = float(min_interval)
        self.done = 0
        self._t0 = time.perf_counter()
        self._last = -1e9

    def update(self, n: int = 1) -> None:
        """Advance by ``n`` steps and redraw if due."""
        self.done = min(self.total, self.done + n)
        now = time.perf_counter()
        if now - self._last >= self.min_interval or self.done >= self.total:
            self._last = now
            self._draw(now)

    def _draw(self, now: float) -> None:
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        el = now - self._t0
        eta = el / frac - el if frac > 0 else float("nan")
        self.stream.write(
            f"\r{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total} "
            f"{el:5.0f}s eta {eta:4.0f}s"
        )
        self.stream.flush()

    def close(self) -> None:
        """Draw the final state and end the line."""
        self._draw(time.perf_counter())
        self.stream.write("\n")
        self.stream.flush()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
