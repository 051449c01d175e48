"""Where a run writes: the database, its CSV export, its summary and its plot.

``--out NAME.db`` (any name not ending in ``.csv``) is the database itself;
``--out NAME.csv`` keeps the meaning it had before the database: the
database goes beside it as ``NAME.db`` and the CSV is its flat export. The
summary and the plot are named after the database: ``NAME_summary.md``,
``NAME.png``. Every path is checked (:func:`outputs.check_output_path`)
before any work.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from benchmarks.runner.errors import RunnerError
from outputs import atomic_write_bytes, atomic_write_text, check_output_path

__all__ = ["Outputs", "outputs_for", "cell", "check_export", "write_export", "write_text", "write_figure"]


@dataclass(frozen=True)
class Outputs:
    """The files of one run: database, CSV export (None for a ``.db`` out), summary, plot."""

    db: Path
    csv: Path | None
    summary: Path
    plot: Path


def outputs_for(out: str | Path, what: str = "--out") -> Outputs:
    """The files ``out`` names, checked, before any work.

    Raises
    ------
    RunnerError
        For a path that cannot be written, or a name whose plot or summary
        would overwrite the results.
    """
    try:
        p = check_output_path(out, what)
        csv_path = p if p.suffix.lower() == ".csv" else None
        db = p.with_suffix(".db") if csv_path is not None else p
        stem = p.with_suffix("") if p.suffix else p
        if csv_path is not None:
            check_output_path(db, f"{what} (its database)")
        summary = check_output_path(f"{stem}_summary.md", f"{what} (its summary)")
        picture = check_output_path(f"{stem}.png", f"{what} (its plot)")
    except ValueError as err:
        raise RunnerError(str(err)) from None
    if db.resolve() in (summary.resolve(), picture.resolve()):
        raise RunnerError(f"{what} {out}: the plot would overwrite the results; give a .db or .csv file name")
    return Outputs(db, csv_path, summary, picture)


def cell(v: Any) -> str:
    """A value as the CSV export spells it: None empty, floats by repr (they round-trip), one line."""
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v).replace("\r", " ").replace("\n", " ")


def check_export(path: Path | None, columns: Sequence[str], db_exists: bool, what: str,
                 older: Mapping[tuple[str, ...], str] | None = None,
                 rewritten: Sequence[tuple[str, ...]] = ()) -> None:
    """Refuse a CSV at ``path`` that is not this run's export; leave it as it is.

    It may be absent or empty, or start with ``columns``' header; one holding
    rows needs its database beside it (else its rows would be lost).
    ``older`` maps other headers to what wrote them, for the message;
    ``rewritten`` lists earlier headers of this database's own export, which is
    written again from the database (with the database beside it).
    """
    if path is None or not path.exists() or path.stat().st_size == 0:
        return
    where = f"results file {path}"
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise RunnerError(f"{where} is not a {what}'s results (not UTF-8 text); it was left as it is: "
                          "choose another --out or move it away") from None
    except OSError as err:
        raise RunnerError(f"{where}: cannot be read ({err.strerror})") from None
    lines = text.split("\n")
    header = tuple(lines[0].rstrip("\r").split(","))
    rows = any(line.strip() for line in lines[1:])
    if header in {tuple(h) for h in rewritten} and db_exists:
        return
    if header != tuple(columns):
        for old, who in (older or {}).items():
            if header == old:
                raise RunnerError(f"{where} was written by {who}; its rows cannot be resumed; it was left as it "
                                  "is: choose another --out or move it away")
        raise RunnerError(f"{where} has other columns than a {what} writes; it was left as it is: "
                          "choose another --out or move it away")
    if rows and not db_exists:
        raise RunnerError(f"{where} holds rows but there is no database {path.with_suffix('.db')} beside it "
                          f"(an older {what} wrote it, or the database was moved); it was left as it is: "
                          "choose another --out or move it away")


def write_export(path: Path, columns: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> Path:
    """Write the flat CSV export (atomically: a reader never sees half of it)."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([cell(r.get(c)) for c in columns])
    try:
        return atomic_write_text(path, buf.getvalue(), what="CSV export")
    except ValueError as err:
        raise RunnerError(str(err)) from None


def write_text(path: str | Path, text: str, what: str) -> Path:
    """Write a summary or a page atomically; a RunnerError saying why it cannot be."""
    try:
        return atomic_write_text(path, text, what=what)
    except ValueError as err:
        raise RunnerError(str(err)) from None


def write_summary_page(path: str | Path, title: str, command: str, notes: str, table: str) -> str:
    """Write a run kind's summary page (title, the command, how to read it, the table); return the table."""
    head = f"# {title}\n\n" + (f"`{command}`\n\n" if command else "")
    write_text(path, head + notes + "\n\n" + table, "summary")
    return table


def write_figure(fig: Any, path: str | Path) -> Path:
    """Save a matplotlib figure as PNG atomically and close it."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, dpi=120, format="png")
    plt.close(fig)
    try:
        return atomic_write_bytes(path, buf.getvalue(), what="plot")
    except ValueError as err:
        raise RunnerError(str(err)) from None
