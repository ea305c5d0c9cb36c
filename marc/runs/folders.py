"""Run folders: a run is written into a hidden sibling of its folder and renamed into place
only when it is complete.

* an earlier complete run in the folder is replaced as a whole, never mixed with the new
  one: stale variant folders and logs of the earlier run go with it;
* a run that fails (an exception, Ctrl-C) or is killed leaves the earlier run untouched;
  its partial results stay in the hidden ``.NAME.partial-XXXX`` folder (the MCAP log there
  is readable up to its last 0.1 s chunk); an empty one is removed;
* a second run into the same folder while one runs is refused (an advisory lock on
  ``.NAME.lock`` beside the folder);
* the two renames that swap a finished run in leave, if the process dies between them, the
  earlier run in ``.NAME.old-XXXX``.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

__all__ = ["staged", "RunFolderError", "RUN_MARKER", "FIGURES"]


RUN_MARKER = ".marc-run"
"""File in every run folder marc writes: marc replaces only folders that have it (or are
empty, or hold an older marc's summary.json or compare.json)."""


class RunFolderError(Exception):
    """The output folder cannot take the run (it is a file, another run writes it, or it
    holds something that is not a marc run)."""


def _is_run_folder(path: Path) -> bool:
    """Whether ``path`` is a folder marc may replace: empty, or a run folder of marc."""
    names = {p.name for p in path.iterdir()}
    figures = {f"{stem}.{ext}" for stem in FIGURES for ext in ("png", "svg")}
    return (not names or RUN_MARKER in names
            or bool(names & {"summary.json", "compare.json"}) and names <= {
                "summary.json", "compare.json", "run.mcap", "compare.mcap", "bench", "ideal",
                "ideal_frictionless"} | figures | {p.name for p in path.iterdir() if p.is_dir()})


FIGURES = ("trajectory", "errors", "errors_adaptive", "estimates", "pe", "commands", "study",
           "compare", "sweep")
"""Figures marc writes into a run folder (as PNG and SVG)."""


def _check_target(given: Path, out: Path) -> None:
    """Refuse a run folder marc may not replace (see :func:`staged`)."""
    if given.is_symlink():
        raise RunFolderError(f"{given}: is a symbolic link (give the folder itself)")
    if out.parent == out or given.name in ("", ".", "..") or os.path.ismount(out):
        raise RunFolderError(f"{given}: cannot be a run folder (it is the current folder, a "
                             f"parent, the root or a mount point; name a folder inside it)")
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"{given}: exists and is not a folder")
    if out.is_dir() and not _is_run_folder(out):
        raise RunFolderError(f"{given}: exists and is not a marc run folder (it holds "
                             f"{', '.join(sorted(p.name for p in out.iterdir())[:3])}...); "
                             f"marc replaces a run folder whole, so choose another --out")
    for ancestor in out.parents:
        if (ancestor / RUN_MARKER).is_file():
            raise RunFolderError(f"{given}: is inside the run folder {ancestor}, which a rerun "
                                 f"replaces whole; choose a folder outside it")


@contextmanager
def staged(out: str | Path) -> Iterator[Path]:
    """A hidden sibling folder to write a run into, renamed to ``out`` when complete.

    See the module docstring for what happens on failure, kill and concurrent runs.

    Parameters
    ----------
    out : str or Path
        The run folder.

    Yields
    ------
    Path
        The folder to write into.

    Raises
    ------
    RunFolderError
        If ``out`` is a file, a symbolic link, the current folder, the root or a mount point,
        a folder that is not a marc run folder or lies inside one, or another run holds its
        lock; or if the finished run cannot be renamed into place (it is then complete in
        the hidden folder the message names).
    OSError
        If the parent folder cannot be created or written.
    """
    given = Path(out)
    out = Path(os.path.abspath(given))
    _check_target(given, out)
    parent = out.parent
    existing = next(p for p in out.parents if p.exists())
    if not existing.is_dir():
        raise RunFolderError(f"{given}: {existing} is a file, not a folder")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        lock = open(parent / f".{out.name}.lock", "a")
    except OSError as exc:
        raise RunFolderError(f"{given}: cannot write a run folder here ({exc.strerror})") from None
    try:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunFolderError(f"{given}: another marc run is writing it (lock "
                                 f"{parent / f'.{out.name}.lock'})") from None
        try:
            stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
            (stage / RUN_MARKER).write_text("a marc run folder: marc replaces it whole\n")
        except OSError as exc:
            raise RunFolderError(f"{given}: cannot write a run folder here "
                                 f"({exc.strerror})") from None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(stage, 0o777 & ~umask)             # mkdtemp makes 0700; use the usual mode
        try:
            yield stage
        except BaseException as exc:
            if any(p.name != RUN_MARKER for p in stage.iterdir()):
                exc.marc_partial = stage                # for the CLI's message
            else:
                shutil.rmtree(stage, ignore_errors=True)
            if isinstance(exc, OSError) and exc.filename is None:
                exc.filename = str(stage)               # e.g. a full disk: say where
            raise
        try:
            if out.exists():
                old = parent / f".{out.name}.old-{os.getpid()}-{time.time_ns()}"
                os.rename(out, old)
                os.rename(stage, out)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.rename(stage, out)
        except OSError as exc:
            raise RunFolderError(f"{given}: the finished run cannot be moved into place "
                                 f"({exc.strerror}); it is complete in {stage}") from None
    finally:
        lock.close()
