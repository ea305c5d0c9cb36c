"""Benchmark: cost per control tick of the closed loop as a ratio to a bare ``mj_step`` loop.

``python benchmarks/loop.py [--ticks N] [--repeat R]`` (a script beside the package: it
times the ``marc`` that is installed) runs, in one process and on the same compiled model
with the same substeps:

* **bare**: ``mujoco.mj_step(model, data, substeps)`` in a Python loop, constant control;
* **loop**: :func:`marc.sim.scheduler.simulate` with the controller against the bench, without
  sinks (sample, PID, hold, step and chunk recording included);

for PID and every MARC variant, at the scenario default substeps and at 1 substep, and the
same loop on the ideal plant. Targets: PID loop <= 1.5x bare at the default substeps and
<= 2.0x at 1 substep (issue 2); adaptive Algorithm II <= 2.0x at the default substeps and
<= 3.0x at 1 (issue 6). Then, end to end, what ``marc run`` costs:

* **marc run**: :func:`marc.runs.runner.run` into a run folder, the loop with the metrics and the
  MCAP log as sinks (``wall_s`` of its summary), against the same loop without sinks,
  recording the substeps as ``marc run`` does, and the log's size per simulated second.
  Targets (issue 14): <= 1.3x at the default substeps, <= 1.5x at 1 substep; <= 100 kB
  per simulated second.
* **against the loop without recording**: the same ``marc run``, and a sweep's or study's
  point (:func:`marc.runs.runner.run` without a folder: the metrics, no log), against the
  loop without sinks and without substep recording, the four loops of a row taken in turns.
  Target (issue 20): <= 1.3x at the default substeps, for both.

Each timing is the best of ``--repeat`` runs (the least disturbed by the rest of the
machine), the two of a ratio taken in turns; ratios compare the same model and substeps.

``--sil PROGRAM`` times instead the in-process PID against PROGRAM, a marc-sil/1 PID run
as ``kind: external`` (``examples/sil/build/pid_ctrl``), on the bench and the ideal plant:
the difference is the cost of the round trip through the pipes (target: at most 20 us per
tick, issue 15).

``--layouts`` compresses instead the chunks of adaptive Algorithm II on the default bench
(4 substeps, ``--ticks``) in the layouts docs/reports/performance.md compares, with zstd as the log
does: bytes a tick of the 16 per-tick signals, and the log file marc writes of the same run.

On a terminal every mode but ``--view`` shows its progress on stderr: the row being timed
(of how many, with an ETA), the sweep's points, the long run's ticks.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import mujoco
import numpy as np
from tqdm import tqdm

from marc.analysis.metrics import TrackingError
from marc.config import PlantConfig, Scenario, from_dict
from marc.results import McapLog
from marc.results.log_format import FLOOR, SIGNIFICANT_BITS, TICK_FIELDS, rounded
from marc.runs.build import build_run, context_for
from marc.runs.limits import Progress
from marc.sim.description import describe_plant
from marc.sim.plant import BenchPlant, IdealPlant, PlantError
from marc.sim.scheduler import Divergence, simulate
from marc.sim.trajectory import SCurve

__all__ = ["bare_step_cost", "loop_cost", "run_cost", "view_overhead", "sweep_throughput",
           "long_run", "sil_overhead", "log_layouts", "main"]


def _first_controller(scenario: Scenario):
    """The scenario's first controller, constructed as marc run constructs it."""
    return build_run(scenario).controllers[0].controller


def _plant(kind: type, cfg: PlantConfig, Tu: float, seed: int = 0):
    """A plant of class ``kind`` (BenchPlant or IdealPlant) for a plant section."""
    return kind(describe_plant(cfg, Tu), Tu, seed)


def bare_step_cost(plant: BenchPlant, ticks: int, repeat: int) -> float:
    """Seconds per tick of a bare ``mj_step(model, data, substeps)`` loop (best of repeats).

    Parameters
    ----------
    plant : BenchPlant
        Supplies the compiled model, its data and the substeps per tick; reset before each
        run, its control held at 0.01.
    ticks : int
        Ticks per run.
    repeat : int
        Runs; the fastest counts.

    Returns
    -------
    float
        Wall seconds per tick.
    """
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


