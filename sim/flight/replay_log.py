"""A flight log read back for ``sim.run --replay``: untrusted data, checked like a world file.

:func:`read_replay_log` reads a JSON log written by ``sim.run`` into a
:class:`ReplayLog`, checking every field it takes before anything is built
or flown: each number against the range the world schema gives its key
(``inputs.seed`` as ``[mission] seed``, ``inputs.iterations`` as
``[planner] iterations_per_period``, ``inputs.dropout`` as ``[sensor]
dropout``, ``inputs.faults`` as the ``[faults]`` table (the faults flown: a
log without them, written before faults, flies the world text's),
``max_time`` as ``[mission] time_limit``; the checks are the
world reader's, :class:`worlds.reader.Reader`), the world text as a world
file (worlds/spec.py's ``loads``), the world text against its logged
SHA-256 (:func:`world_hash`), the logged seed against the seed its scenario
and its result were drawn with, and the scenario the seed draws now against
the logged one. A planner named ``package.module:Class`` is imported only
when the caller allows it (``--allow-import``): a log is not code. Every
refusal is one :class:`ReplayLogError` naming the log, the field and what
is wrong. No PyBullet here.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from planning.api import canonical_name, known_names
from sim.world.vehicle import CONTROL_HZ
from worlds.keys import Key, keys_of
from worlds.faults import with_faults
from worlds.reader import Reader
from worlds.scenario import describe, draw
from worlds.schema import MissionSpec, PlannerSpec, SensorSpec
from worlds.spec import WorldError, WorldSpec, loads

__all__ = ["MAX_REPLAN_BUDGET", "OUTCOMES", "ReplayLog", "ReplayLogError", "read_replay_log", "world_hash"]

#: Longest wall time (s) a replan's budget may be (``--replan-budget``): a minute per replan is
#: already 120 times the sensing period of every shipped world.
MAX_REPLAN_BUDGET = 60.0
#: A flight's outcomes as a log records them.
OUTCOMES = ("arrived", "collision", "timeout", "interrupted", "error")
#: Longest ``world_source`` (a path): Linux's PATH_MAX.
MAX_SOURCE = 4096
_HEX64 = re.compile(r"[0-9a-f]{64}")


class ReplayLogError(ValueError):
    """A log that cannot be flown again; the message says which log, which field and why."""


def world_hash(text: str) -> str:
    """The SHA-256 (hex) of a world's text, as a log records it (``world_sha256``)."""
    return hashlib.sha256(text.encode("utf-8", errors="surrogatepass")).hexdigest()


def _key(cls: type, name: str) -> Key:
    return dict(keys_of(cls))[name]


@dataclass(frozen=True)
class ReplayLog:
    """What a checked log says to fly, and what it says came of it.

    Attributes
    ----------
    spec : WorldSpec
        The world of ``world_text``, as loaded (nominal values).
    planner : str
        The planner's registered name or ``module:Class`` reference.
    outcome, flight_time, distance
        The logged result (s, m).
    notes : tuple of str
        What could not be checked (an old log without a world hash).
    """

    path: Path
    world_text: str
    world_source: str
    spec: WorldSpec
    seed: int
    nominal: bool
    planner: str
    dropout: float
    iterations: int
    replan_budget: float | None
    max_time: float
    outcome: str
    flight_time: float
    distance: float
    notes: tuple[str, ...] = ()
    replan_limit: float | None = None
    latency: str = "none"
    latency_scale: float = 1.0

    def mission_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of :class:`~sim.flight.builder.Mission` that fly it again."""
        return dict(planner=self.planner, seed=self.seed, dropout=self.dropout, iterations=self.iterations,
                    nominal=self.nominal, replan_budget=self.replan_budget, replan_limit=self.replan_limit,
                    latency=self.latency, latency_scale=self.latency_scale)


class _LogReader(Reader):
    """The world reader's key checks, naming the log and the field (``inputs: key 'seed' ...``)."""

    def table(self, where: str, key: str, v: Any, k: Key | None = None) -> Mapping[str, Any]:  # type: ignore[override]
        if not isinstance(v, dict):
            raise self.fail(where, f"'{key}' must be a JSON object, got {type(v).__name__} {_short(v)}")
        return v

    def need(self, t: Mapping[str, Any], where: str, *names: str) -> None:
        missing = [n for n in names if n not in t]
        if missing:
            raise self.fail(where, f"not a flight log of sim.run with replay data (missing "
                                   f"{', '.join(repr(n) for n in missing)}); logs written before replay existed "
                                   "cannot be replayed")


