"""benchmarks/evasion_probe.py: a time-aware planner's evasions, against its own forecast."""

from __future__ import annotations

import math

from benchmarks import evasion_probe
from sim.flight import Mission
from worlds import load


def test_the_probe_sees_every_evasion_of_the_arenas_flight():
    events, outcome = evasion_probe.probe("convoy", "sipp", 3001)
    with Mission(load("convoy"), planner="sipp", seed=3001, dropout=0.1) as m:
        res, _ = m.run()
    assert outcome == res.outcome and len(events) == res.evades > 0
    assert all(math.isfinite(e["speed"]) and e["t"] > 0 for e in events)
    table = evasion_probe.table(events, 1)
    assert f"{len(events)} evasions in 1 flights" in table and "no mover forecast" in table


def test_bad_input_exits_2(capsys, tmp_path):
    assert evasion_probe.main(["--planner", "astar", "--seeds", "1"]) == 2  # reads no forecast
    assert evasion_probe.main(["--dropout", "1.5", "--seeds", "1"]) == 2
    assert evasion_probe.main(["--world", "nowhere", "--seeds", "1", "--out", str(tmp_path / "p.md")]) == 2
    assert not (tmp_path / "p.md").exists() and "error:" in capsys.readouterr().err
