"""The world schema is declared once (worlds/schema.py): the loader, the document and the specs agree."""

from __future__ import annotations

import json
from dataclasses import fields, replace
from pathlib import Path

import pytest

from worlds import schema, schema_doc
from worlds.spec import load

ROOT = Path(__file__).resolve().parents[1]
REPRS = json.loads((ROOT / "tests" / "data" / "world_reprs.json").read_text())


def test_docs_worlds_md_is_current():
    # Rewrite it with: python -m worlds.schema_doc
    assert schema_doc.DOC.read_text(encoding="utf-8") == schema_doc.render()


def test_every_key_is_documented_in_the_generated_file():
    text = schema_doc.render()
    for f in fields(schema.WorldSpec):
        cls = f.metadata.get("cls")
        if cls is None:
            continue
        name = f.metadata.get("table") or f.metadata.get("array")
        assert f"[{name}]" in text
        for key in schema.toml_keys(cls):
            assert f"| `{key}` |" in text, (name, key)
    for name, k in schema.keys_of(schema.WorldSpec):
        assert k.doc and f"| `{name}` |" in text


@pytest.mark.parametrize("path", sorted(REPRS))
def test_every_world_file_loads_to_the_spec_it_loaded_to_before_the_schema_moved(path):
    # Each field's repr, pinned before spec.py became a walk over the dataclass
    # fields (fields added since, such as new threat kinds, are not pinned); a
    # world file edited on purpose updates tests/data/world_reprs.json with it.
    spec = replace(load(ROOT / path), source="")
    for name, pinned in REPRS[path].items():
        assert repr(getattr(spec, name)) == pinned, name