def _short(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:40] + "..." + text[-10:]


def _load_json(path: Path) -> Any:
    if not path.is_file():
        what = "a folder" if path.is_dir() else "not a file" if path.exists() else "not found"
        raise ReplayLogError(f"--replay {path}: {what}; give a JSON log written by sim.run --log")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ReplayLogError(f"--replay {path}: not a readable JSON flight log ({e})") from None
    except RecursionError:
        raise ReplayLogError(f"--replay {path}: not a flight log (JSON nested too deeply to read)") from None


def read_replay_log(path: str | Path, allow_import: bool = False) -> ReplayLog:
    """Read and check the log at ``path``; nothing is imported, built or flown.

    Parameters
    ----------
    path : path
        A JSON log of ``sim.run`` (``--log``).
    allow_import : bool
        Allow a planner named ``package.module:Class``, which imports that module.

    Raises
    ------
    ReplayLogError
        The first field that is missing, of the wrong type, out of its range, or inconsistent
        with the rest of the log (an edited world text, an edited seed), in one line.
    """
    path = Path(path)
    data = _load_json(path)
    r = _LogReader(f"--replay {path}")
    if not isinstance(data, dict):
        raise r.fail("top level", f"not a flight log of sim.run (a JSON object is needed, got {type(data).__name__})")
    r.need(data, "top level", "world_text", "world_source", "inputs", "scenario", "result", "max_time")
    text, source = data["world_text"], data["world_source"]
    for name, v in (("world_text", text), ("world_source", source)):
        if not isinstance(v, str):
            raise r.fail("top level", f"'{name}' must be a string, got {type(v).__name__} {_short(v)}")
    if len(source) > MAX_SOURCE:
        raise r.fail("top level", f"'world_source' is {len(source):,} characters, longer than a path ({MAX_SOURCE})")
    notes = _check_hash(r, data, text)
    try:
        spec = loads(text, source=f"{r.source}: world_text (from {source[:200]})")
    except WorldError as err:
        raise ReplayLogError(str(err)) from None
    inp = r.table("top level", "inputs", data["inputs"])
    r.need(inp, "inputs", "seed", "nominal", "planner", "dropout", "iterations")
    seed = r.integer("inputs", "seed", inp["seed"], _key(MissionSpec, "seed"))
    nominal = r.boolean("inputs", "nominal", inp["nominal"], Key("boolean", ""))
    planner = _check_planner(r, inp["planner"], allow_import)
    dropout = r.number("inputs", "dropout", inp["dropout"], _key(SensorSpec, "dropout"))
    iterations = r.integer("inputs", "iterations", inp["iterations"], _key(PlannerSpec, "iterations_per_period"))
    budget = inp.get("replan_budget")
    if budget is not None:
        budget = r.number("inputs", "replan_budget", budget,
                          Key("number", "", unit="s", positive=True, maximum=MAX_REPLAN_BUDGET))
    limit = inp.get("replan_limit")  # logs written before the replan limit have none: the world's
    if limit is not None:
        limit = r.number("inputs", "replan_limit", limit, _key(MissionSpec, "replan_limit"))
    if inp.get("faults") is not None:  # the faults flown (the command line's may differ from the world text's)
        try:
            spec = with_faults(spec, r.table("inputs", "faults", inp["faults"]), f"{r.source}: inputs")
        except WorldError as err:
            raise ReplayLogError(str(err)) from None
    # Logs written before the latency have none: the world waited for the planner.
    latency = r.string("inputs", "latency", inp.get("latency", "none"), _key(MissionSpec, "latency"))
    scale = r.number("inputs", "latency_scale", inp.get("latency_scale", 1.0), _key(MissionSpec, "latency_scale"))
    max_time = r.number("top level", "max_time", data["max_time"], _key(MissionSpec, "time_limit"))
    outcome, flight_time, distance = _check_result(r, data["result"], spec, seed, max_time)
    _check_scenario(r, data["scenario"], spec, seed, nominal, hashed=not notes)
    return ReplayLog(path, text, source, spec, seed, nominal, planner, dropout, iterations, budget, max_time,
                     outcome, flight_time, distance, notes, limit, latency, scale)


