"""The frontier's run kind: an arena flight of a generated town, labelled with its point and metrics.

benchmarks/frontier.py builds these runs; the runner (benchmarks/runner/run.py) flies and stores
them like the arena's, each experiment (one generated world) carrying its axis, level (and a
second axis's on a grid) and the world's difficulty metrics (worlds/difficulty.py).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping

from benchmarks.runner.database import Column, Layout
from benchmarks.runner.flight_task import FlightRun
from benchmarks.runner.kinds import ArenaKind

__all__ = ["FRONTIER", "METRICS", "FrontierKind", "FrontierRun"]

#: The world's metrics a frontier row carries (worlds/difficulty.py).
METRICS = ("density", "straight", "path_length", "path_ratio", "tortuosity", "exposure", "narrowest_gap")


@dataclass(frozen=True)
class FrontierRun(FlightRun):
    """An arena flight of a generated town, labelled with its point on the frontier.

    ``axis``/``level`` (and ``axis2``/``level2`` on a grid) and the world's ``metrics`` (JSON) label
    the flight; they are not in its run id (the world file's bytes already are), so a flight two
    points share is flown once."""

    axis: str = "base"
    level: float = 0.0
    axis2: str = ""
    level2: float | None = None
    metrics: str = "{}"

    @property
    def run_id(self) -> str:
        labels = ("axis", "level", "axis2", "level2", "metrics")
        return FlightRun(**{k: v for k, v in self.__dict__.items() if k not in labels}).run_id


class FrontierKind(ArenaKind):
    """The arena's layout, each experiment (one generated world) with its frontier point and metrics."""

    name = "frontier"
    _POINT = (Column("axis", "TEXT"), Column("level", "REAL"), Column("axis2", "TEXT"), Column("level2", "REAL"))
    layout = Layout(kind="frontier", experiment=ArenaKind.layout.experiment + _POINT
                    + tuple(Column(m, "REAL") for m in METRICS),
                    runs=ArenaKind.layout.runs, progress=ArenaKind.layout.progress, enums=ArenaKind.layout.enums,
                    later=ArenaKind.layout.later)
    columns = ("axis", "level", "axis2", "level2") + ArenaKind.KEY_COLUMNS + METRICS + ArenaKind.columns[
        len(ArenaKind.KEY_COLUMNS):]
    older: Mapping[tuple[str, ...], str] = {}
    rewritten: tuple[tuple[str, ...], ...] = ()

    def record(self, spec: Any, result: Mapping[str, Any]) -> Any:
        rec = super().record(spec, result)
        point = {"axis": spec.axis, "level": spec.level, "axis2": spec.axis2, "level2": spec.level2}
        rec.experiment.update(point, **json.loads(spec.metrics))
        return rec


FRONTIER = FrontierKind()