def loop_cost(scenario: Scenario, plant, ticks: int, repeat: int,
              record_substeps: bool = False) -> float:
    """Seconds per tick of the closed loop of the scenario's first controller, without sinks
    (best of repeats).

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
    record_substeps : bool
        Record the angle after every physics substep (as ``marc run`` does by default).

    Returns
    -------
    float
        Wall seconds per tick.
    """
    trajectory = SCurve.from_config(scenario.trajectory)
    best = float("inf")
    for _ in range(repeat):
        stats = simulate(plant, _first_controller(scenario), trajectory,
                         scenario.rates, ticks, context=context_for(scenario, plant.u_max),
                         record_substeps=record_substeps)
        best = min(best, stats.wall_s / ticks)
    return best


class RunCost(NamedTuple):
    """What :func:`run_cost` measures: wall seconds per tick, and the log's size."""

    loop: float
    """The loop without sinks, recording the substeps when the scenario does."""
    plain: float
    """The loop without sinks and without substep recording (issue 20's baseline)."""
    logged: float
    """:func:`marc.runs.runner.run` into a folder: metrics and MCAP log (``wall_s``)."""
    point: float
    """:func:`marc.runs.runner.run` without a folder, as a sweep's or a study's point runs:
    the metrics, no log (``wall_s``)."""
    log_bytes: float
    """Size of the MCAP log per simulated second [bytes/s]."""


def run_cost(scenario: Scenario, plant, ticks: int, repeat: int, out: Path) -> RunCost:
    """End to end: ``marc run`` and a sweep point of the scenario's first controller against
    the same loop without sinks, with and without substep recording, the four taken in turns
    (best of repeats each).

    Parameters
    ----------
    scenario : Scenario
        The scenario (its first controller and ``analysis``; run for ``ticks``).
    plant : BenchPlant or IdealPlant
        The plant to run against (built for the scenario's plant section).
    ticks : int
        Ticks per run.
    repeat : int
        Runs of each; the fastest counts.
    out : Path
        Folder for the run folders.

    Returns
    -------
    RunCost
    """
    from marc.runs.runner import run
    scenario = dataclasses.replace(scenario, controllers=scenario.controllers[:1],
                                   duration=ticks * scenario.timing.Tu)
    record = scenario.analysis.record_substeps
    loop = plain = logged = point = float("inf")
    for i in range(repeat):
        loop = min(loop, loop_cost(scenario, plant, ticks, 1, record_substeps=record))
        plain = min(plain, loop_cost(scenario, plant, ticks, 1, record_substeps=False))
        built = build_run(scenario, plant_for=lambda *args: plant)
        logged = min(logged, run(built, out / f"run{i}").wall_s / ticks)
        built = build_run(scenario, plant_for=lambda *args: plant)
        point = min(point, run(built).wall_s / ticks)
    return RunCost(loop, plain, logged, point,
                   (out / "run0" / "run.mcap").stat().st_size / scenario.duration)


CONTROLLERS = (
    ({"name": "PID", "kind": "pid"}, 1.5, 2.0),
    ({"name": "I", "kind": "marc", "algorithm": 1}, None, None),
    ({"name": "II", "kind": "marc", "algorithm": 2}, None, None),
    ({"name": "I-adaptive", "kind": "marc", "algorithm": 1, "adaptive": True}, None, None),
    ({"name": "II-adaptive", "kind": "marc", "algorithm": 2, "adaptive": True}, 2.0, 3.0),
)
"""Controllers timed, with the targets at (default, 1) substeps (issues 2 and 6)."""


def view_overhead(scenario_path: Path, repeat: int) -> tuple[float, float, int]:
    """Closed-loop wall time of a scenario without and with the live meshcat view.

    Parameters
    ----------
    scenario_path : Path
        Scenario file.
    repeat : int
        Runs of each; the fastest counts.

    Returns
    -------
    without, with_view : float
        Total loop wall time [s] (``RunSummary.wall_s``, logging included).
    updates : int
        Live updates sent in the run with the view.
    """
    from marc.config import load
    from marc.runs.runner import run
    from marc.view import LiveView, Viewer
    scenario = load(scenario_path)
    viewer = Viewer([c.name for c in scenario.controllers])
    try:
        with tempfile.TemporaryDirectory() as tmp:
            without = min(run(build_run(scenario), Path(tmp) / f"a{i}").wall_s
                          for i in range(repeat))
            best, updates = float("inf"), 0
            for i in range(repeat):
                live = LiveView(viewer)
                wall = run(build_run(scenario), Path(tmp) / f"b{i}", extra_sinks=(live,)).wall_s
                if wall < best:
                    best, updates = wall, live.updates
    finally:
        viewer.close()
    return without, best, updates


