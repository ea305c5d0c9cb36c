"""One function in a supervised child (:mod:`marc.system.supervise`): a sweep point's user
code, whose ``os._exit``, threads and forks end with the child, which also kills what it
left running; its value is pickled back."""

from __future__ import annotations

import os
import signal
import struct
import threading
from typing import Any, Callable

from marc.system.process import die_with_parent, kill_descendants, set_subreaper
from marc.system.supervise import (Ended, _Records, _send, _start, _wait, available,
                                   guard)

__all__ = ["call", "Ended", "SPARE"]

SPARE = 1 << 20
"""Bytes of shared memory that also carry the value back (a larger one only by the pipe)."""


def call(fn: Callable[..., Any], *args: Any) -> Any:
    """``fn(*args)`` in a supervised child, whose value is returned (pickled back).

    The child is a subreaper and kills what it left running (:func:`kill_descendants`)
    before it ends. Off Linux, or off the main thread (a Dask worker's task thread, where
    forking is not safe), ``fn`` runs here.

    Parameters
    ----------
    fn : callable
        The function (it runs in a forked copy of this process: its arguments are not
        pickled; its value is).
    *args
        Its arguments.

    Returns
    -------
    object
        ``fn(*args)``.

    Raises
    ------
    Ended
        If the child ended without a value (the message says how and while what).
    Exception
        What ``fn`` raised, if it can be pickled.
    """
    if not available() or threading.current_thread() is not threading.main_thread():
        return fn(*args)
    import mmap
    import pickle
    _reap_late()
    read, write = os.pipe()
    parent = os.getpid()
    spare = mmap.mmap(-1, SPARE)                       # the value, should the pipe be closed
    try:
        pid = os.fork()
    except OSError:                                    # no process to spare: run it here
        os.close(read)
        os.close(write)
        return fn(*args)
    if pid == 0:                                       # pragma: no cover - the child
        _call_child(fn, args, read, write, parent, spare)
    os.close(write)
    records = _Records()
    try:
        status = _wait(pid, read, records, until_result=True)
        if status is None:                             # it is ending: reaped later
            _LATE.append(pid)
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        raise
    finally:
        records.drain(read)
    if records.result is None and spare[:1] in (b"r", b"e"):
        n = struct.unpack("<I", spare[1:5])[0]
        records.result = (spare[:1], spare[5:5 + n])
    spare.close()
    if records.result is None:
        raise Ended(records.ending(status or 0))
    kind, payload = records.result
    value = pickle.loads(payload)
    if kind == b"e":
        raise value
    return value


_LATE: list[int] = []
"""Children of :func:`call` that had sent their value and were still ending."""


def _reap_late() -> None:
    """Reap the children of :func:`call` that have ended since (without waiting)."""
    for pid in list(_LATE):
        try:
            done, _ = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            done = pid
        if done:
            _LATE.remove(pid)


def _call_child(fn: Callable[..., Any], args: tuple, read: int, write: int, parent: int,
                spare: Any) -> None:                  # pragma: no cover - runs in the child
    """The child of :func:`call`: the value (or the exception) pickled back, then the end."""
    import pickle
    os.close(read)
    try:
        die_with_parent(parent)
        set_subreaper()
        _start(write)
        payload = (b"r", pickle.dumps(fn(*args)))
    except BaseException as exc:                      # noqa: BLE001 - handed to the caller
        try:
            payload = (b"e", pickle.dumps(exc))
        except Exception:                             # noqa: BLE001 - not picklable
            payload = (b"e", pickle.dumps(RuntimeError(f"{type(exc).__name__}: {exc}")))
    guard()
    kill_descendants()                                # what the point left running
    kind, data = payload
    if len(data) + 5 <= SPARE:                        # a closerange() of the user's code
        spare[5:5 + len(data)] = data                 # cannot lose it
        spare[:5] = kind + struct.pack("<I", len(data))
    _send(kind, data)
    os._exit(0)
