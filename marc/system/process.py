"""Child processes that never outlive marc: sweep workers, the meshcat server and
external controllers; and the CPU an external controller runs on.

On Linux a child asks the kernel for SIGKILL when its parent dies (``PR_SET_PDEATHSIG``),
and exits at once if the parent died before it asked. The signal is kept across ``exec``,
so it also covers a program that :mod:`marc.control.external` starts. The kernel sends it
when the *thread* that started the child ends, so start children from a thread that lives
as long as they should (marc's main thread, a sweep worker's).

A process that supervises user code is a subreaper (``PR_SET_CHILD_SUBREAPER``): a
descendant orphaned below it (a program's child that called ``setsid()``, which no
parent-death signal covers) becomes its child, and :func:`kill_descendants` ends them all.
"""

from __future__ import annotations

import functools
import os
import signal
import sys
from typing import Callable

__all__ = ["die_with_parent", "child_setup", "current_cpu", "set_subreaper",
           "kill_descendants", "PR_SET_PDEATHSIG", "PR_SET_CHILD_SUBREAPER"]

PR_SET_PDEATHSIG = 1
"""The ``prctl`` option of ``<linux/prctl.h>``."""

PR_SET_CHILD_SUBREAPER = 36
"""The ``prctl`` option of ``<linux/prctl.h>``."""


@functools.cache
def _libc():
    """libc, loaded once (None off Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes
    return ctypes.CDLL(None, use_errno=True)


def _prctl() -> Callable[..., int] | None:
    """libc's ``prctl`` (None off Linux)."""
    libc = _libc()
    return libc.prctl if libc is not None else None


def current_cpu() -> int | None:
    """The CPU the calling thread runs on now (``sched_getcpu``; None off Linux).

    Returns
    -------
    int or None
    """
    libc = _libc()
    cpu = libc.sched_getcpu() if libc is not None else -1
    return cpu if cpu >= 0 else None


def die_with_parent(parent: int) -> bool:
    """Tie the calling process to ``parent``: SIGKILL when it dies (Linux).

    Parameters
    ----------
    parent : int
        Process id of the parent, read before the fork; if the process's parent is no
        longer it (it died before this call), the process exits with status 1 at once.

    Returns
    -------
    bool
        True on Linux; False elsewhere, where nothing was done (the caller watches the
        parent another way).

    Raises
    ------
    OSError
        If ``prctl`` fails.
    """
    prctl = _prctl()
    if prctl is not None and prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        import ctypes
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    if os.getppid() != parent:
        os._exit(1)
    return prctl is not None


def child_setup(cpu: int | None = None) -> Callable[[], None]:
    """A ``preexec_fn`` for :class:`subprocess.Popen`: :func:`die_with_parent`, and run on
    ``cpu`` only.

    libc is loaded here, in the parent, so the child between fork and exec only makes the
    system calls.

    Parameters
    ----------
    cpu : int, optional
        The one CPU the child may run on (its affinity; None: the parent's). A CPU that
        cannot be set is left alone: the affinity only saves time.

    Returns
    -------
    callable
    """
    _libc()
    parent = os.getpid()
    pin = cpu is not None and hasattr(os, "sched_setaffinity")

    def preexec() -> None:
        die_with_parent(parent)
        if pin:
            try:
                os.sched_setaffinity(0, {cpu})
            except OSError:
                pass
    return preexec


def set_subreaper() -> bool:
    """Make the calling process the subreaper of its descendants (Linux).

    Returns
    -------
    bool
        Whether the kernel accepted it.
    """
    prctl = _prctl()
    return prctl is not None and prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0


def _children() -> list[int]:
    """The calling process's children, from /proc (every thread's)."""
    me = os.getpid()
    try:
        tasks = os.listdir(f"/proc/{me}/task")
        found = []
        for task in tasks:
            with open(f"/proc/{me}/task/{task}/children") as f:
                found += [int(p) for p in f.read().split()]
        return found
    except (OSError, ValueError):                     # no CONFIG_PROC_CHILDREN: scan
        return [pid for pid, ppid in _parents() if ppid == me]


def _parents() -> list[tuple[int, int]]:
    """(pid, parent pid) of every process, from /proc/*/stat."""
    pairs = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    pairs.append((int(entry), int(f.read().rsplit(")", 1)[1].split()[1])))
            except (OSError, IndexError, ValueError):
                continue
    return pairs


def kill_descendants() -> int:
    """Kill (SIGKILL) and reap every child of the calling process, and every descendant
    that is orphaned meanwhile (a subreaper inherits them), until none is left.

    Returns
    -------
    int
        How many were killed.
    """
    killed = 0
    for _ in range(1000):
        kids = _children()
        if not kids:
            break
        for pid in kids:
            try:
                os.kill(pid, signal.SIGKILL)
                killed += 1
            except ProcessLookupError:
                pass
        for pid in kids:
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass
    return killed
