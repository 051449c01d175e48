"""The one run loop: specs in, results database out, resumable, one Ctrl-C path.

A run kind (:class:`RunKind`: the arena, the sweep) says how its specs and
results map onto the database (:class:`~benchmarks.runner.database.Layout`)
and onto its flat CSV export. :func:`run` skips the specs already in the
database (a primary-key lookup; ``retry_failed`` runs the failed ones
again), hands the rest to an executor through
:func:`benchmarks.runner.tasks.execute`, writes each result as it lands (one
transaction each), and on Ctrl-C writes what was under way before it stops.
"""

from __future__ import annotations

import os
import sys
from collections import Counter
from contextlib import ExitStack
from typing import Any, Callable, Mapping, Protocol, Sequence

from benchmarks.progress import Progress
from benchmarks.runner.database import Layout, Record, ResultsDB
from benchmarks.runner.executors import completed, open_executor
from benchmarks.runner.paths import Outputs, cell, check_export, write_export
from benchmarks.runner.tasks import execute

__all__ = ["RunKind", "run", "read", "as_cells"]


class RunKind(Protocol):
    """How one kind of run is stored.

    Attributes
    ----------
    name : str
        "arena", "sweep": the kind's word in messages.
    layout : Layout
    columns : tuple of str
        The CSV export's columns.
    older : mapping of header to its writer
        Headers of earlier CSVs, named in the refusal.
    rewritten : tuple of headers
        Earlier headers of the kind's own export, written again from the database beside them.
    """

    name: str
    layout: Layout
    columns: tuple[str, ...]
    older: Mapping[tuple[str, ...], str]
    rewritten: tuple[tuple[str, ...], ...]

    def record(self, spec: Any, result: Mapping[str, Any]) -> Record:
        """The database record of ``spec``'s result (provenance included)."""

    def flat(self, row: Mapping[str, Any]) -> dict[str, Any]:
        """A database row (:meth:`ResultsDB.rows`) as the export's columns."""

    def tally(self, result: Mapping[str, Any]) -> str:
        """The word the progress bar counts ``result`` under."""


def as_cells(kind: RunKind, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, str]]:
    """Database rows as the export's cells (strings), which the summaries read."""
    return [{c: cell(v) for c, v in kind.flat(r).items()} for r in rows]


def read(kind: RunKind, db_path: Any, what: str = "--out") -> list[dict[str, str]]:
    """Every row of a database, as cells, in the order written (no lock: a reader)."""
    with ResultsDB(db_path, kind.layout, write=False, what=what) as db:
        return as_cells(kind, db.rows())


def run(kind: RunKind, specs: Sequence[Any], out: Outputs, executor: str = "local", jobs: int | None = None,
        scheduler: str | None = None, client: Any = None, retry_failed: bool = False, progress: bool = True,
        command: str = "", what: str = "--out",
        check: Callable[[ResultsDB, Sequence[Any]], None] | None = None) -> list[dict[str, str]]:
    """Run the specs not yet in ``out.db`` and return the rows of ``specs`` (cells, in their order).

    Parameters
    ----------
    kind : RunKind
    specs : sequence
        Tasks with ``run_id`` and ``run()``, of classes importable by module path.
    out : Outputs
        The database, and the CSV export rewritten at the end (also after Ctrl-C).
    executor : {"local", "dask", "inline"}
    jobs : int, optional
        Worker processes; default all cores (never more than the runs to do).
    scheduler : str, optional
        A Dask scheduler's address.
    client : dask.distributed.Client, optional
    retry_failed : bool
        Run again the specs whose row has an error.
    progress : bool
        A bar on stderr counting results by :meth:`RunKind.tally`.
    command : str
        The command line, recorded in ``experiments.command``.
    what : str
        Where ``out`` came from, for messages.
    check : callable, optional
        ``check(db, specs)`` before any run (a kind's refusal of stale rows).

    Raises
    ------
    RunnerError
        For a database or CSV that is not this kind's, one another run is
        writing, or what ``check`` refuses.
    """
    check_export(out.csv, kind.columns, out.db.exists() and out.db.stat().st_size > 0, kind.name, kind.older,
                 kind.rewritten)
    with ResultsDB(out.db, kind.layout, what=what) as db:
        if check is not None:
            check(db, specs)
        # One run per run id (two spellings of one definition run once), in the order given.
        todo, seen = [], set()
        for s in specs:
            if s.run_id not in seen and not db.done(s.run_id, retry_failed):
                todo.append(s)
            seen.add(s.run_id)
        counts: Counter[str] = Counter()
        stream = sys.stderr if progress else open(os.devnull, "w")
        try:
            with Progress(len(todo), kind.name, stream=stream) as bar, ExitStack() as stack:
                n = min(jobs or os.cpu_count() or 1, max(1, len(todo)))
                ex = open_executor(stack, executor if todo else "inline", n, scheduler, client)
                for spec, result in completed(ex, execute, todo, remote=ex is not None):
                    db.write(kind.record(spec, result), command)
                    counts[kind.tally(result)] += 1
                    bar.label = f"{kind.name} " + " ".join(f"{v:>4} {k}" for k, v in sorted(counts.items()))
                    bar.update()
        finally:
            if not progress:
                stream.close()
            if out.csv is not None:
                write_export(out.csv, kind.columns, (kind.flat(r) for r in db.rows()))
        rows = db.rows([s.run_id for s in specs])
    return as_cells(kind, rows)
