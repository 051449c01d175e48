"""Faults set from outside a world file (the command line, the Gymnasium environment, a replayed
log), checked key by key as the world file's ``[faults]`` table is (worlds/reader.py)."""

from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any, Mapping

from worlds.keys import keys_of
from worlds.reader import Reader
from worlds.schema import FaultSpec, WorldSpec

__all__ = ["FAULT_KEYS", "with_faults"]

#: The keys of ``[faults]``, in the schema's order.
FAULT_KEYS: tuple[str, ...] = tuple(name for name, _ in keys_of(FaultSpec))


def with_faults(spec: WorldSpec, values: Mapping[str, Any], source: str = "faults") -> WorldSpec:
    """``spec`` with the ``[faults]`` keys in ``values`` set, the others kept.

    Parameters
    ----------
    spec : WorldSpec
    values : mapping of str to number
        ``FaultSpec`` field names (``wind_speed`` m/s, ``gust`` m/s, ``false_free``, ...) to values.
    source : str
        What to name in an error (the flag, the log).

    Raises
    ------
    worlds.WorldError
        For an unknown key (with the nearest known one) or a value of the wrong type or out of
        the key's range, naming ``source`` and the key.
    """
    if not isinstance(values, Mapping):
        raise Reader(source).fail("[faults]", f"must be a mapping of [faults] keys to numbers, got "
                                            f"{type(values).__name__}")
    r = Reader(source)
    r.check_keys("[faults]", values, list(FAULT_KEYS))
    faults = FaultSpec(**r.read(FaultSpec, "[faults]", values, defaults=asdict(spec.faults)))
    return spec if faults == spec.faults else replace(spec, faults=faults)
