"""Checks for planner parameters: type, finiteness and range, one message style.

Every check returns the value as a plain Python ``float``/``int``/``bool`` or
raises a ``ValueError`` that names the parameter, the value it got and what
is allowed, e.g. ``"pso: w must be a finite number in [0, 10], got nan"``.
``owner`` (a planner's name) prefixes the message so that the same check
reads right from the Python API, a world file or a sweep file.

A bool is not a number here (``True`` for ``alpha`` is a mistake, not 1.0),
an integer parameter refuses ``2.7`` and ``3.0`` alike, and strings are
never parsed: the caller (a TOML reader, a CLI) has already typed them.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Iterable

import numpy as np

__all__ = ["check_real", "check_int", "check_bool", "check_choice", "check_seed", "describe", "is_int", "is_real"]


def describe(value: Any) -> str:
    """``repr`` of a value, with its type when the repr alone would not tell (``'3'`` vs ``3``)."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    if isinstance(value, (bool, np.bool_)):
        return f"{text} (a boolean)"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return text
    return f"{text} ({type(value).__name__})"


def is_int(value: Any) -> bool:
    """An integer that is not a bool (Python or numpy)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def is_real(value: Any) -> bool:
    """A real number that is not a bool (Python or numpy ints and floats)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _num(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x)).removesuffix(".0") if float(x).is_integer() else repr(float(x))


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    if math.isinf(lo) and math.isinf(hi):
        return "any finite value"
    if math.isinf(hi):
        return f"{'>' if lo_open else '>='} {_num(lo)}"
    if math.isinf(lo):
        return f"{'<' if hi_open else '<='} {_num(hi)}"
    return f"in {'(' if lo_open else '['}{_num(lo)}, {_num(hi)}{')' if hi_open else ']'}"


def _prefix(owner: str | None) -> str:
    return f"{owner}: " if owner else ""


def check_real(name: str, value: Any, lo: float = -math.inf, hi: float = math.inf, lo_open: bool = False,
               hi_open: bool = False, owner: str | None = None) -> float:
    """``value`` as a finite float in the interval ``lo``..``hi`` (closed unless ``*_open``).

    Infinite bounds mean "no bound", but the value itself must always be finite.

    Raises
    ------
    ValueError
        Naming ``name``, the value and the allowed interval.
    """
    allowed = _interval(lo, hi, lo_open, hi_open)
    where = f"{_prefix(owner)}{name} must be a finite number"
    where += "" if allowed == "any finite value" else f" {allowed}"
    if not is_real(value):
        raise ValueError(f"{where}, got {describe(value)}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{where}, got {'nan' if math.isnan(x) else _num(x)}")
    if x < lo or x > hi or (lo_open and x == lo) or (hi_open and x == hi):
        raise ValueError(f"{where}, got {x!r}")
    return x


def check_int(name: str, value: Any, lo: int | None = None, hi: int | None = None,
              owner: str | None = None) -> int:
    """``value`` as an int in ``lo``..``hi`` inclusive (None: no bound).

    Raises
    ------
    ValueError
        For a non-integer (a bool, ``2.7``, ``3.0``, a string) or one out of range.
    """
    if lo is not None and hi is not None:
        allowed = f" in [{lo}, {hi}]"
    elif lo is not None:
        allowed = f" >= {lo}"
    elif hi is not None:
        allowed = f" <= {hi}"
    else:
        allowed = ""
    where = f"{_prefix(owner)}{name} must be an integer{allowed}"
    if not is_int(value):
        raise ValueError(f"{where}, got {describe(value)}")
    n = int(value)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        raise ValueError(f"{where}, got {n}")
    return n


def check_bool(name: str, value: Any, owner: str | None = None) -> bool:
    """``value`` as a bool; only ``True``/``False`` (Python or numpy), not 0/1 or strings."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{_prefix(owner)}{name} must be true or false, got {describe(value)}")
    return bool(value)


def check_choice(name: str, value: Any, choices: Iterable[str], owner: str | None = None) -> str:
    """``value`` as one of the strings ``choices``."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{_prefix(owner)}{name} must be one of {', '.join(map(repr, choices))}, "
                         f"got {describe(value)}")
    return value


def check_seed(value: Any, name: str = "seed", owner: str | None = None) -> Any:
    """A seed for ``numpy.random.default_rng``: a non-negative integer, a
    ``Generator``, a ``SeedSequence`` or None; returned unchanged (ints as int)."""
    if value is None or isinstance(value, (np.random.Generator, np.random.SeedSequence, np.random.BitGenerator)):
        return value
    if not is_int(value) or int(value) < 0:
        raise ValueError(f"{_prefix(owner)}{name} must be a non-negative integer, a numpy Generator or None, "
                         f"got {describe(value)}")
    return int(value)
