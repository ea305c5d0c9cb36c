"""``marc compare``: every controller of a scenario on the bench and on the ideal model.

Both runs use the same scenario (controllers, trajectory, seed, nominal model, friction,
actuator and encoder); only ``plant.kind`` differs, so the difference is what the bench's
two bodies (coupling compliance, unequal sides) do to controllers designed on eq. 2. A
third run, the ideal plant without friction (``DIR/ideal_frictionless/``), separates what
friction does: ideal minus frictionless ideal. Writes ``DIR/bench/``, ``DIR/ideal/`` and
``DIR/ideal_frictionless/`` (each a normal run folder), ``DIR/compare.json``,
``DIR/compare.mcap`` with the bench-minus-ideal trace of every controller, and
``DIR/compare.png``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from marc.config import Scenario, ScenarioError
from marc.plots import plot_compare
from marc.results import McapLog, read_log
from marc.results.summary import ControllerSummary, FailedController
from marc.runs.build import build_run
from marc.runs.runner import run
from marc.sim.chunks import Chunk
from marc.sim.description import frictionless
from marc.sim.plant import make_plant
from marc.system.files import write_json_atomic

__all__ = ["compare", "format_compare", "failed_controllers", "Comparison",
           "ControllerComparison", "RUNS"]

RUNS = ("bench", "ideal", "ideal_frictionless")
"""The three runs of a comparison, each a run folder under the comparison's folder."""


@dataclass
class ControllerComparison:
    """One controller on the three plants, and the differences [rad].

    Attributes
    ----------
    bench, ideal, ideal_frictionless : ControllerSummary or FailedController
        Its result on each plant.
    rmsd_difference, max_abs_error_difference : float or None
        Bench minus ideal (None when either run stopped).
    friction_rmsd_difference : float or None
        Ideal minus frictionless ideal: what friction adds (None when either run stopped).
    """

    bench: ControllerSummary | FailedController
    ideal: ControllerSummary | FailedController
    ideal_frictionless: ControllerSummary | FailedController
    rmsd_difference: float | None = None
    max_abs_error_difference: float | None = None
    friction_rmsd_difference: float | None = None

    def errors(self) -> list[str]:
        """``"PLANT: ERROR"`` of each run that stopped."""
        return [f"{kind}: {r.error}" for kind, r in zip(RUNS, (self.bench, self.ideal,
                                                               self.ideal_frictionless))
                if isinstance(r, FailedController)]


