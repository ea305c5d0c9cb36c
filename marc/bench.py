"""Benchmark: cost per control tick of the closed loop as a ratio to a bare ``mj_step`` loop.

``python -m marc.bench [--ticks N] [--repeat R]`` runs, in one process and on the same
compiled model with the same substeps:

* **bare**: ``mujoco.mj_step(model, data, substeps)`` in a Python loop, constant control;
* **loop**: :func:`marc.scheduler.simulate` with the controller against the bench, without
  sinks (sample, PID, hold, step and chunk recording included);
* **loop + log**: the same with the MCAP log as sink, for information;

at the scenario default substeps and at 1 substep, and the same loop on the ideal plant.
Each timing is the best of ``--repeat`` runs (the least disturbed by the rest of the
machine); ratios compare the same model and substeps. Targets (issue 2): PID loop
<= 1.5x bare at the default substeps, <= 2.0x at 1 substep.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path
from typing import Sequence

import mujoco

from marc.control import build_controller
from marc.log import McapLog
from marc.plant import BenchPlant, IdealPlant
from marc.scenario import PidConfig, Scenario, from_dict
from marc.scheduler import simulate
from marc.trajectory import SCurve

__all__ = ["bare_step_cost", "loop_cost", "main"]


def bare_step_cost(plant: BenchPlant, ticks: int, repeat: int) -> float:
    """Seconds per tick of a bare ``mj_step(model, data, substeps)`` loop (best of repeats)."""
    m, d, n = plant.model, plant.data, plant.substeps
    best = float("inf")
    for _ in range(repeat):
        plant.reset(0.0)
        d.ctrl[:] = 0.01
        start = time.perf_counter()
        for _ in range(ticks):
            mujoco.mj_step(m, d, n)
        best = min(best, (time.perf_counter() - start) / ticks)
    return best


def loop_cost(scenario: Scenario, plant, ticks: int, repeat: int, log_dir: Path | None = None) -> float:
    """Seconds per tick of the closed loop of the scenario's first controller (best of repeats).

    Parameters
    ----------
    scenario : Scenario
        Supplies timing, nominal model, trajectory and the controller.
    plant : BenchPlant or IdealPlant
        The plant to run against.
    ticks : int
        Ticks per run.
    repeat : int
        Runs; the fastest counts.
    log_dir : Path, optional
        If given, every run also writes an MCAP log there.

    Returns
    -------
    float
        Wall seconds per tick.
    """
    trajectory = SCurve.from_config(scenario.trajectory)
    best = float("inf")
    for i in range(repeat):
        controller = build_controller(scenario.controllers[0], scenario.nominal,
                                      scenario.timing, plant.u_max)
        log = McapLog(log_dir / f"bench{i}.mcap", scenario.timing.Tu) if log_dir else None
        try:
            stats = simulate(plant, controller, trajectory, scenario.timing, ticks,
                             sinks=(log,) if log else ())
        finally:
            if log:
                log.close()
        best = min(best, stats.wall_s / ticks)
    return best


def main(argv: Sequence[str] | None = None) -> int:
    """Print the benchmark table; see the module docstring.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0.
    """
    parser = argparse.ArgumentParser(prog="python -m marc.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=10000, help="ticks per timed run (10000 = 4 s)")
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per entry; the best counts")
    args = parser.parse_args(argv)
    base = from_dict({"name": "bench", "controllers": [dataclasses.asdict(PidConfig(name="PID"))]})
    print(f"cost per control tick, best of {args.repeat} runs of {args.ticks} ticks "
          f"(Tu = {base.timing.Tu * 1e3:g} ms, PID on the bench, Coulomb "
          f"{base.plant.coulomb:g} N m)")
    print(f"{'substeps':>8} {'bare mj_step':>14} {'PID loop':>12} {'ratio':>7} {'target':>7}"
          f" {'loop+MCAP':>12} {'ratio':>7} {'ideal loop':>12}")
    default = base.plant.substeps
    with tempfile.TemporaryDirectory() as tmp:
        for substeps, target in ((default, 1.5), (1, 2.0)):
            plant_cfg = dataclasses.replace(base.plant, substeps=substeps)
            scenario = dataclasses.replace(base, plant=plant_cfg)
            bench = BenchPlant(plant_cfg, base.timing.Tu)
            bare = bare_step_cost(bench, args.ticks, args.repeat)
            loop = loop_cost(scenario, bench, args.ticks, args.repeat)
            logged = loop_cost(scenario, bench, args.ticks, min(args.repeat, 2), Path(tmp))
            ideal = loop_cost(scenario, IdealPlant(plant_cfg, base.timing.Tu), args.ticks,
                              args.repeat)
            print(f"{substeps:>8} {bare * 1e6:>11.2f} us {loop * 1e6:>9.2f} us "
                  f"{loop / bare:>6.2f}x {target:>6.1f}x {logged * 1e6:>9.2f} us "
                  f"{logged / bare:>6.2f}x {ideal * 1e6:>9.2f} us")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