def _check_hash(r: _LogReader, data: Mapping[str, Any], text: str) -> tuple[str, ...]:
    """The world text against its logged hash; a note when the log has none (written before hashes)."""
    logged = data.get("world_sha256")
    if logged is None:
        return ("this log carries no world hash (written before logs had one): an edited world text is "
                "caught only where it changes the scenario drawn or the world's name",)
    if not isinstance(logged, str) or not _HEX64.fullmatch(logged):
        raise r.fail("top level", f"'world_sha256' must be 64 hex digits, got {_short(logged)}")
    if world_hash(text) != logged:
        raise r.fail("top level", "the world text was changed after the log was written (its SHA-256 is not the "
                                  "logged world_sha256); the log cannot be flown again as it was")
    return ()


def _check_planner(r: _LogReader, name: Any, allow_import: bool) -> str:
    """A registered planner's name, or a ``module:Class`` reference if imports are allowed; nothing imported."""
    if not isinstance(name, str) or not name.strip():
        raise r.fail("inputs", f"'planner' must name a planner, got {_short(name)}")
    if ":" in name:
        if not allow_import:
            raise r.fail("inputs", f"the planner {_short(name)} is imported from outside the project; flying it "
                                   "runs that module's code: pass --allow-import if you trust this log")
        return name
    try:
        return canonical_name(name)
    except ValueError:
        raise r.fail("inputs", f"unknown planner {_short(name)}; this project has {', '.join(known_names())}") from None


def _check_result(r: _LogReader, res: Any, spec: WorldSpec, seed: int, max_time: float) -> tuple[str, float, float]:
    """(outcome, flight time s, distance m) of the logged result, consistent with the rest of the log."""
    res = r.table("top level", "result", res)
    r.need(res, "result", "outcome", "flight_time", "distance")
    outcome = r.string("result", "outcome", res["outcome"], Key("string", "", choices=OUTCOMES))
    flight_time = r.number("result", "flight_time", res["flight_time"],
                           Key("number", "", unit="s", nonneg=True, maximum=max_time + 1.0 / CONTROL_HZ))
    distance = r.number("result", "distance", res["distance"], Key("number", "", unit="m", nonneg=True))
    if "world" in res and res["world"] != spec.name:
        raise r.fail("result", f"the flight was of world {_short(res['world'])} but the log's world_text is world "
                               f"'{spec.name}': the log was edited or pieced together")
    if "seed" in res and (isinstance(res["seed"], bool) or res["seed"] != seed):
        raise r.fail("inputs", f"'seed' {seed} is not the seed the logged flight flew ({_short(res['seed'])} in its "
                               "result): the log was edited")
    return outcome, flight_time, distance


def _check_scenario(r: _LogReader, logged: Any, spec: WorldSpec, seed: int, nominal: bool, hashed: bool) -> None:
    """The logged scenario against the one ``seed`` draws from the logged world now."""
    if nominal or logged == "nominal":
        if not (nominal and logged == "nominal"):
            raise r.fail("scenario", f"inputs.nominal is {nominal} but the scenario is "
                                     f"{'nominal' if logged == 'nominal' else 'drawn'}: the log was edited")
        return
    logged = r.table("top level", "scenario", logged)
    drawn_with = logged.get("seed")
    if isinstance(drawn_with, bool) or drawn_with != seed:
        raise r.fail("inputs", f"'seed' {seed} is not the seed the logged scenario was drawn with "
                               f"({_short(drawn_with)}): the log was edited")
    try:
        now = json.loads(json.dumps(describe(draw(spec, seed))))
    except WorldError as err:
        raise ReplayLogError(str(err)) from None
    if now != logged:
        why = ("this version of the project draws a different scenario from the logged world and seed" if hashed
               else "the scenario the logged world text draws for the logged seed is not the logged one: the world "
                    "text or the scenario was edited (the log has no world hash to tell which), or this version "
                    "of the project draws differently")
        raise r.fail("scenario", f"{why}; the log cannot be flown again as it was")
