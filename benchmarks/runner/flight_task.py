"""The flight task: the one place the benchmarks fly a :class:`sim.flight.Mission`.

:class:`FlightRun` is everything one arena flight depends on; :func:`fly`
flies it and returns its measured columns (never raising for a failing
flight: the error goes to its ``error`` column and the outcome is "error";
so does a planner's fault, which the flight itself turns into outcome
"error", and a flight past its ``flight_limit`` of wall seconds). What a
planner raises outside the flight's guard (its constructor) is contained
too, ``SystemExit`` and ``GeneratorExit`` included, and ``KeyboardInterrupt``
where it cannot be a Ctrl-C (a worker process ignores SIGINT).
:func:`fly_world` is the sweep's flight (a ``world:NAME`` scenario).
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass
from typing import Any

from benchmarks.runner.identity import file_sha256, planner_settings, run_hash, settings_json
from benchmarks.runner.provenance import flight_version, project_version

__all__ = ["DEFAULT_FLIGHT_LIMIT", "planner_raised", "OUTCOMES", "MEASURED", "PROGRESS_SECONDS", "FlightRun", "world_planner_kwargs", "fly", "fly_world",
           "flight_progress", "MEASURED_BEFORE"]

#: Seconds of flight between two points of a flight's time series (``progress``).
PROGRESS_SECONDS = 1.0

#: Default wall seconds one arena flight may take (``--flight-limit``).
DEFAULT_FLIGHT_LIMIT = 600.0
#: What a flight ends in ("error": it raised, its planner failed, or it ran past its wall limit).
OUTCOMES: tuple[str, ...] = ("arrived", "collision", "timeout", "error")
#: The measured columns of a flight, in the order results list them.
MEASURED: tuple[str, ...] = (
    "outcome", "arrived", "reason", "flight_time", "distance", "min_clearance", "min_clearance_to",
    "ambushes", "replans", "reversals", "plan_reversals", "evades", "kept", "switched", "blocked",
    "iterations", "planning_seconds", "wall_seconds", "planning_share", "max_period_planning",
    "intervention_share", "invalid", "over_bound",
)
#: The measured columns before the shield's share, the invalid plans and the threats over the
#: shield's speed bound were recorded (issue 27).
MEASURED_BEFORE: tuple[str, ...] = MEASURED[:-3]


@dataclass(frozen=True)
class FlightRun:
    """One arena flight: world (and its file's bytes), planner and full parameters, seed, options, versions.

    ``version`` and ``flight_version`` are the submitting process's: a worker
    running other code refuses the flight rather than file it under them.
    ``flight_limit`` (wall seconds, None: none) bounds the flight, not its
    definition: it is left out of the run id. ``safety`` False flies without the
    reactive safety layer (the planner's own safety); it is in the run id only
    then, so the flights recorded before it existed keep their ids. ``latency`` and
    ``latency_scale`` (sim/decide/latency.py; the world's unless given) are in the run
    id only when the latency is not "none", for the same reason.
    """

    world: str
    world_file: str
    world_sha256: str
    planner: str
    planner_params: str
    seed: int
    dropout: float
    nominal: bool = False
    max_time: float | None = None
    version: str = ""
    flight_version: int = 0
    flight_limit: float | None = DEFAULT_FLIGHT_LIMIT
    safety: bool = True
    latency: str = "none"
    latency_scale: float = 1.0

    @property
    def run_id(self) -> str:
        """16 hex digits of everything above but the file's path (its bytes are in the hash) and the
        flight limit; ``safety`` only when off, the latency only when not "none"."""
        return run_hash({"kind": "flight", **{k: v for k, v in self.__dict__.items()
                                              if k not in ("world_file", "flight_limit")
                                              and not (k == "safety" and v is True)
                                              and not (k.startswith("latency") and self.latency == "none")}})

    def run(self) -> dict[str, Any]:
        return fly(self)

    @classmethod
    def make(cls, world: str, planner: str, seed: int, dropout: float, nominal: bool = False,
             max_time: float | None = None, flight_limit: float | None = DEFAULT_FLIGHT_LIMIT,
             safety: bool = True, latency: str | None = None, latency_scale: float | None = None) -> "FlightRun":
        """The flight of ``planner`` in ``world`` (a name or a TOML path) at ``seed``
        (``safety`` False: without the reactive safety layer; ``latency``, ``latency_scale``:
        the world's unless given).

        Raises
        ------
        ValueError, TypeError, OSError
            For a world that does not load or planner parameters the planner refuses.
        """
        import worlds
        from pathlib import Path

        spec = worlds.load(world)
        path = Path(spec.source)
        if not path.is_file():
            raise ValueError(f"world {world!r}: its file {spec.source} is not a file")
        from sim.decide.latency import Latency

        params = settings_json(planner_settings(planner, world_planner_kwargs(spec, planner)))
        lat = Latency(spec.mission.latency if latency is None else latency,
                      float(spec.mission.latency_scale if latency_scale is None else latency_scale))
        return cls(world, str(path.resolve()), file_sha256(path), planner, params, int(seed), float(dropout),
                   bool(nominal), None if max_time is None else float(max_time), project_version(), flight_version(),
                   None if flight_limit is None else float(flight_limit), bool(safety), lat.mode, lat.scale)


def world_planner_kwargs(spec: Any, name: str) -> dict[str, Any]:
    """The keyword arguments a mission hands ``make_planner``: the world's
    ``[planner.params]`` apply to the world's own planner only (whatever its spelling)."""
    from planning.api import canonical_name

    return dict(spec.planner.params) if canonical_name(name) == canonical_name(spec.planner.name) else {}


def fly(flight: FlightRun) -> dict[str, Any]:
    """Fly one flight and return its :data:`MEASURED` columns and ``error`` ("" when none)."""
    wall0 = time.perf_counter()
    row: dict[str, Any] = {c: None for c in MEASURED}
    row["error"] = ""
    try:
        import worlds
        from sim.flight import Mission

        if flight.flight_version != flight_version() or flight.version != project_version():
            raise RuntimeError(f"this worker runs project {project_version()} (flight version {flight_version()}), "
                               f"not the {flight.version} (flight version {flight.flight_version}) the run "
                               "was started with; install the same code on every worker")
        if file_sha256(flight.world_file) != flight.world_sha256:
            raise RuntimeError(f"{flight.world_file} changed since the run started; run it again")
        spec = worlds.load(flight.world_file)
        with Mission(spec, planner=flight.planner, seed=flight.seed, dropout=flight.dropout,
                     nominal=flight.nominal, safety=flight.safety, latency=flight.latency,
                     latency_scale=flight.latency_scale) as mission:
            flown = settings_json(dict(mission.planner.params))
            if flown != flight.planner_params:
                raise RuntimeError(f"the mission's planner has parameters {flown}, "
                                   f"not the {flight.planner_params} the run recorded")
            res, log = mission.run(max_time=flight.max_time, wall_limit=flight.flight_limit)
            iterations = mission.iterations
        row["progress"] = flight_progress(log)
        if res.nominal != flight.nominal:
            raise RuntimeError(f"the mission flew nominal={res.nominal}, not the nominal={flight.nominal} asked for")
        row.update(
            outcome=str(res.outcome), arrived=bool(res.arrived), reason=res.reason,
            flight_time=float(res.flight_time), distance=float(res.distance),
            min_clearance=float(res.min_clearance), min_clearance_to=res.min_clearance_to,
            ambushes=int(res.ambushes), replans=int(res.replans), reversals=int(res.reversals),
            plan_reversals=int(res.plan_reversals), evades=int(res.evades), kept=int(res.kept),
            switched=int(res.switched), blocked=int(res.blocked), iterations=int(iterations),
            planning_seconds=float(res.planning_seconds), wall_seconds=float(res.wall_seconds),
            planning_share=float(res.planning_share), max_period_planning=float(res.max_period_planning),
            intervention_share=float(res.intervention_share), invalid=int(res.invalid),
            over_bound=int(res.over_bound),
        )
        if res.outcome == "error":  # the planner failed, or the wall limit was passed: the reason says which
            row["error"] = res.reason
    # Any exception of one flight must become a row, not end the others.
    except Exception as err:  # noqa: BLE001
        _error_row(row, err, wall0)
    except (SystemExit, GeneratorExit, KeyboardInterrupt) as err:
        if not planner_raised(err):
            raise  # a real Ctrl-C: the runner's interrupt path writes what is done
        _error_row(row, err, wall0)
    return row


def planner_raised(err: BaseException) -> bool:
    """Whether ``err`` (SystemExit, GeneratorExit, KeyboardInterrupt) must be code's, not the user's:
    anything but a KeyboardInterrupt, or one where Ctrl-C raises none (SIGINT not Python's default
    handler, as in a worker process, or off the main thread)."""
    if not isinstance(err, KeyboardInterrupt):
        return True
    main = threading.current_thread() is threading.main_thread()
    return not main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler


def _error_row(row: dict[str, Any], err: BaseException, wall0: float) -> None:
    row.update(outcome="error", arrived=False, error=" ".join(f"{type(err).__name__}: {err}".split()))
    if row["wall_seconds"] is None:
        row["wall_seconds"] = time.perf_counter() - wall0


def flight_progress(log: Any, every: float = PROGRESS_SECONDS) -> list[dict[str, Any]]:
    """The flight's time series, a point every ``every`` seconds and the last one: time,
    position (x, y), speed, distance flown so far and the least clearance at that moment."""
    import numpy as np

    t = np.asarray(log.t, dtype=float)
    if len(t) == 0:
        return []
    pos = np.asarray(log.position, dtype=float)
    flown = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    clear = np.asarray(log.clearance, dtype=float)
    least = clear.min(axis=1) if clear.ndim == 2 and clear.shape[1] else np.full(len(t), np.inf)
    idx = np.unique(np.append(np.searchsorted(t, np.arange(t[0], t[-1], every)), len(t) - 1))
    speed = np.linalg.norm(np.asarray(log.velocity, dtype=float)[:, :2], axis=1)
    return [{"time": float(t[i]), "x": float(pos[i, 0]), "y": float(pos[i, 1]), "speed": float(speed[i]),
             "distance": float(flown[i]), "clearance": float(least[i]) if np.isfinite(least[i]) else None}
            for i in idx]


def fly_world(world: Any, planner: str, seed: int, iterations: int,
              flight_limit: float | None = DEFAULT_FLIGHT_LIMIT) -> Any:
    """The sweep's flight: ``planner`` in the loaded ``world`` at ``seed`` (nominal
    values, default dropout), ``iterations`` per sensing period, at most ``flight_limit``
    wall seconds; its MissionResult (outcome "error" when the planner failed or the limit passed)."""
    from sim.flight import Mission

    with Mission(world, planner=planner, seed=seed, iterations=iterations) as mission:
        res, _ = mission.run(wall_limit=flight_limit)
    return res