def sweep_throughput(sweep_path: Path, workers: tuple[int, ...] = (1, 2),
                     progress: bool = False) -> dict[int, float]:
    """Points per second of a sweep with each number of local workers.

    Parameters
    ----------
    sweep_path : Path
        Sweep file.
    workers : tuple of int
        Worker counts to time.
    progress : bool
        Say on stderr which worker count runs, and show the sweep's progress bar.

    Returns
    -------
    dict
        Workers -> points per second (wall time of the whole sweep, pool start included).
    """
    from marc.sweep.sweep import load_sweep, run_sweep
    sweep = load_sweep(sweep_path)
    n = len(sweep.points())
    rates = {}
    with tempfile.TemporaryDirectory() as tmp:
        for w in workers:
            if progress:
                print(f"{sweep_path}: {n} points with {w} worker(s)", file=sys.stderr)
            start = time.perf_counter()
            run_sweep(sweep, Path(tmp) / f"w{w}", workers=w, progress=progress)
            rates[w] = n / (time.perf_counter() - start)
    return rates


def sil_overhead(program: Path, ticks: int, repeat: int,
                 progress: bool = False) -> list[tuple[str, int, float, float]]:
    """Seconds per tick of the PID in marc's process and of ``program`` in the loop.

    Parameters
    ----------
    program : Path
        A marc-sil/1 program computing marc's PID (``examples/sil/build/pid_ctrl``).
    ticks : int
        Ticks per run.
    repeat : int
        Runs of each; the fastest counts.
    progress : bool
        Show the rows being timed on stderr.

    Returns
    -------
    list of (plant, substeps, in_process, external)
        Per plant kind and substeps, the wall seconds per tick of the two loops.
    """
    base = from_dict({"name": "sil", "controllers": [
        {"name": "PID", "kind": "pid"},
        {"name": "C-PID", "kind": "external", "command": [str(Path(program).resolve())]}]})
    rows = []
    cases = [(kind, n) for n in (base.plant.substeps, 1) for kind in ("bench", "ideal")]
    for kind, n in tqdm(cases, desc="timing", unit="row", file=sys.stderr,
                        disable=not progress, leave=False):
        plant_cfg = dataclasses.replace(base.plant, substeps=n)
        plant = _plant(BenchPlant if kind == "bench" else IdealPlant, plant_cfg, base.timing.Tu)
        cost = [loop_cost(dataclasses.replace(base, plant=plant_cfg, controllers=(cfg,)), plant,
                          ticks, repeat) for cfg in base.controllers]
        rows.append((kind, n, *cost))
    return rows


LONG_RUN = {
    "name": "long_run", "seed": 1,
    "plant": {"kind": "bench", "coulomb": 0.005, "encoder": {"noise": 1e-5}},
    "trajectory": {"dwell": 1.0},
    "controllers": [{"name": "I-adaptive", "kind": "marc", "algorithm": 1, "adaptive": True}],
}
"""The long-run study: adaptive Algorithm I on the bench, a 1 s dwell at each end of every
move (PE fails there), encoder noise, logged to MCAP as any run."""


