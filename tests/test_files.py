"""outputs.files: output paths checked before work, atomic writes that never replace a non-file, safe names."""

from __future__ import annotations

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from outputs.files import NAME_MAX_LENGTH, atomic_write_bytes, atomic_write_text, check_output_path, safe_name

FUZZ = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture
def place(tmp_path):
    (tmp_path / "afile").write_text("keep")
    (tmp_path / "adir").mkdir()
    return tmp_path


def test_files_needs_no_pybullet():
    code = "import sys, outputs.files; sys.exit('pybullet' in sys.modules or 'numpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1]).returncode == 0


@pytest.mark.parametrize("rel, words", [
    ("adir", "is a folder"), ("adir/..", "give a file name"), ("afile/x.json", "afile is a file, not a folder"),
    ("afile/a/b/x.json", "afile is a file, not a folder"), ("", "empty"), ("   ", "empty"),
    ("x\0y", "NUL"), ("x" * 300, "--log"),
])
def test_check_output_path_refuses_with_the_flag_and_the_path(place, rel, words):
    path = str(place / rel) if rel.strip() and "\0" not in rel else rel
    with pytest.raises(ValueError) as err:
        check_output_path(path, "--log")
    msg = str(err.value)
    assert msg.startswith("--log") and words in msg and "\n" not in msg, msg
    assert sorted(p.name for p in place.iterdir()) == ["adir", "afile"]
    assert (place / "afile").read_text() == "keep"


@pytest.mark.parametrize("path, words", [
    ("/dev/full", "is a device"), ("/dev/null", "is a device"), ("/proc/x.json", "cannot write"),
    ("/proc/nope/x.json", "cannot write"), ("/sys/x.json", "cannot write"),
])
def test_check_output_path_refuses_system_places(path, words):
    with pytest.raises(ValueError, match=words):
        check_output_path(path, "--log")


def test_check_output_path_makes_the_folder_and_leaves_nothing_else(place):
    p = check_output_path(place / "new" / "deep" / "x.json")
    assert p == place / "new" / "deep" / "x.json" and (place / "new" / "deep").is_dir()
    assert list((place / "new" / "deep").iterdir()) == []  # the write probe is gone
    assert check_output_path(place / "afile") == place / "afile"  # an existing file is fine
    os.symlink(place / "afile", place / "link")
    assert check_output_path(place / "link") == place / "link"
    os.symlink(place / "nowhere", place / "dangling")
    with pytest.raises(ValueError, match="link to nowhere"):
        check_output_path(place / "dangling")
    with pytest.raises(ValueError, match="path is needed"):
        check_output_path(3)  # type: ignore[arg-type]


def test_atomic_writes_never_replace_a_device_or_a_folder(place):
    for target in ("/dev/full", "/dev/null", str(place / "adir")):
        before = os.stat(target)
        with pytest.raises(ValueError, match="not a regular file"):
            atomic_write_text(target, "{}", what="--log")
        after = os.stat(target)
        assert (stat.S_IFMT(after.st_mode), after.st_ino) == (stat.S_IFMT(before.st_mode), before.st_ino)
    with pytest.raises(ValueError, match="afile"):
        atomic_write_text(place / "afile" / "x.json", "{}")
    assert sorted(p.name for p in place.iterdir()) == ["adir", "afile"]  # no temporary file left


def test_atomic_writes_replace_a_file_whole_keep_its_mode_and_follow_links(place):
    f = place / "afile"
    os.chmod(f, 0o640)
    atomic_write_text(f, "new text")
    assert f.read_text() == "new text" and stat.S_IMODE(os.stat(f).st_mode) == 0o640
    atomic_write_bytes(place / "sub" / "b.bin", b"\x00\x01")
    assert (place / "sub" / "b.bin").read_bytes() == b"\x00\x01"
    os.symlink(f, place / "link")
    atomic_write_text(place / "link", "via the link")
    assert (place / "link").is_symlink() and f.read_text() == "via the link"
    assert sorted(p.name for p in place.iterdir()) == ["adir", "afile", "link", "sub"]


@pytest.mark.parametrize("name, words", [
    ("../../escaped", "path separator"), ("a/b", "path separator"), ("a\\b", "path separator"), ("", "empty"),
    ("  ", "empty"), (".", "only dots"), ("..", "only dots"), ("...", "only dots"), ("a\0b", "NUL"),
    ("\u65e5\u672c", "no letter or digit"), ("___", "no letter or digit"), ("x" * 101, "at most 100"),
    (None, "must be a string"), (5, "must be a string"),
])
def test_safe_name_refuses(name, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        safe_name(name, "world name")


def test_safe_name_slugs():
    assert safe_name("battlefield") == "battlefield"
    assert safe_name("my world\n2") == "my_world_2"
    assert safe_name(".hidden") == "_hidden" and safe_name("-x") == "_x"
    assert safe_name("Caf\u00e9 v1.2") == "Caf__v1.2"


@FUZZ
@given(st.text(max_size=120))
def test_fuzzed_names_are_safe_or_refused(tmp_path, name):
    try:
        slug = safe_name(name)
    except ValueError as err:
        assert "\n" not in str(err)
        return
    assert re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9._-]*", slug) and len(slug) <= NAME_MAX_LENGTH
    assert (tmp_path / f"{slug}.json").resolve().parent == tmp_path.resolve()


PARTS = st.sampled_from(["afile", "adir", "new", "..", ".", "x.csv", "a b", "\u00e9", "", "//", "dev", "full"])


@FUZZ
@given(st.lists(PARTS, min_size=1, max_size=4))
def test_fuzzed_output_paths_are_writable_or_refused(place, parts):
    path = str(place) + "/" + "/".join(parts)
    before = (place / "afile").read_text()
    try:
        p = check_output_path(path, "--out")
    except ValueError as err:
        assert "\n" not in str(err) and str(err).startswith("--out")
        return
    finally:
        assert (place / "afile").read_text() == before and (place / "adir").is_dir()
    assert not p.exists() or p.is_file()
    if p.exists():
        return  # afile itself: writable, and not ours to overwrite here
    atomic_write_text(p, "ok")
    assert p.read_text() == "ok"
    p.unlink()
