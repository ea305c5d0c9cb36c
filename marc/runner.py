"""Run a scenario: every controller against the scenario's plant, logged and summarized.

This is the reusable entry point behind ``marc run`` (the CLI only parses and prints).

Run folders. A run is written into a hidden sibling of its folder, ``.NAME.partial-XXXX``
beside ``NAME``, and renamed into place only when every controller (and variant) has run:

* an earlier complete run in the folder is replaced as a whole, never mixed with the new
  one: stale variant folders and logs of the earlier run go with it;
* a run that fails (an exception, Ctrl-C) or is killed leaves the earlier run untouched;
  its partial results stay in the hidden ``.NAME.partial-XXXX`` folder (the MCAP log there
  is readable up to its last 0.1 s chunk); an empty one is removed;
* a second run into the same folder while one runs is refused (an advisory lock on
  ``.NAME.lock`` beside the folder);
* the two renames that swap a finished run in leave, if the process dies between them, the
  earlier run in ``.NAME.old-XXXX``.

A controller that diverges is a result, not a failure of the run: its entry in summary.json
says where and why, and the folder is replaced.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import math
import os
import shutil
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

from marc.control import build_controller, context_for
from marc.control.external import ProgramError
from marc.control.user import EntryError
from marc.log import McapLog
from marc.metrics import CouplingLoad, EstimatorTrace, ReversalWindows
from marc.plant import PlantError, make_plant
from marc.scenario import Scenario, ScenarioError
from marc.summary import ControllerSummary, FailedController, RunSummary, StudySummary
from marc.scheduler import Chunk, ControllerError, Divergence, simulate
from marc.trajectory import SCurve

__all__ = ["run", "run_study", "write_json_atomic", "with_plant", "staged", "RunFolderError",
           "RunEstimate", "estimate", "check_size", "Progress", "MAX_RUN_TICKS",
           "MAX_LOG_BYTES"]

MAX_RUN_TICKS = 1e8
"""Most ticks (all controllers and variants) a run starts without ``--force`` (about 0.6 h
of wall time at the 20 us a logged tick costs at 4 substeps)."""

MAX_LOG_BYTES = 10e9
"""Largest estimated MCAP log a run starts without ``--force`` [bytes]."""

MAX_WALL_S = 4 * 3600.0
"""Longest estimated wall time a run starts without ``--force`` [s]."""

LOG_BYTES_PER_TICK = 75.0
"""Measured MCAP bytes per controller and tick without the substeps (table3_bench: 74 B,
89 B with its 4 substeps recorded)."""

LOG_BYTES_PER_SUBSTEP = 4.0
"""Measured MCAP bytes per recorded physics substep."""

WALL_PER_TICK = 10e-6
"""Measured wall time per controller and tick of a logged run on this machine, besides
the physics [s] (adaptive Algorithm II; PID about 4 us)."""

WALL_PER_SUBSTEP = 4e-6
"""Measured wall time per physics substep (MuJoCo, 2 bodies) [s]; 1000 substeps per tick
cost 4.25 ms a tick."""


RUN_MARKER = ".marc-run"
"""File in every run folder marc writes: marc replaces only folders that have it (or are
empty, or hold an older marc's summary.json or compare.json)."""


class RunFolderError(Exception):
    """The output folder cannot take the run (it is a file, another run writes it, or it
    holds something that is not a marc run)."""


def _is_run_folder(path: Path) -> bool:
    """Whether ``path`` is a folder marc may replace: empty, or a run folder of marc."""
    names = {p.name for p in path.iterdir()}
    figures = {f"{stem}.{ext}" for stem in _FIGURES for ext in ("png", "svg")}
    return (not names or RUN_MARKER in names
            or bool(names & {"summary.json", "compare.json"}) and names <= {
                "summary.json", "compare.json", "run.mcap", "compare.mcap", "bench", "ideal",
                "ideal_frictionless"} | figures | {p.name for p in path.iterdir() if p.is_dir()})


_FIGURES = ("trajectory", "errors", "errors_adaptive", "estimates", "pe", "study", "compare",
            "sweep")
"""Figures marc writes into a run folder (as PNG and SVG)."""


@dataclass(frozen=True)
class RunEstimate:
    """What a run will cost, estimated before it starts.

    Attributes
    ----------
    ticks : int
        Ticks of Tu of every controller in every variant.
    log_bytes : float
        MCAP log size [bytes].
    wall_s : float
        Wall time [s].
    """

    ticks: int
    log_bytes: float
    wall_s: float


def estimate(scenario: Scenario, runs: int = 1) -> RunEstimate:
    """Estimate the ticks, log size and wall time of :func:`run_study`.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario.
    runs : int
        Times the study runs (``marc compare``: 3).

    Returns
    -------
    RunEstimate
    """
    studies = scenario.variants and [v.scenario for v in scenario.variants] or [scenario]
    ticks = log = wall = 0.0
    for s in studies:
        n = s.n_ticks * len(s.controllers) * runs
        sub = s.plant.substeps
        ticks += n
        log += n * (LOG_BYTES_PER_TICK + (sub * LOG_BYTES_PER_SUBSTEP
                                          if s.analysis.record_substeps else 0.0))
        wall += n * (WALL_PER_TICK + sub * WALL_PER_SUBSTEP)
    return RunEstimate(int(ticks), log, wall)


def check_size(scenario: Scenario, runs: int = 1) -> RunEstimate:
    """Refuse a run beyond :data:`MAX_RUN_TICKS` or :data:`MAX_LOG_BYTES`.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario.
    runs : int
        Times the study runs (``marc compare``: 3).

    Returns
    -------
    RunEstimate
        The estimate, when within the limits.

    Raises
    ------
    ScenarioError
        With the estimate and the key to change (the CLI's ``--force`` skips this check).
    """
    e = estimate(scenario, runs)
    if e.ticks > MAX_RUN_TICKS or e.log_bytes > MAX_LOG_BYTES or e.wall_s > MAX_WALL_S:
        raise ScenarioError(
            f"duration: {scenario.duration:g} s is {e.ticks:.3g} ticks in all, about "
            f"{e.log_bytes / 1e9:.3g} GB of log and {e.wall_s / 3600:.3g} h (limits "
            f"{MAX_RUN_TICKS:.0e} ticks, {MAX_LOG_BYTES / 1e9:g} GB, {MAX_WALL_S / 3600:g} h); "
            f"shorten duration or pass --force")
    return e


class Progress:
    """A tqdm progress bar over the ticks of a run, on stderr; a scheduler sink.

    Parameters
    ----------
    total : int
        Ticks of every controller in every variant.
    """

    def __init__(self, total: int) -> None:
        from tqdm import tqdm
        self._bar = tqdm(total=total, unit="tick", unit_scale=True, file=sys.stderr,
                         desc="simulating", leave=False, mininterval=0.5)

    def write(self, controller: str, chunk: Chunk) -> None:
        """Advance by the chunk's ticks.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.scheduler.Chunk
            Its next ticks.
        """
        self._bar.set_postfix_str(controller, refresh=False)
        self._bar.update(len(chunk))

    def close(self) -> None:
        """Remove the bar."""
        self._bar.close()


@contextmanager
def staged(out: str | Path) -> Iterator[Path]:
    """A hidden sibling folder to write a run into, renamed to ``out`` when complete.

    See the module docstring for what happens on failure, kill and concurrent runs.

    Parameters
    ----------
    out : str or Path
        The run folder.

    Yields
    ------
    Path
        The folder to write into.

    Raises
    ------
    RunFolderError
        If ``out`` is a file, a symbolic link, the current folder, the root or a mount point,
        a folder that is not a marc run folder or lies inside one, or another run holds its
        lock; or if the finished run cannot be renamed into place (it is then complete in
        the hidden folder the message names).
    OSError
        If the parent folder cannot be created or written.
    """
    given = Path(out)
    out = Path(os.path.abspath(given))
    if given.is_symlink():
        raise RunFolderError(f"{given}: is a symbolic link (give the folder itself)")
    if out.parent == out or given.name in ("", ".", "..") or os.path.ismount(out):
        raise RunFolderError(f"{given}: cannot be a run folder (it is the current folder, a "
                             f"parent, the root or a mount point; name a folder inside it)")
    if out.exists() and not out.is_dir():
        raise RunFolderError(f"{given}: exists and is not a folder")
    if out.is_dir() and not _is_run_folder(out):
        raise RunFolderError(f"{given}: exists and is not a marc run folder (it holds "
                             f"{', '.join(sorted(p.name for p in out.iterdir())[:3])}...); "
                             f"marc replaces a run folder whole, so choose another --out")
    for ancestor in out.parents:
        if (ancestor / RUN_MARKER).is_file():
            raise RunFolderError(f"{given}: is inside the run folder {ancestor}, which a rerun "
                                 f"replaces whole; choose a folder outside it")
    parent = out.parent
    existing = next(p for p in out.parents if p.exists())
    if not existing.is_dir():
        raise RunFolderError(f"{given}: {existing} is a file, not a folder")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        lock = open(parent / f".{out.name}.lock", "a")
    except OSError as exc:
        raise RunFolderError(f"{given}: cannot write a run folder here ({exc.strerror})") from None
    try:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunFolderError(f"{given}: another marc run is writing it (lock "
                                 f"{parent / f'.{out.name}.lock'})") from None
        try:
            stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
            (stage / RUN_MARKER).write_text("a marc run folder: marc replaces it whole\n")
        except OSError as exc:
            raise RunFolderError(f"{given}: cannot write a run folder here "
                                 f"({exc.strerror})") from None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(stage, 0o777 & ~umask)             # mkdtemp makes 0700; use the usual mode
        try:
            yield stage
        except BaseException as exc:
            if any(p.name != RUN_MARKER for p in stage.iterdir()):
                exc.marc_partial = stage                # for the CLI's message
            else:
                shutil.rmtree(stage, ignore_errors=True)
            if isinstance(exc, OSError) and exc.filename is None:
                exc.filename = str(stage)               # e.g. a full disk: say where
            raise
        try:
            if out.exists():
                old = parent / f".{out.name}.old-{os.getpid()}-{time.time_ns()}"
                os.rename(out, old)
                os.rename(stage, out)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.rename(stage, out)
        except OSError as exc:
            raise RunFolderError(f"{given}: the finished run cannot be moved into place "
                                 f"({exc.strerror}); it is complete in {stage}") from None
    finally:
        lock.close()


def with_plant(scenario: Scenario, kind: str | None) -> Scenario:
    """The scenario with ``plant.kind`` replaced (``--plant``); unchanged for None."""
    if kind is None or kind == scenario.plant.kind:
        return scenario
    return dataclasses.replace(scenario, plant=dataclasses.replace(scenario.plant, kind=kind))


def _finite(data: Any) -> Any:
    """``data`` with every NaN and infinity as None (JSON has neither)."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    return data


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` through a temporary file and a rename: never half a file.

    Parameters
    ----------
    path : Path
        Destination.
    data : Any
        JSON-serializable data; NaN and infinities are written as null.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)              # mkstemp makes 0600; use the usual mode
        with os.fdopen(fd, "w") as f:
            json.dump(_finite(data), f, indent=2, sort_keys=False)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def _kappa_min(controller: object) -> float | None:
    """The controller's PE threshold (its optional ``kappa_min`` attribute) if a number."""
    value = getattr(controller, "kappa_min", None)
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def _estimate_summary(estimates: dict[str, float] | None, params) -> dict[str, Any]:
    """Final estimates and their relative errors against the plant's effective values."""
    if estimates is None:
        return {"estimates": None, "estimate_error": None}
    truth = {"J": params.J, "D": params.D, "U": params.U, "Fc": params.coulomb}
    return {"estimates": estimates,
            "estimate_error": {k: (v - truth[k]) / truth[k] if truth[k] else None
                               for k, v in estimates.items()}}


def run(scenario: Scenario, out_dir: str | Path | None = None,
        extra_sinks: tuple = (), plant=None) -> RunSummary:
    """Run every controller of a scenario on its plant.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario.
    out_dir : str or Path, optional
        Folder for ``summary.json`` and ``run.mcap``; nothing is written when None.
    extra_sinks : tuple of Sink
        More receivers of the recorded chunks (e.g. :class:`marc.viewer.LiveView`).
    plant : BenchPlant or IdealPlant, optional
        A plant already built for this scenario's plant section (a sweep worker's);
        built from the scenario when None.

    Returns
    -------
    RunSummary
        What ``summary.json`` holds: the plant's effective parameters and per controller
        the metrics of :mod:`marc.metrics`, or the error (naming the time) of a run that
        stopped.

    Raises
    ------
    marc.plant.PlantError
        If the plant cannot be built from the scenario.
    """
    if plant is None:
        plant = make_plant(scenario.plant, scenario.timing.Tu, scenario.seed)
    trajectory = SCurve.from_config(scenario.trajectory)
    n_ticks = scenario.n_ticks
    out = Path(out_dir) if out_dir is not None else None
    log = None
    if out is not None:
        log = McapLog(out / "run.mcap", scenario.timing.Tu,
                      metadata={"scenario": scenario.name, "plant": plant.kind,
                                "Tu": repr(scenario.timing.Tu), "ticks": str(n_ticks)})
    reversals = trajectory.reversal_times(scenario.duration)
    windows = ReversalWindows(reversals, scenario.analysis.reversal_window)
    change = scenario.plant.load_change
    after = None
    if change.time is not None:
        after = (plant.params.J * change.J_factor, plant.params.U * change.U_factor)
    trace = EstimatorTrace(change.time, after)
    coupling = CouplingLoad()
    sinks = (windows, trace, coupling) + ((log,) if log else ()) + tuple(extra_sinks)
    settle_tick = round(trajectory.period / scenario.timing.Tu)      # after the first period
    results: dict[str, ControllerSummary | FailedController] = {}
    context = context_for(scenario, plant.u_max)
    try:
        for cfg in scenario.controllers:
            try:
                controller = build_controller(cfg, out)
                stats = simulate(plant, controller, trajectory, scenario.timing, n_ticks,
                                 sinks, context=context, name=cfg.name,
                                 record_substeps=scenario.analysis.record_substeps,
                                 settle_tick=settle_tick)
            except (Divergence, ControllerError, PlantError, EntryError, ProgramError) as exc:
                results[cfg.name] = FailedController(error=str(exc))
                continue
            inter = stats.intersample_max_abs_error
            settled = stats.settled_rmsd
            results[cfg.name] = ControllerSummary(
                rmsd=stats.rmsd, settled_rmsd=None if math.isnan(settled) else settled,
                max_abs_error=stats.max_abs_error,
                intersample_max_abs_error=None if math.isnan(inter) else inter,
                **windows.summary(cfg.name), **coupling.summary(cfg.name),
                saturation_share=stats.saturated_ticks / max(stats.ticks, 1),
                **trace.summary(cfg.name, scenario.duration),
                kappa_min=_kappa_min(controller) if trace.estimates(cfg.name) else None,
                **_estimate_summary(trace.estimates(cfg.name), plant.params),
                wall_s=stats.wall_s, ticks=stats.ticks)
    finally:
        if log is not None:
            log.close()
    pids = [c.name for c in scenario.controllers if c.kind == "pid"]
    summary = RunSummary(
        scenario=scenario.name, plant=plant.kind, ticks=n_ticks,
        wall_s=sum(getattr(r, "wall_s", 0.0) for r in results.values()),
        duration=scenario.duration, seed=scenario.seed,
        plant_params=dataclasses.asdict(plant.params),     # at the end (after a load change)
        coupling_frequency_hz=plant.coupling_frequency,
        settle_time=settle_tick * scenario.timing.Tu,
        baseline=pids[0] if pids else scenario.controllers[0].name,
        reversals=reversals.tolist(), controllers=results)
    if out is not None:
        write_json_atomic(out / "summary.json", summary.to_json())
    return summary


def run_study(scenario: Scenario, out_dir: str | Path | None = None,
              plant_kind: str | None = None, progress: bool = False,
              sinks_for: Callable[[str], tuple] | None = None
              ) -> RunSummary | StudySummary:
    """Run a scenario, or each of its variants in turn, into a staged run folder.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario.
    out_dir : str or Path, optional
        Output folder, written through :func:`staged` (replaced as a whole when the run is
        complete); a variant writes into ``out_dir/<variant>/`` and the folder gets a
        ``summary.json`` with every variant's summary under ``variants``.
    plant_kind : {"bench", "ideal"}, optional
        Replaces ``plant.kind`` (of every variant).
    progress : bool
        Show a progress bar over the ticks on stderr.
    sinks_for : callable, optional
        ``sinks_for(variant)`` -> more sinks for that variant's run (``""`` without
        variants), e.g. a recorder of the time series.

    Returns
    -------
    RunSummary or StudySummary
        :func:`run`'s summary, or one per variant.

    Raises
    ------
    RunFolderError
        If the output folder cannot take the run (see :func:`staged`).
    marc.plant.PlantError
        If a variant's plant cannot be built (checked before anything runs).
    """
    for i, v in enumerate(scenario.variants):          # every plant builds, before any run
        try:
            make_plant(with_plant(v.scenario, plant_kind).plant, v.scenario.timing.Tu)
        except PlantError as exc:
            raise PlantError(f"variants[{i}] ({v.name}): {exc}") from None
    bar = Progress(estimate(scenario).ticks) if progress else None
    sinks = (bar,) if bar is not None else ()
    more = sinks_for or (lambda variant: ())
    try:
        if out_dir is None:
            return _study(scenario, None, plant_kind, sinks, more)
        with staged(out_dir) as stage:
            return _study(scenario, stage, plant_kind, sinks, more)
    finally:
        if bar is not None:
            bar.close()


def _study(scenario: Scenario, out: Path | None, plant_kind: str | None,
           sinks: tuple, more: Callable[[str], tuple]) -> RunSummary | StudySummary:
    if not scenario.variants:
        return run(with_plant(scenario, plant_kind), out, extra_sinks=sinks + more(""))
    variants = {v.name: run(with_plant(v.scenario, plant_kind),
                            out / v.name if out is not None else None,
                            extra_sinks=sinks + more(v.name))
                for v in scenario.variants}
    summary = StudySummary(scenario=scenario.name, variants=variants,
                           sets={v.name: v.overrides for v in scenario.variants})
    if out is not None:
        write_json_atomic(out / "summary.json", summary.to_json())
    return summary
