"""A user's own controller (``kind: python``): execute the entry that the scenario names,
find its class and construct it.

The entry was resolved when the scenario loaded (:func:`marc.registry.entries.resolve_entry`:
its file's source read, carried with the scenario). It runs here, when a run is built: a
file entry is executed afresh under a private name, so module-level state does not outlive
a run and two entry files may both be ``ctrl.py``. Modules it imports from its own folder
("neighbours") are imported normally, and afresh for each run too: the neighbours an
execution imported are dropped from ``sys.modules`` before the next execution of an entry,
so two identical variants, or two runs, cannot share a neighbour's state (nor can two
folders' neighbours of the same name). The
folder stays on ``sys.path`` (at its end) after the execution, so a neighbour imported
inside a method is found; such an import gets the neighbour of the latest execution.
"""

from __future__ import annotations

import importlib
import os
import sys
import types
from pathlib import Path
from typing import Any

from marc.registry.entries import EntryError, UserEntry

__all__ = ["EntryError", "ParamsError", "load_class", "construct"]


class ParamsError(EntryError):
    """The class rejected the scenario's ``params``."""


_NEIGHBOURS: set[str] = set()
"""The modules that executions of entry files imported from their folders."""


def _neighbours_imported(folder: str, before: set[str]) -> set[str]:
    """The modules imported since ``before`` whose file lies in ``folder`` (a submodule of a
    package imported earlier, marc's own among them, is not one)."""
    inside = folder.rstrip(os.sep) + os.sep
    found = set()
    for name in set(sys.modules) - before:
        if name.partition(".")[0] in before:
            continue
        file = getattr(sys.modules.get(name), "__file__", None)
        if isinstance(file, str) and file.startswith(inside):
            found.add(name)
    return found


def _file_module(e: UserEntry) -> types.ModuleType:
    """Execute an entry file afresh (module-level state does not outlive a run), with
    fresh neighbours."""
    name = f"marc_user_{Path(e.path).stem}_{e.digest[:12]}"
    if not name.isidentifier():
        name = f"marc_user_{e.digest[:16]}"
    module = types.ModuleType(name)
    module.__file__ = e.path
    sys.modules[name] = module                      # dataclasses and pickle look it up
    folder = str(Path(e.path).parent)
    for old in _NEIGHBOURS:                         # every earlier execution's neighbours
        sys.modules.pop(old, None)
    _NEIGHBOURS.clear()
    while folder in sys.path:
        sys.path.remove(folder)
    sys.path.insert(0, folder)                      # so it can import its neighbours
    before = set(sys.modules)
    try:
        exec(compile(e.source, e.path, "exec"), module.__dict__)
    except BaseException as exc:
        del sys.modules[name]
        if isinstance(exc, KeyboardInterrupt):
            raise
        if isinstance(exc, SyntaxError):
            text = exc.msg + (f" (line {exc.lineno})" if exc.lineno else "")
        else:
            text = f"{' '.join(str(exc).split())}{_line(exc, e.path)}"
        raise EntryError(f"{e.path}: running it raised {type(exc).__name__}: {text}") from None
    finally:
        _NEIGHBOURS.update(_neighbours_imported(folder, before))
        while folder in sys.path:
            sys.path.remove(folder)
        sys.path.append(folder)                     # a neighbour imported in a method
    return module


def _line(exc: BaseException, path: str) -> str:
    """`` (line N)`` of the deepest frame of ``exc`` in ``path``, or ""."""
    tb, line = exc.__traceback__, 0
    while tb is not None:
        if tb.tb_frame.f_code.co_filename == path:
            line = tb.tb_lineno
        tb = tb.tb_next
    return f" (line {line})" if line else ""


def load_class(e: UserEntry) -> type:
    """The class an entry names.

    Parameters
    ----------
    e : UserEntry
        A resolved entry.

    Returns
    -------
    type

    Raises
    ------
    EntryError
        If the module cannot be imported or run, or has no such class.
    """
    if e.module:
        try:
            module = importlib.import_module(e.module)
        except ImportError as exc:
            hint = (f"; for the file {e.module}.py, write {e.module}.py:{e.cls}"
                    if "." not in e.module else "")
            raise EntryError(f"cannot import {e.module!r} ({exc}){hint}") from None
        except KeyboardInterrupt:
            raise
        except BaseException as exc:                # noqa: BLE001 - the user's code failed
            raise EntryError(f"importing {e.module!r} raised {type(exc).__name__}: {exc}") from None
        where = e.module
    else:
        module = _file_module(e)
        where = Path(e.path).name
    try:
        return _find_class(module, e.cls, where)
    except EntryError:
        raise
    except Exception as exc:                        # noqa: BLE001 - e.g. a metaclass that raises
        raise EntryError(f"{where}:{e.cls}: looking it up raised {type(exc).__name__}: "
                         f"{exc}") from None


def _find_class(module: types.ModuleType, cls: str, where: str) -> type:
    """The (dotted) class ``cls`` in ``module``, with the controller's two methods."""
    obj: Any = module
    for part in cls.split("."):
        if not hasattr(obj, part):
            classes = sorted(n for n, v in vars(module).items() if isinstance(v, type)
                             and getattr(v, "__module__", "") == module.__name__)
            raise EntryError(f"{where} has no class {cls!r} (it defines "
                             f"{', '.join(classes) or 'no classes'})")
        obj = getattr(obj, part)
    if not isinstance(obj, type):
        raise EntryError(f"{where}:{cls} is a {type(obj).__name__}, not a class")
    for method in ("reset", "update"):
        if not callable(getattr(obj, method, None)):
            raise EntryError(f"{where}:{cls} has no {method}() method (a controller needs "
                             f"reset(context) and update(obs))")
    return obj


def construct(e: UserEntry, params: dict[str, Any]) -> Any:
    """``Class(**params)``.

    Parameters
    ----------
    e : UserEntry
        A resolved entry.
    params : dict
        Keyword arguments from the scenario.

    Returns
    -------
    object
        The controller.

    Raises
    ------
    EntryError
        If the class cannot be loaded; the constructor's own exception is re-raised as
        :class:`ParamsError`.
    """
    cls = load_class(e)
    try:
        return cls(**params)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:                    # noqa: BLE001 - the user's code failed
        raise ParamsError(f"{e.cls}(**params) raised {type(exc).__name__}: {exc}") from None

