"""``python -m marc`` and the ``marc`` command: :func:`marc.cli.main.main`, after the modules it
needs have loaded (a second or so); a Ctrl-C while they load ends with one line and exit
130 instead of an import traceback.

A command that runs a user's code (:data:`SUPERVISED`) runs in a child process that this
one supervises (:func:`marc.system.supervise.supervise`): what the user's code does to its
process (``os._exit``, a thread that never ends, a fork) ends there and is reported here.
"""

import os
import signal
import sys

SUPERVISED = frozenset({"run", "check", "compare", "sweep", "frf", "certify", "calibrate",
                        "budget"})
"""The commands that run a user's controllers (``kind: python`` or ``kind: external``)."""


def main() -> int:
    """Run the command, supervised if it runs a user's code.

    Returns
    -------
    int
        The exit status of :func:`marc.cli.main.main`.
    """
    command = next((a for a in sys.argv[1:] if not a.startswith("-")), None)
    if command in SUPERVISED:
        from marc.system.supervise import supervise
        return supervise(_main, f"marc {command}")
    return _main()


def _main() -> int:
    """Load :mod:`marc.cli.main` with Ctrl-C ending quietly, then run it."""
    def interrupted(signum: int, frame: object) -> None:
        os.write(2, b"marc: interrupted\n")
        from marc.system.supervise import finish
        finish(130)

    previous = signal.signal(signal.SIGINT, interrupted)
    from marc.cli.main import main as cli_main
    from marc.system.interrupt import keep_interrupts
    keep_interrupts()                  # a Ctrl-C inside a finalizer is not dropped
    signal.signal(signal.SIGINT, previous)
    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
