"""docs/architecture.md and README.md: the code they show is the code that runs.

A block marked ``<!-- verbatim: PATH -->`` must stand in PATH exactly as
shown; a block marked ``<!-- runs -->`` is executed from the repository root.
README.md is a front page: short, no commit hashes (results pages name
them), and its links and those of the pages it sends readers to lead to
files that exist.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
README = ROOT / "README.md"
BLOCK = re.compile(r"<!-- (verbatim: (?P<path>\S+)|runs) -->\n```python\n(?P<code>.*?)```", re.S)


def _blocks(kind: str, doc: Path = DOC) -> list[tuple[str, str]]:
    found = [(m.group("path") or "", m.group("code")) for m in BLOCK.finditer(doc.read_text())]
    return [(p, c) for p, c in found if (p != "") == (kind == "verbatim")]


def test_the_document_has_its_examples():
    assert len(_blocks("verbatim")) >= 3 and len(_blocks("runs")) >= 2


@pytest.mark.parametrize("path, code", _blocks("verbatim"), ids=lambda v: str(v)[:40])
def test_a_verbatim_block_stands_in_its_file(path, code):
    assert code in (ROOT / path).read_text(), f"docs/architecture.md's block is not in {path} as shown"


@pytest.mark.parametrize("doc, code", [(d, c) for d in (DOC, README) for _, c in _blocks("runs", d)],
                         ids=lambda v: v.name if isinstance(v, Path) else v.splitlines()[0][:40])
def test_a_runnable_block_runs(doc, code):
    if "import gymnasium" in code:
        pytest.importorskip("gymnasium")
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code, str(doc), "exec"), {"__name__": "docs_example"})
    finally:
        os.chdir(cwd)


# -- README.md as a front page ------------------------------------------------------------
#: A commit hash: 7 to 40 hex digits (at least one of them a digit), standing alone.
HASH = re.compile(r"(?<![0-9A-Za-z_])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}(?![0-9A-Za-z_])")
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")


def test_the_readme_is_a_front_page():
    text = README.read_text()
    assert len(text.splitlines()) <= 250, "README.md is a front page: move details into docs/"
    assert not HASH.findall(text), f"commit hashes belong in docs/results/ and CHANGELOG.md: {HASH.findall(text)}"
    assert "<!-- runs -->" in text and "docs/results/" in text and "FLIGHT_VERSION" in text


@pytest.mark.parametrize("doc", ["README.md", "CHANGELOG.md", "docs/paper.md", "docs/flight.md", "docs/sweeps.md",
                                 *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs" / "results").glob("*.md"))])
def test_links_lead_to_files(doc):
    page = ROOT / doc
    for target in LINK.findall(page.read_text()):
        if "://" in target:
            continue
        path = (page.parent / target).resolve()
        assert path.exists(), f"{doc} links to {target}, which does not exist"
