"""User code in a supervised child process: what a user's controller does to its process
(``os._exit``, a thread that never ends, a fork, a program's child that leaves its session)
ends in that child, and the supervisor reports it in one line.

Two supervisors, one protocol:

* :func:`supervise` runs a whole ``marc`` command that executes user code (``run``,
  ``check``, ``sweep``, ...) in a child and waits for it. The child ends with ``os._exit``
  once the command returns, so a non-daemon thread the user's code started cannot keep
  marc alive, and it tells the supervisor it finished; a child that ends any other way
  (``os._exit`` or ``exit()`` in the user's code, a signal) is reported naming the code that
  was running (:func:`activity`), with exit status 1.
* :func:`marc.system.isolate.call` runs one function (a sweep point) in a child and returns
  its value, or raises :class:`Ended` naming how and where the child ended.

In either child:

* a copy of the process that the user's code forked and that returns into marc's code ends
  at marc's next checkpoint (:func:`guard`: after each constructor, at each controller's
  start and end, every recorded chunk), before it writes or prints anything;
* the child dies with its supervisor (``PR_SET_PDEATHSIG``, :mod:`marc.system.process`).

The supervisor is a subreaper (``PR_SET_CHILD_SUBREAPER``): a descendant orphaned while it
lives (the child of a program in the loop that called ``setsid()``) becomes its child, and
every descendant left when the command or the point ends is killed (:func:`kill_descendants`).
The command's child runs in its own process group: the terminal's Ctrl-C reaches only the
supervisor, which passes one SIGINT on and kills the child if it has not ended
:data:`GRACE` seconds later (at once on a second Ctrl-C); Ctrl-Z stops both. The child
ignores SIGTTOU and SIGTTIN, so that it writes to the terminal from its background group
even under ``stty tostop`` (and a read of the terminal fails instead of stopping it).

What remains when the supervisor itself is killed with SIGKILL: the child and the programs it
started die with it (their parent-death signal), but a program's own child that called
``setsid()`` does not (a fork clears the parent-death signal); it is reparented to the
nearest subreaper or to init. Only a cgroup (``systemd-run --scope marc ...``) covers that.

Linux only; elsewhere both supervisors run the code in-process.
"""

from __future__ import annotations

import os
import select
import signal
import struct
import sys
import threading
import time
from typing import Any, Callable

from marc.system.process import die_with_parent, kill_descendants, set_subreaper

__all__ = ["supervise", "Ended", "guard", "activity", "stage", "fail", "finish", "adopt",
           "available", "supervised", "kill_descendants", "set_subreaper", "GRACE"]

GRACE = 5.0
"""How long the supervisor waits for a command to end after passing on Ctrl-C [s]."""

_HEADER = struct.Struct("<cI")                 # kind, payload length
_OWNER: int | None = None                      # the supervised process (not a stray copy)
_CHANNEL: int | None = None                    # its pipe to the supervisor
_LOCK = threading.Lock()                       # the watchdog's thread writes too
_DONE: Any = None                              # shared memory: "D" and the exit status


class Ended(Exception):
    """A supervised child ended without its result; the message says how and while what."""


def available() -> bool:
    """Whether code can run supervised here (Linux, with ``os.fork`` and ``pidfd_open``).

    Returns
    -------
    bool
    """
    return (sys.platform.startswith("linux") and hasattr(os, "fork")
            and hasattr(os, "pidfd_open"))


# -- the child's side -------------------------------------------------------------------

def _start(channel: int) -> None:
    """Make the calling process the supervised one, talking on ``channel``."""
    global _OWNER, _CHANNEL
    _OWNER, _CHANNEL = os.getpid(), channel


def supervised() -> bool:
    """Whether the calling process is a supervised child (not a copy the user forked).

    Returns
    -------
    bool
    """
    return _OWNER is not None and os.getpid() == _OWNER


def adopt() -> None:
    """Make the calling process, a fork marc made itself (a sweep's local worker), the owner
    of its own code, with no channel: :func:`guard` must not take it for a stray copy."""
    global _OWNER, _CHANNEL
    _OWNER, _CHANNEL = os.getpid(), None


def guard() -> None:
    """End the calling process at once if it is a copy that the user's code forked.

    A no-op outside a supervised child, and in the supervised process itself.
    """
    if _OWNER is not None and os.getpid() != _OWNER:
        os._exit(0)


def _send(kind: bytes, payload: bytes) -> None:
    """One record to the supervisor (nothing without one)."""
    if _CHANNEL is None:
        return
    guard()
    data = _HEADER.pack(kind, len(payload)) + payload
    with _LOCK:
        try:
            while data:
                data = data[os.write(_CHANNEL, data):]
        except OSError:                               # the supervisor is gone, or the user
            pass                                      # closed the pipe: nothing to tell


