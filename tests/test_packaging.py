"""pyproject.toml: the entry points resolve, and every third-party import is a declared dependency."""

import ast
import importlib
import os
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PROJECT = PYPROJECT["project"]
#: The project's own top-level packages, as pyproject.toml ships them.
PACKAGES = sorted({p.split(".")[0] for p in PYPROJECT["tool"]["setuptools"]["packages"]["find"]["include"]})
#: Import name -> distribution name, where they differ.
DISTRIBUTION = {"PIL": "pillow", "pybullet_utils": "pybullet", "pybullet_data": "pybullet", "imageio_ffmpeg": "imageio-ffmpeg"}


def _names(requirements):
    return {re.split(r"[<>=!\[ ;]", r, maxsplit=1)[0].lower() for r in requirements}


def test_entry_points_name_callables():
    scripts = PROJECT["scripts"]
    assert set(scripts) == {"pdaco-fly", "pdaco-sweep", "pdaco-arena", "pdaco-paper", "pdaco-results"}
    for target in scripts.values():
        module, func = target.split(":")
        assert callable(getattr(importlib.import_module(module), func)), target


def test_every_third_party_import_is_declared():
    declared = _names(PROJECT["dependencies"])
    for extra in PROJECT.get("optional-dependencies", {}).values():
        declared |= _names(extra)
    ours = set(PACKAGES) | {"tests"}
    missing = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    tops = [a.name.split(".")[0] for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    tops = [node.module.split(".")[0]]
                else:
                    continue
                for top in tops:
                    if top in sys.stdlib_module_names or top in ours or top == "__future__":
                        continue
                    if DISTRIBUTION.get(top, top).lower() not in declared:
                        missing.setdefault(top, str(path.relative_to(ROOT)))
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"


def _dry_run(tmp_path, target):
    """What ``make TARGET`` would run in a clone with no .venv yet (``make -n``)."""
    import shutil
    import subprocess

    if shutil.which("make") is None:
        import pytest

        pytest.skip("no make on PATH")
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    # Under `make test` (as CI runs it) a parent make's MAKEFLAGS and MAKELEVEL
    # would leak in, and make would print "Entering directory" around the plan.
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES")}
    out = subprocess.run(["make", "--no-print-directory", "-n", target, "PYTHON=" + sys.executable], cwd=tmp_path,
                         capture_output=True, text=True, check=True, env=env)
    return out.stdout


def test_make_run_installs_only_what_a_flight_needs(tmp_path):
    run = _dry_run(tmp_path, "run")
    assert "pip install --quiet --no-compile -e ." in run
    assert "[test" not in run and "dask" not in run
    assert run.rstrip().endswith(".venv/bin/python -m sim.run --world battlefield")


def test_make_test_installs_the_extras_first(tmp_path):
    test = _dry_run(tmp_path, "test")
    assert test.index("-e .") < test.index("-e '.[test,dask]'") < test.index("-m pytest")
