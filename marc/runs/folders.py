"""Run folders: a run is written into a hidden sibling of its folder and renamed into place
only when it is complete.

* an earlier complete run in the folder is replaced as a whole, never mixed with the new
  one: stale variant folders and logs of the earlier run go with it;
* a run that fails (an exception, Ctrl-C) or is killed leaves the earlier run untouched;
  its partial results stay in the hidden ``.NAME.partial-XXXX`` folder (the MCAP log there
  is readable up to its last 0.1 s chunk); an empty one is removed, and so is one whose
  run failed on a full disk (it would hold the space);
* a second run into the same folder while one runs is refused (an advisory lock on
  ``.NAME.lock`` beside the folder);
* the two renames that swap a finished run in leave, if the process dies between them, the
  earlier run in ``.NAME.old-XXXX``;
* litter is cleaned when it is provably dead: the lock file goes when its run ends, and the
  next run into the folder that completes removes the partial and old folders earlier runs
  left (its lock proves no process writes them).
"""

from __future__ import annotations

import errno
import fcntl
import glob
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from marc.system.files import FileRefused, naming, read_regular
from marc.system.supervise import stage as tell_stage

__all__ = ["staged", "RunFolderError", "RUN_MARKER", "FIGURES", "SWEEP_MARKER", "SWEEP_FILES",
           "STUDY_FILES", "KINDS", "sweep_folder", "check_sweep_folder", "check_run_folder"]


RUN_MARKER = ".marc-run"
"""File in every run folder marc writes, naming the command that wrote it (``a marc frf
folder: ...``): a command replaces only its own kind of folder (or an empty one, or one
holding an older marc's summary.json or compare.json)."""

KINDS = ("run", "compare", "frf", "certify")
"""The commands that write run folders, each its own kind (``marc check`` writes ``run``)."""

_OWN_FILE = {"compare": "compare.json", "frf": "frf.json", "certify": "certificate.json"}
"""The file that tells a folder's kind where its marker does not (marc 0.5.0 and earlier
wrote one marker for all)."""


SWEEP_MARKER = ".marc-sweep"
"""File in every sweep folder marc writes (and the sweep's lock): ``marc sweep`` writes only
into folders that have it (or are empty, or hold an older marc's sweep), ``marc run`` never
replaces one."""

SWEEP_FILES = frozenset({SWEEP_MARKER, "points.jsonl", "results.csv", "results.parquet",
                         "sweep.png", "sweep.svg"})
"""What ``marc sweep`` writes into its folder."""

LOCK_WAIT_S = 2.0
"""How long a sweep waits for its folder's lock before it refuses the folder [s]."""

STUDY_FILES = frozenset({"study.csv", "study.parquet", "report.json", "report.md"} | {
    f"{stem}.{ext}" for stem in ("distribution", "sobol", "influence") for ext in ("png", "svg")})
"""What ``marc study`` writes into its folder besides the sweep's files (a study folder is a
sweep folder plus these)."""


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


FIGURES = ("trajectory", "errors", "errors_adaptive", "estimates", "pe", "commands", "response",
           "study", "compare", "sweep")
"""Figures marc writes into a run folder (as PNG and SVG)."""


def _refuse_odd(given: Path, out: Path, kind: str) -> None:
    """Refuse what can be no ``kind`` folder: a symbolic link, the current folder, a
    parent, the root or a mount point, a file."""
    if given.is_symlink():
        raise RunFolderError(f"{given}: is a symbolic link (give the folder itself)")
    if out.parent == out or given.name in ("", ".", "..") or os.path.ismount(out):
        raise RunFolderError(f"{given}: cannot be a {kind} folder (it is the current folder, "
                             f"a parent, the root or a mount point; name a folder inside it)")
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"{given}: exists and is not a folder")


def _kind_of(folder: Path) -> str:
    """The kind of a run folder marc wrote: its marker's, else its own file's, else run."""
    marker = folder / RUN_MARKER
    words: list[str] = []
    if os.path.lexists(marker):
        try:                             # a FIFO or /dev/zero as the marker would hang
            words = read_regular(marker, 4096).decode("utf-8", "replace").split()
        except FileRefused as exc:
            raise RunFolderError(f"{exc}; marc marks its run folders with a small regular "
                                 f"file, so choose another --out") from None
    if len(words) > 5 and words[:2] == ["a", "marc"] and words[2] in KINDS \
            and words[4:6] == ["marc", words[2]]:           # "a marc frf folder: marc frf ..."
        return words[2]
    return next((k for k, name in _OWN_FILE.items() if (folder / name).exists()), "run")


