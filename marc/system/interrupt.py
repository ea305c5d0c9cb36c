"""A Ctrl-C that Python would drop: one that lands while a finalizer or a weakref callback
runs (the garbage collector runs them between any two bytecodes) is printed by Python as
"Exception ignored in ..." with a traceback, and the program goes on as if it never came.
:func:`keep_interrupts` has such a KeyboardInterrupt raised again, a moment later, where the
program can catch it, and prints nothing."""

from __future__ import annotations

import signal
import sys

__all__ = ["keep_interrupts"]

AGAIN_S = 0.001
"""Delay before a dropped Ctrl-C is raised again [s]: the callback has returned by then."""


def _again(signum: int, frame: object) -> None:
    """SIGALRM's handler: the dropped Ctrl-C, to SIGINT's handler of now."""
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        handler(signal.SIGINT, frame)
    elif handler == signal.SIG_DFL:
        raise KeyboardInterrupt


def keep_interrupts() -> None:
    """Install the ``sys.unraisablehook`` that keeps a dropped KeyboardInterrupt.

    The hook arms a one-shot timer (SIGALRM, :data:`AGAIN_S`) whose handler calls SIGINT's
    handler of that moment, in the main thread at a bytecode after the callback: a program
    that ignores a second Ctrl-C by then ignores this one too. Every other unraisable
    exception goes to the hook that was there before.
    """
    previous = sys.unraisablehook

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            signal.signal(signal.SIGALRM, _again)
            signal.setitimer(signal.ITIMER_REAL, AGAIN_S)
        else:
            previous(unraisable)

    sys.unraisablehook = hook
