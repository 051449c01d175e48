"""The command line every runner tool shares: one parser class, the seed and list syntax, the run options.

House rule: a bad input is one line ``error: ...`` on stderr and exit code 2
(:func:`report`); Ctrl-C is exit code 130 with a line saying how to resume.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, Iterable, Sequence

from benchmarks.runner.errors import RunnerError
from benchmarks.runner.executors import EXECUTORS

__all__ = ["MAX_SEEDS", "MAX_SEED", "Parser", "split", "short", "parse_seeds", "add_run_options", "command_line",
           "report"]

#: Most seeds in one run, and the largest seed.
MAX_SEEDS = 100_000
MAX_SEED = 2**63 - 1


class Parser(argparse.ArgumentParser):
    """argparse whose errors are a :class:`RunnerError` (one line, exit 2), not usage and exit."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise RunnerError(message)


def split(values: Iterable[str]) -> list[str]:
    """Both ``a b`` and ``a,b`` on the command line."""
    return [v.strip() for s in values for v in s.split(",") if v.strip()]


def short(value: Any) -> str:
    """``repr(value)``, cut to about 60 characters for a message."""
    text = repr(value)
    return text if len(text) <= 60 else text[:40] + "..." + text[-12:]


def parse_seeds(value: int | str | Sequence[int]) -> tuple[int, ...]:
    """Seeds from ``N`` (0..N-1), ``"A-B"`` (A..B inclusive), ``"a,b,c"`` or a list; repeats dropped.

    Raises
    ------
    RunnerError
        For anything else, no seed, a negative one, one above 2**63 - 1, or
        more than :data:`MAX_SEEDS` seeds (checked before any list is made).
    """
    what = f"seeds {short(value)}: use N (0..N-1), A-B (inclusive) or a list of integers"

    def count_ok(n: int) -> None:
        if n > MAX_SEEDS:
            raise RunnerError(f"seeds {short(value)}: {n} seeds is more than a run takes; at most {MAX_SEEDS}")

    def integer(x: str) -> int:
        x = x.strip()
        if not (x.isascii() and x.isdigit()) or len(x) > 30:
            raise ValueError(x)
        return int(x)

    if isinstance(value, bool):
        raise RunnerError(what)
    if isinstance(value, int):
        count_ok(value)
        seeds: list[int] = list(range(value))
    elif isinstance(value, str):
        text = value.strip()
        try:
            if text.isascii() and text.isdigit():
                count_ok(integer(text))
                seeds = list(range(integer(text)))
            elif "-" in text and "," not in text:
                a, b = (integer(x) for x in text.split("-"))
                if b < a:
                    raise RunnerError(f"seeds {short(value)}: the range A-B needs A <= B")
                count_ok(b - a + 1)
                seeds = list(range(a, b + 1))
            else:
                parts = text.split(",")
                count_ok(len(parts))
                seeds = [integer(x) for x in parts]
        except RunnerError:
            raise
        except ValueError:
            raise RunnerError(what) from None
    elif isinstance(value, (list, tuple)) and all(isinstance(x, int) and not isinstance(x, bool) for x in value):
        count_ok(len(value))
        seeds = list(value)
    else:
        raise RunnerError(what)
    if not seeds:
        raise RunnerError(f"seeds {short(value)}: no seed to run")
    if min(seeds) < 0:
        raise RunnerError(f"seeds {short(value)}: seeds must not be negative")
    if max(seeds) > MAX_SEED:
        raise RunnerError(f"seeds {short(value)}: seeds must be at most 2**63 - 1")
    return tuple(dict.fromkeys(seeds))


def add_run_options(ap: argparse.ArgumentParser, out_help: str, executor_default: str | None = "local",
                    scheduler_help: str = "Dask scheduler address, e.g. tcp://10.0.0.1:8786") -> None:
    """The options of every run: --out, --jobs, --executor, --scheduler, --retry-failed, --no-plot, --quiet."""
    ap.add_argument("--out", help=out_help)
    ap.add_argument("--jobs", type=int, help="worker processes (default: all cores)")
    ap.add_argument("--executor", choices=EXECUTORS, default=executor_default,
                    help="local processes (default), inline (this process) or dask")
    ap.add_argument("--scheduler", help=scheduler_help)
    ap.add_argument("--retry-failed", action="store_true",
                    help="run again the runs whose row in the database has an error (otherwise they count as done)")
    ap.add_argument("--no-plot", action="store_true", help="skip the plot")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")


def command_line(prog: str, argv: Sequence[str] | None) -> str:
    """The command as typed (for the results page and the database)."""
    return " ".join([prog, *(sys.argv[1:] if argv is None else argv)]).strip()


def report(err: BaseException) -> int:
    """Print ``error: ...`` (one line) and return 2."""
    print(f"error: {str(err).replace(chr(10), chr(32))}", file=sys.stderr)
    return 2
