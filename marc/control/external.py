"""A program in the loop (``kind: external``, software in the loop): marc starts a command
and exchanges fixed-size binary messages with it over its stdin and stdout, in lockstep.

The protocol, ``marc-sil/1``, is specified in ``docs/reference/sil.md`` (enough to write a
client from it alone); in short:

* **hello**: marc writes one line of JSON (the :class:`~marc.control.interface.Context`
  and the trajectory's parameters); the program answers one line of JSON with
  ``"protocol": "marc-sil/1"`` and its ``"name"``;
* **every Ty** (each fresh sample): marc writes :data:`MESSAGE` (48 bytes: uint64 k,
  float64 t, y, theta_d, omega_d, alpha_d, little-endian), the program answers
  :data:`ANSWER` (8 bytes: float64 u, the total torque [N m]); u is held between samples;
* **bye**: marc closes the program's stdin and waits for it to exit (status 0).

A failure (no answer within ``timeout``, a short read, a non-finite torque, a program that
dies or answers a bad hello) kills the program and stops the run with a
:class:`~marc.control.interface.ControllerError` naming the tick, the time and the cause, plus the
last line the program wrote to stderr. The program dies with marc (``PR_SET_PDEATHSIG`` on
Linux, :mod:`marc.system.process`; elsewhere it reads end of file on stdin), runs in its own
process group (a terminal's Ctrl-C goes to marc, which ends it) and writes its stderr into
a file: ``<run folder>/<controller>.stderr`` when the run has a folder, a temporary file
otherwise.

The program starts on the CPU marc's thread runs on, and only there (its affinity): in
lockstep the two never compute at the same time, and waking a process that sleeps on
another core costs far more than on the same core on a virtual machine (both measured in
docs/reports/performance.md). A program that wants more cores sets its own affinity.
"""

from __future__ import annotations

import errno
import json
import math
import os
import select
import signal
import struct
import subprocess
import tempfile
import time
from pathlib import Path
from typing import IO

from marc.control.interface import Context, ControllerError, Observation
from marc.registry.entries import Program, ProgramError
from marc.system.process import child_setup, current_cpu

__all__ = ["PROTOCOL", "MESSAGE", "ANSWER", "Program", "ProgramError", "ExternalController"]

PROTOCOL = "marc-sil/1"
"""The protocol's name, in both hellos."""

MESSAGE = struct.Struct("<Q5d")
"""marc -> program every Ty: k, t [s], y [rad], theta_d [rad], omega_d [rad/s],
alpha_d [rad/s^2] (48 bytes)."""

ANSWER = struct.Struct("<d")
"""program -> marc every Ty: u, the total torque command [N m] (8 bytes)."""

MAX_HELLO = 1 << 16
"""Longest hello line the program may answer [bytes]."""

STDERR_TAIL = 4096
"""Bytes at the end of the program's stderr searched for its last line (failures)."""

STDERR_KEEP = 1 << 20
"""Most bytes of the program's stderr kept [bytes]: when its file grows beyond twice this
(checked every :data:`STDERR_CHECK` samples and when the program ends), the earlier part is
dropped and the last ``STDERR_KEEP`` bytes are kept, after a line that says so."""

STDERR_CHECK = 1024
"""Samples between two checks of the stderr file's size (a power of 2)."""


def _where(k: int, Tu: float) -> str:
    return f"t = {k * Tu:.4f} s (tick {k})"


def _pending(fd: int) -> int:
    """Bytes waiting unread on ``fd``, read without blocking (a child of the program may
    still hold the pipe open)."""
    os.set_blocking(fd, False)
    count = 0
    try:
        while chunk := os.read(fd, 1 << 16):
            count += len(chunk)
    except BlockingIOError:
        pass
    return count


def _start_failure(path: str, exc: BaseException) -> str:
    """Why ``path`` could not be executed: a missing ``#!`` interpreter, a file the kernel
    cannot run, or the system's own words."""
    if isinstance(exc, OSError) and exc.errno in (errno.ENOENT, errno.ENOEXEC, errno.EACCES):
        try:
            with open(path, "rb") as f:
                first = f.readline(256)
        except OSError:
            first = None
        if first is not None and first.startswith(b"#!"):
            words = first[2:].split()
            interpreter = words[0].decode("utf-8", "replace") if words else ""
            if exc.errno == errno.ENOENT:
                return (f"its interpreter {interpreter or '(none)'} does not exist: its first "
                        f"line is {first.rstrip()[:80]!r}")
            return (f"its interpreter {interpreter or '(none)'} cannot be run "
                    f"({os.strerror(exc.errno)})")
        if first is not None and exc.errno == errno.ENOEXEC:
            return ("not a program the system can run: no #! line and not a binary of this "
                    "machine")
    return " ".join(str(exc).split())


