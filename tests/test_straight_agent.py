"""benchmarks/straight_agent.py: the Gymnasium agent straight at the goal, one JSON line per episode."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("gymnasium")
from benchmarks import straight_agent  # noqa: E402


@pytest.mark.timeout(300)
def test_an_episode_is_written_once_and_a_rerun_skips_it(tmp_path):
    out = tmp_path / "agent.jsonl"
    assert straight_agent.main(["--worlds", "static", "--seeds", "0-0", "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 1
    ep = json.loads(lines[0])
    assert (ep["world"], ep["seed"], ep["dropout"]) == ("static", 0, 0.1)
    assert ep["outcome"] != "collision" and 0.0 < ep["share"] <= 1.0  # the shield held it off the pillars
    assert straight_agent.main(["--worlds", "static", "--seeds", "0-0", "--out", str(out)]) == 0
    assert out.read_text().splitlines() == lines  # flown once


@pytest.mark.parametrize("argv", [["--seeds", "x"], ["--seeds", "-3"], ["--dropout", "1.0"], ["--worlds", "moon"]])
def test_bad_input_exits_2(tmp_path, argv):
    with pytest.raises(SystemExit) as err:
        straight_agent.main(argv + ["--out", str(tmp_path / "a.jsonl")])
    assert err.value.code == 2
    assert not (tmp_path / "a.jsonl").exists()
