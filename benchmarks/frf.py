"""Benchmark: wall time of one controller's frequency-response measurement.

``python benchmarks/frf.py [SCENARIO] [--controller NAME] [--plant bench|ideal]`` times
:func:`marc.studies.frf_study.frf_study` for one controller at theta0 = 0 on one plant,
1-200 Hz at 20 lines per decade (48 lines, 10 s period, one discarded and two averaged),
as ``marc frf`` runs it: the plant-input and the reference test each at two amplitudes,
and on the bench the dense test about the coupling mode. Target (issue 22): under 60 s
on this project's machine.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from marc.config import load
from marc.studies.frf import FrfOptions
from marc.studies.frf_study import frf_study

TARGET_S = 60.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", type=Path, nargs="?",
                   default=Path(__file__).resolve().parent.parent / "scenarios/paper_hardware.yaml")
    p.add_argument("--controller", default="PID")
    p.add_argument("--plant", choices=("bench", "ideal"), default="bench")
    args = p.parse_args()
    scenario = load(args.scenario)
    t0 = time.perf_counter()
    frf_study(scenario, FrfOptions(plants=(args.plant,), angles_deg=(0.0,)), [args.controller])
    wall = time.perf_counter() - t0
    print(f"frf of {args.controller} on the {args.plant} of {scenario.name}, 1-200 Hz at 20 "
          f"per decade: {wall:.1f} s (target < {TARGET_S:g} s: "
          f"{'met' if wall < TARGET_S else 'MISSED'})")


if __name__ == "__main__":
    main()
