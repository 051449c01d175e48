"""planning.warmup: a flight's warm-up loads what it is sure to run, and no more."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from planning.warmup import warm_up

ROOT = Path(__file__).resolve().parents[1]


def _run(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": ""})
    return out.stdout.strip()


def test_warm_up_loads_the_planner_and_pruning_but_not_the_searches():
    # A fresh process: other tests here have run A* already.
    got = _run(
        "import planning._search_kernels as S, planning._smoothing_kernels as L\n"
        "from planning.warmup import warm_up, warm_search\n"
        "warm_up('pdaco')\n"
        "print(len(L.prune_kernel.signatures), len(S.astar_kernel.signatures), len(S.cost_to_go_kernel.signatures))\n"
        "warm_search()\n"
        "print(len(S.astar_kernel.signatures), len(S.cost_to_go_kernel.signatures))\n"
    )
    assert got.splitlines() == ["1 0 0", "1 1"]


def test_warm_up_refuses_an_unknown_planner():
    with pytest.raises(ValueError, match="nope"):
        warm_up("nope")
