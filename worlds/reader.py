"""The generic reader of a TOML table: each key checked as its :class:`~worlds.schema.Key` says.

:meth:`Reader.read` walks a dataclass's fields and returns their values,
checking each key's type, finiteness and range and naming the file, the
table and the key in every error; what no single key can check (a cruise
speed above the speed limit) is left to :mod:`worlds.spec`.
"""

from __future__ import annotations

import difflib
import math
from types import MappingProxyType
from typing import Any, Mapping

from worlds.keys import REQUIRED, Key, keys_of


class WorldError(ValueError):
    """A world file that cannot be loaded; the message says where and why."""


def _is_number(x: Any) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float))


class Reader:
    """Typed key readers; every check raises one :class:`WorldError`.

    ``origin`` and ``extent`` (m) bound the points of keys with ``inside``;
    the loader sets them once the ``[world]`` table is read.
    """

    def __init__(self, source: str):
        self.source = source
        self.origin: tuple[float, float] = (0.0, 0.0)
        self.extent: tuple[float, float] | None = None

    def fail(self, where: str, msg: str) -> WorldError:
        return WorldError(f"{self.source}: {where}: {msg}")

    def check_keys(self, where: str, table: Mapping[str, Any], allowed: list[str]) -> None:
        for key in table:
            if key not in allowed:
                hint = difflib.get_close_matches(key, sorted(allowed), n=1)
                extra = f"; did you mean '{hint[0]}'?" if hint else f"; allowed: {', '.join(sorted(allowed))}"
                raise self.fail(where, f"unknown key '{key}'{extra}")

    # -- one dataclass ------------------------------------------------------
    def read(self, cls: type, where: str, t: Mapping[str, Any], defaults: Mapping[str, Any] = MappingProxyType({}),
             *, inside: bool = True) -> dict[str, Any]:
        """Values of the TOML fields of ``cls`` from table ``t`` (inline dataclasses built).

        ``defaults`` gives the loader's defaults of keys whose default
        depends on other keys (``Key.default_doc``); ``inside`` False leaves
        the extent checks to the caller.
        """
        out: dict[str, Any] = {}
        for name, k in keys_of(cls):
            if k.type == "inline":
                out[name] = k.inline(**self.read(k.inline, where, t))
                continue
            toml = k.toml or name
            if toml not in t:
                out[name] = self.absent(where, toml, k, defaults.get(name, REQUIRED))
                continue
            out[name] = getattr(self, k.type)(where, toml, t[toml], k)
            if inside and k.inside and k.type == "pair":
                self.inside(where, toml, out[name])
        return out

    def absent(self, where: str, toml: str, k: Key, given: Any) -> Any:
        if given is not REQUIRED:
            return given
        if k.default is not REQUIRED:
            return k.default
        if k.optional:
            return None
        what = " (a list of [x, y] waypoints)" if k.type == "points" else ""
        raise self.fail(where, f"missing required key '{toml}'{what}")

    # -- one key of each type ----------------------------------------------
    def number(self, where: str, key: str, v: Any, k: Key) -> float:
        if not _is_number(v):
            raise self.fail(where, f"key '{key}' must be a number, got {type(v).__name__} {v!r}")
        v = float(v)
        if not math.isfinite(v) and not (k.allow_inf and v == math.inf):
            raise self.fail(where, f"key '{key}' must be finite, got {v}")
        if k.positive and not v > 0:
            raise self.fail(where, f"key '{key}' must be positive, got {v:g}")
        if k.nonneg and v < 0:
            raise self.fail(where, f"key '{key}' must not be negative, got {v:g}")
        if (k.minimum is not None and v < k.minimum) or (k.maximum is not None and v > k.maximum):
            lo = f"[{k.minimum:g}" if k.minimum is not None else "(0" if k.positive else "[0" if k.nonneg else "[-inf"
            hi = "inf" if k.maximum is None else f"{k.maximum:g}"
            raise self.fail(where, f"key '{key}' must lie in {lo}, {hi}], got {v:g}")
        if k.below is not None and v >= k.below:
            raise self.fail(where, f"key '{key}' must be below {k.below:g} (a fraction in [0, {k.below:g})), "
                                   f"got {v:g}")
        return v

    def integer(self, where: str, key: str, v: Any, k: Key) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(where, f"key '{key}' must be an integer, got {type(v).__name__} {v!r}")
        if k.minimum is not None and v < k.minimum:
            raise self.fail(where, f"key '{key}' must be at least {k.minimum}, got {v}")
        if k.maximum is not None and v > k.maximum:
            raise self.fail(where, f"key '{key}' must be at most {k.maximum}, got {v}")
        return v

    def string(self, where: str, key: str, v: Any, k: Key) -> str:
        if not isinstance(v, str):
            raise self.fail(where, f"key '{key}' must be a string, got {type(v).__name__} {v!r}")
        if k.choices and v not in k.choices:
            raise self.fail(where, f"key '{key}' must be one of {', '.join(k.choices)}, got '{v}'")
        return v

    def boolean(self, where: str, key: str, v: Any, k: Key) -> bool:
        if not isinstance(v, bool):
            raise self.fail(where, f"key '{key}' must be true or false, got {v!r}")
        return v

    def table(self, where: str, key: str, v: Any, k: Key) -> Mapping[str, Any]:
        if not isinstance(v, dict):
            raise self.fail(where, f"key '{key}' must be a table ([{where.strip('[]')}.{key}]), "
                                   f"got {type(v).__name__}")
        return MappingProxyType(dict(v))

    def pair(self, where: str, key: str, v: Any, k: Key) -> tuple[float, float]:
        if not isinstance(v, list) or len(v) != 2 or not all(_is_number(x) for x in v):
            raise self.fail(where, f"key '{key}' must be a list of 2 numbers, got {v!r}")
        out = (float(v[0]), float(v[1]))
        if any(not math.isfinite(x) for x in out):
            raise self.fail(where, f"key '{key}' must hold finite numbers, got {v!r}")
        if k.positive and any(x <= 0 for x in out):
            raise self.fail(where, f"key '{key}' must hold positive numbers, got {v!r}")
        return out

    def interval(self, where: str, key: str, v: Any, k: Key) -> tuple[float, float]:
        lo, hi = self.pair(where, key, v, Key("pair", ""))
        if lo > hi:
            raise self.fail(where, f"key '{key}' = [{lo:g}, {hi:g}] must have low <= high")
        if k.positive and lo <= 0:
            raise self.fail(where, f"key '{key}' must be positive, got [{lo:g}, {hi:g}]")
        if k.nonneg and lo < 0:
            raise self.fail(where, f"key '{key}' must not be negative, got [{lo:g}, {hi:g}]")
        if (k.minimum is not None and lo < k.minimum) or (k.maximum is not None and hi > k.maximum):
            low = k.minimum if k.minimum is not None else (0.0 if k.nonneg or k.positive else -math.inf)
            high = math.inf if k.maximum is None else k.maximum
            raise self.fail(where, f"key '{key}' = [{lo:g}, {hi:g}] must lie in [{low:g}, {high:g}]")
        return (lo, hi)

    def points(self, where: str, key: str, v: Any, k: Key) -> tuple[tuple[float, float], ...]:
        if not isinstance(v, list) or any(not isinstance(p, list) or len(p) != 2
                                          or not all(_is_number(x) for x in p) for p in v):
            raise self.fail(where, f"key '{key}' must be a list of [x, y] number pairs, got {v!r}")
        if len(v) < 2:
            raise self.fail(where, f"key '{key}' needs at least two points, got {len(v)}")
        out = tuple((float(p[0]), float(p[1])) for p in v)
        for j, p in enumerate(out):
            self.inside(where, f"{key} point {j + 1}", p)
        return out

    def region(self, where: str, key: str, v: Any, k: Key) -> tuple[tuple[float, float], tuple[float, float]]:
        if not isinstance(v, list) or len(v) != 2 or any(not isinstance(p, list) or len(p) != 2
                                                         or not all(_is_number(x) for x in p) for p in v):
            raise self.fail(where, f"key '{key}' must be [[x0, y0], [x1, y1]], got {v!r}")
        (x0, y0), (x1, y1) = v
        if not (x0 < x1 and y0 < y1):
            raise self.fail(where, f"key '{key}' {v!r} must have x0 < x1 and y0 < y1")
        out = ((float(x0), float(y0)), (float(x1), float(y1)))
        for j, p in enumerate(out):
            self.inside(where, f"{key} corner {j + 1}", p)
        return out

    def inside(self, where: str, key: str, p: tuple[float, float]) -> None:
        x0, y0 = self.origin
        w, h = self.extent
        if not (x0 <= p[0] <= x0 + w and y0 <= p[1] <= y0 + h):
            raise self.fail(where, f"'{key}' ({p[0]:g}, {p[1]:g}) is outside the extent "
                                   f"x in [{x0:g}, {x0 + w:g}], y in [{y0:g}, {y0 + h:g}]")
