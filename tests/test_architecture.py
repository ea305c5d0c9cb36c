"""The layout: stages as packages, each importing only the stages below it; files and
functions of a size a reader can hold."""

from __future__ import annotations

import ast
import os

import pytest

from conftest import REPO


def test_every_stage_imports_only_the_stages_below_it(capsys):
    """import-linter's layers contract in pyproject.toml (no cycle, no upward import) holds;
    it failed on the import cycle scenario -> control.external -> scheduler -> plant ->
    scenario of v0.4.0."""
    from importlinter.cli import lint_imports
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        status = lint_imports(config_filename=str(REPO / "pyproject.toml"), no_cache=True,
                              no_logo=True)
    finally:
        os.chdir(cwd)
    assert status == 0, capsys.readouterr().out[-3000:]


def test_the_schema_imports_no_controller_and_no_mujoco():
    """Loading a scenario runs no user code and needs neither MuJoCo nor the controllers:
    importing marc.config in a fresh interpreter loads no module of marc.control, marc.sim
    or MuJoCo."""
    import subprocess
    import sys
    code = ("import sys, marc.config; "
            "print(sorted(m for m in sys.modules if m.startswith(('marc.control', 'marc.sim', "
            "'mujoco'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


MAX_FILE_LINES = 500
MAX_FUNCTION_LINES = 60

LONG = {
    "marc.sim.scheduler._Loop._ticks": "the hot loop: every tick's steps 1-6 inline, so that "
                                       "no call is paid per tick",
}
"""Functions over :data:`MAX_FUNCTION_LINES` lines, with the reason written beside them."""


def _sources():
    for path in sorted((REPO / "marc").rglob("*.py")):
        yield path, ".".join(path.relative_to(REPO).with_suffix("").parts)


def test_no_file_over_500_lines():
    long = {m: n for path, m in _sources()
            if (n := len(path.read_text().splitlines())) > MAX_FILE_LINES}
    assert not long, long


def _code_lines(function: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of a function's code: its body without the docstring."""
    first = function.body[0]
    docstring = (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                 and isinstance(first.value.value, str))
    start = first.end_lineno + 1 if docstring and len(function.body) > 1 else first.lineno
    return function.end_lineno - start + 1


@pytest.mark.slow
def test_no_function_over_60_lines_without_a_reason():
    """Counted without docstrings (numpydoc sections are long by design)."""
    found = {}
    for path, module in _sources():
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    owner = node.name + "." if isinstance(node, ast.ClassDef) else ""
                    n = _code_lines(child)
                    if n > MAX_FUNCTION_LINES:
                        found[f"{module}.{owner}{child.name}"] = n
    unexplained = {k: v for k, v in found.items() if k not in LONG}
    assert not unexplained, unexplained
    assert set(LONG) <= set(found), "a reason for a function that is no longer long"


def _redefined(body: list[ast.stmt], where: str) -> list[str]:
    seen: dict[str, int] = {}
    found = []
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            if node.name in seen:
                found.append(f"{where}{node.name}: lines {seen[node.name]} and {node.lineno}")
            seen[node.name] = node.lineno
            if isinstance(node, ast.ClassDef):
                found += _redefined(node.body, f"{where}{node.name}.")
    return found


def test_no_function_or_class_is_defined_twice_in_one_scope():
    """A second definition silently replaces the first (the stage split pasted
    runner._estimate_summary and McapFile._channel/_schema twice)."""
    found = [f"{module}: {r}" for path, module in _sources()
             for r in _redefined(ast.parse(path.read_text()).body, "")]
    assert not found, found
