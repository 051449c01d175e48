"""benchmarks/shield_report.py: the shield's page from arena databases and the agent's episodes."""

from __future__ import annotations

import json

import pytest

from benchmarks import arena, shield_report
from sim.flight.version import FLIGHT_VERSION


@pytest.fixture(scope="module")
def dbs(tmp_path_factory):
    d = tmp_path_factory.mktemp("shield")
    common = ["--worlds", "static", "--planners", "astar", "--seeds", "3-4", "--max-time", "3", "--jobs", "1",
              "--quiet", "--no-plot"]
    assert arena.main(common + ["--out", str(d / "on.db")]) == 0
    assert arena.main(common + ["--no-safety", "--out", str(d / "off.db")]) == 0
    agent = d / "agent.jsonl"
    agent.write_text("".join(json.dumps(dict(world="static", seed=s, dropout=0.1, outcome=o, t=3.0, share=0.5,
                                             reason="")) + "\n" for s, o in ((1, "timeout"), (2, "collision"))))
    return d


@pytest.mark.timeout(300)
def test_the_page_counts_flights_and_contacts_with_their_bounds(dbs, tmp_path):
    out = tmp_path / "shield.md"
    assert shield_report.main(["--shielded", str(dbs / "on.db"), "--raw", str(dbs / "off.db"),
                               "--agent", str(dbs / "agent.jsonl"), "--fast", str(dbs / "on.db"),
                               "--out", str(out)]) == 0
    page = out.read_text()
    assert f"flight version: `{FLIGHT_VERSION}`" in page and "--no-safety" in page
    row = next(line for line in page.splitlines() if line.startswith("| **astar** | all |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "2" and cells[3].startswith("0 (") and cells[7].startswith("0 (")  # 2 flights, no contact
    agent = next(line for line in page.splitlines() if "Gymnasium agent" in line)
    assert "| 2 | 1 (" in agent  # two episodes, one contact
    assert "## Lanes of fast trucks" in page


@pytest.mark.timeout(300)
def test_the_previous_flights_are_paired_by_seed(dbs, tmp_path):
    out = tmp_path / "before.md"
    assert shield_report.main(["--shielded", str(dbs / "on.db"), "--before", str(dbs / "off.db"),
                               "--out", str(out)]) == 0
    row = next(line for line in out.read_text().splitlines() if line.startswith("| static | astar |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "2"  # seeds 3 and 4 in both
    assert shield_report.main(["--before", str(dbs / "off.db"), "--out", str(tmp_path / "x.md")]) == 2


def test_bad_inputs_exit_2_and_write_nothing(dbs, tmp_path, capsys):
    out = tmp_path / "p.md"
    assert shield_report.main(["--out", str(out)]) == 2  # no input at all
    bad = tmp_path / "bad.jsonl"
    bad.write_text("not json\n")
    assert shield_report.main(["--agent", str(bad), "--out", str(out)]) == 2
    assert shield_report.main(["--shielded", str(dbs / "on.db"), "--out", str(dbs / "on.db")]) == 2  # the input
    assert not out.exists()
    assert "bad.jsonl:1" in capsys.readouterr().err
