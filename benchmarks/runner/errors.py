"""The runner's error: bad input to a run (spec, output path, results database)."""

from __future__ import annotations

__all__ = ["RunnerError"]


class RunnerError(ValueError):
    """Bad input to a run kind or to the runner; its message says what to do.

    The command-line tools print it as one line ``error: ...`` and exit 2.
    """
