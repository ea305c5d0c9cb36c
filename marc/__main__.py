"""``python -m marc`` and the ``marc`` command: :func:`marc.cli.main.main`, after the modules it
needs have loaded (a second or so); a Ctrl-C while they load ends with one line and exit
130 instead of an import traceback."""

import os
import signal
import sys


def main() -> int:
    """Load :mod:`marc.cli.main` with Ctrl-C ending quietly, then run it.

    Returns
    -------
    int
        The exit status of :func:`marc.cli.main.main`.
    """
    def interrupted(signum: int, frame: object) -> None:
        os.write(2, b"marc: interrupted\n")
        os._exit(130)

    previous = signal.signal(signal.SIGINT, interrupted)
    from marc.cli.main import main as cli_main
    signal.signal(signal.SIGINT, previous)
    return cli_main()


if __name__ == "__main__":
    sys.exit(main())
