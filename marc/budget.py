"""``python -m marc.budget``: the ``marc budget`` command under its first name."""

import sys

from marc.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["budget", *sys.argv[1:]]))
