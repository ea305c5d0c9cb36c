"""The ``timeout`` of a controller of your own (``kind: python``): a watchdog thread, not
SIGALRM (Dask runs its tasks in threads), that watches the loop's progress.

The loop costs nothing more: the watchdog reads the tick the loop is at (``obs.k``) every
quarter of the timeout. When ``reset()``, one tick (its ``estimate()``, ``frame()`` and
``update()``) or ``close()`` has not returned within the timeout, it

1. interrupts the thread that runs the loop with :class:`Stalled` (in the main thread by a
   signal, SIGUSR2, whose handler marc holds while such a controller runs, which also ends
   a blocking call such as ``time.sleep``; elsewhere an asynchronous exception, which stops
   Python code but not a blocking call); the loop stops, and the controller's run fails with
   one line (:attr:`Watchdog.message`) naming the time, the tick and the call;
2. if the thread still has not moved after a second timeout (a C call that holds on),
   ends the process when it runs supervised (:mod:`marc.system.supervise`: a sweep point's
   child or a command's), telling the supervisor the same line.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from typing import Callable

from marc.system import supervise

__all__ = ["Watchdog", "Stalled", "UNWATCHED"]

_SIGNAL = signal.SIGUSR2 if hasattr(signal, "SIGUSR2") else None
"""The signal that ends a blocking call of the main thread."""


class Stalled(BaseException):
    """Raised into the loop's thread by the watchdog (a BaseException, so that a
    controller's ``except Exception`` does not swallow it)."""


def _raise_stalled(signum: int, frame: object) -> None:
    raise Stalled()


class Watchdog:
    """Watch one controller's run for a call that does not return.

    Parameters
    ----------
    timeout : float
        Longest ``reset()``, tick or ``close()`` [s].
    Tu : float
        Control period [s], for the message.
    loop_code : callable
        ``loop_code()`` -> the code object of the loop's tick function: the frame the loop
        calls the controller from, to name the call that hangs.

    Attributes
    ----------
    message : str
        The one-line failure once it fired ("" before).
    """

    def __init__(self, timeout: float, Tu: float, loop_code: Callable[[], object]) -> None:
        self.timeout, self.Tu, self._loop_code = timeout, Tu, loop_code
        self.message = ""
        self._phase = "reset()"
        self._obs: object | None = None
        self._target = threading.get_ident()
        self._main = threading.current_thread() is threading.main_thread()
        self._stop = threading.Event()
        self._previous = None
        self._thread = threading.Thread(target=self._watch, name="marc-watchdog", daemon=True)

    def start(self) -> Watchdog:
        """Start watching (``reset()`` first).

        Returns
        -------
        Watchdog
            Itself.
        """
        if self._main and _SIGNAL is not None:
            self._previous = signal.signal(_SIGNAL, _raise_stalled)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop watching (again: nothing)."""
        if not self._stop.is_set():
            self._stop.set()
            self._thread.join()
        if self._previous is not None:
            signal.signal(_SIGNAL, self._previous)
            self._previous = None

    def follow(self, phase: str, obs: object | None = None) -> None:
        """Watch ``phase`` ("reset()", "the loop", "close()"), the loop through ``obs.k``."""
        self._phase, self._obs = phase, obs

    def _progress(self) -> tuple:
        obs = self._obs
        return (self._phase, getattr(obs, "k", None) if obs is not None else None)

    def _watch(self) -> None:
        poll = min(self.timeout / 4, 0.25)
        last, since, fired = self._progress(), time.monotonic(), 0.0
        while not self._stop.wait(poll):
            now, seen = time.monotonic(), self._progress()
            if seen != last:
                last, since = seen, now
                continue
            if not self.message and now - since > self.timeout:
                self.message = self._describe(seen)
                fired = now
                self._interrupt()
            elif self.message and now - fired > self.timeout:
                supervise.fail(f"{self.message}; it did not stop when interrupted, so its "
                               f"process was ended")
                if supervise.supervised():
                    os._exit(1)
                return

    def _describe(self, seen: tuple) -> str:
        phase, k = seen
        if phase != "the loop":
            k = 0 if phase == "reset()" else k
            call = phase
        else:
            call = self._hanging_call() or "its tick"
        k = k or 0
        return (f"t = {k * self.Tu:.4f} s (tick {k}): {call} did not return within "
                f"{self.timeout:g} s (the controller's timeout)")

    def _hanging_call(self) -> str:
        """The controller's method the loop waits for (the frame below the loop's)."""
        frame = sys._current_frames().get(self._target)
        code = self._loop_code()
        while frame is not None:
            if frame.f_back is not None and frame.f_back.f_code is code:
                return f"{frame.f_code.co_name}()"
            frame = frame.f_back
        return ""

    def _interrupt(self) -> None:
        """Stalled in the loop's thread: by a signal in the main thread (it also ends a
        blocking call), else as an asynchronous exception (at its next bytecode)."""
        if self._main and _SIGNAL is not None:
            signal.pthread_kill(self._target, _SIGNAL)
        else:
            ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(self._target),
                                                       ctypes.py_object(Stalled))


class _Unwatched:
    """The watchdog of a controller without a timeout: nothing."""

    message = ""

    def follow(self, phase: str, obs: object | None = None) -> None:
        """Nothing."""

    def stop(self) -> None:
        """Nothing."""


UNWATCHED = _Unwatched()
"""What :func:`marc.sim.scheduler.simulate` uses without a timeout."""
