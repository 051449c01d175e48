"""The run kinds: how the arena's flights and the sweep's runs map onto the database and the CSV export."""

from __future__ import annotations

import json
from typing import Any, Mapping

from benchmarks.runner.database import Column, Layout, Record
from benchmarks.runner.flight_task import MEASURED, MEASURED_BEFORE, OUTCOMES
from benchmarks.runner.provenance import PROVENANCE_COLUMNS

__all__ = ["ARENA", "SWEEP", "ArenaKind", "SweepKind"]

_PROVENANCE_TYPES = {"version": "TEXT", "flight_version": "INTEGER", "commit": "TEXT", "dirty": "BOOLEAN",
                     "date": "TEXT", "host": "TEXT", "python": "TEXT", "numpy": "TEXT"}
PROVENANCE = tuple(Column(c, _PROVENANCE_TYPES[c]) for c in PROVENANCE_COLUMNS)


def _cols(spec: str) -> tuple[Column, ...]:
    """``"a:REAL b:INTEGER"`` as columns."""
    return tuple(Column(*x.split(":")) for x in spec.split())


class ArenaKind:
    """The arena: one experiment per world file, dropout, nominal, time limit and safety setting; one run per flight."""

    name = "arena"
    #: The flight's measured columns in the database.
    MEASURED_TYPES = _cols(
        "outcome:ENUM arrived:BOOLEAN reason:TEXT flight_time:REAL distance:REAL min_clearance:REAL "
        "min_clearance_to:TEXT ambushes:INTEGER replans:INTEGER reversals:INTEGER plan_reversals:INTEGER "
        "evades:INTEGER kept:INTEGER switched:INTEGER blocked:INTEGER iterations:INTEGER "
        "planning_seconds:REAL wall_seconds:REAL planning_share:REAL max_period_planning:REAL "
        "intervention_share:REAL invalid:INTEGER over_bound:INTEGER")
    layout = Layout(
        kind="arena",
        experiment=_cols("world:TEXT world_file:TEXT world_sha256:TEXT dropout:REAL nominal:BOOLEAN max_time:REAL "
                         "flight_version:INTEGER safety:BOOLEAN latency:TEXT latency_scale:REAL"),
        runs=MEASURED_TYPES + PROVENANCE + (Column("error", "TEXT"),),
        progress=_cols("x:REAL y:REAL speed:REAL distance:REAL clearance:REAL"),
        enums={"outcome": OUTCOMES},
        # Issue 27's columns: an arena database written before them reads with the safety
        # layer on and no share or count known, and gains them when written to again.
        later={"safety": True, "intervention_share": None, "invalid": None, "over_bound": None,
               "latency": "none", "latency_scale": 1.0},
    )
    #: The columns that name a flight in the export (before issue 27: without ``safety``).
    KEY_COLUMNS: tuple[str, ...] = ("world", "world_sha256", "planner", "planner_params", "seed", "dropout",
                                    "nominal", "max_time", "safety")
    KEY_BEFORE: tuple[str, ...] = KEY_COLUMNS[:-1]
    columns: tuple[str, ...] = KEY_COLUMNS + MEASURED + ("world_file",) + PROVENANCE_COLUMNS + ("run_id", "error")
    older = {
        KEY_BEFORE + ("scenario_drawn",) + MEASURED_BEFORE[:11] + ("backtracks",) + MEASURED_BEFORE[11:]
        + ("world_file", "version", "commit", "dirty", "date", "host", "python", "numpy", "error"):
        "an arena before the results database",
    }
    #: Exports of this database before issue 27's columns: rewritten from the database beside them.
    rewritten = (KEY_BEFORE + MEASURED_BEFORE + ("world_file",) + PROVENANCE_COLUMNS + ("run_id", "error"),
                 KEY_COLUMNS + MEASURED[:-1] + ("world_file",) + PROVENANCE_COLUMNS + ("run_id", "error"))

    def record(self, spec: Any, result: Mapping[str, Any]) -> Record:
        experiment = {"name": spec.world, "timelimit": spec.max_time, "world": spec.world,
                      "world_file": spec.world_file, "world_sha256": spec.world_sha256, "dropout": spec.dropout,
                      "nominal": spec.nominal, "max_time": spec.max_time, "flight_version": spec.flight_version,
                      "safety": spec.safety, "latency": spec.latency, "latency_scale": spec.latency_scale}
        values = dict(result)
        progress = values.pop("progress", None) or ()
        return Record(spec.run_id, spec.seed, experiment, (spec.planner, spec.planner_params, spec.planner),
                      values, progress)

    def flat(self, row: Mapping[str, Any]) -> dict[str, Any]:
        out = {c: row.get(c) for c in self.columns}
        out["planner_params"] = row["settings"]
        out["error"] = row.get("error") or ""
        return out

    def tally(self, result: Mapping[str, Any]) -> str:
        return str(result.get("outcome"))