def long_run(duration: float, out_dir: Path, progress: bool = False) -> dict[str, Any]:
    """Run :data:`LONG_RUN` for ``duration`` [s] and watch the RLS covariance throughout.

    Parameters
    ----------
    duration : float
        Simulated time [s].
    out_dir : Path
        Where the MCAP log goes.
    progress : bool
        Show a progress bar over the ticks, with an ETA, on stderr.

    Returns
    -------
    dict
        Wall time, peak RSS [MiB] of this process, the extreme eigenvalues of P over every
        estimator call, whether P stayed symmetric and the estimates inside their bounds,
        the number of updates and the final estimates.
    """
    import resource
    scenario = from_dict({**LONG_RUN, "duration": duration})
    plant = _plant(BenchPlant, scenario.plant, scenario.timing.Tu, scenario.seed)
    controller = _first_controller(scenario)
    estimate = controller.estimate
    watch = {"min_eig": float("inf"), "max_eig": 0.0, "symmetric": True, "in_bounds": True,
             "updates": 0, "calls": 0}

    def watched(obs):
        record = estimate(obs)
        rls = controller.adaptive.rls                # built by reset(context)
        cfg = rls.cfg
        P = np.array(rls.P)
        eig = np.linalg.eigvalsh(0.5 * (P + P.T))
        watch["min_eig"] = min(watch["min_eig"], float(eig[0]))
        watch["max_eig"] = max(watch["max_eig"], float(eig[-1]))
        watch["symmetric"] &= bool(np.allclose(P, P.T, rtol=1e-12, atol=0.0))
        watch["in_bounds"] &= all(lo <= v <= hi for v, lo, hi in
                                  zip(rls.estimate, cfg.lower, cfg.upper))
        watch["updates"] += rls.updated
        watch["calls"] += 1
        return record

    controller.estimate = watched
    bar = Progress(scenario.n_ticks) if progress else None
    tracking = TrackingError(0, plant.u_max)
    try:
        with McapLog(out_dir / "run.mcap", scenario.timing.Tu) as log:
            stats = simulate(plant, controller, SCurve.from_config(scenario.trajectory),
                             scenario.rates, scenario.n_ticks,
                             sinks=(log, tracking) + ((bar,) if bar else ()),
                             record_substeps=True,
                             context=context_for(scenario, plant.u_max),
                             name=scenario.controllers[0].name)
    finally:
        if bar is not None:
            bar.close()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"duration_s": duration, "wall_s": stats.wall_s, "peak_rss_mib": peak,
            "rmsd": tracking.summary(scenario.controllers[0].name)["rmsd"], **watch,
            "estimates": dict(zip("JDU", controller.adaptive.rls.estimate)),
            "log_mib": (out_dir / "run.mcap").stat().st_size / 2**20}


class _Chunks:
    """A sink that keeps the chunks of a run (the loop's own, unrounded signals)."""

    def __init__(self) -> None:
        self.chunks: list = []

    def write(self, controller: str, chunk) -> None:
        self.chunks.append(chunk)


