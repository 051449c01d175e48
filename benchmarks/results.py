"""A results page (Markdown) from a results database, with its provenance header.

::

    python -m benchmarks.results results/arena/flights.db --out docs/results/arena.md
    python -m benchmarks.results results/sweep.csv            # the database beside it; the page on stdout

The header says what the numbers describe: project version, flight
version, git commit (and whether the tree had uncommitted edits), the dates
and hosts of the runs, and the commands that wrote the database; then the
run kind's notes and summary table (``benchmarks/arena_summary.py``,
``benchmarks/sweep_summary.py``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from benchmarks import arena_summary, sweep_summary
from benchmarks.runner import run as runner
from benchmarks.runner.cli import Parser, command_line, report
from benchmarks.runner.database import ResultsDB, kind_of
from benchmarks.runner.errors import RunnerError
from benchmarks.runner.kinds import ARENA, SWEEP
from benchmarks.runner.paths import write_text
from outputs import check_output_path

__all__ = ["provenance_header", "results_page", "main"]

_KINDS = {"arena": (ARENA, arena_summary, "Flight arena"), "sweep": (SWEEP, sweep_summary, "Sweep")}


def _values(rows: Sequence[Mapping[str, str]], col: str) -> str:
    vals = sorted({r.get(col, "") for r in rows} - {""})
    return ", ".join(f"`{v}`" for v in vals) if vals else "none recorded"


def provenance_header(rows: Sequence[Mapping[str, str]], commands: Sequence[str], db: Path) -> str:
    """The page's provenance: a Markdown list."""
    dates = sorted(r["date"] for r in rows if r.get("date"))
    dirty = any(r.get("dirty") == "True" for r in rows)
    lines = [
        f"- Database: `{db}` ({len(rows)} runs)",
        f"- Project version: {_values(rows, 'version')}; flight version: {_values(rows, 'flight_version')}",
        f"- Commit: {_values(rows, 'commit')}" + (" (with uncommitted edits)" if dirty else ""),
        f"- Dates: {dates[0]} to {dates[-1]}" if dates else "- Dates: none recorded",
        f"- Hosts: {_values(rows, 'host')}; Python {_values(rows, 'python')}; numpy {_values(rows, 'numpy')}",
        "- Commands:" + "".join(f"\n  - `{c}`" for c in commands) if commands else "- Commands: none recorded",
    ]
    return "\n".join(lines)


def results_page(db: str | Path, title: str | None = None) -> str:
    """The Markdown results page of the database at ``db``.

    Raises
    ------
    RunnerError
        For a path that is not a results database, or one without runs.
    """
    db = Path(db)
    kind, summary, default_title = _KINDS[kind_of(db)]
    with ResultsDB(db, kind.layout, write=False, what="results database") as d:
        rows = runner.as_cells(kind, d.rows())
        commands = d.commands()
    if not rows:
        raise RunnerError(f"{db} holds no run yet")
    table = summary.summary_markdown(summary.summarize(rows))
    return (f"# {title or default_title}\n\n" + provenance_header(rows, commands, db) + "\n\n"
            + summary.summary_notes(rows) + "\n\n" + table)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI: write (or print) the results page of a database; 2 on bad input."""
    ap = Parser(prog="python -m benchmarks.results", description=__doc__.split("\n")[0])
    ap.add_argument("database", help="a results database (.db), or the .csv export beside one")
    ap.add_argument("--out", help="the page to write (Markdown); default: print it")
    ap.add_argument("--title", help="the page's title (default: the run kind's)")
    try:
        a = ap.parse_args(argv)
        db = Path(a.database)
        if db.suffix.lower() == ".csv":
            db = db.with_suffix(".db")
        out = None
        if a.out is not None:
            try:
                out = check_output_path(a.out, "--out")
            except ValueError as err:
                raise RunnerError(str(err)) from None
            if out.resolve() == db.resolve():
                raise RunnerError(f"--out {a.out} is the database; give a .md file name")
        page = results_page(db, a.title)
        page += f"\n_Written by `{command_line('python -m benchmarks.results', argv)}`._\n"
        if out is None:
            print(page, end="")
        else:
            write_text(out, page, "results page")
            print(f"results page {out}")
    except ValueError as err:  # RunnerError is one
        return report(err)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
