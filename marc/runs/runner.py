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
import math
from pathlib import Path
from typing import Any, Callable

from marc.analysis.metrics import (CouplingLoad, EstimatorTrace, IntersampleError,
                                   ReversalWindows, TrackingError, response_sinks)
from marc.config import Scenario, ScenarioError
from marc.control.interface import ControllerError
from marc.results import McapLog
from marc.results.foxglove_layout import write_layout
from marc.results.summary import ControllerSummary, FailedController, RunSummary, StudySummary
from marc.runs.build import BuiltRun, build_run, context_for
from marc.runs.folders import staged
from marc.runs.limits import Progress, estimate
from marc.sim.description import PlantError, PlantParams
from marc.sim.scheduler import Divergence, simulate
from marc.system.files import write_json_atomic

__all__ = ["run", "run_study", "build_study"]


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
    scenario, plant = built.scenario, built.plant
    Tu = scenario.timing.Tu
    trajectory = built.reference
    n_ticks = scenario.n_ticks
    out = Path(out_dir) if out_dir is not None else None
    log = None
    if out is not None:
        log = McapLog(out / "run.mcap", Tu,
                      metadata={"scenario": scenario.name, "plant": plant.kind,
                                "Tu": repr(Tu), "ticks": str(n_ticks)})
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
                stats = simulate(plant, b.controller, trajectory, scenario.rates, n_ticks,
                                 sinks, context=context, name=name,
                                 record_substeps=scenario.analysis.record_substeps,
                                 initial=built.initial)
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
            return _study(scenario, built, stage, sinks, more)
    finally:
        if bar is not None:
            bar.close()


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