def _check_target(given: Path, out: Path, kind: str) -> None:
    """Refuse a run folder marc may not replace (see :func:`staged`)."""
    _refuse_odd(given, out, "run")
    if out.is_dir() and (out / SWEEP_MARKER).exists():
        raise RunFolderError(f"{given}: is a marc sweep folder (its journal and tables); marc "
                             f"run replaces a folder whole, so choose another --out")
    if out.is_dir() and not _is_run_folder(out):
        raise RunFolderError(f"{given}: exists and is not a marc run folder (it holds "
                             f"{', '.join(sorted(p.name for p in out.iterdir())[:3])}...); "
                             f"marc replaces a run folder whole, so choose another --out")
    if out.is_dir() and any(out.iterdir()) and (found := _kind_of(out)) != kind:
        raise RunFolderError(f"{given}: is the folder of a marc {found}; marc {kind} replaces "
                             f"only its own folders whole, so choose another --out")
    for ancestor in out.parents:
        if (ancestor / RUN_MARKER).is_file():
            raise RunFolderError(f"{given}: is inside the run folder {ancestor}, which a rerun "
                                 f"replaces whole; choose a folder outside it")


def check_run_folder(out: str | Path, kind: str) -> None:
    """Refuse at once, before any work, a folder :func:`staged` would refuse to replace.

    Parameters
    ----------
    out : str or Path
        The run folder.
    kind : str
        The command that will write it, one of :data:`KINDS`.

    Raises
    ------
    RunFolderError
        As :func:`staged` (but not for its lock, which is taken when writing).
    """
    _check_target(Path(out), Path(os.path.abspath(out)), kind)


