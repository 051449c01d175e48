"""The results database: SQLite in OMPL's benchmark schema.

Planner Arena (plannerarena.org) and ``sqlite3`` read it as they read
``ompl_benchmark_statistics.py``'s output:

- ``experiments``: OMPL's twelve columns in their order (id, name,
  totaltime, timelimit, memorylimit, runcount, version, hostname, cpuinfo,
  date, seed, setup), then ``kind`` (the run kind: arena, sweep), the
  scenario parameters of the kind's :class:`Layout` and ``command`` (the
  last command that wrote to it). One row per scenario (a world with its
  file hash, dropout and time limit; a sweep's scenario string).
- ``plannerConfigs``: id, name (the planner's label), settings (its full
  parameters, JSON), planner (its registry name).
- ``runs``: id, experimentid, plannerid (OMPL's), then run_id (16 hex
  digits, :func:`benchmarks.runner.identity.run_hash`), seed, ordinal (the
  order of writing), then one typed column per measured property, the
  provenance block and error. ``id`` is the run id as an integer
  (:func:`benchmarks.runner.identity.row_id`): resuming is a primary-key
  lookup, and a run written twice (``--retry-failed``) replaces its row.
- ``progress``: runid, time, and the kind's series columns, where a run has
  a time series.
- ``enums``: name, value, description for every ENUM column (the outcome).

Columns a kind added later (:attr:`Layout.later`) are optional in a
database written before them: opened to write, it gains them (``ALTER TABLE
... ADD COLUMN``, its rows NULL there); read, a NULL there is the column's
default. Each run is one transaction, so a kill leaves every finished run and no
half of one. One writer at a time: :class:`ResultsDB` takes an exclusive
``flock`` on the file and a second writer is refused at once.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from benchmarks.runner.errors import RunnerError
from benchmarks.runner.identity import row_id, run_hash
from benchmarks.runner.provenance import cpuinfo, now, project_version

__all__ = ["OMPL_EXPERIMENT_COLUMNS", "Column", "Layout", "Record", "ResultsDB", "kind_of"]

#: OMPL's experiments columns, in order, with their types.
OMPL_EXPERIMENT_COLUMNS: tuple[tuple[str, str], ...] = (
    ("id", "INTEGER PRIMARY KEY"), ("name", "VARCHAR(512)"), ("totaltime", "REAL"), ("timelimit", "REAL"),
    ("memorylimit", "REAL"), ("runcount", "INTEGER"), ("version", "VARCHAR(128)"), ("hostname", "VARCHAR(1024)"),
    ("cpuinfo", "TEXT"), ("date", "DATETIME"), ("seed", "INTEGER"), ("setup", "TEXT"),
)
TYPES = ("REAL", "INTEGER", "BOOLEAN", "ENUM", "TEXT")
_MAGIC = b"SQLite format 3\x00"


@dataclass(frozen=True)
class Column:
    """A typed column: REAL, INTEGER, BOOLEAN (0/1), ENUM (an integer of ``enums``) or TEXT."""

    name: str
    type: str

    def __post_init__(self) -> None:
        if self.type not in TYPES:
            raise ValueError(f"column {self.name}: type must be one of {TYPES}, got {self.type!r}")


@dataclass(frozen=True)
class Layout:
    """What a run kind stores beyond OMPL's columns.

    Attributes
    ----------
    kind : str
        The run kind's name (``experiments.kind``).
    experiment : tuple of Column
        Scenario parameters (after OMPL's twelve columns and ``kind``).
    runs : tuple of Column
        Measured properties, provenance and ``error`` (after id, experimentid,
        plannerid, run_id, seed, ordinal).
    progress : tuple of Column
        Columns of a run's time series (after runid, time).
    enums : mapping of column name to its values
        Every ENUM column's values; value ``i`` is stored as ``i``.
    wall : str
        The REAL run column summed into ``experiments.totaltime``.
    later : mapping of column name to its default
        Experiment or run columns added after a database of this kind could have been
        written: a database without them still opens (see the module docstring), a NULL
        there reads as the default, and an experiment column at its default is left out
        of the experiment's id (so the experiments written before it keep theirs).
    """

    kind: str
    experiment: tuple[Column, ...]
    runs: tuple[Column, ...]
    progress: tuple[Column, ...] = ()
    enums: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    wall: str = "wall_seconds"
    later: Mapping[str, Any] = field(default_factory=dict)

    def run_names(self) -> tuple[str, ...]:
        return ("id", "experimentid", "plannerid", "run_id", "seed", "ordinal") + tuple(c.name for c in self.runs)


@dataclass(frozen=True)
class Record:
    """One finished run, ready to write.

    Attributes
    ----------
    run_id : str
        16 hex digits naming everything the result depends on.
    seed : int
    experiment : mapping
        ``name``, optional ``timelimit``, and every :attr:`Layout.experiment` column.
    planner : (label, settings JSON, registry name)
    values : mapping
        Every :attr:`Layout.runs` column (missing ones are NULL).
    progress : sequence of mappings
        ``time`` and the :attr:`Layout.progress` columns, one per point.
    """

    run_id: str
    seed: int
    experiment: Mapping[str, Any]
    planner: tuple[str, str, str]
    values: Mapping[str, Any]
    progress: Sequence[Mapping[str, Any]] = ()


def _encode(col: Column, v: Any, enums: Mapping[str, tuple[str, ...]]) -> Any:
    if v is None or (isinstance(v, str) and v == "" and col.type != "TEXT"):
        return None
    if col.type == "ENUM":
        values = enums[col.name]
        if v not in values:
            raise RunnerError(f"{col.name} {v!r} is not one of {', '.join(values)}; nothing was written")
        return values.index(v)
    if col.type == "BOOLEAN":
        if isinstance(v, str):
            return int(v.strip().lower() in ("true", "1", "yes"))
        return int(bool(v))
    if col.type == "INTEGER":
        return int(v)
    if col.type == "REAL":
        f = float(v)
        return None if math.isnan(f) else f
    text = str(v)
    return text or None


def _decode(col: Column, v: Any, enums: Mapping[str, tuple[str, ...]]) -> Any:
    if v is None:
        return None
    if col.type == "ENUM":
        return enums[col.name][int(v)]
    if col.type == "BOOLEAN":
        return bool(v)
    if col.type == "REAL":
        return float(v)
    return v


def _ddl(layout: Layout) -> list[str]:
    exp = [f'"{n}" {t}' for n, t in OMPL_EXPERIMENT_COLUMNS] + ['"kind" TEXT NOT NULL'] + [
        f'"{c.name}" {c.type}' for c in layout.experiment] + ['"command" TEXT']
    runs = ['"id" INTEGER PRIMARY KEY', '"experimentid" INTEGER NOT NULL', '"plannerid" INTEGER NOT NULL',
            '"run_id" TEXT NOT NULL UNIQUE', '"seed" INTEGER', '"ordinal" INTEGER NOT NULL'] + [
        f'"{c.name}" {c.type}' for c in layout.runs] + [
        "FOREIGN KEY(experimentid) REFERENCES experiments(id) ON DELETE CASCADE",
        "FOREIGN KEY(plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE"]
    prog = ['"runid" INTEGER NOT NULL', '"time" REAL NOT NULL'] + [f'"{c.name}" {c.type}' for c in layout.progress] + [
        "PRIMARY KEY (runid, time)", "FOREIGN KEY(runid) REFERENCES runs(id) ON DELETE CASCADE"]
    return [
        f"CREATE TABLE IF NOT EXISTS experiments ({', '.join(exp)})",
        "CREATE TABLE IF NOT EXISTS plannerConfigs (id INTEGER PRIMARY KEY, name VARCHAR(512) NOT NULL, "
        "settings TEXT, planner TEXT)",
        f"CREATE TABLE IF NOT EXISTS runs ({', '.join(runs)})",
        f"CREATE TABLE IF NOT EXISTS progress ({', '.join(prog)})",
        "CREATE TABLE IF NOT EXISTS enums (name VARCHAR(512), value INTEGER, description TEXT, "
        "PRIMARY KEY (name, value))",
    ]


def _quoted(names: Sequence[str]) -> str:
    return ", ".join(f'"{n}"' for n in names)


def _columns(conn: sqlite3.Connection, table: str) -> tuple[str, ...]:
    return tuple(r[1] for r in conn.execute(f'PRAGMA table_info("{table}")'))


def _looks_like_sqlite(path: Path, what: str) -> bool:
    """Whether ``path`` holds a database (False: absent or empty); RunnerError for anything else."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(_MAGIC))
    except FileNotFoundError:
        return False
    except IsADirectoryError:
        raise RunnerError(f"{what} {path} is a folder; give a database file name") from None
    except OSError as err:
        raise RunnerError(f"{what} {path}: cannot be read ({err.strerror})") from None
    if not head:
        return False
    if head != _MAGIC:
        raise RunnerError(f"{what} {path} is not a results database (not SQLite); it was left as it is: "
                          "choose another --out or move it away")
    return True


def kind_of(path: str | Path) -> str:
    """The run kind of the results database at ``path`` (RunnerError if it is none)."""
    path = Path(path)
    if not _looks_like_sqlite(path, "results database"):
        raise RunnerError(f"no results database at {path}; run the arena or the sweep first")
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        kinds = [r[0] for r in conn.execute("SELECT DISTINCT kind FROM experiments")]
    except sqlite3.DatabaseError as err:
        raise RunnerError(f"{path} is not a results database ({err})") from None
    finally:
        conn.close()
    if len(kinds) != 1:
        raise RunnerError(f"{path} holds {'no run' if not kinds else 'runs of ' + ', '.join(kinds)}; "
                          "nothing to summarise")
    return kinds[0]


class ResultsDB:
    """A results database of one run kind, opened to write (exclusively) or to read.

    Opening checks the file without changing it: absent or empty (a new
    database), or SQLite with this kind's tables and columns; otherwise a
    RunnerError says what is wrong and the file is left as it is.

    Parameters
    ----------
    path : path
    layout : Layout
    write : bool
        Take the writer's lock and create the tables if new.
    what : str
        Where the path came from, for messages.
    """

    def __init__(self, path: str | Path, layout: Layout, write: bool = True, what: str = "--out"):
        self.path = Path(path)
        self.layout = layout
        self.what = what
        self._lock_fd: int | None = None
        exists = _looks_like_sqlite(self.path, f"{what} database")
        if not write and not exists:
            raise RunnerError(f"no results database {self.path}; run the {layout.kind} first")
        if write:
            self._lock()
        try:
            if write:
                self.conn = sqlite3.connect(self.path, timeout=60, isolation_level=None)
                self.conn.execute("PRAGMA synchronous = FULL")
            else:
                self.conn = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, timeout=60,
                                            isolation_level=None)
            self.conn.execute("PRAGMA foreign_keys = ON")
            self._check(exists)
            if write:
                self._create()
        except sqlite3.DatabaseError as err:
            self.close()
            raise RunnerError(f"{what} {self.path} is not a results database ({err}); it was left as it is: "
                              "choose another --out or move it away") from None
        except BaseException:
            self.close()
            raise

    # -- opening ----------------------------------------------------------------
    def _lock(self) -> None:
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise RunnerError(f"{self.what} {self.path}: cannot open the database ({err.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise RunnerError(f"{self.what} {self.path} is being written by another run; wait for it to end "
                              "or give another --out") from None
        self._lock_fd = fd

    def _check(self, exists: bool) -> None:
        if not exists:
            return
        tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:
            return
        want = {"experiments", "plannerConfigs", "runs", "progress", "enums"}
        if not want <= tables:
            raise RunnerError(f"{self.what} {self.path} is a database, but not a results database (it lacks "
                              f"{', '.join(sorted(want - tables))}); it was left as it is: choose another --out")
        kinds = {r[0] for r in self.conn.execute("SELECT DISTINCT kind FROM experiments")} \
            if "kind" in _columns(self.conn, "experiments") else {None}
        later = self.layout.later
        have = [n for n in _columns(self.conn, "runs") if n not in later]
        want = [n for n in self.layout.run_names() if n not in later]
        if kinds - {self.layout.kind} or have[:len(want)] != want:
            other = ", ".join(sorted(str(k) for k in kinds if k != self.layout.kind)) or "another version"
            raise RunnerError(f"{self.what} {self.path} has other columns than the {self.layout.kind} writes "
                              f"(runs of {other}); it was left as it is: choose another --out or move it away")

    def _present(self, table: str, columns: Sequence[Column]) -> list[bool]:
        """Whether each of ``columns`` is in ``table`` (a database before a later column lacks it)."""
        have = set(_columns(self.conn, table))
        return [c.name in have for c in columns]

    def _create(self) -> None:
        lay = self.layout
        with self.conn:
            self.conn.execute("BEGIN IMMEDIATE")
            for stmt in _ddl(lay):
                self.conn.execute(stmt)
            for table, columns in (("experiments", lay.experiment), ("runs", lay.runs)):
                for c, there in zip(columns, self._present(table, columns)):
                    if not there:  # a later column (``_check`` let nothing else through)
                        self.conn.execute(f'ALTER TABLE {table} ADD COLUMN "{c.name}" {c.type}')
            for name, values in self.layout.enums.items():
                self.conn.executemany("INSERT OR REPLACE INTO enums (name, value, description) VALUES (?, ?, ?)",
                                      [(name, i, v) for i, v in enumerate(values)])

    # -- reading ----------------------------------------------------------------
    def done(self, run_id: str, retry_failed: bool = False) -> bool:
        """Whether the run is not to run again (a primary-key lookup): it is in the
        database, and with ``retry_failed`` it has no error."""
        hit = self.conn.execute("SELECT error FROM runs WHERE id = ?", (row_id(run_id),)).fetchone()
        return hit is not None and not (retry_failed and hit[0] is not None)

    def has(self, run_id: str) -> bool:
        """Whether the run is in the database (a primary-key lookup)."""
        return self.done(run_id)

    def rows(self, run_ids: Sequence[str] | None = None) -> list[dict[str, Any]]:
        """Runs as flat records (decoded values), in the order written, or of ``run_ids`` in their order.

        Keys: the experiment's ``name``, ``timelimit`` and scenario columns, ``planner`` (the
        label), ``settings``, ``planner_name``, ``run_id``, ``seed`` and the run columns.
        """
        lay = self.layout

        def col(alias: str, c: Column, there: bool) -> str:
            return f'{alias}."{c.name}"' if there else "NULL"  # a later column of an older database

        sel = (["e.name", "e.timelimit"]
               + [col("e", c, t) for c, t in zip(lay.experiment, self._present("experiments", lay.experiment))]
               + ["p.name", "p.settings", "p.planner", "r.run_id", "r.seed"]
               + [col("r", c, t) for c, t in zip(lay.runs, self._present("runs", lay.runs))])
        names = (["name", "timelimit"] + [c.name for c in lay.experiment]
                 + ["planner", "settings", "planner_name", "run_id", "seed"] + [c.name for c in lay.runs])
        cols = ([Column("name", "TEXT"), Column("timelimit", "REAL")] + list(lay.experiment)
                + [Column(n, "TEXT") for n in ("planner", "settings", "planner_name", "run_id")]
                + [Column("seed", "INTEGER")] + list(lay.runs))
        q = (f"SELECT {', '.join(sel)} FROM runs r JOIN experiments e ON r.experimentid = e.id "
             "JOIN plannerConfigs p ON r.plannerid = p.id ORDER BY r.ordinal")
        out = [{n: lay.later.get(n) if v is None and n in lay.later else _decode(c, v, lay.enums)
                for n, c, v in zip(names, cols, row)} for row in self.conn.execute(q)]
        if run_ids is None:
            return out
        by = {r["run_id"]: r for r in out}
        return [by[i] for i in run_ids if i in by]

    def commands(self) -> list[str]:
        """The commands that wrote to the database, one per experiment, distinct."""
        return sorted({r[0] for r in self.conn.execute("SELECT command FROM experiments") if r[0]})

    # -- writing ----------------------------------------------------------------
    def write(self, rec: Record, command: str = "") -> None:
        """Write one run in one transaction (replacing an earlier row of the same run id).

        Raises
        ------
        RunnerError
            For a value an ENUM column does not know (nothing is written).
        """
        lay = self.layout
        values = [_encode(c, rec.values.get(c.name), lay.enums) for c in lay.runs]
        exp_values = [_encode(c, rec.experiment.get(c.name), lay.enums) for c in lay.experiment]
        defaults = {n: _encode(c, lay.later[n], lay.enums) for c in lay.experiment if (n := c.name) in lay.later}
        exp_id = row_id(run_hash({"kind": lay.kind, "name": rec.experiment["name"], "version": project_version(),
                                  **{c.name: v for c, v in zip(lay.experiment, exp_values)
                                     if not (c.name in defaults and v == defaults[c.name])}}))
        label, settings, planner = rec.planner
        plan_id = row_id(run_hash({"name": label, "settings": settings, "planner": planner}))
        rid = row_id(rec.run_id)
        c = self.conn
        with c:
            c.execute("BEGIN IMMEDIATE")
            names = [n for n, _ in OMPL_EXPERIMENT_COLUMNS] + ["kind"] + [x.name for x in lay.experiment] + ["command"]
            row = [exp_id, rec.experiment["name"], 0.0, rec.experiment.get("timelimit"), None, 0, project_version(),
                   rec.values.get("host"), cpuinfo(), now(), None,
                   json.dumps({c_.name: v for c_, v in zip(lay.experiment, exp_values)}, sort_keys=True),
                   lay.kind, *exp_values, command or None]
            c.execute(f"INSERT OR IGNORE INTO experiments ({_quoted(names)}) VALUES ({', '.join('?' * len(row))})",
                      row)
            c.execute("INSERT OR IGNORE INTO plannerConfigs (id, name, settings, planner) VALUES (?, ?, ?, ?)",
                      (plan_id, label, settings, planner))
            c.execute("DELETE FROM progress WHERE runid = ?", (rid,))
            c.execute("DELETE FROM runs WHERE id = ?", (rid,))
            ordinal = c.execute("SELECT COALESCE(MAX(ordinal), 0) + 1 FROM runs").fetchone()[0]
            run_cols = lay.run_names()
            c.execute(f"INSERT INTO runs ({_quoted(run_cols)}) VALUES ({', '.join('?' * len(run_cols))})",
                      [rid, exp_id, plan_id, rec.run_id, int(rec.seed), ordinal, *values])
            if rec.progress:
                pcols = ["runid", "time"] + [x.name for x in lay.progress]
                c.executemany(
                    f"INSERT OR REPLACE INTO progress ({_quoted(pcols)}) VALUES ({', '.join('?' * len(pcols))})",
                    [[rid, float(p["time"])] + [_encode(x, p.get(x.name), lay.enums) for x in lay.progress]
                     for p in rec.progress])
            c.execute(f"UPDATE experiments SET runcount = (SELECT COUNT(*) FROM runs WHERE experimentid = ?), "
                      f"totaltime = (SELECT TOTAL(\"{lay.wall}\") FROM runs WHERE experimentid = ?), "
                      "command = COALESCE(?, command) WHERE id = ?", (exp_id, exp_id, command or None, exp_id))

    def close(self) -> None:
        conn = getattr(self, "conn", None)
        if conn is not None:
            conn.close()
            self.conn = None  # type: ignore[assignment]
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None

    def __enter__(self) -> "ResultsDB":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
