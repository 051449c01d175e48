"""docs/architecture.md: the code it shows is the code that runs.

A block marked ``<!-- verbatim: PATH -->`` must stand in PATH exactly as
shown; a block marked ``<!-- runs -->`` is executed from the repository root.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
BLOCK = re.compile(r"<!-- (verbatim: (?P<path>\S+)|runs) -->\n```python\n(?P<code>.*?)```", re.S)


def _blocks(kind: str) -> list[tuple[str, str]]:
    found = [(m.group("path") or "", m.group("code")) for m in BLOCK.finditer(DOC.read_text())]
    return [(p, c) for p, c in found if (p != "") == (kind == "verbatim")]


def test_the_document_has_its_examples():
    assert len(_blocks("verbatim")) >= 3 and len(_blocks("runs")) >= 2


@pytest.mark.parametrize("path, code", _blocks("verbatim"), ids=lambda v: str(v)[:40])
def test_a_verbatim_block_stands_in_its_file(path, code):
    assert code in (ROOT / path).read_text(), f"docs/architecture.md's block is not in {path} as shown"


@pytest.mark.parametrize("code", [c for _, c in _blocks("runs")], ids=lambda c: c.splitlines()[0][:40])
def test_a_runnable_block_runs(code):
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code, str(DOC), "exec"), {"__name__": "docs_example"})
    finally:
        os.chdir(cwd)
