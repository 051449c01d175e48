"""What names a result: file hashes, a planner's full parameters, the run id.

A run id is 16 hex digits of the SHA-256 of everything that determines the
result (:func:`run_hash`); its integer form (:func:`row_id`) is the primary
key of the run in the results database, so resuming is a key lookup.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["file_sha256", "jsonable", "settings_json", "planner_settings", "run_hash", "row_id"]


@functools.lru_cache(maxsize=256)
def _sha256_of(path: str, mtime_ns: int, size: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            h.update(block)
    return h.hexdigest()


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes (cached while its size and mtime stay)."""
    st = os.stat(path)
    return _sha256_of(str(Path(path).resolve()), st.st_mtime_ns, st.st_size)


def jsonable(v: Any) -> Any:
    """``v`` with numpy scalars, tuples and mappings made plain JSON values (anything else by repr)."""
    if isinstance(v, Mapping):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, (np.integer, np.floating, np.bool_)):
        return v.item()
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return repr(v)


def settings_json(params: Mapping[str, Any]) -> str:
    """One line of JSON, keys sorted: the same parameters always read the same."""
    return json.dumps(jsonable(params), sort_keys=True, separators=(",", ":"))


def planner_settings(name: str, given: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Every declared parameter of planner ``name`` built with ``given``, defaults
    filled in, sorted; the planner's own ValueError or TypeError for a bad one."""
    from planning.api import make_planner

    return jsonable(dict(sorted(make_planner(name, seed=0, **dict(given or {})).params.items())))


def run_hash(definition: Mapping[str, Any]) -> str:
    """16 hex digits of the SHA-256 of ``definition`` (JSON, keys sorted)."""
    text = json.dumps(jsonable(definition), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def row_id(run_id: str) -> int:
    """The database key of a run id: its first 15 hex digits as an integer (fits SQLite's int64)."""
    return int(run_id[:15], 16)