def activity(text: str) -> None:
    """Tell the supervisor what runs now ("" when marc's own code runs).

    Parameters
    ----------
    text : str
        What runs, for the message if the process ends: ``constructing controllers[1]
        (Mine)``, ``running controller Mine``.
    """
    guard()
    if _CHANNEL is not None:
        _send(b"a", " ".join(text.split()).encode("utf-8", "replace")[:2000])


def stage(path: str | None) -> None:
    """Tell the supervisor the partial folder being written (None: none any more).

    Parameters
    ----------
    path : str or None
        The hidden folder a run is staged in.
    """
    if _CHANNEL is not None:
        _send(b"s", (path or "").encode("utf-8", "surrogateescape"))


def fail(text: str) -> None:
    """Tell the supervisor why the process is about to end (a watchdog's finding).

    Parameters
    ----------
    text : str
        One line.
    """
    if _CHANNEL is not None:
        _send(b"f", " ".join(text.split()).encode("utf-8", "replace")[:2000])


def finish(code: int) -> None:
    """End the process with ``code``, telling the supervisor it finished.

    Stray threads do not keep it alive: it ends with ``os._exit`` after flushing stdout and
    stderr. Outside a supervised child it just does that.

    Parameters
    ----------
    code : int
        Exit status.
    """
    guard()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    if _DONE is not None:                             # kept even if the pipe was closed
        _DONE[:5] = b"D" + struct.pack("<i", int(code))
    _send(b"d", str(int(code)).encode())
    os._exit(code)


# -- the supervisor's side --------------------------------------------------------------

class _Records:
    """What a child said: its records, parsed as they arrive."""

    def __init__(self) -> None:
        self.buffer = b""
        self.activity = ""
        self.stage = ""
        self.failure = ""
        self.done: int | None = None
        self.result: tuple[bytes, bytes] | None = None

    def feed(self, data: bytes) -> None:
        self.buffer += data
        while len(self.buffer) >= _HEADER.size:
            kind, n = _HEADER.unpack_from(self.buffer)
            if len(self.buffer) < _HEADER.size + n:
                return
            payload = self.buffer[_HEADER.size:_HEADER.size + n]
            self.buffer = self.buffer[_HEADER.size + n:]
            text = payload.decode("utf-8", "replace")
            if kind == b"a":
                self.activity = text
            elif kind == b"s":
                self.stage = payload.decode("utf-8", "surrogateescape")
            elif kind == b"f":
                self.failure = text
            elif kind == b"d":
                self.done = int(text)
            elif kind in (b"r", b"e"):
                self.result = (kind, payload)

    def drain(self, fd: int) -> None:
        """Read what is left without waiting (a stray copy may hold the pipe open)."""
        os.set_blocking(fd, False)
        try:
            while chunk := os.read(fd, 1 << 16):
                self.feed(chunk)
        except (BlockingIOError, OSError):
            pass
        os.close(fd)

    def ending(self, status: int) -> str:
        """How a child that did not finish ended, and while doing what."""
        if self.failure:
            return self.failure + (f" (while {self.activity})" if self.activity else "")
        if os.WIFSIGNALED(status):
            number = os.WTERMSIG(status)
            try:
                how = f"was killed by signal {number} ({signal.Signals(number).name})"
            except ValueError:
                how = f"was killed by signal {number}"
        else:
            how = f"exited with status {os.waitstatus_to_exitcode(status)} before finishing"
        doing = (f"while {self.activity}" if self.activity else
                 "while marc's own code ran (a thread of a controller's?)")
        return (f"the process running the user's code {how}, {doing}: a controller must not "
                f"end its process (os._exit, exit() in a thread, a signal)")


def _wait(pid: int, fd: int, records: _Records, on_tick: Callable[[], None] | None = None,
          until_result: bool = False) -> int | None:
    """Read ``records`` from ``fd`` until the child ``pid`` ends; its wait status (None if
    ``until_result`` and its result came first: the child is not reaped)."""
    pidfd = os.pidfd_open(pid)
    watched = [fd, pidfd]
    try:
        while True:
            ready = select.select(watched, [], [], 0.1)[0]
            if fd in ready:
                chunk = os.read(fd, 1 << 16)
                if chunk:
                    records.feed(chunk)
                else:
                    watched.remove(fd)
            if pidfd in ready:
                break
            if until_result and records.result is not None:
                return None
            if on_tick is not None:
                on_tick()
        return os.waitpid(pid, 0)[1]
    finally:
        os.close(pidfd)