@contextmanager
def staged(out: str | Path, kind: str = "run") -> Iterator[Path]:
    """A hidden sibling folder to write a run into, renamed to ``out`` when complete.

    See the module docstring for what happens on failure, kill and concurrent runs.

    Parameters
    ----------
    out : str or Path
        The run folder.
    kind : str
        The command writing it, one of :data:`KINDS`: a folder another kind wrote is
        refused.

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
    if kind not in KINDS:
        raise ValueError(f"kind: {kind!r} is not one of {KINDS}")
    given = Path(out)
    out = Path(os.path.abspath(given))
    _check_target(given, out, kind)
    parent = out.parent
    existing = next(p for p in out.parents if p.exists())
    if not existing.is_dir():
        raise RunFolderError(f"{given}: {existing} is a file, not a folder")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        lock = open(parent / f".{out.name}.lock", "a")
    except OSError as exc:
        raise RunFolderError(f"{given}: cannot write a run folder here ({exc.strerror})") from None
    lock_path = parent / f".{out.name}.lock"
    try:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            if not os.path.samestat(os.fstat(lock.fileno()), os.stat(lock_path)):
                raise BlockingIOError            # removed by the run that held it: retry
        except (BlockingIOError, FileNotFoundError):
            raise RunFolderError(f"{given}: another marc run is writing it (lock "
                                 f"{lock_path})") from None
        try:
            stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
            (stage / RUN_MARKER).write_text(f"a marc {kind} folder: marc {kind} replaces "
                                            f"it whole\n")
        except OSError as exc:
            raise RunFolderError(f"{given}: cannot write a run folder here "
                                 f"({exc.strerror})") from None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(stage, 0o777 & ~umask)             # mkdtemp makes 0700; use the usual mode
        tell_stage(str(stage))                      # named if the process ends meanwhile
        try:
            yield stage
        except BaseException as exc:
            full = isinstance(exc, OSError) and exc.errno == errno.ENOSPC
            if full:                                    # a partial run would hold the space
                exc.marc_removed = stage
            if not full and any(p.name != RUN_MARKER for p in stage.iterdir()):
                exc.marc_partial = stage                # for the CLI's message
            else:
                shutil.rmtree(stage, ignore_errors=True)
            if isinstance(exc, OSError) and exc.filename is None:
                exc.filename = str(stage)               # e.g. a full disk: say where
            raise
        _move_into_place(stage, out, given)
        tell_stage(None)
        _clean_litter(parent, out.name, stage)
    finally:
        try:
            os.unlink(lock_path)             # held: no run writes here now, none can start
        except OSError:
            pass
        lock.close()


def _move_into_place(stage: Path, out: Path, given: Path) -> None:
    """Rename the complete run ``stage`` to ``out``, the earlier run there (if any) moved
    aside first and removed after."""
    try:
        if out.exists():
            old = out.parent / f".{out.name}.old-{os.getpid()}-{time.time_ns()}"
            os.rename(out, old)
            os.rename(stage, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(stage, out)
    except OSError as exc:
        raise RunFolderError(f"{given}: the finished run cannot be moved into place "
                             f"({exc.strerror}); it is complete in {stage}") from None


def _clean_litter(parent: Path, name: str, stage: Path) -> None:
    """Remove what earlier runs into ``name`` left and no process can still write: their
    partial folders (killed or failed; the lock held now proves them over) and the earlier
    runs a crash between the two renames left in ``.NAME.old-*``. Called once the new run
    is complete in place, so it supersedes them."""
    for left in parent.glob(f".{glob.escape(name)}.partial-*"):
        if left != stage and left.is_dir() and not left.is_symlink():
            shutil.rmtree(left, ignore_errors=True)
    for left in parent.glob(f".{glob.escape(name)}.old-*"):
        if left.is_dir() and not left.is_symlink():
            shutil.rmtree(left, ignore_errors=True)


def _check_sweep_target(given: Path, out: Path) -> None:
    """Refuse a folder ``marc sweep`` may not write into (see :func:`sweep_folder`)."""
    _refuse_odd(given, out, "sweep")
    for ancestor in out.parents:
        if (ancestor / RUN_MARKER).is_file():
            raise RunFolderError(f"{given}: is inside the run folder {ancestor}, which a rerun "
                                 f"replaces whole; choose a folder outside it")
    if not out.is_dir():
        return
    names = {p.name for p in out.iterdir()}
    if RUN_MARKER in names:
        raise RunFolderError(f"{given}: is a marc run folder, which marc run replaces whole; "
                             f"choose another --out for the sweep")
    accepted = SWEEP_FILES | STUDY_FILES
    older = "points.jsonl" in names and names <= accepted    # a sweep or study of marc <= 0.9
    if names and SWEEP_MARKER not in names and not older:
        raise RunFolderError(f"{given}: exists and is not a marc sweep folder (it holds "
                             f"{', '.join(sorted(names)[:3])}...); marc writes its journal "
                             f"and tables there, so choose another --out")
    for name in sorted(names & accepted):
        if (out / name).is_symlink():
            raise RunFolderError(f"{given / name}: is a symbolic link; marc writes its sweep "
                                 f"and study files itself, so remove it or choose another --out")
        if (out / name).is_dir():                    # refused before a point runs
            raise RunFolderError(f"{given / name}: is a directory, not a file marc writes; "
                                 f"remove it or choose another --out")


def check_sweep_folder(out: str | Path) -> None:
    """Refuse a folder ``marc sweep`` may not write into, before anything runs.

    Parameters
    ----------
    out : str or Path
        The sweep folder.

    Raises
    ------
    RunFolderError
        As :func:`sweep_folder` (but for the lock).
    """
    _check_sweep_target(Path(out), Path(os.path.abspath(out)))


@contextmanager
def sweep_folder(out: str | Path) -> Iterator[Path]:
    """The folder of a sweep, checked, marked and locked while the sweep writes it.

    Parameters
    ----------
    out : str or Path
        The sweep folder (created with its marker :data:`SWEEP_MARKER`).

    Yields
    ------
    Path
        The folder.

    Raises
    ------
    RunFolderError
        If ``out`` is a file, a symbolic link, the current folder, the root or a mount point,
        a run folder or inside one, a folder marc did not make as a sweep's, holds one of
        :data:`SWEEP_FILES` or :data:`STUDY_FILES` as a symbolic link or a folder, or another
        sweep writes it.
    OSError
        If the folder cannot be created or written.
    """
    given = Path(out)
    out = Path(os.path.abspath(given))
    _check_sweep_target(given, out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(out / SWEEP_MARKER, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0),
                     0o666)
    except OSError as exc:
        raise RunFolderError(f"{given}: cannot write a sweep or study folder here "
                             f"({exc.strerror})") from None
    try:
        # a forked child of this process (a user-code point's) shares the lock of a sweep
        # that has just ended until it exits: wait a moment for it, then refuse
        deadline = time.monotonic() + LOCK_WAIT_S
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise RunFolderError(f"{given}: another marc sweep or study is writing "
                                         f"it (lock {out / SWEEP_MARKER})") from None
                time.sleep(0.05)
        with naming(given):                           # a full disk says where
            if os.fstat(fd).st_size == 0:
                os.write(fd, b"a marc sweep folder: its journal points.jsonl and its tables\n")
            yield out
    finally:
        os.close(fd)
