"""Run a scenario: every controller against the scenario's plant, logged and summarized.

This is the reusable entry point behind ``marc run`` (the CLI only parses and prints). A run
is built first (:func:`marc.runs.build.build_run`: plant and controllers, checked), then
each controller runs in the loop of :mod:`marc.sim.scheduler` with the metric sinks of
:mod:`marc.analysis.metrics` and the log of :mod:`marc.results.log_writer`, into a run folder of
:mod:`marc.runs.folders`.

A controller that diverges is a result, not a failure of the run: its entry in summary.json
says where and why, and the folder is replaced.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any, Callable

from marc.analysis.metrics import (CouplingLoad, EstimatorTrace, IntersampleError,
                                   ReversalWindows, TrackingError, response_sinks)
from marc.config import PythonConfig, Scenario, ScenarioError
from marc.control.interface import Context, ControllerError
from marc.results import McapLog
from marc.results.foxglove_layout import write_layout
from marc.results.summary import ControllerSummary, FailedController, RunSummary, StudySummary
from marc.runs.build import BuiltController, BuiltRun, build_run, context_for
from marc.runs.folders import RunFolderError, staged
from marc.runs.limits import Progress, estimate
from marc.sim.description import PlantError, PlantParams
from marc.sim.scheduler import Divergence, RunStats, simulate
from marc.system.files import write_json_atomic
from marc.system.supervise import activity, guard

__all__ = ["run", "run_study", "build_study", "NOTHING_RAN"]

NOTHING_RAN = "t = 0.0000 s (tick 0): "
"""How the error of a controller that failed before its first tick starts."""


def _kappa_min(controller: object) -> float | None:
    """The controller's PE threshold (its optional ``kappa_min`` attribute) if a number."""
    value = getattr(controller, "kappa_min", None)
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return float(value)
    return None


def _estimate_summary(estimates: dict[str, float] | None, params: PlantParams) -> dict[str, Any]:
    """Final estimates and their relative errors against the plant's effective values."""
    if estimates is None:
        return {"estimates": None, "estimate_error": None}
    truth = {"J": params.J, "D": params.D, "U": params.U, "Fc": params.coulomb}
    return {"estimates": estimates,
            "estimate_error": {k: (v - truth[k]) / truth[k] if truth[k] else None
                               for k, v in estimates.items()}}


def _simulate(built: BuiltRun, b: BuiltController, sinks: tuple, context: Context
              ) -> RunStats:
    """One controller's run of :func:`run`, told to its supervisor (marc.system.supervise)."""
    scenario = built.scenario
    activity(f"running controller {b.config.name} of {scenario.name}")
    try:
        return simulate(built.plant, b.controller, built.reference, scenario.rates,
                        scenario.n_ticks, sinks, context=context, name=b.config.name,
                        record_substeps=scenario.analysis.record_substeps,
                        initial=built.initial,
                        timeout=(b.config.timeout if isinstance(b.config, PythonConfig)
                                 else None))
    finally:
        guard()                                     # a copy the controller forked ends here
        activity("")


def run(built: BuiltRun, out_dir: str | Path | None = None, extra_sinks: tuple = ()
        ) -> RunSummary:
    """Run every controller of a built run on its plant.

    Parameters
    ----------
    built : BuiltRun
        The run, built by :func:`marc.runs.build.build_run`.
    out_dir : str or Path, optional
        Folder for ``summary.json`` and ``run.mcap``; nothing is written when None.
    extra_sinks : tuple of Sink
        More receivers of the recorded chunks (e.g. :class:`marc.view.viewer.LiveView`).

    Returns
    -------
    RunSummary
        What ``summary.json`` holds: the plant's effective parameters and per controller
        its metrics, or the error (naming the time) of a run that stopped.
    """
    guard()                                         # a copy the user's code forked ends here
    scenario, plant = built.scenario, built.plant
    Tu = scenario.timing.Tu
    trajectory = built.reference
    n_ticks = scenario.n_ticks
    out = Path(out_dir) if out_dir is not None else None
    log = None
    if out is not None:
        names = json.dumps([b.config.name for b in built.controllers])
        log = McapLog(out / "run.mcap", Tu, metadata={
            "scenario": scenario.name, "plant": plant.kind, "Tu": repr(Tu),
            "ticks": str(n_ticks), "controllers": names})
    reversals = trajectory.reversal_times(scenario.duration)
    period = trajectory.period                  # settled: after the first period, if any
    settle_tick = round(period / Tu) if period is not None else 0
    change = scenario.plant.load_change
    after = None
    if change.time is not None:
        after = (plant.params.J * change.J_factor, plant.params.U * change.U_factor)
    trace = EstimatorTrace(change.time, after)
    metrics = (TrackingError(settle_tick, plant.u_max), IntersampleError(trajectory, Tu),
               ReversalWindows(reversals, scenario.analysis.reversal_window), CouplingLoad(),
               *response_sinks(trajectory, scenario.duration))
    sinks = metrics + (trace,) + ((log,) if log else ()) + tuple(extra_sinks)
    results: dict[str, ControllerSummary | FailedController] = {}
    context = context_for(scenario, plant.u_max, str(out) if out is not None else None)
    try:
        for b in built.controllers:
            name = b.config.name
            try:
                stats = _simulate(built, b, sinks, context)
            except (Divergence, ControllerError, PlantError) as exc:
                results[name] = FailedController(error=str(exc))
                continue
            fields: dict[str, Any] = {}
            for sink in metrics:
                fields.update(sink.summary(name))
            estimates = trace.estimates(name)
            results[name] = ControllerSummary(
                **fields, **trace.summary(name, scenario.duration),
                kappa_min=_kappa_min(b.controller) if estimates else None,
                **_estimate_summary(estimates, plant.params),
                wall_s=stats.wall_s, ticks=stats.ticks)
    finally:
        if log is not None:
            log.close()
    summary = RunSummary(
        scenario=scenario.name, plant=plant.kind, ticks=n_ticks,
        wall_s=sum(getattr(r, "wall_s", 0.0) for r in results.values()),
        duration=scenario.duration, seed=scenario.seed,
        plant_params=dataclasses.asdict(plant.params),     # at the end (after a load change)
        coupling_frequency_hz=plant.coupling_frequency,
        settle_time=settle_tick * Tu, baseline=scenario.baseline_name,
        reversals=reversals.tolist(), controllers=results, torque_limit=plant.u_max)
    if out is not None:
        write_layout(out, list(results))
        write_json_atomic(out / "summary.json", summary.to_json())
    return summary


