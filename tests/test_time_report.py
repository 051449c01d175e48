"""benchmarks/time_report.py: SIPP's page from an arena database."""

from __future__ import annotations

import pytest

from benchmarks import arena, time_report
from sim.flight.version import FLIGHT_VERSION


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    d = tmp_path_factory.mktemp("time_report")
    assert arena.main(["--worlds", "convoy", "--planners", "astar", "sipp", "--seeds", "3-4", "--max-time", "4",
                       "--jobs", "1", "--quiet", "--no-plot", "--out", str(d / "arena.db")]) == 0
    return d / "arena.db"


@pytest.mark.timeout(300)
def test_the_page_pairs_sipp_with_astar_on_the_same_seeds(db, tmp_path):
    out = tmp_path / "sipp.md"
    assert time_report.main(["--arena", str(db), "--out", str(out)]) == 0
    page = out.read_text()
    assert f"flight version: `{FLIGHT_VERSION}`" in page and (tmp_path / "sipp.png").stat().st_size > 0
    row = next(line for line in page.splitlines() if line.startswith("| convoy | sipp |"))
    assert [c.strip() for c in row.strip("|").split("|")][2] == "2"  # two flights
    pair = next(line for line in page.splitlines() if line.startswith("| convoy | SIPP |"))
    assert [c.strip() for c in pair.strip("|").split("|")][2] == "2"  # seeds 3 and 4 flown by both


def test_bad_inputs_exit_2_and_write_nothing(db, tmp_path, capsys):
    out = tmp_path / "p.md"
    assert time_report.main(["--arena", str(tmp_path / "none.db"), "--out", str(out)]) == 2
    assert time_report.main(["--arena", str(db), "--out", str(tmp_path / "p.txt")]) == 2
    assert time_report.main(["--arena", str(db), "--frontier", str(db), "--out", str(out)]) == 2  # not a frontier
    assert not out.exists() and "error:" in capsys.readouterr().err
