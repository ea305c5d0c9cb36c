"""Where a user's controller lives: a ``kind: python`` entry and a ``kind: external``
command, resolved when the scenario loads, without running any of the user's code.

``entry`` is ``module:Class`` (an importable module) or ``path.py:Class`` (a file, relative
to the scenario file). A file's source is read once, when the scenario loads, and carried
with the scenario: a sweep worker (a local process or a Dask worker on another machine)
runs exactly the code that was loaded (:mod:`marc.control.user` executes it).

Modules the entry imports from its own folder ("neighbours") are imported normally when it
runs: they are not carried (a worker on another machine needs them on its path). Their
files are found here by reading the source's import statements (every one, those inside a
function too), and their content, and a module entry's file, enter :attr:`UserEntry.digest`,
so a sweep re-runs its points when any of them changes.

A ``command`` is resolved to its absolute executable and a digest of it and of the files
its arguments name (:class:`Program`).
"""

from __future__ import annotations

import ast
import errno
import functools
import hashlib
import importlib.util
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from marc.system.files import FileRefused, read_regular
from marc.typed import InputError, read_text

__all__ = ["UserEntry", "EntryError", "resolve_entry", "Program", "ProgramError",
           "resolve_command", "MAX_SOURCE_BYTES"]

MAX_SOURCE_BYTES = 1 << 20
"""Largest controller file read [bytes]."""


class EntryError(ValueError):
    """An entry that cannot be loaded or constructed; the message names the cause."""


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
        SHA-256 of ``source`` and of the neighbour modules it imports (for a module
        entry: of the module's file, "" if it has none).
    """

    entry: str
    cls: str
    module: str = ""
    path: str = ""
    source: str = ""
    digest: str = ""


def resolve_entry(entry: Any, base: Path | None) -> UserEntry:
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
        return UserEntry(entry=entry, cls=cls, module=where, digest=_module_digest(where))
    path = Path(where).expanduser()
    if not path.is_absolute():
        path = (base if base is not None else Path.cwd()) / path
    try:
        path = _resolved(path)
        source = read_text(path, MAX_SOURCE_BYTES)
    except (InputError, ValueError) as exc:
        raise EntryError(str(exc)) from None
    return UserEntry(entry=entry, cls=cls, path=str(path), source=source,
                     digest=_digest(source, _neighbours(source, path)))


def _resolved(path: Path) -> Path:
    """``path`` with its symbolic links resolved; ValueError naming a link loop (Python
    3.11 raises RuntimeError for one, 3.13 OSError)."""
    try:
        return Path(path.resolve())
    except RuntimeError:
        raise ValueError(f"{path}: a symbolic-link loop, not a file") from None
    except OSError as exc:
        raise ValueError(f"{path}: " + ("a symbolic-link loop, not a file"
                                        if exc.errno == errno.ELOOP else
                                        f"cannot be resolved ({exc.strerror})")) from None


def _neighbours(source: str, path: Path) -> list[Path]:
    """Files beside ``path`` that ``source`` imports (``import x``, ``from x import y``,
    at any depth of the code; a file that does not parse imports nothing here)."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        return []
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module.split(".")[0])
    folder = path.parent
    found = []
    for name in sorted(names):
        for candidate in (folder / f"{name}.py", folder / name / "__init__.py"):
            if candidate.is_file() and candidate != path:
                found.append(candidate)
    return found


def _digest(source: str, files: list[Path]) -> str:
    """SHA-256 of a source and of the files it imports (unreadable ones left out)."""
    digest = hashlib.sha256(source.encode())
    for f in files:
        try:
            digest.update(str(f).encode() + b"\0" + read_regular(f, MAX_SOURCE_BYTES))
        except FileRefused:
            continue
    return digest.hexdigest()


def _module_digest(module: str) -> str:
    """SHA-256 of an importable module's file, found without importing it or its packages
    ("" if it has none)."""
    top, *rest = module.split(".")
    try:
        spec = importlib.util.find_spec(top)          # a top-level name imports nothing
    except (ImportError, ValueError):
        return ""
    if spec is None:
        return ""
    origin = spec.origin
    for part in rest:
        origin = next((str(c) for folder in (spec.submodule_search_locations or ())
                       for c in (Path(folder) / f"{part}.py", Path(folder) / part / "__init__.py")
                       if c.is_file()), None)
        if origin is None:
            return ""
        spec = importlib.util.spec_from_file_location(part, origin)
    if not origin or not Path(origin).is_file():
        return ""
    return _digest("", [Path(origin)])


class ProgramError(ValueError):
    """A command that cannot be run (missing, not executable); the message names it."""


@dataclass(frozen=True)
class Program:
    """A resolved ``command``: what marc executes, where, and a digest of it.

    Attributes
    ----------
    argv : tuple of str
        The command with its first item an absolute path.
    cwd : str
        Folder the program runs in (the scenario file's).
    digest : str
        SHA-256 of the executable and of every argument that names a file in ``cwd``
        (a script, a parameter file), so that a sweep re-runs its points when one changes.
    """

    argv: tuple[str, ...]
    cwd: str
    digest: str


def resolve_command(command: Sequence[str], base: Path | None) -> Program:
    """Find the executable of ``command`` and digest it.

    Parameters
    ----------
    command : sequence of str
        The program and its arguments; a first item with a ``/`` is a path relative to
        ``base``, a bare name is looked up in ``PATH``.
    base : Path, optional
        The scenario file's folder (the current folder when None); the program runs there.

    Returns
    -------
    Program

    Raises
    ------
    ProgramError
        If the executable does not exist, is not a file or is not executable.
    """
    cwd = Path(base if base is not None else Path.cwd()).resolve()
    first = command[0]
    if "/" in first:
        try:
            path = _resolved(cwd / Path(first).expanduser())
        except ValueError as exc:
            raise ProgramError(f"{first}: {exc}") from None
        if not path.exists():
            raise ProgramError(f"{first}: no such file ({path}; build it first)")
        if not path.is_file() or not os.access(path, os.X_OK):
            raise ProgramError(f"{first}: {path} is not an executable file")
    else:
        found = shutil.which(first)
        if found is None:
            raise ProgramError(f"{first}: not found in PATH (write ./{first} for a file in "
                               f"the scenario's folder)")
        try:
            path = _resolved(Path(found))
        except ValueError as exc:
            raise ProgramError(f"{first}: {exc}") from None
    digest = hashlib.sha256()
    for i, item in enumerate((str(path), *command[1:])):
        f = cwd / item
        try:
            if f.is_file():
                st = f.stat()
                digest.update(f"{i}\0".encode() + _file_digest(str(f.resolve()), st.st_mtime_ns,
                                                               st.st_size))
        except (OSError, ValueError):                 # unreadable, or a NUL in an argument
            continue
    return Program(argv=(str(path), *command[1:]), cwd=str(cwd), digest=digest.hexdigest())


@functools.lru_cache(maxsize=256)
def _file_digest(path: str, mtime_ns: int, size: int) -> bytes:
    """SHA-256 of a file, cached by its modification time and size (a sweep resolves the
    same command at every point)."""
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").digest()