def log_layouts(ticks: int) -> list[tuple[str, float]]:
    """Bytes a tick, after zstd at level 3 per chunk, of the per-tick signals of adaptive
    Algorithm II on the default bench at 4 substeps, in several layouts.

    Parameters
    ----------
    ticks : int
        Ticks of the run.

    Returns
    -------
    list of (str, float)
        Layout and its bytes a tick; the last, the log marc writes of the same run
        (``t_ns``, the estimator's message and MCAP's records included).
    """
    import zstandard
    scenario = from_dict({"name": "layouts", "duration": ticks * 4e-4, "controllers": [
        {"name": "IIa", "kind": "marc", "algorithm": 2, "adaptive": True}]})
    plant = _plant(BenchPlant, scenario.plant, scenario.timing.Tu, scenario.seed)
    kept = _Chunks()
    with tempfile.TemporaryDirectory() as tmp:
        with McapLog(Path(tmp) / "run.mcap", scenario.timing.Tu) as log:
            simulate(plant, _first_controller(scenario),
                     SCurve.from_config(scenario.trajectory), scenario.rates,
                     scenario.n_ticks, (kept, log), record_substeps=True,
                     context=context_for(scenario, plant.u_max), name="IIa")
        file_size = (Path(tmp) / "run.mcap").stat().st_size

    def columns(chunk) -> list[np.ndarray]:
        derived = {"error": chunk.theta_d - chunk.theta1, "twist": chunk.theta2 - chunk.theta1}
        return ([derived[f] if f in derived else getattr(chunk, f)
                 for f in TICK_FIELDS] + list(chunk.theta1_substeps.T))

    layouts = {
        "float32, an array per signal": lambda c: c.astype("<f4"),
        "doubles holding the float32 values": lambda c: c.astype("<f4").astype("<f8"),
        f"doubles to {SIGNIFICANT_BITS} significant bits": lambda c: rounded(c, floor=0.0),
        f"{SIGNIFICANT_BITS} bits, 0 below 2^{np.log2(FLOOR):.0f} (the log's values)": rounded,
        f"16 significant bits, 0 below 2^{np.log2(FLOOR):.0f}": lambda c: rounded(c, bits=16),
    }
    out = []
    for level, names in ((3, list(layouts)), (6, [list(layouts)[3]])):
        zstd = zstandard.ZstdCompressor(level=level)
        for name in names:
            size = sum(len(zstd.compress(b"".join(layouts[name](v).tobytes()
                                                    for v in columns(c))))
                       for c in kept.chunks)
            out.append((name if level == 3 else f"{SIGNIFICANT_BITS} bits, 0 below "
                        f"2^{np.log2(FLOOR):.0f}, zstd level {level}", size / ticks))
    out.append(("the log file marc writes (t_ns, estimator, MCAP records)", file_size / ticks))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Print the benchmark table; see the module docstring.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments.

    Returns
    -------
    int
        Exit status: 0; 2 if --ticks or --repeat is below 1 or the --plant scenario is not
        valid; 1 if the plant cannot be built or the loop diverges.
    """
    parser = argparse.ArgumentParser(prog="python benchmarks/loop.py",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=10000,
                        help="ticks per timed run (10000 = 4 s simulated)")
    parser.add_argument("--repeat", type=int, default=5,
                        help="timed runs per entry; the fastest counts")
    parser.add_argument("--view", type=Path, metavar="SCENARIO",
                        help="instead: wall time of SCENARIO with and without the live meshcat "
                             "view (marc run --view)")
    parser.add_argument("--throughput", type=Path, metavar="SWEEP",
                        help="instead: points per second of SWEEP with 1 and 2 local workers")
    parser.add_argument("--long", type=float, nargs="*", metavar="SECONDS",
                        help="instead: the long run (adaptive I with a dwell, logged) for each "
                             "duration (default 60 600), each in a fresh process, for its peak "
                             "memory")
    parser.add_argument("--plant", type=Path, metavar="SCENARIO",
                        help="time the loop on SCENARIO's plant (e.g. scenarios/"
                             "paper_hardware.yaml: friction law, cogging and drives) instead "
                             "of the default bench")
    parser.add_argument("--sil", type=Path, metavar="PROGRAM",
                        help="instead: the in-process PID against PROGRAM, a marc-sil/1 PID "
                             "(examples/sil/build/pid_ctrl: make -C examples/sil)")
    parser.add_argument("--layouts", action="store_true",
                        help="instead: bytes a tick of the log's signals in the layouts "
                             "docs/reports/performance.md compares (II-adaptive, 4 substeps)")
    parser.add_argument("--end-to-end", action="store_true",
                        help="only the end-to-end tables (marc run and a sweep point), not "
                             "the loop's cost against bare mj_step")
    parser.add_argument("--long-child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    progress = sys.stderr.isatty()
    if args.long_child is not None:
        with tempfile.TemporaryDirectory() as tmp:
            print(json.dumps(long_run(args.long_child, Path(tmp), progress)))
        return 0
    if args.long is not None:
        for duration in args.long or [60.0, 600.0]:
            if progress:
                print(f"long run: {duration:g} s simulated, in a fresh process", file=sys.stderr)
            # The child's stderr is this one's: its progress bar, or why it failed.
            out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--long-child",
                                  str(duration)], stdout=subprocess.PIPE, text=True, check=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{duration:g} s simulated: {r['wall_s']:.1f} s wall, peak RSS "
                  f"{r['peak_rss_mib']:.0f} MiB, log {r['log_mib']:.0f} MiB, RMSD "
                  f"{r['rmsd']:.3e} rad; P eigenvalues in [{r['min_eig']:.3g}, "
                  f"{r['max_eig']:.3g}], symmetric {r['symmetric']}, estimates in bounds "
                  f"{r['in_bounds']}, {r['updates']} updates of {r['calls']}; final "
                  + ", ".join(f"{k} {v:.4g}" for k, v in r["estimates"].items()))
        return 0
    if args.throughput is not None:
        rates = sweep_throughput(args.throughput, progress=progress)
        for w, rate in rates.items():
            print(f"{args.throughput}: {w} worker(s): {rate:.2f} points/s")
        print(f"speed-up with 2 workers: {rates[2] / rates[1]:.2f}x (target >= 1.7x)")
        return 0
    if args.sil is not None:
        print(f"cost per control tick, best of {args.repeat} runs of {args.ticks} ticks: PID "
              f"in marc's process against {args.sil} through the pipes (marc-sil/1)")
        print(f"{'plant':<6} {'substeps':>8} {'in-process':>11} {'external':>11} "
              f"{'overhead':>11} {'target':>9}")
        for kind, n, inside, outside in sil_overhead(args.sil, args.ticks, args.repeat,
                                                     progress):
            extra = (outside - inside) * 1e6
            print(f"{kind:<6} {n:>8} {inside * 1e6:>8.2f} us {outside * 1e6:>8.2f} us "
                  f"{extra:>8.2f} us {'<= 20 us' + (' MISSED' if extra > 20 else ''):>9}")
        return 0
    if args.view is not None:
        without, with_view, updates = view_overhead(args.view, args.repeat)
        print(f"{args.view}: loops {without:.3f} s without the live view, {with_view:.3f} s "
              f"with it ({updates} updates): {100 * (with_view / without - 1):+.1f} % "
              f"(target <= +10 %)")
        return 0
    if args.ticks < 1 or args.repeat < 1:
        print(f"marc: error: --ticks {args.ticks} and --repeat {args.repeat} must be at least 1",
              file=sys.stderr)
        return 2
    if args.layouts:
        print(f"bytes a tick after zstd, {args.ticks} ticks of II-adaptive on the default "
              f"bench, 4 substeps recorded (16 values a tick; 40 bytes = 100 kB/s)")
        for name, size in log_layouts(args.ticks):
            print(f"{name:<62} {size:6.1f} B {size * 2.5:6.1f} kB/s")
        return 0
    base = from_dict({"name": "bench", "controllers": [c for c, _, _ in CONTROLLERS]})
    what = f"bench with Coulomb {base.plant.coulomb:g} N m"
    if args.plant is not None:
        from marc.config import ScenarioError, load
        try:
            plant = load(args.plant).plant
        except ScenarioError as exc:
            print(f"marc: error: {exc}", file=sys.stderr)
            return 2
        base = dataclasses.replace(base, plant=dataclasses.replace(plant, kind="bench"))
        what = f"the plant of {args.plant}; the targets are the default bench's"
    print(f"cost per control tick, best of {args.repeat} runs of {args.ticks} ticks "
          f"(Tu = {base.timing.Tu * 1e3:g} ms, {what}; "
          f"ratio = loop / bare mj_step loop of the same model and substeps)")
    try:
        if not args.end_to_end:
            print(f"{'controller':<12} {'substeps':>8} {'bare':>9} {'loop':>9} {'ratio':>6} "
                  f"{'target':>13} {'ideal':>9}")
            _timing_rows(base, args, targets_apply=args.plant is None, progress=progress)
        print(f"\nend to end: marc run (loop, metrics and MCAP log: the summary's wall_s) "
              f"against the same loop without sinks, recording the substeps; best of "
              f"{args.repeat} runs each, in turns")
        print(f"{'controller':<12} {'substeps':>8} {'loop':>9} {'marc run':>9} {'ratio':>6} "
              f"{'target':>13} {'log kB/s':>9} {'target':>13}")
        _run_rows(base, args, targets_apply=args.plant is None, progress=progress)
    except (PlantError, Divergence) as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return 1
    return 0


def _plants(base: Scenario) -> list[tuple[int, int, Any]]:
    """(substeps, column of the targets, plant section) at the scenario's substeps and at 1,
    when valid; a note for the others."""
    from marc.config import ScenarioError, validate
    plants = []
    for substeps, column in ((base.plant.substeps, 0), (1, 1)):
        plant_cfg = dataclasses.replace(base.plant, substeps=substeps)
        try:
            validate(dataclasses.replace(base, plant=plant_cfg))
        except ScenarioError as exc:
            print(f"(no rows at {substeps} substep(s): {exc})")
            continue
        plants.append((substeps, column, plant_cfg))
    return plants


def _bar(rows: int, progress: bool) -> tqdm:
    """A progress bar over ``rows`` rows on stderr (disabled without ``progress``)."""
    return tqdm(total=rows, desc="timing", unit="row", file=sys.stderr, disable=not progress,
                leave=False)


def _target(value: float, target: float | None, unit: str = "x") -> str:
    """The target as shown, MISSED when ``value`` is above it."""
    if not target:
        return "-"
    return f"{target:.{0 if target >= 10 else 1}f}{unit}" + (" MISSED" if value > target else "")


def _timing_rows(base: Scenario, args: argparse.Namespace, targets_apply: bool,
                 progress: bool) -> None:
    """Print the loop's cost rows at the scenario's substeps and at 1 (when that is valid),
    with a progress bar over the rows on stderr when ``progress``."""
    plants = _plants(base)
    with _bar(len(plants) * len(base.controllers), progress) as bar:
        for substeps, column, plant_cfg in plants:
            bench = _plant(BenchPlant, plant_cfg, base.timing.Tu)
            ideal = _plant(IdealPlant, plant_cfg, base.timing.Tu)
            bar.set_postfix_str(f"bare mj_step, {substeps} substep(s)")
            bare = bare_step_cost(bench, args.ticks, args.repeat)
            for cfg, (_, *targets) in zip(base.controllers, CONTROLLERS):
                bar.set_postfix_str(f"{cfg.name}, {substeps} substep(s)")
                scenario = dataclasses.replace(base, plant=plant_cfg, controllers=(cfg,))
                loop = loop_cost(scenario, bench, args.ticks, args.repeat)
                on_ideal = loop_cost(scenario, ideal, args.ticks, args.repeat)
                target = _target(loop / bare, targets[column] if targets_apply else None)
                bar.write(f"{cfg.name:<12} {substeps:>8} {bare * 1e6:>6.2f} us "
                          f"{loop * 1e6:>6.2f} us {loop / bare:>5.2f}x {target:>13} "
                          f"{on_ideal * 1e6:>6.2f} us", file=sys.stdout)
                bar.update()


RUN_TARGETS = (1.3, 1.5)
"""Most ``marc run`` may cost against the loop without sinks, at the default substeps and at
1 (issue 14)."""

LOG_TARGET = 100e3
"""Most log bytes per simulated second and controller (issue 14)."""


def _run_rows(base: Scenario, args: argparse.Namespace, targets_apply: bool,
              progress: bool) -> None:
    """Print the end-to-end rows at the scenario's substeps and at 1 (when that is valid),
    with a progress bar over the rows on stderr when ``progress``; then the same runs against
    the loop without substep recording (:func:`_plain_rows`)."""
    plants = _plants(base)
    costs = []
    with tempfile.TemporaryDirectory() as tmp, \
            _bar(len(plants) * len(base.controllers), progress) as bar:
        for substeps, column, plant_cfg in plants:
            bench = _plant(BenchPlant, plant_cfg, base.timing.Tu)
            for cfg in base.controllers:
                bar.set_postfix_str(f"marc run {cfg.name}, {substeps} substep(s)")
                scenario = dataclasses.replace(base, plant=plant_cfg, controllers=(cfg,))
                out = Path(tmp) / f"{cfg.name}-{substeps}"
                c = run_cost(scenario, bench, args.ticks, args.repeat, out)
                costs.append((cfg.name, substeps, column, c))
                target = _target(c.logged / c.loop,
                                 RUN_TARGETS[column] if targets_apply else None)
                size_target = _target(c.log_bytes / 1e3,
                                      LOG_TARGET / 1e3 if targets_apply else None, unit="")
                bar.write(f"{cfg.name:<12} {substeps:>8} {c.loop * 1e6:>6.2f} us "
                          f"{c.logged * 1e6:>6.2f} us {c.logged / c.loop:>5.2f}x {target:>13} "
                          f"{c.log_bytes / 1e3:>9.0f} {size_target:>13}", file=sys.stdout)
                bar.update()
    _plain_rows(costs, args.repeat, targets_apply)


PLAIN_TARGET = 1.3
"""Most ``marc run`` and a sweep's or study's point may cost against the loop without substep
recording, at the default substeps (issue 20)."""


def _plain_rows(costs: list[tuple[str, int, int, RunCost]], repeat: int,
                targets_apply: bool) -> None:
    """Print ``marc run`` and a sweep point (:func:`marc.runs.runner.run` without a folder)
    against the loop without sinks and without substep recording, from the runs of the
    end-to-end table (the four of a row were taken in turns)."""
    print(f"\nend to end against the loop without substep recording: marc run (as above) and "
          f"a sweep or study point (the run without a folder: metrics, no log), each the "
          f"summary's wall_s; best of {repeat} runs each, in turns with the loops above")
    print(f"{'controller':<12} {'substeps':>8} {'loop':>9} {'marc run':>9} {'ratio':>6} "
          f"{'point':>9} {'ratio':>6} {'target':>13}")
    for name, substeps, column, c in costs:
        worst = max(c.logged, c.point) / c.plain
        target = _target(worst, PLAIN_TARGET if targets_apply and column == 0 else None)
        print(f"{name:<12} {substeps:>8} {c.plain * 1e6:>6.2f} us {c.logged * 1e6:>6.2f} us "
              f"{c.logged / c.plain:>5.2f}x {c.point * 1e6:>6.2f} us {c.point / c.plain:>5.2f}x "
              f"{target:>13}")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