def _status(code: int) -> str:
    """How a process ended, from its return code."""
    if code < 0:
        try:
            return f"was killed by signal {-code} ({signal.Signals(-code).name})"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with status {code}"


class ExternalController:
    """A program that computes the torque, in lockstep over its stdin and stdout.

    Parameters
    ----------
    program : Program
        The resolved command.
    timeout : float
        Longest wait for each answer: the hello's, each tick's, and the exit at the end [s].
    stderr_name : str
        File name of the program's stderr in the run's folder (``context.folder``), where
        it is appended to; without a folder a temporary file (read only for the failure
        messages).

    Attributes
    ----------
    name : str
        The name the program gave in its hello ("" before the first ``reset``).
    """

    def __init__(self, program: Program, timeout: float = 1.0,
                 stderr_name: str = "program.stderr") -> None:
        self.program = program
        self.timeout = timeout
        self.stderr_name = stderr_name
        self.stderr: Path | None = None
        self.name = ""
        self._proc: subprocess.Popen | None = None
        self._err: IO[bytes] | None = None
        self._u = 0.0                                  # the torque held between samples
        self._k = 0                                    # the tick of the last message
        self._Tu = 0.0
        self._stderr_tail = ""
        self._w = self._r = -1                         # the pipes' file descriptors
        self._readable = None                          # poll() of the program's stdout
        self._ms = timeout * 1e3
        self._pack, self._unpack = MESSAGE.pack, ANSWER.unpack
        self._affinity: set[int] | None = None          # marc's own, while it is pinned
        self._check = STDERR_CHECK - 1

    # -- the run ---------------------------------------------------------------------

    def _pin(self) -> int | None:
        """The CPU marc runs on now, for the program; marc's thread stays on it too until
        the program ends (the two alternate in lockstep, and a wake-up across cores costs
        tens of microseconds on this kind of VM). None where affinities cannot be set."""
        cpu = current_cpu()
        if cpu is None or not hasattr(os, "sched_setaffinity"):
            return None
        try:
            affinity = os.sched_getaffinity(0)
            os.sched_setaffinity(0, {cpu})
        except OSError:
            return cpu
        self._affinity = affinity
        return cpu

    def reset(self, context: Context) -> None:
        """Start the program and exchange the hellos.

        Parameters
        ----------
        context : Context
            Periods, nominal model, torque limit, seed and trajectory of the run; sent in
            the hello.

        Raises
        ------
        marc.control.interface.ControllerError
            If the program cannot start or its hello is bad (it is killed).
        """
        self._stop()                                   # a run that was not closed
        self._Tu, self._k, self._u = context.Tu, 0, 0.0
        self.stderr = (Path(context.folder) / self.stderr_name if context.folder is not None
                       else None)
        self._err = (open(self.stderr, "ab+") if self.stderr is not None
                     else tempfile.TemporaryFile("ab+"))      # appended: it can be cut
        self._bound_stderr()
        try:
            self._proc = subprocess.Popen(
                self.program.argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                stderr=self._err, cwd=self.program.cwd, bufsize=0, close_fds=True,
                process_group=0, preexec_fn=child_setup(self._pin()))
        except (OSError, subprocess.SubprocessError) as exc:
            self._stop()
            raise self._error(0, f"cannot start {self.program.argv[0]} "
                                 f"({_start_failure(self.program.argv[0], exc)})") from None
        self._w = self._proc.stdin.fileno()
        self._r = self._proc.stdout.fileno()
        os.set_blocking(self._w, False)               # a full pipe is a timeout, not a hang
        self._readable = select.poll()
        self._readable.register(self._r, select.POLLIN)
        self._hello(context)

    def update(self, obs: Observation) -> float:
        """The program's torque for a fresh sample; the held torque otherwise.

        Parameters
        ----------
        obs : Observation
            This tick's sample and reference.

        Returns
        -------
        float
            Torque command [N m].

        Raises
        ------
        marc.control.interface.ControllerError
            No answer within ``timeout``, a short read, a non-finite torque or a program
            that died (it is killed).
        """
        if obs.fresh:
            k = self._k = obs.k
            if not k & self._check:
                self._bound_stderr()
            message = self._pack(k, obs.t, obs.y, obs.theta_d, obs.omega_d, obs.alpha_d)
            try:
                os.write(self._w, message)
            except BlockingIOError:
                self._write_slow(k, message)
            except BrokenPipeError:
                raise self._died(k, "before reading its message", pipe="stdin") from None
            if not self._readable.poll(self._ms):
                raise self._fail(k, f"no answer within {self.timeout:g} s{self._stdin_closed()}")
            data = os.read(self._r, 8)
            if len(data) != 8:
                data = self._read_rest(k, data)
            u = self._unpack(data)[0]
            if not math.isfinite(u):
                raise self._fail(k, f"the program answered u = {u!r}, not a finite torque")
            self._u = u
        return self._u

    def close(self) -> None:
        """Bye: close the program's stdin and wait for it to exit.

        Raises
        ------
        marc.control.interface.ControllerError
            If it does not exit within ``timeout`` (it is killed) or exits with a status
            other than 0.
        """
        proc = self._proc
        if proc is None:
            return
        proc.stdin.close()
        code, extra = self._wait_exit(proc)
        if code is None:
            blocked = (f" (it was still writing: {extra} bytes beyond its answers so far, "
                       f"each answer is 8 bytes)" if extra else "")
            raise self._fail(self._k, f"after the last message the program did not exit "
                                      f"within {self.timeout:g} s of marc closing its stdin"
                                      f"{blocked}")
        if code != 0:
            raise self._fail(self._k, f"after the last message the program {_status(code)}")
        extra += _pending(proc.stdout.fileno())
        if extra:
            raise self._fail(self._k, f"the program wrote {extra} bytes beyond its answers "
                                      f"(each answer is 8 bytes: one float64)")
        self._stop()

    def _wait_exit(self, proc: subprocess.Popen) -> tuple[int | None, int]:
        """Wait up to ``timeout`` for the program to exit, reading what it still writes (a
        program blocked writing bytes nobody reads would never exit): its status (None if
        it did not exit) and the bytes it wrote."""
        deadline = time.monotonic() + self.timeout
        fd, extra = proc.stdout.fileno(), 0
        os.set_blocking(fd, False)
        poller = select.poll()
        poller.register(fd, select.POLLIN)
        while (code := proc.poll()) is None:
            left = deadline - time.monotonic()
            if left <= 0:
                return None, extra
            if poller.poll(min(left, 0.05) * 1e3):
                try:
                    chunk = os.read(fd, 1 << 16)
                except BlockingIOError:
                    continue
                if not chunk:                       # it closed its stdout: only the exit
                    try:
                        return proc.wait(max(0.0, deadline - time.monotonic())), extra
                    except subprocess.TimeoutExpired:
                        return None, extra
                extra += len(chunk)
        return code, extra

    # -- the hello -------------------------------------------------------------------

    def _hello(self, context: Context) -> None:
        n, tr = context.nominal, context.trajectory
        hello = {"protocol": PROTOCOL, "Tu": context.Tu, "Ty": context.Ty, "Tr": context.Tr,
                 "T_rls": context.T_rls, "nominal": {"J": n.J, "D": n.D, "U": n.U},
                 "torque_limit": context.torque_limit, "seed": context.seed}
        if tr is not None:
            hello["trajectory"] = tr.describe()
        line = (json.dumps(hello, allow_nan=False) + "\n").encode()
        deadline = time.monotonic() + self.timeout
        while line:
            try:
                line = line[os.write(self._w, line):]
            except BlockingIOError:
                self._wait(self._w, select.POLLOUT, deadline, 0, "reading the hello")
            except BrokenPipeError:
                raise self._died(0, "before reading the hello", "bad hello: ",
                                 pipe="stdin") from None
        got = b""
        while not got.endswith(b"\n"):
            self._wait(self._r, select.POLLIN, deadline, 0, "answering the hello",
                       "bad hello: ")
            chunk = os.read(self._r, MAX_HELLO)
            if not chunk:
                raise self._died(0, f"after {len(got)} bytes of its hello", "bad hello: ")
            got += chunk
            if len(got) > MAX_HELLO or b"\n" in got[:-1]:
                raise self._fail(0, "bad hello: " + (
                    f"longer than {MAX_HELLO} bytes" if len(got) > MAX_HELLO else
                    "bytes after the hello's line (answer only after each message)"))
        try:
            answer = json.loads(got)
        except ValueError:
            raise self._fail(0, f"bad hello: {got[:80]!r} is not one line of JSON") from None
        if not isinstance(answer, dict) or answer.get("protocol") != PROTOCOL:
            raise self._fail(0, f"bad hello: {got[:80]!r} does not say \"protocol\": "
                                f"\"{PROTOCOL}\"")
        if not isinstance(answer.get("name"), str):
            raise self._fail(0, f"bad hello: {got[:80]!r} has no \"name\" string")
        self.name = answer["name"]

    # -- the slow and the failing paths ----------------------------------------------

    def _wait(self, fd: int, event: int, deadline: float, k: int, doing: str,
              prefix: str = "") -> None:
        """Wait for ``fd`` to be ready until ``deadline``, or fail (the program is killed)."""
        poller = select.poll()
        poller.register(fd, event)
        left = deadline - time.monotonic()
        if left <= 0 or not poller.poll(left * 1e3):
            raise self._fail(k, f"{prefix}no answer within {self.timeout:g} s (the program "
                                f"was not {doing})")

    def _write_slow(self, k: int, data: bytes) -> None:
        """Write a message into a full pipe (the program stopped reading)."""
        self._wait(self._w, select.POLLOUT, time.monotonic() + self.timeout, k,
                   "reading its messages")
        try:
            os.write(self._w, data)
        except BrokenPipeError:
            raise self._died(k, "before reading its message", pipe="stdin") from None

    def _read_rest(self, k: int, data: bytes) -> bytes:
        """The rest of a torque that came in pieces, or fail at end of file."""
        if not data:
            raise self._died(k, "instead of answering")
        deadline = time.monotonic() + self.timeout
        while len(data) < 8:
            self._wait(self._r, select.POLLIN, deadline, k, "answering",
                       f"short read ({len(data)} of 8 bytes): ")
            chunk = os.read(self._r, 8 - len(data))
            if not chunk:
                raise self._died(k, f"after {len(data)} of the 8 bytes of its answer",
                                 "short read: ")
            data += chunk
        return data

    def _stdin_closed(self) -> str:
        """`` (it closed its stdin)`` if the program closed the pipe marc writes, else ""."""
        poller = select.poll()
        poller.register(self._w, select.POLLOUT)
        events = poller.poll(0)
        return " (it closed its stdin)" if events and events[0][1] & select.POLLERR else ""

    def _died(self, k: int, when: str, prefix: str = "", pipe: str = "stdout") -> Exception:
        """The error of a program that closed its end of a pipe (``pipe``: its stdin, which
        marc writes, or its stdout, which marc reads): it ended, or only closed that pipe
        (then it is killed)."""
        try:
            code = self._proc.wait(self.timeout)
            what = f"the program {_status(code)} {when}"
        except subprocess.TimeoutExpired:
            what = f"the program closed its {pipe} {when}"
        return self._fail(k, prefix + what)

    def _fail(self, k: int, cause: str) -> Exception:
        """Kill the program; the one-line error naming the tick, the cause and its stderr."""
        self._stop()
        return self._error(k, cause)

    def _error(self, k: int, cause: str) -> Exception:
        tail = self._stderr_tail
        return ControllerError(f"{_where(k, self._Tu)}: {cause}"
                               + (f"; its stderr ends: {tail!r}" if tail else ""))

    def _stop(self) -> None:
        """Kill the program (if it runs) and close the pipes and the stderr file."""
        proc, self._proc = self._proc, None
        if proc is not None:
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            try:                                    # children it left in its process group
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            for pipe in (proc.stdin, proc.stdout):
                pipe.close()
        if self._affinity is not None:                 # marc may use every CPU again
            os.sched_setaffinity(0, self._affinity)
            self._affinity = None
        self._bound_stderr()
        self._stderr_tail = self._tail()
        if self._err is not None:
            self._err.close()
            self._err = None

    def _bound_stderr(self) -> None:
        """Keep the stderr file at most about 2 :data:`STDERR_KEEP` bytes: beyond, cut it to
        its last ``STDERR_KEEP`` bytes after one line saying how much went (the program
        appends, so its next line lands after them)."""
        if self._err is None:
            return
        fd = self._err.fileno()
        try:
            size = os.fstat(fd).st_size
            if size <= 2 * STDERR_KEEP:
                return
            last = os.pread(fd, STDERR_KEEP, size - STDERR_KEEP)
            cut = last.find(b"\n") + 1                 # from a line's start, if there is one
            kept = last[cut:] if 0 < cut < len(last) else last
            note = (f"[marc: {size - len(kept)} earlier bytes of this program's stderr were "
                    f"dropped; its last {len(kept)} bytes follow]\n").encode()
            os.ftruncate(fd, 0)
            os.write(fd, note + kept)
        except OSError:                                # a full disk: the run says so later
            pass

    def _tail(self) -> str:
        """The last line the program wrote to stderr, at most 200 characters."""
        if self._err is None:
            return ""
        fd = self._err.fileno()
        size = os.fstat(fd).st_size
        text = os.pread(fd, STDERR_TAIL, max(0, size - STDERR_TAIL)).decode("utf-8", "replace")
        lines = [line.strip() for line in text.splitlines() if line.strip()]
        last = lines[-1] if lines else ""
        return last if len(last) <= 200 else last[:197] + "..."
