"""The provenance block every result records: what code, where, when.

One block (:func:`provenance`) per process, cached: the project and flight
versions, the git commit and whether the tree had uncommitted edits, the
host, Python and numpy. :func:`now` is the date of one result (UTC, ISO 8601).
"""

from __future__ import annotations

import datetime
import functools
import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

import numpy as np

__all__ = ["ROOT", "PROVENANCE_COLUMNS", "project_version", "flight_version", "git_commit", "git_dirty",
           "provenance", "cpuinfo", "now"]

#: The checkout (or installed copy) this code runs from.
ROOT = Path(__file__).resolve().parents[2]
#: The block's keys, in the order results list them (``date`` is added per result).
PROVENANCE_COLUMNS: tuple[str, ...] = ("version", "flight_version", "commit", "dirty", "date", "host", "python",
                                       "numpy")


def project_version() -> str:
    """The installed version of this project ("unknown" when it is not installed)."""
    try:
        return importlib.metadata.version("pdaco-testbed")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def flight_version() -> int:
    """:data:`sim.flight.version.FLIGHT_VERSION`: which flights a result describes."""
    from sim.flight.version import FLIGHT_VERSION

    return int(FLIGHT_VERSION)


def git_commit(root: str | Path = ROOT) -> str | None:
    """HEAD of the git checkout at ``root``; None when ``root`` is not the top
    of a checkout or git is missing."""
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel", "HEAD"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    lines = top.stdout.split()
    if top.returncode != 0 or len(lines) != 2:
        return None
    if Path(lines[0]).resolve() != Path(root).resolve():
        return None  # a checkout above an installed copy is not this code's
    return lines[1]


def git_dirty(root: str | Path = ROOT) -> bool | None:
    """Whether tracked files of the checkout at ``root`` differ from HEAD (the
    commit then does not name the code that ran); None without a checkout."""
    if git_commit(root) is None:
        return None
    try:
        st = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return bool(st.stdout.strip()) if st.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def provenance() -> dict[str, str | int | bool | None]:
    """The block of this process: every key of :data:`PROVENANCE_COLUMNS` but ``date``."""
    return {"version": project_version(), "flight_version": flight_version(), "commit": git_commit(),
            "dirty": git_dirty(), "host": platform.node() or None, "python": platform.python_version(),
            "numpy": np.__version__}


def cpuinfo() -> str:
    """The machine in one line (OMPL's ``cpuinfo``): processor, cores, system."""
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, {platform.platform()}"


def now() -> str:
    """The moment, UTC, ISO 8601 to the second."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
