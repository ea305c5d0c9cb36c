"""``python -m marc.bench``: the repository's benchmark, ``benchmarks/loop.py``.

The benchmark times marc against a bare MuJoCo loop and reads the repository's scenarios
and examples, so it lives beside the package in the repository, not in it. Run from the
repository's top folder (``python -m`` puts it first on the path), this module finds it
there and runs it with the same arguments (``--help`` lists them): the cost per tick, then
``marc run`` end to end with the log's kB per simulated second.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "loop.py"
"""Where the benchmark is when marc is imported from a checkout of its repository."""


def main() -> int:
    """Run :data:`SCRIPT` as ``__main__``; exit 2 with one line when it is not there.

    Returns
    -------
    int
        The benchmark's exit status (2 without the script).
    """
    if not SCRIPT.is_file():
        print(f"marc: error: the benchmark is benchmarks/loop.py of marc's repository, not "
              f"of the installed package ({SCRIPT} does not exist): run "
              f"'python -m marc.bench' in the repository's top folder", file=sys.stderr)
        return 2
    sys.argv[0] = str(SCRIPT)
    try:
        runpy.run_path(str(SCRIPT), run_name="__main__")
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
