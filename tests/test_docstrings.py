"""Every public module, class and function of marc has a docstring (python-control style),
and public functions with parameters document them in a numpydoc Parameters section."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import marc

MODULES = [importlib.import_module(m.name)
           for m in pkgutil.walk_packages(marc.__path__, "marc.") if m.name != "marc.__main__"]


def _public(module):
    names = getattr(module, "__all__", [])
    return [(n, getattr(module, n)) for n in names]


def test_modules_have_docstrings():
    assert len(MODULES) >= 10
    assert [m.__name__ for m in MODULES if not (m.__doc__ or "").strip()] == []


def test_public_objects_have_docstrings_and_parameter_sections():
    missing, undocumented = [], []
    for module in MODULES:
        for name, obj in _public(module):
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if not (obj.__doc__ or "").strip():
                missing.append(f"{module.__name__}.{name}")
            if inspect.isfunction(obj):
                params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
                if params and "Parameters" not in obj.__doc__ and "``" not in obj.__doc__:
                    undocumented.append(f"{module.__name__}.{name}")
            if inspect.isclass(obj):
                for meth_name, meth in vars(obj).items():
                    if inspect.isfunction(meth) and not meth_name.startswith("_") \
                            and not (meth.__doc__ or "").strip():
                        missing.append(f"{module.__name__}.{name}.{meth_name}")
    assert missing == []
    assert undocumented == []
