"""The vocabulary of the schema: a dataclass field declares its TOML key with :func:`key`.

:class:`Key` says how a world file spells, types and bounds one field;
:func:`table` and :func:`array` declare WorldSpec's tables. Both
:mod:`worlds.schema` (the world's parts) and :mod:`worlds.tuning` (the
flight's tuning) are written in it. This module imports nothing of the project.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, Mapping


class _Required:
    """The type of :data:`REQUIRED`."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a key that must be given.
REQUIRED = _Required()


@dataclass(frozen=True)
class Key:
    """One TOML key: how a world file spells, types and bounds a dataclass field.

    ``type`` is "number", "integer", "string", "boolean", "pair" (two
    numbers), "interval" (two numbers, low <= high), "points" (a list of
    [x, y]), "region" ([[x0, y0], [x1, y1]]), "table" (free-form) or
    "inline" (the field is a dataclass, ``inline``, whose keys sit in this same table).
    ``default`` is :data:`REQUIRED`, a value, or None with ``default_doc``
    saying what the loader puts there (it depends on other keys).
    ``positive``, ``nonneg``, ``minimum``, ``maximum`` (closed) and
    ``below`` (open) bound a number or both ends of a pair; ``inside``
    asks a point to lie in the world's extent; ``choices`` lists the
    allowed strings; ``optional`` lets the key be absent (value None);
    ``reason`` says why the default is what it is (every tuning key has one).
    """

    type: str
    doc: str
    default: Any = REQUIRED
    default_doc: str = ""
    unit: str = ""
    toml: str = ""
    positive: bool = False
    nonneg: bool = False
    minimum: float | None = None
    maximum: float | None = None
    below: float | None = None
    inside: bool = False
    allow_inf: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False
    #: Why the default is what it is, in one line: the physical argument (tuning keys).
    reason: str = ""
    #: The dataclass of an "inline" key (its keys sit in the enclosing table).
    inline: type | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED and not self.default_doc and not self.optional


def key(type: str, doc: str, default: Any = REQUIRED, *, keep_default: bool = True, **checks: Any) -> Any:
    """A dataclass field declaring the TOML key of :class:`Key` ``(type, doc, default, **checks)``.

    The field gets ``default`` as its dataclass default too unless it is
    :data:`REQUIRED` (with ``default_doc``: the loader fills it in) or
    ``keep_default`` is False (a field that must stay positional).
    """
    meta = {"key": Key(type, doc, default, **checks)}
    if default is REQUIRED or not keep_default:
        return field(metadata=meta)
    if isinstance(default, Mapping):
        return field(default_factory=lambda: MappingProxyType(dict(default)), hash=False, metadata=meta)
    return field(default=default, metadata=meta)


def table(name: str, cls: type, doc: str) -> Any:
    """A WorldSpec field read from the TOML table ``[name]`` into ``cls`` (all keys optional)."""
    return field(default=cls(), metadata={"table": name, "cls": cls, "doc": doc})


def array(name: str, cls: type, doc: str) -> Any:
    """A WorldSpec field read from the array of tables ``[[name]]``, one ``cls`` each."""
    return field(default=(), metadata={"array": name, "cls": cls, "doc": doc})


def keys_of(cls: type) -> list[tuple[str, Key]]:
    """(field name, Key) of every TOML key of ``cls``, in declaration order."""
    return [(f.name, f.metadata["key"]) for f in fields(cls) if "key" in f.metadata]
