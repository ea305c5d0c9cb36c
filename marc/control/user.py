"""A user's own controller (``kind: python``): find, load and construct the class that a
scenario's ``entry`` names.

``entry`` is ``module:Class`` (an importable module) or ``path.py:Class`` (a file, relative
to the scenario file). A file's source is read once, when the scenario loads, and carried
with the scenario: a sweep worker (a local process or a Dask worker on another machine)
runs exactly the code that was loaded. The module is executed under a private name, so two
entry files may both be ``ctrl.py``.

Modules the entry imports from its own folder ("neighbours") are imported normally: they
are not carried (a worker on another machine needs them on its path), and two entries'
neighbours of the same name are one module. Their content, and a module entry's file, enter
:attr:`UserEntry.digest`, so a sweep re-runs its points when any of them changes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import sys
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from marc.typed_yaml import InputError, read_text

__all__ = ["UserEntry", "EntryError", "ParamsError", "resolve", "load", "load_class",
           "construct"]

MAX_SOURCE_BYTES = 1 << 20
"""Largest controller file read [bytes]."""


class EntryError(ValueError):
    """An entry that cannot be loaded or constructed; the message names the cause."""


class ParamsError(EntryError):
    """The class rejected the scenario's ``params``."""


@dataclass(frozen=True)
class UserEntry:
    """A resolved ``entry``: where the class lives and, for a file, its source.

    Attributes
    ----------
    entry : str
        As written in the scenario.
    cls : str
        Class name (dotted for a nested class).
    module : str
        Importable module name ("" for a file).
    path : str
        Absolute path of the file ("" for a module).
    source : str
        The file's text at load ("" for a module).
    digest : str
        SHA-256 of ``source`` and of the neighbour modules it imported at load (for a
        module entry: of the module's file, "" if it has none).
    """

    entry: str
    cls: str
    module: str = ""
    path: str = ""
    source: str = ""
    digest: str = ""


def resolve(entry: Any, base: Path | None) -> UserEntry:
    """Parse ``entry`` and read a file entry's source.

    Parameters
    ----------
    entry : str
        ``module:Class`` or ``path.py:Class``.
    base : Path, optional
        Folder a relative path is relative to (the scenario file's); the current folder
        when None.

    Returns
    -------
    UserEntry

    Raises
    ------
    EntryError
        If the entry is malformed or the file cannot be read.
    """
    if not isinstance(entry, str) or ":" not in entry:
        raise EntryError(f"{entry!r} is not module:Class or path.py:Class")
    where, _, cls = entry.rpartition(":")
    if not where or not cls or not all(part.isidentifier() for part in cls.split(".")):
        raise EntryError(f"{entry!r} is not module:Class or path.py:Class")
    if not (where.endswith(".py") or "/" in where or "\\" in where):
        if not all(part.isidentifier() for part in where.split(".")):
            raise EntryError(f"{where!r} is neither a module name nor a path ending in .py")
        return UserEntry(entry=entry, cls=cls, module=where)
    path = Path(where).expanduser()
    if not path.is_absolute():
        path = (base if base is not None else Path.cwd()) / path
    try:
        path = Path(path.resolve())
        source = read_text(path, MAX_SOURCE_BYTES)
    except (InputError, ValueError) as exc:
        raise EntryError(str(exc)) from None
    return UserEntry(entry=entry, cls=cls, path=str(path), source=source,
                     digest=hashlib.sha256(source.encode()).hexdigest())


def _file_module(e: UserEntry) -> types.ModuleType:
    """Execute an entry file afresh (module-level state does not outlive a run)."""
    key = f"{e.digest}:{e.path}"
    name = f"marc_user_{Path(e.path).stem}_{e.digest[:12]}"
    if not name.isidentifier():
        name = f"marc_user_{e.digest[:16]}"
    module = types.ModuleType(name)
    module.__file__ = e.path
    sys.modules[name] = module                      # dataclasses and pickle look it up
    folder = str(Path(e.path).parent)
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
        if folder in sys.path:
            sys.path.remove(folder)
    _NEIGHBOURS.setdefault(key, sorted(
        str(Path(f).resolve()) for m in set(sys.modules) - before
        if (f := getattr(sys.modules[m], "__file__", None)) and Path(f).resolve().parent
        == Path(folder)))
    return module


_NEIGHBOURS: dict[str, list[str]] = {}
"""Files of the modules each entry file imported from its own folder at its first run, by
digest and path."""


def load(entry: Any, base: Path | None, params: dict[str, Any]) -> UserEntry:
    """Resolve an entry, construct it once with ``params``, and digest what it runs.

    Parameters
    ----------
    entry : str
        ``module:Class`` or ``path.py:Class``.
    base : Path, optional
        Folder a relative path is relative to (the current folder when None).
    params : dict
        Keyword arguments of the constructor.

    Returns
    -------
    UserEntry
        With a digest of the source and the neighbour modules it imported (a module
        entry: of its file).

    Raises
    ------
    EntryError
        If the entry cannot be resolved or loaded; :class:`ParamsError` if the constructor
        rejects ``params``.
    """
    e = resolve(entry, base)
    construct(e, params)
    digest = hashlib.sha256(e.digest.encode())
    if e.module:
        path = getattr(sys.modules.get(e.module), "__file__", None)
        files = [path] if path else []
    else:
        files = _NEIGHBOURS.get(f"{e.digest}:{e.path}", [])
    for f in files:
        try:
            digest.update(f.encode() + b"\0" + Path(f).read_bytes())
        except OSError:
            continue
    return dataclasses.replace(e, digest=digest.hexdigest()) if files else e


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
            classes = sorted(n for n, v in vars(module).items()
                             if isinstance(v, type) and getattr(v, "__module__", "") == module.__name__)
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