@dataclass
class Comparison:
    """What ``compare.json`` holds.

    Attributes
    ----------
    scenario : str
        Scenario name.
    controllers : dict of str to ControllerComparison
        By name, in the scenario's order.
    plant_params : dict of str to dict
        Each run's effective plant parameters, by run (:data:`RUNS`).
    """

    scenario: str
    controllers: dict[str, ControllerComparison]
    plant_params: dict[str, dict[str, float]]

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``compare.json``."""
        return dataclasses.asdict(self)


def compare(scenario: Scenario, out_dir: str | Path,
            sinks_for: Callable[[str], tuple] | None = None) -> Comparison:
    """Run the scenario on the three plants and write the comparison.

    Parameters
    ----------
    scenario : Scenario
        A scenario without variants.
    out_dir : str or Path
        Output folder.
    sinks_for : callable, optional
        ``sinks_for(run)`` -> more sinks for the run on that plant (one of :data:`RUNS`),
        e.g. a progress bar.

    Returns
    -------
    Comparison

    Raises
    ------
    ScenarioError
        If the scenario has variants (compare one of them with ``--set``).
    """
    if scenario.variants:
        raise ScenarioError("variants: marc compare runs one scenario; pick a variant's values "
                            "with --set (e.g. --set plant.coulomb=0.02)")
    out = Path(out_dir)
    more = sinks_for or (lambda kind: ())
    kept = {kind: _Kept() for kind in ("bench", "ideal")}
    built = {kind: build_run(scenario, kind) for kind in ("bench", "ideal")}
    ideal = build_run(scenario, "ideal")
    smooth = frictionless(ideal.description)
    built["ideal_frictionless"] = dataclasses.replace(
        ideal, description=smooth,
        plant=make_plant("ideal", smooth, scenario.timing.Tu, scenario.seed))
    runs = {kind: run(built[kind], out / kind, extra_sinks=tuple(more(kind)) + (kept[kind],))
            for kind in ("bench", "ideal")}
    runs["ideal_frictionless"] = run(built["ideal_frictionless"], out / "ideal_frictionless",
                                     extra_sinks=more("ideal_frictionless"))
    logs = {kind: read_log(out / kind / "run.mcap") for kind in ("bench", "ideal")}
    table: dict[str, ControllerComparison] = {}
    with McapLog(out / "compare.mcap", scenario.timing.Tu,
                 metadata={"scenario": scenario.name, "content": "bench minus ideal"}) as log:
        for name in runs["bench"].controllers:
            b, i, f = (runs[kind].controllers[name] for kind in RUNS)
            entry = ControllerComparison(b, i, f)
            if isinstance(i, ControllerSummary) and isinstance(f, ControllerSummary):
                entry.friction_rmsd_difference = i.rmsd - f.rmsd
            if isinstance(b, ControllerSummary) and isinstance(i, ControllerSummary):
                entry.rmsd_difference = b.rmsd - i.rmsd
                entry.max_abs_error_difference = b.max_abs_error - i.max_abs_error
                lb, li = kept["bench"].signals(name), kept["ideal"].signals(name)
                m = min(len(lb["u"]), len(li["u"]))
                log.write_difference(name, {f: lb[f][:m] - li[f][:m] for f in lb})
            table[name] = entry
    comparison = Comparison(scenario=scenario.name, controllers=table,
                            plant_params={k: r.plant_params for k, r in runs.items()})
    write_json_atomic(out / "compare.json", comparison.to_json())
    plot_compare(runs["bench"], runs["ideal"], logs["bench"], logs["ideal"], out)
    return comparison


class _Kept:
    """A sink that keeps theta1, error and u of every controller unrounded (the log rounds
    them to 21 significant bits, too coarse for the difference of two angles of 1.6 rad that
    differ by micro-radians)."""

    def __init__(self) -> None:
        self._chunks: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        self._chunks.setdefault(controller, []).append(
            (chunk.theta1.copy(), chunk.theta_d - chunk.theta1, chunk.u.copy()))

    def signals(self, controller: str) -> dict[str, np.ndarray]:
        """Field of :data:`marc.results.log_format.DIFFERENCE_FIELDS` -> its values over the run."""
        parts = list(zip(*self._chunks.get(controller, []))) or [(), (), ()]
        return {f: np.concatenate(p) if p else np.zeros(0)
                for f, p in zip(("theta1", "error", "u"), parts)}


def failed_controllers(comparison: Comparison) -> list[str]:
    """Names of the controllers whose run failed on any of the three plants.

    Parameters
    ----------
    comparison : Comparison
        As returned by :func:`compare`.

    Returns
    -------
    list of str
    """
    return [name for name, e in comparison.controllers.items() if e.errors()]


def format_compare(comparison: Comparison) -> str:
    """Side-by-side table of a comparison.

    Parameters
    ----------
    comparison : Comparison
        As returned by :func:`compare`.

    Returns
    -------
    str
    """
    w = max(10, *(len(n) for n in comparison.controllers))
    lines = [f"scenario {comparison.scenario}: bench vs ideal (one rigid body with the same "
             f"friction and actuator) and ideal without friction;",
             "  errors in rad; difference = bench - ideal, friction = ideal - no friction",
             f"{'controller':<{w}} {'RMSD bench':>11} {'RMSD ideal':>11} {'difference':>11} "
             f"{'no friction':>11} {'friction':>10} "
             f"{'max bench':>10} {'max ideal':>10}"]
    estimates = []
    for name, e in comparison.controllers.items():
        errors = e.errors()
        if errors:
            lines.append(f"{name:<{w}} FAILED: " + "; ".join(errors))
            continue
        b, i, f = e.bench, e.ideal, e.ideal_frictionless
        if b.estimates and i.estimates:
            estimates.append(f"{name} final estimates, bench / ideal: D = "
                             f"{b.estimates['D']:.3e} / {i.estimates['D']:.3e} N m s/rad, "
                             f"J = {b.estimates['J']:.3e} / {i.estimates['J']:.3e} kg m^2")
        lines.append(f"{name:<{w}} {b.rmsd:>11.4e} {i.rmsd:>11.4e} "
                     f"{e.rmsd_difference:>+11.3e} {f.rmsd:>11.4e} "
                     f"{e.friction_rmsd_difference:>+10.3e} "
                     f"{b.max_abs_error:>10.3e} "
                     f"{i.max_abs_error:>10.3e}")
    lines += estimates
    return "\n".join(lines)