def supervise(command: Callable[[], int], what: str) -> int:
    """Run ``command()`` in a supervised child; its exit status, or 1 with one line.

    Parameters
    ----------
    command : callable
        The command; returns its exit status. It runs in the child, which ends with
        :func:`finish` after it.
    what : str
        The command, for messages (``marc run``).

    Returns
    -------
    int
        The command's exit status; 1 if its child ended without finishing (one line on
        stderr says how, while what); 130 after Ctrl-C, 128 + N after signal N.
    """
    if not available():
        return command()
    set_subreaper()
    read, write = os.pipe()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    signals = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGTSTP}
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, signals)
    parent = os.getpid()
    import mmap
    done = mmap.mmap(-1, 8)                            # shared: a user's closerange()
    try:                                               # cannot lose the child's "done"
        pid = os.fork()
    except OSError:                                    # no process to spare: unsupervised
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        os.close(read)
        os.close(write)
        return command()
    if pid == 0:                                       # pragma: no cover - the child
        global _DONE
        _DONE = done
        _child(command, read, write, parent, mask)
    try:
        os.setpgid(pid, pid)
    except OSError:
        pass
    os.close(write)
    records = _Records()
    signalled = _Signals(pid, signals)
    status = _wait(pid, read, records, signalled.check)
    records.drain(read)
    kill_descendants()
    if records.done is None and done[:1] == b"D":
        records.done = struct.unpack("<i", done[1:5])[0]
    if records.done is not None:
        return records.done
    partial = records.stage if records.stage and _has_results(records.stage) else ""
    where = f"; the partial results are in {partial}" if partial else ""
    if signalled.number is not None:
        name = "interrupted" if signalled.number == signal.SIGINT else "terminated"
        late = (f" (it did not stop within {GRACE:g} s: killed)" if signalled.killed else "")
        print(f"marc: {name}{late}{where}", file=sys.stderr)
        return 128 + signalled.number
    print(f"marc: error: {what}: {records.ending(status)}{where}", file=sys.stderr)
    return 1


def _has_results(folder: str) -> bool:
    """Whether a staged folder holds more than its marker."""
    try:
        return any(not name.startswith(".marc-run") for name in os.listdir(folder))
    except OSError:
        return False


def _child(command: Callable[[], int], read: int, write: int, parent: int,
           mask: set) -> None:                        # pragma: no cover - runs in the child
    """The command's child: its own process group, dies with ``parent``, ends by finish."""
    code = 1
    try:
        os.close(read)
        os.setpgid(0, 0)
        for number in (signal.SIGTTOU, signal.SIGTTIN):  # a background group may write to
            signal.signal(number, signal.SIG_IGN)        # the terminal even with tostop
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        die_with_parent(parent)
        _start(write)
        code = command()
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:                             # noqa: BLE001 - a bug: its traceback
        import traceback
        traceback.print_exc()
    finish(code)


class _Signals:
    """The supervisor's signals: one SIGINT (or SIGTERM, SIGHUP) passed on to the child; a
    kill after :data:`GRACE` or a second one."""

    def __init__(self, pid: int, signals: set) -> None:
        self.pid, self.signals = pid, signals
        self.number: int | None = None
        self.deadline: float | None = None
        self.killed = False

    def check(self) -> None:
        info = signal.sigtimedwait(self.signals, 0)
        if info is not None and info.si_signo == signal.SIGTSTP:
            self._suspend()
        elif info is not None:
            if self.number is None:
                self.number = info.si_signo
                self.deadline = time.monotonic() + GRACE
                self._send(signal.SIGINT if info.si_signo == signal.SIGINT else signal.SIGTERM)
            else:
                self.deadline = 0.0                   # a second one: at once
        if self.deadline is not None and time.monotonic() >= self.deadline and not self.killed:
            self.killed = True
            try:
                os.killpg(self.pid, signal.SIGKILL)
            except OSError:
                pass
            self._send(signal.SIGKILL)

    def _suspend(self) -> None:
        """Ctrl-Z: stop the child's group, then this process; continue both after ``fg``."""
        try:
            os.killpg(self.pid, signal.SIGSTOP)
        except OSError:
            pass
        os.kill(os.getpid(), signal.SIGSTOP)
        try:
            os.killpg(self.pid, signal.SIGCONT)
        except OSError:
            pass

    def _send(self, number: int) -> None:
        try:
            os.kill(self.pid, number)
        except ProcessLookupError:
            pass
