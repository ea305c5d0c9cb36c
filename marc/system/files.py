"""Files: input read only from regular files of a bounded size, output written whole or not
at all (JSON through a temporary file and a rename)."""

from __future__ import annotations

import errno
import json
import math
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO, Iterator

__all__ = ["read_regular", "open_regular", "FileRefused", "write_json_atomic", "finite",
           "naming", "replacing", "refuse_folder"]


class FileRefused(ValueError):
    """An input file marc does not read: missing, unreadable, not a regular file, too large;
    the message is ``PATH: cause``."""


def _kind(mode: int) -> str:
    """What a non-regular file is, for a message."""
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _cannot(path: str | Path, exc: OSError) -> FileRefused:
    """The refusal of a file the system will not open: a link loop said as one."""
    if exc.errno == errno.ELOOP:
        return FileRefused(f"{path}: a symbolic-link loop, not a file")
    return FileRefused(f"{path}: cannot read ({exc.strerror})")


def open_regular(path: str | Path, limit: int | None = None, hint: str = "") -> BinaryIO:
    """Open a regular file for reading in binary, refusing anything else.

    The file is inspected before it is opened (opening a device can have effects), and
    again once open: it is opened without blocking, so a FIFO put in its place meanwhile is
    refused instead of waited on.

    Parameters
    ----------
    path : str or Path
        The file.
    limit : int, optional
        Largest size accepted [bytes] (as the file system states it); None: any.
    hint : str
        Appended to the message of a file that is too large.

    Returns
    -------
    file object
        Open for reading in binary; the caller closes it.

    Raises
    ------
    FileRefused
        ``PATH: cause`` if it does not exist, cannot be read, is a symbolic-link loop, is
        not a regular file (a FIFO, a device such as ``/dev/zero``, a socket, a folder) or
        is larger than ``limit``.
    """
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise _cannot(path, exc) from None
    except ValueError as exc:                       # a NUL in the path
        raise FileRefused(f"{str(path)!r}: not a usable path ({exc})") from None
    if not stat.S_ISREG(mode):
        raise FileRefused(f"{path}: {_kind(mode)}, not a regular file (marc reads input "
                          f"from regular files only)")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise _cannot(path, exc) from None
    f = os.fdopen(fd, "rb")
    info = os.fstat(f.fileno())
    if not stat.S_ISREG(info.st_mode):
        f.close()
        raise FileRefused(f"{path}: {_kind(info.st_mode)}, not a regular file (marc "
                          f"reads input from regular files only)")
    if limit is not None and info.st_size > limit:
        f.close()
        raise FileRefused(f"{path}: larger than {_size(limit)}{hint}")
    return f


def read_regular(path: str | Path, limit: int, hint: str = "") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes.

    The rules are :func:`open_regular`'s. At most ``limit + 1`` bytes are read, so a file
    that grows while it is read costs nothing beyond the limit.

    Parameters
    ----------
    path : str or Path
        The file.
    limit : int
        Largest size read [bytes].
    hint : str
        Appended to the message of a file that is too large.

    Returns
    -------
    bytes

    Raises
    ------
    FileRefused
        ``PATH: cause`` if it does not exist, cannot be read, is not a regular file or is
        larger than ``limit``.
    """
    with open_regular(path, limit, hint) as f:
        raw = f.read(limit + 1)
    if len(raw) > limit:
        raise FileRefused(f"{path}: larger than {_size(limit)}{hint}")
    return raw


def _size(n: int) -> str:
    """A byte count as a message says it (1 MiB, 64 MiB, 4096 bytes)."""
    return f"{n >> 20} MiB" if n >= 1 << 20 and not n % (1 << 20) else f"{n} bytes"


def finite(data: Any) -> Any:
    """``data`` with every NaN and infinity as None (JSON has neither)."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [finite(v) for v in data]
    return data


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` through a temporary file and a rename: never half a file.

    Parameters
    ----------
    path : Path
        Destination.
    data : Any
        JSON-serializable data; NaN and infinities are written as null.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)              # mkstemp makes 0600; use the usual mode
        with os.fdopen(fd, "w") as f:
            json.dump(finite(data), f, indent=2, sort_keys=False)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


@contextmanager
def naming(path: str | Path) -> Iterator[None]:
    """Give an OSError raised inside the block that names no file (a ``write`` on a full
    disk: ``[Errno 28] No space left on device``) ``path`` as its file, so its message says
    where.

    Parameters
    ----------
    path : str or Path
        The file (or folder) being written in the block.
    """
    try:
        yield
    except OSError as exc:
        if exc.filename is None:
            exc.filename = str(path)
        raise


def refuse_folder(path: Path, other: str = "another folder") -> None:
    """Raise IsADirectoryError naming ``path`` if a folder (not a link) stands where marc
    writes a file, so a command can refuse it before it runs.

    Parameters
    ----------
    path : Path
        A file marc is about to write.
    other : str
        What to choose instead, in the message ("another --out").
    """
    if path.is_dir() and not path.is_symlink():
        raise IsADirectoryError(errno.EISDIR, "is a directory, not a file marc writes; "
                                f"remove it or choose {other}", str(path))


@contextmanager
def replacing(path: Path) -> Iterator[str]:
    """A temporary file beside ``path`` that replaces it when the block ends without an
    error: a symbolic link planted as ``path`` is replaced, never written through, no half
    file is left, and the earlier file stays whole if the block fails (a full disk); an
    OSError of the block that names no file names ``path``.

    Parameters
    ----------
    path : Path
        The file to write.

    Yields
    ------
    str
        The temporary file's path, to write the whole file to.
    """
    refuse_folder(path)                               # os.replace would name the temporary
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with naming(path):
            yield tmp
            os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