def build_study(scenario: Scenario, plant_kind: str | None = None) -> dict[str, BuiltRun]:
    """Build the run of a scenario, or of each of its variants, before any of them runs.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    plant_kind : {"bench", "ideal"}, optional
        Replaces ``plant.kind`` (of every variant).

    Returns
    -------
    dict of str to BuiltRun
        ``{"": run}`` without variants, else variant name -> its run.

    Raises
    ------
    marc.config.ScenarioError, marc.sim.plant.PlantError
        As :func:`marc.runs.build.build_run`; a variant's message starts with
        ``variants[i] (NAME):``.
    """
    if not scenario.variants:
        return {"": build_run(scenario, plant_kind)}
    built = {}
    for i, v in enumerate(scenario.variants):
        try:
            built[v.name] = build_run(v.scenario, plant_kind)
        except PlantError as exc:
            raise PlantError(f"variants[{i}] ({v.name}): {exc}") from None
        except ScenarioError as exc:
            raise ScenarioError(f"variants[{i}] ({v.name}): {exc}") from None
    return built


def run_study(scenario: Scenario, out_dir: str | Path | None = None,
              plant_kind: str | None = None, progress: bool = False,
              sinks_for: Callable[[str], tuple] | None = None,
              built: dict[str, BuiltRun] | None = None) -> RunSummary | StudySummary:
    """Run a scenario, or each of its variants in turn, into a staged run folder.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    out_dir : str or Path, optional
        Output folder, written through :func:`marc.runs.folders.staged` (replaced as a whole
        when the run is complete); a variant writes into ``out_dir/<variant>/`` and the
        folder gets a ``summary.json`` with every variant's summary under ``variants``.
    plant_kind : {"bench", "ideal"}, optional
        Replaces ``plant.kind`` (of every variant).
    progress : bool
        Show a progress bar over the ticks on stderr.
    sinks_for : callable, optional
        ``sinks_for(variant)`` -> more sinks for that variant's run (``""`` without
        variants), e.g. a recorder of the time series.
    built : dict of str to BuiltRun, optional
        The runs already built by :func:`build_study` (built here when None).

    Returns
    -------
    RunSummary or StudySummary
        :func:`run`'s summary, or one per variant.

    Raises
    ------
    marc.runs.folders.RunFolderError
        If the output folder cannot take the run (see :func:`marc.runs.folders.staged`).
    marc.config.ScenarioError, marc.sim.plant.PlantError
        If a run cannot be built (checked before anything runs).
    """
    if built is None:
        built = build_study(scenario, plant_kind)
    bar = Progress(estimate(scenario).ticks) if progress else None
    sinks = (bar,) if bar is not None else ()
    more = sinks_for or (lambda variant: ())
    try:
        if out_dir is None:
            return _study(scenario, built, None, sinks, more)
        with staged(out_dir) as stage:
            summary = _study(scenario, built, stage, sinks, more)
            _keep_earlier(Path(out_dir), stage, summary)
            return summary
    finally:
        if bar is not None:
            bar.close()


def _keep_earlier(out: Path, stage: Path, summary: RunSummary | StudySummary) -> None:
    """Refuse to replace an earlier run in ``out`` with one in which no controller ran a
    tick (a program that cannot start or says a bad hello, a reset() that raises): the
    earlier run is kept, this one stays in ``stage``."""
    runs = summary.runs().values()
    failed = [(name, r.error) for s in runs for name, r in s.controllers.items()
              if isinstance(r, FailedController) and r.error.startswith(NOTHING_RAN)]
    if not (out / "summary.json").is_file() or len(failed) < sum(len(s.controllers)
                                                                  for s in runs):
        return
    name, error = failed[0]
    raise RunFolderError(f"{out}: no controller ran a tick ({name}: {error}); the earlier run "
                         f"there is kept, this one is in {stage}")


def _study(scenario: Scenario, built: dict[str, BuiltRun], out: Path | None, sinks: tuple,
           more: Callable[[str], tuple]) -> RunSummary | StudySummary:
    if not scenario.variants:
        return run(built[""], out, extra_sinks=sinks + more(""))
    variants = {name: run(b, out / name if out is not None else None,
                          extra_sinks=sinks + more(name))
                for name, b in built.items()}
    summary = StudySummary(scenario=scenario.name, variants=variants,
                           sets={v.name: v.overrides for v in scenario.variants})
    if out is not None:
        write_json_atomic(out / "summary.json", summary.to_json())
    return summary
