"""The house's shape: the layers contract, no import cycle, small classes and functions,
no reaching into another package's private names (docs/architecture.md)."""

from __future__ import annotations

import ast
import io
import os
import tokenize
from pathlib import Path

import grimp
import pytest
from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("benchmarks", "sim", "planning", "controllers", "worlds", "outputs")
#: Lines of code (no docstrings, comments or blank lines) a class or a function may hold.
MAX_CLASS, MAX_FUNCTION = 250, 60


def _sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def code_lines(source: str) -> set[int]:
    """The line numbers of ``source`` holding code: not blank, not only a comment, not a docstring."""
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type not in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
                            tokenize.ENDMARKER):
            lines.update(range(tok.start[0], tok.end[0] + 1))
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                lines.difference_update(range(first.lineno, first.end_lineno + 1))
    return lines


def test_code_lines_leave_out_docstrings_comments_and_blanks():
    src = 'def f():\n    """Doc\n    string."""\n    # a comment\n\n    return 1\n'
    assert code_lines(src) == {1, 6}


def test_the_layers_contracts_hold(capsys):
    cwd = os.getcwd()
    os.chdir(ROOT)  # the contracts are in pyproject.toml
    try:
        assert lint_imports(no_cache=True, no_logo=True) == 0, capsys.readouterr().out
    finally:
        os.chdir(cwd)


def test_no_import_cycle_anywhere():
    graph = grimp.build_graph(*PACKAGES, exclude_type_checking_imports=True)
    modules = sorted(graph.modules)
    # Tarjan's strongly connected components over the import graph (iterative).
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    cycles: list[list[str]] = []
    counter = 0
    for root in modules:
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.find_modules_directly_imported_by(child)))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    m = stack.pop()
                    on_stack.discard(m)
                    component.append(m)
                    if m == node:
                        break
                # A package's __init__ importing its own modules is not a cycle of modules.
                real = [m for m in component if not any(o.startswith(m + ".") for o in component)]
                if len(real) > 1:
                    cycles.append(sorted(component))
    assert not cycles, cycles


def _sizes() -> list[tuple[int, str, str]]:
    out = []
    for path in _sources():
        source = path.read_text(encoding="utf-8")
        code = code_lines(source)
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                n = sum(1 for line in code if node.lineno <= line <= node.end_lineno)
                kind = "class" if isinstance(node, ast.ClassDef) else "function"
                out.append((n, kind, f"{path.relative_to(ROOT)}:{node.lineno} {node.name}"))
    return out


@pytest.mark.parametrize("kind, limit", [("class", MAX_CLASS), ("function", MAX_FUNCTION)])
def test_no_class_or_function_is_too_long_to_read(kind, limit):
    too_long = sorted((n, where) for n, k, where in _sizes() if k == kind and n > limit)
    assert not too_long, f"over {limit} lines of code: {too_long}"


def test_no_module_imports_another_packages_private_names():
    # A `_name` (a private module such as a numba kernel file, or a private name) may be
    # imported only inside the package that holds it.
    bad = []
    for path in _sources():
        package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom) or not node.module or node.level:
                continue
            names = [node.module + "." + a.name for a in node.names]
            for name in names:
                parts = name.split(".")
                private = [i for i, p in enumerate(parts) if p.startswith("_") and not p.startswith("__")]
                if private and ".".join(parts[:private[0]]) != package:
                    bad.append(f"{path.relative_to(ROOT)}: {name}")
    assert not bad, bad
