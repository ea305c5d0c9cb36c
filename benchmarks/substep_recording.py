"""What substep recording costs end to end (issue 20, "what each point costs end to end"):
``marc run`` and a sweep's or study's point with the substeps recorded in one C call (a
``mj_step(m, d, substeps)`` and the history of the substep sensor, :class:`marc.sim.bench.
BenchPlant`) and one Python ``mj_step`` per substep (the way before it, kept as the plant's
fallback), against the loop without sinks and without recording.

In one process, on the same compiled bench, per controller and in turns: the loop, then for
each way of recording the loop recording, ``marc run`` into a folder (metrics and MCAP log)
and the run without a folder (a point: the metrics, no log); each the best of ``--repeat``
runs of ``--ticks`` ticks, timed by the loop's own ``wall_s``. A second table gives what
recording adds to the loop alone. ``--cpu-time`` times the loop by this thread's CPU time
instead of the wall clock: on a shared machine the time the process waits for a core then
does not count, which steadies the ratios (what it still counts: the caches it shares).

Usage::

    python benchmarks/substep_recording.py                      # the default bench
    python benchmarks/substep_recording.py --plant scenarios/paper_hardware.yaml --cpu-time
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
import types
from pathlib import Path
from typing import Sequence

from marc.config import from_dict
from marc.runs.build import build_run, context_for
from marc.runs.runner import run
from marc.sim import scheduler
from marc.sim.description import describe_plant
from marc.sim.plant import BenchPlant
from marc.sim.trajectory import SCurve

CONTROLLERS = (
    {"name": "PID", "kind": "pid"},
    {"name": "I", "kind": "marc", "algorithm": 1},
    {"name": "II", "kind": "marc", "algorithm": 2},
    {"name": "I-adaptive", "kind": "marc", "algorithm": 1, "adaptive": True},
    {"name": "II-adaptive", "kind": "marc", "algorithm": 2, "adaptive": True},
)
"""The built-in controllers, as the loop benchmark times them."""


def _loop(scenario, plant, ticks: int, record: bool = False) -> float:
    """Seconds a tick of the loop without sinks, recording the substeps or not."""
    built = build_run(scenario, plant_for=lambda *args: plant)
    stats = scheduler.simulate(plant, built.controllers[0].controller,
                               SCurve.from_config(scenario.trajectory), scenario.rates, ticks,
                               context=context_for(scenario, plant.u_max),
                               record_substeps=record)
    return stats.wall_s / ticks


def costs(scenario, ticks: int, repeat: int) -> dict[str, float]:
    """Best seconds a tick of the loop and, per way of recording, of marc run and a point.

    Parameters
    ----------
    scenario : marc.config.Scenario
        One controller, bench plant; run for ``ticks``.
    ticks : int
        Ticks per run.
    repeat : int
        Turns; the fastest of each entry counts.

    Returns
    -------
    dict
        ``loop``, and per way (``C``, ``Python``) ``loop W`` (the loop recording), ``run W``
        and ``point W`` -> s a tick.
    """
    Tu = scenario.timing.Tu
    fast = BenchPlant(describe_plant(scenario.plant, Tu), Tu, scenario.seed)
    slow = BenchPlant(describe_plant(scenario.plant, Tu), Tu, scenario.seed)
    slow._recorded = None                       # one Python mj_step per substep
    best = dict.fromkeys(("loop", "loop C", "run C", "point C", "loop Python", "run Python",
                          "point Python"), float("inf"))
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeat):
            best["loop"] = min(best["loop"], _loop(scenario, fast, ticks))
            for way, plant in (("C", fast), ("Python", slow)):
                best[f"loop {way}"] = min(best[f"loop {way}"], _loop(scenario, plant, ticks, True))
                built = build_run(scenario, plant_for=lambda *args: plant)
                wall = run(built, Path(tmp) / f"{way}{i}").wall_s / ticks
                best[f"run {way}"] = min(best[f"run {way}"], wall)
                built = build_run(scenario, plant_for=lambda *args: plant)
                best[f"point {way}"] = min(best[f"point {way}"], run(built).wall_s / ticks)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    """Print a table row per controller; see the module docstring.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments.

    Returns
    -------
    int
        Exit status: 0; 2 for bad arguments or a --plant scenario that is not valid.
    """
    parser = argparse.ArgumentParser(prog="python benchmarks/substep_recording.py",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--plant", type=Path, metavar="SCENARIO",
                        help="the plant section of this scenario (as a bench) instead of the "
                             "default bench")
    parser.add_argument("--ticks", type=int, default=2500, help="ticks per timed run")
    parser.add_argument("--repeat", type=int, default=15, help="turns; the fastest counts")
    parser.add_argument("--cpu-time", action="store_true",
                        help="time the loop by this thread's CPU time, not the wall clock")
    args = parser.parse_args(argv)
    if args.ticks < 1 or args.repeat < 1:
        print(f"marc: error: --ticks {args.ticks} and --repeat {args.repeat} must be at least 1",
              file=sys.stderr)
        return 2
    base = from_dict({"name": "bench", "controllers": list(CONTROLLERS)})
    what = "the default bench"
    if args.plant is not None:
        from marc.config import ScenarioError, load
        try:
            plant = load(args.plant).plant
        except ScenarioError as exc:
            print(f"marc: error: {exc}", file=sys.stderr)
            return 2
        base = dataclasses.replace(base, plant=dataclasses.replace(plant, kind="bench"))
        what = f"the plant of {args.plant}"
    if args.cpu_time:                           # the loop's wall_s becomes CPU time
        scheduler.time = types.SimpleNamespace(perf_counter=time.thread_time)
    clock = "this thread's CPU time" if args.cpu_time else "wall clock"
    print(f"{what}, {base.plant.substeps} substeps: us a tick ({clock}), best of {args.repeat} "
          f"turns of {args.ticks} ticks; ratios to the loop without sinks and recording")
    print(f"{'controller':<12} {'loop':>9} {'run C':>9} {'ratio':>6} {'run Py':>9} {'ratio':>6} "
          f"{'point C':>9} {'ratio':>6} {'point Py':>9} {'ratio':>6}")
    rows = []
    for cfg in base.controllers:
        scenario = dataclasses.replace(base, controllers=(cfg,),
                                       duration=args.ticks * base.timing.Tu)
        c = costs(scenario, args.ticks, args.repeat)
        rows.append((cfg.name, c))
        loop = c["loop"]
        cells = " ".join(f"{c[k] * 1e6:>6.2f} us {c[k] / loop:>5.2f}x"
                         for k in ("run C", "run Python", "point C", "point Python"))
        print(f"{cfg.name:<12} {loop * 1e6:>6.2f} us {cells}", flush=True)
    print("\nthe loop alone (no sinks), from the same turns: what recording adds to it")
    print(f"{'controller':<12} {'loop':>9} {'rec. C':>9} {'adds':>7} {'rec. Py':>9} {'adds':>7}")
    for name, c in rows:
        loop = c["loop"]
        cells = " ".join(f"{c[k] * 1e6:>6.2f} us {100 * (c[k] / loop - 1):>+5.1f}%"
                         for k in ("loop C", "loop Python"))
        print(f"{name:<12} {loop * 1e6:>6.2f} us {cells}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
