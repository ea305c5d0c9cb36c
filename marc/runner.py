"""Run a scenario: every controller against the scenario's plant, logged and summarized.

This is the reusable entry point behind ``marc run`` (the CLI only parses and prints).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from marc.control import build_controller
from marc.log import McapLog
from marc.metrics import CouplingLoad, EstimatorTrace, ReversalWindows
from marc.plant import PlantError, make_plant
from marc.scenario import Scenario
from marc.scheduler import Divergence, simulate
from marc.trajectory import SCurve

__all__ = ["run", "run_study", "write_json_atomic", "with_plant"]


def with_plant(scenario: Scenario, kind: str | None) -> Scenario:
    """The scenario with ``plant.kind`` replaced (``--plant``); unchanged for None."""
    if kind is None or kind == scenario.plant.kind:
        return scenario
    return dataclasses.replace(scenario, plant=dataclasses.replace(scenario.plant, kind=kind))


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` through a temporary file and a rename: never half a file.

    Parameters
    ----------
    path : Path
        Destination.
    data : Any
        JSON-serializable data.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)              # mkstemp makes 0600; use the usual mode
        with os.fdopen(fd, "w") as f:
            json.dump(data, f, indent=2, sort_keys=False)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def _estimate_summary(estimates: dict[str, float] | None, params) -> dict[str, Any]:
    """Final estimates and their relative errors against the plant's effective values."""
    if estimates is None:
        return {"estimates": None, "estimate_error": None}
    truth = {"J": params.J, "D": params.D, "U": params.U, "Fc": params.coulomb}
    return {"estimates": estimates,
            "estimate_error": {k: (v - truth[k]) / truth[k] if truth[k] else None
                               for k, v in estimates.items()}}


def run(scenario: Scenario, out_dir: str | Path | None = None,
        extra_sinks: tuple = (), plant=None) -> dict[str, Any]:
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
    dict
        The summary (as written to ``summary.json``): scenario, plant, ticks, wall_s,
        plant_params (the true J, D, U, Coulomb torque) and per controller the metrics of
        :mod:`marc.metrics`, or ``error`` (a message naming the time) for a run that failed.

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
    windows = ReversalWindows(reversals,
                              scenario.analysis.reversal_window, scenario.timing.Tu)
    change = scenario.plant.load_change
    after = None
    if change.time is not None:
        after = (plant.params.J * change.J_factor, plant.params.U * change.U_factor)
    trace = EstimatorTrace(scenario.timing.Tu, change.time, after)
    coupling = CouplingLoad()
    sinks = (windows, trace, coupling) + ((log,) if log else ()) + tuple(extra_sinks)
    settle_tick = round(trajectory.period / scenario.timing.Tu)      # after the first period
    results: dict[str, Any] = {}
    try:
        for cfg in scenario.controllers:
            controller = build_controller(cfg, scenario.nominal, scenario.timing, plant.u_max)
            try:
                stats = simulate(plant, controller, trajectory, scenario.timing, n_ticks,
                                 sinks=sinks, record_substeps=scenario.analysis.record_substeps,
                                 settle_tick=settle_tick)
            except (Divergence, PlantError) as exc:
                results[cfg.name] = {"error": str(exc)}
                continue
            inter = stats.intersample_max_abs_error
            settled = stats.settled_rmsd
            results[cfg.name] = {"rmsd": stats.rmsd,
                                 "settled_rmsd": None if math.isnan(settled) else settled,
                                 "max_abs_error": stats.max_abs_error,
                                 "intersample_max_abs_error": None if math.isnan(inter) else inter,
                                 **windows.summary(cfg.name),
                                 **coupling.summary(cfg.name),
                                 "saturation_share": stats.saturated_ticks / max(stats.ticks, 1),
                                 **trace.summary(cfg.name, scenario.duration),
                                 **_estimate_summary(controller.estimates, plant.params),
                                 "wall_s": stats.wall_s, "ticks": stats.ticks}
    finally:
        if log is not None:
            log.close()
    pids = [c.name for c in scenario.controllers if c.kind == "pid"]
    summary = {
        "scenario": scenario.name,
        "plant": plant.kind,
        "ticks": n_ticks,
        "wall_s": sum(r.get("wall_s", 0.0) for r in results.values()),
        "duration": scenario.duration,
        "seed": scenario.seed,
        "plant_params": dataclasses.asdict(plant.params),     # at the end (after a load change)
        "coupling_frequency_hz": plant.coupling_frequency,
        "settle_time": settle_tick * scenario.timing.Tu,
        "baseline": pids[0] if pids else scenario.controllers[0].name,
        "reversals": reversals.tolist(),
        "controllers": results,
    }
    if out is not None:
        write_json_atomic(out / "summary.json", summary)
    return summary


def run_study(scenario: Scenario, out_dir: str | Path | None = None,
              plant_kind: str | None = None) -> dict[str, Any]:
    """Run a scenario, or each of its variants in turn.

    Parameters
    ----------
    scenario : Scenario
        Validated scenario.
    out_dir : str or Path, optional
        Output folder; a variant writes into ``out_dir/<variant>/`` and the folder gets a
        ``summary.json`` with every variant's summary under ``variants``.
    plant_kind : {"bench", "ideal"}, optional
        Replaces ``plant.kind`` (of every variant).

    Returns
    -------
    dict
        :func:`run`'s summary, or ``{"scenario", "variants": {name: summary}}``.
    """
    if not scenario.variants:
        return run(with_plant(scenario, plant_kind), out_dir)
    out = Path(out_dir) if out_dir is not None else None
    variants = {v.name: run(with_plant(v.scenario, plant_kind),
                            out / v.name if out is not None else None)
                for v in scenario.variants}
    summary = {"scenario": scenario.name, "variants": variants}
    if out is not None:
        write_json_atomic(out / "summary.json", summary)
    return summary