class SweepKind:
    """The sweep: one experiment per scenario; one run per (scenario, planner label, seed, iterations)."""

    name = "sweep"
    layout = Layout(
        kind="sweep",
        experiment=_cols("scenario:TEXT scenario_kind:TEXT rows:INTEGER cols:INTEGER density:REAL periods:INTEGER "
                         "world:TEXT world_sha256:TEXT flight_version:INTEGER"),
        runs=_cols("iterations:INTEGER unit:TEXT success:BOOLEAN length:REAL optimum:REAL gap_pct:REAL "
                   "plan_seconds:REAL iteration_ms:REAL arrived:BOOLEAN reason:TEXT min_clearance:REAL "
                   "flight_time:REAL replans:INTEGER wall_seconds:REAL") + PROVENANCE + (Column("error", "TEXT"),),
        progress=_cols("iteration:INTEGER best_length:REAL"),
    )
    #: main's columns before the database (the first 19 before runs recorded their definition).
    BEFORE: tuple[str, ...] = (
        "scenario", "planner", "seed", "iterations", "kind", "unit", "success", "length", "optimum",
        "gap_pct", "plan_seconds", "iteration_ms", "arrived", "reason", "min_clearance", "flight_time",
        "replans", "wall_seconds", "error", "name", "params", "world_sha256", "version", "run_id",
    )
    columns: tuple[str, ...] = BEFORE[:23] + ("flight_version", "commit", "dirty", "date", "host", "python", "numpy",
                                              "run_id")
    older = {BEFORE[:19]: "an older sweep whose rows do not record their parameters, world file and version",
             BEFORE: "a sweep before the results database"}
    rewritten: tuple[tuple[str, ...], ...] = ()

    def record(self, spec: Any, result: Mapping[str, Any]) -> Record:
        d = spec.definition
        sc = d["scenario"]
        experiment = {"name": spec.scenario, "scenario": spec.scenario, "scenario_kind": sc["kind"],
                      "rows": sc["rows"], "cols": sc["cols"], "density": sc["density"], "periods": sc["periods"],
                      "world": sc["world"], "world_sha256": d["world_sha256"], "flight_version": d["flight_version"]}
        values = dict(result)
        progress = values.pop("progress", ())
        return Record(spec.run_id, spec.seed, experiment,
                      (spec.planner, json.dumps(d["params"], sort_keys=True, separators=(",", ":")), d["name"]),
                      values, progress)

    def flat(self, row: Mapping[str, Any]) -> dict[str, Any]:
        out = {c: row.get(c) for c in self.columns}
        out.update(scenario=row["name"], kind=row["scenario_kind"], name=row["planner_name"], params=row["settings"],
                   error=row.get("error") or "")
        if out["success"] is None:
            out["success"] = False
        return out

    def tally(self, result: Mapping[str, Any]) -> str:
        return "failed" if result.get("error") else "done"


ARENA = ArenaKind()
SWEEP = SweepKind()
