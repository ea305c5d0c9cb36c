"""Every public module, class and function of marc (and of the benchmark beside it) has a
docstring (python-control style); public functions and the public methods of public classes
with parameters document them in a numpydoc Parameters section whose names are the
signature's, in its order.

A class's constructor is documented in the class docstring's Parameters section (or its
``__init__``'s); a dataclass without one documents its fields as Attributes instead. A
docstring without a Parameters section passes if it names its arguments inline in
``double backquotes`` (one-line docstrings of small functions).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import pkgutil
from pathlib import Path
from types import FunctionType, ModuleType

import pytest

import marc
from conftest import REPO


def _by_path(name: str, path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


MODULES = [importlib.import_module(m.name)
           for m in pkgutil.walk_packages(marc.__path__, "marc.") if m.name != "marc.__main__"]
MODULES.append(_by_path("benchmarks.loop", REPO / "benchmarks" / "loop.py"))

KNOWN: dict[str, str] = {}
"""Docstrings the checks below flag that are known and accepted, with what they flag (none:
keep it so; an entry no longer flagged fails)."""


def _public(module):
    names = getattr(module, "__all__", [])
    return [(n, getattr(module, n)) for n in names]


def _is_heading(lines: list[str], i: int) -> bool:
    """Whether ``lines[i]`` is a numpydoc section heading (a line underlined with dashes)."""
    under = lines[i + 1].strip() if i + 1 < len(lines) else ""
    return bool(lines[i].strip()) and bool(under) and set(under) == {"-"}


def documented_parameters(doc: str | None) -> list[str] | None:
    """The names of a numpydoc Parameters section, in order; None without one.

    Parameters
    ----------
    doc : str or None
        A docstring.

    Returns
    -------
    list of str or None
        Names as the signature spells them (``*args`` as ``args``); ``a, b : float``
        gives both.
    """
    lines = inspect.cleandoc(doc or "").splitlines()
    start = next((i + 2 for i, line in enumerate(lines)
                  if line.strip() == "Parameters" and _is_heading(lines, i)), None)
    if start is None:
        return None
    names = []
    for i in range(start, len(lines)):
        line = lines[i]
        if not line.strip() or line[0].isspace():           # a description
            continue
        if _is_heading(lines, i):                            # the next section
            break
        names += [n.strip().lstrip("*") for n in line.split(" : ")[0].split(",")]
    return names


def _callables(module):
    """(qualified name, callable, its docstring, parameter names) of the public functions,
    constructors (the class stands for its ``__init__``) and public methods of a module's
    ``__all__``; a method's parameters without ``self`` or ``cls``."""
    for _, obj in _public(module):
        if inspect.isfunction(obj):
            yield (f"{obj.__module__}.{obj.__qualname__}", obj, obj.__doc__,
                   list(inspect.signature(obj).parameters))
        if not inspect.isclass(obj):
            continue
        own = vars(obj)
        protocol = getattr(obj, "_is_protocol", False)           # typing.Protocol: no instances
        if ("__init__" in own or dataclasses.is_dataclass(obj)) and not protocol:
            doc = obj.__doc__
            if documented_parameters(doc) is None and "__init__" in own \
                    and documented_parameters(own["__init__"].__doc__) is not None:
                doc = own["__init__"].__doc__
            yield (f"{obj.__module__}.{obj.__qualname__}.__init__", obj, doc,
                   list(inspect.signature(obj).parameters))
        for name, member in own.items():
            if name.startswith("_"):
                continue
            if isinstance(member, (classmethod, staticmethod)):
                func = member.__func__
            elif isinstance(member, FunctionType):
                func = member
            else:
                continue
            params = list(inspect.signature(func).parameters)
            if not isinstance(member, staticmethod):
                params = params[1:]                             # self or cls
            yield f"{func.__module__}.{func.__qualname__}", func, func.__doc__, params


def parameter_problem(obj, doc: str | None, params: list[str]) -> str | None:
    """What is wrong with the Parameters section of a callable's docstring; None if nothing.

    Parameters
    ----------
    obj : function or class
        The callable (a class stands for its constructor).
    doc : str or None
        The docstring that documents its parameters.
    params : list of str
        Its parameter names, without ``self`` or ``cls``.

    Returns
    -------
    str or None
    """
    documented = documented_parameters(doc)
    if documented is None:
        exempt = (not params or "``" in (doc or "")
                  or (inspect.isclass(obj) and dataclasses.is_dataclass(obj)))
        return None if exempt else f"no Parameters section for {', '.join(params)}"
    missing = [p for p in params if p not in documented]
    extra = [d for d in documented if d not in params]
    twice = sorted({d for d in documented if documented.count(d) > 1})
    if missing or extra or twice:
        return "Parameters: " + "; ".join(
            f"{what}: {', '.join(names)}" for what, names in
            (("not documented", missing), ("not in the signature", extra),
             ("documented twice", twice)) if names)
    if documented != params:
        return f"Parameters: in the order {', '.join(documented)}, not {', '.join(params)}"
    return None


def _problems() -> dict[str, str]:
    """Qualified name -> :func:`parameter_problem` of every callable that has one."""
    problems = {}
    for module in MODULES:
        for name, obj, doc, params in _callables(module):
            problem = parameter_problem(obj, doc, params)
            if problem:
                problems[name] = problem
    return problems


def test_modules_have_docstrings():
    # every module file of the package is checked (a folder without __init__.py, which
    # pkgutil does not walk, would leave its modules out)
    files = {".".join(p.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
             for p in (REPO / "marc").rglob("*.py")}
    assert {m.__name__ for m in MODULES} == files - {"marc", "marc.__main__"} | {"benchmarks.loop"}
    assert [m.__name__ for m in MODULES if not (m.__doc__ or "").strip()] == []


def test_public_objects_and_methods_have_docstrings():
    missing = []
    for module in MODULES:
        for name, obj in _public(module):
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if not (obj.__doc__ or "").strip():
                missing.append(f"{module.__name__}.{name}")
        for name, func, doc, _ in _callables(module):
            if not (doc or "").strip():
                missing.append(name)
    assert missing == []


def test_parameter_sections_match_the_signatures():
    problems = _problems()
    assert {n: p for n, p in problems.items() if n not in KNOWN} == {}
    assert {n: p for n, p in KNOWN.items() if problems.get(n) != p} == {}, \
        "fixed (or flagged differently): update KNOWN"


@pytest.mark.parametrize("doc, problem", [
    ("Do.\n\n    Parameters\n    ----------\n    a : int\n        A.\n    b : float\n"
     "        B.\n\n    Returns\n    -------\n    c : int\n        C.\n", None),
    ("Do.\n\n    Parameters\n    ----------\n    a, b : int\n        A and B.\n", None),
    ("Do.\n\n    Parameters\n    ----------\n    a : int\n        A.\n",
     "Parameters: not documented: b"),
    ("Do.\n\n    Parameters\n    ----------\n    a : int\n    b : int\n    c : int\n",
     "Parameters: not in the signature: c"),
    ("Do.\n\n    Parameters\n    ----------\n    b : int\n    a : int\n",
     "Parameters: in the order b, a, not a, b"),
    ("Do ``a`` with ``b``.", None),
    ("Do.", "no Parameters section for a, b"),
])
def test_the_check_flags_a_wrong_section(doc, problem):
    def f(a, b):
        pass

    assert parameter_problem(f, doc, ["a", "b"]) == problem
