"""``python -m marc.calibration``: the ``marc calibrate`` command under its first name."""

import sys

from marc.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["calibrate", *sys.argv[1:]]))
