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
from dataclasses import dataclass, replace
from typing import Any, Iterable, Mapping

import numpy as np

__all__ = ["Param", "check_params", "with_defaults", "check_real", "check_int", "check_bool", "check_choice",
           "check_seed", "describe", "is_int", "is_real"]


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
    return x + 0.0  # -0.0 becomes 0.0 (numpy refuses a normal scale of -0.0)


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


#: Kinds of a declared parameter.
KINDS = ("real", "int", "bool", "choice")


@dataclass(frozen=True)
class Param:
    """One planner parameter, declared once: its type, range, default and meaning.

    The same declaration checks the Python API (``make_planner``), a world
    file's ``[planner.params]`` and a sweep file's ``params`` (they all build
    the planner), and is what ``python -m sim.run --planner NAME
    --help-planner`` prints.

    Attributes
    ----------
    name : str
    kind : {"real", "int", "bool", "choice"}
    default : Any
        The value when the parameter is not given (None where ``optional``:
        the planner picks one from the problem, as ``doc`` says).
    lo, hi : float
        Bounds of a number (inclusive unless ``lo_open``/``hi_open``); infinite: none.
    choices : tuple of str
        The allowed strings of a "choice".
    optional : bool
        Whether None is accepted (meaning "the planner chooses").
    doc : str
        One line: what it is, with its unit.
    """

    name: str
    kind: str
    default: Any
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False
    doc: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"parameter {self.name!r}: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.kind == "choice" and not self.choices:
            raise ValueError(f"parameter {self.name!r}: a choice needs its choices")
        if self.default is not None or not self.optional:
            self.check(self.default)  # a declaration with a bad default is a bug: fail on import

    def check(self, value: Any, owner: str | None = None) -> Any:
        """``value`` checked and as a plain Python value; ValueError naming the parameter otherwise."""
        if value is None and self.optional:
            return None
        if self.kind == "real":
            return check_real(self.name, value, self.lo, self.hi, self.lo_open, self.hi_open, owner=owner)
        if self.kind == "int":
            lo = None if math.isinf(self.lo) else int(self.lo)
            hi = None if math.isinf(self.hi) else int(self.hi)
            return check_int(self.name, value, lo, hi, owner=owner)
        if self.kind == "bool":
            return check_bool(self.name, value, owner=owner)
        return check_choice(self.name, value, self.choices, owner=owner)

    def allowed(self) -> str:
        """What the parameter accepts, in words: ``real > 0``, ``int in [1, 100]``, ``one of 'a', 'b'``."""
        if self.kind == "bool":
            text = "true or false"
        elif self.kind == "choice":
            text = "one of " + ", ".join(map(repr, self.choices))
        else:
            span = _interval(self.lo, self.hi, self.lo_open, self.hi_open)
            text = f"{self.kind} {'(any)' if span == 'any finite value' else span}"
        return text + (" or none" if self.optional else "")

    def describe(self) -> str:
        """One line: ``name  allowed  default  doc``."""
        default = "none" if self.default is None else _show(self.default)
        return f"{self.name}: {self.allowed()}, default {default}" + (f" -- {self.doc}" if self.doc else "")


def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    return _num(value) if isinstance(value, float) else str(value)


def with_defaults(params: Iterable[Param], **defaults: Any) -> tuple[Param, ...]:
    """``params`` with some defaults replaced (a variant of a planner, e.g. PDACO of ACO's)."""
    params = tuple(params)
    names = {p.name for p in params}
    unknown = sorted(set(defaults) - names)
    if unknown:
        raise ValueError(f"no parameter {unknown[0]!r} to give a default to")
    return tuple(replace(p, default=defaults[p.name]) if p.name in defaults else p for p in params)


def check_params(params: Iterable[Param], given: Mapping[str, Any], owner: str | None = None) -> dict[str, Any]:
    """Every declared parameter's value: those ``given`` checked, the others their defaults.

    Raises
    ------
    ValueError
        For a name not declared (listing the declared ones) or a bad value
        (naming the parameter, the value and what is allowed).
    """
    params = tuple(params)
    names = [p.name for p in params]
    for key in given:
        if key not in names:
            takes = f"known parameters: {', '.join(names)}" if names else "it takes no parameters"
            raise ValueError(f"{_prefix(owner)}unknown parameter {str(key)!r}; {takes}")
    return {p.name: p.check(given[p.name], owner) if p.name in given else p.default for p in params}
