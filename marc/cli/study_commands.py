"""``marc calibrate`` and ``marc budget``: studies of many runs of one scenario.

``python -m marc.calibration`` and ``python -m marc.budget`` run the same commands under
their first names.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import sys
from pathlib import Path
from typing import Sequence

from marc.cli.common import EXIT_FAILED, EXIT_OK, EXIT_USAGE

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the two commands to the ``marc`` program.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The program's subparsers.
    """
    p_cal = sub.add_parser("calibrate", help="fit a scenario's free parameters to the paper's "
                                             "Table 3 (a calibration, not a prediction)",
                           description="Fit a scenario's four free parameters (true J and U, "
                                       "the Coulomb friction with the breakaway in its ratio, "
                                       "the move time), starting from the file's values, to "
                                       "the paper's Table 3 with scipy.optimize.least_squares; "
                                       "print the fit, the sensitivities and what Table 3 "
                                       "cannot identify, and write DIR/calibration.json.")
    p_cal.add_argument("scenario", type=Path,
                       help="scenario YAML (scenarios/paper_hardware.yaml)")
    p_cal.add_argument("--out", type=Path, default=Path("runs/calibration"), metavar="DIR",
                       help="folder for calibration.json (default: runs/calibration)")
    p_cal.add_argument("--evaluations", type=int, default=120, metavar="N",
                       help="most scenario runs of the optimizer (default 120)")
    p_cal.set_defaults(func=_cmd_calibrate)

    p_bud = sub.add_parser("budget", help="error budget: each bench effect alone",
                           description="Run the scenario's plant with every non-ideal effect "
                                       "off, each effect alone and all together; print each "
                                       "effect's share of the RMSD and of the reversal peak; "
                                       "write DIR/budget.json, budget.png and budget.svg.")
    p_bud.add_argument("scenario", type=Path,
                       help="scenario YAML (scenarios/paper_hardware.yaml)")
    p_bud.add_argument("--out", type=Path, default=Path("runs/budget"), metavar="DIR",
                       help="folder for budget.json, budget.png, budget.svg (default: "
                            "runs/budget)")
    p_bud.add_argument("--controllers", nargs="+", default=["PID", "I-adaptive"],
                       metavar="NAME", help="controllers to run (default: PID I-adaptive)")
    p_bud.set_defaults(func=_cmd_budget)


def _writable(folder: Path, files: Sequence[str]) -> None:
    """Make ``folder``, before anything runs (OSError naming it if it cannot be made or
    written, or naming one of ``files`` that is a folder there)."""
    folder.mkdir(parents=True, exist_ok=True)
    if not os.access(folder, os.W_OK):
        raise PermissionError(errno.EACCES, "Permission denied", str(folder))
    from marc.system.files import refuse_folder
    for name in files:
        refuse_folder(folder / name, "another --out")


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from marc.studies.calibration import calibrate, format_report
    from marc.system.files import write_json_atomic
    if args.evaluations < 1:
        print(f"marc: error: --evaluations: {args.evaluations} must be at least 1",
              file=sys.stderr)
        return EXIT_USAGE
    _writable(args.out, ["calibration.json"])

    def progress(i: int, cost: float) -> None:
        if sys.stderr.isatty():
            print(f"\rrun {i} (at most {args.evaluations}): cost {cost:.3g}   ", end="",
                  file=sys.stderr, flush=True)
        elif i % 10 == 0:                             # a log: a line every 10 runs
            print(f"run {i} (at most {args.evaluations}): cost {cost:.3g}", file=sys.stderr,
                  flush=True)

    result = calibrate(args.scenario, evaluations=args.evaluations, progress=progress)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    print(format_report(result))
    write_json_atomic(args.out / "calibration.json", result)
    print(f"wrote {args.out / 'calibration.json'}")
    unmeasured = [k for k, n in result["numbers"].items() if not math.isfinite(n["fitted"])]
    if unmeasured:
        print(f"marc: error: {', '.join(unmeasured)}: not measured at the fit (a Table 3 "
              f"controller failed; marc run the scenario to see why)", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _cmd_budget(args: argparse.Namespace) -> int:
    from marc.config import load
    from marc.studies.budget import budget, failed_cases, format_budget, plot_budget
    from marc.system.files import write_json_atomic
    _writable(args.out, ["budget.json", "budget.png", "budget.svg"])
    scenario = load(args.scenario)
    result = budget(scenario, args.controllers, progress=lambda name: print(
        f"running: {name}", file=sys.stderr) if sys.stderr.isatty() else None)
    print(format_budget(result))
    for line in failed_cases(result):
        print(f"FAILED {line}")
    write_json_atomic(args.out / "budget.json", result)
    paths = plot_budget(result, args.out)
    print(f"wrote {args.out / 'budget.json'}, " + ", ".join(map(str, paths)))
    return EXIT_FAILED if failed_cases(result) else EXIT_OK
