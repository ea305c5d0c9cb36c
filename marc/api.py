"""The Python API: load a scenario, run it, get its metrics and time series as numpy arrays.

.. code-block:: python

    import marc

    sc = marc.load_scenario("scenarios/table3_bench.yaml", overrides={"duration": 2.0})
    result = marc.run(sc)                        # or marc.run(sc, plant="ideal", out="runs/x")
    pid = result.controllers["PID"]
    pid.rmsd, pid.max_abs_error                  # the metrics of summary.json [rad]
    pid.t, pid.theta_d, pid.theta1, pid.u        # the time series [s], [rad], [N m]

The numbers are those ``marc run`` prints and writes, to the bit: both call
:func:`marc.runs.runner.run_study`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marc.config import Scenario, load
from marc.results.summary import ControllerSummary, FailedController, RunSummary
from marc.runs.runner import run_study
from marc.sim.chunks import SIGNALS, Chunk, Series

__all__ = ["load_scenario", "run", "RunResult", "ControllerResult"]

_METRICS = frozenset(f.name for f in dataclasses.fields(ControllerSummary))


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file, as ``marc run`` does.

    Parameters
    ----------
    path : str or Path
        The scenario YAML file.
    overrides : dict, optional
        Dotted key -> value, validated like ``--set`` (e.g. ``{"plant.coulomb": 0.02,
        "controllers.PID.pole": 40}``).

    Returns
    -------
    Scenario

    Raises
    ------
    marc.config.ScenarioError
        Naming the field, the value and what was expected.
    """
    from marc.config import ScenarioError
    if overrides is not None and not isinstance(overrides, dict):
        raise ScenarioError(f"overrides: a {type(overrides).__name__} is not a mapping of "
                            f"dotted keys to values")
    return load(path, set_values=overrides)


@dataclass(kw_only=True, frozen=True)
class ControllerResult(Series):
    """One controller's run: its metrics as attributes and its time series as arrays.

    Every metric of summary.json is an attribute (``rmsd``, ``max_abs_error``,
    ``estimates``, ...; see :class:`marc.results.summary.ControllerSummary`); for a run that
    stopped they raise AttributeError naming the cause, and the series end at the tick
    before it. The time series are those of :class:`marc.sim.scheduler.Series` (``t``,
    ``theta_d``, ``omega_d``, ``alpha_d``, ``y``, ``theta1``, ``theta2``,
    ``coupling_torque``, ``u``, ``u_ff``, ``u_fb``), and:

    Attributes
    ----------
    name : str
        Controller name.
    error : str or None
        Why the run stopped (None when it completed).
    metrics : ControllerSummary or None
        The metrics (None when the run stopped).
    signals : dict of str to ndarray
        The controller's own ``signals``.
    estimator : dict of str to ndarray
        At each estimator call: ``t`` [s], ``J``, ``D``, ``U`` (and ``Fc``), ``kappa``,
        ``gate``, ``updated`` (empty without an estimator).
    """

    name: str
    error: str | None
    metrics: ControllerSummary | None
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    estimator: dict[str, np.ndarray] = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        if name in _METRICS:
            metrics = self.__dict__.get("metrics")
            if metrics is None:
                raise AttributeError(f"{self.__dict__.get('name')}: no {name}, the run "
                                     f"stopped ({self.__dict__.get('error')})")
            return getattr(metrics, name)
        raise AttributeError(name)


@dataclass
class RunResult:
    """A scenario's run, as :func:`run` returns it.

    Attributes
    ----------
    scenario : str
        Scenario name.
    summary : RunSummary or None
        The run's summary.json as a record (None for a study with variants).
    controllers : dict of str to ControllerResult
        By name (empty for a study with variants).
    variants : dict of str to RunResult
        For a scenario with variants, one result per variant.
    out : Path or None
        The run folder, when written.
    """

    scenario: str
    summary: RunSummary | None
    controllers: dict[str, ControllerResult]
    variants: dict[str, "RunResult"]
    out: Path | None


class _Series:
    """Keeps every chunk of every controller of one run; a scheduler sink."""

    def __init__(self) -> None:
        self.chunks: dict[str, list[Chunk]] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Keep the chunk (its arrays are the chunk's own)."""
        self.chunks.setdefault(controller, []).append(chunk)

    def result(self, name: str, entry: ControllerSummary | FailedController) -> ControllerResult:
        chunks = self.chunks.get(name, [])
        arrays = {s: np.concatenate([getattr(c, s) for c in chunks]) if chunks else np.zeros(0)
                  for s in SIGNALS}
        signals = {}
        if chunks and chunks[0].signals:
            signals = {s: np.concatenate([c.signals[s] for c in chunks])
                       for s in chunks[0].signals}
        events = [e for c in chunks for e in c.estimator]
        estimator: dict[str, np.ndarray] = {}
        if events:
            fields = ["J", "D", "U"] + (["Fc"] if events[0].record.Fc is not None else [])
            estimator["t"] = np.array([e.t for e in events])
            for f in (*fields, "kappa", "gate", "updated"):
                estimator[f] = np.array([getattr(e.record, f) for e in events],
                                        dtype=bool if f in ("gate", "updated") else float)
        failed = isinstance(entry, FailedController)
        return ControllerResult(name=name, error=entry.error if failed else None,
                                metrics=None if failed else entry, signals=signals,
                                estimator=estimator, **arrays)


def _result(summary: RunSummary, series: _Series, out: Path | None) -> RunResult:
    return RunResult(scenario=summary.scenario, summary=summary,
                     controllers={n: series.result(n, e) for n, e in summary.controllers.items()},
                     variants={}, out=out)


def run(scenario: Scenario | str | Path, plant: str | None = None,
        out: str | Path | None = None, progress: bool = False) -> RunResult:
    """Run every controller of a scenario (each variant in turn), as ``marc run`` does.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario from :func:`load_scenario`, or the path of its file.
    plant : {"bench", "ideal"}, optional
        Replaces ``plant.kind``, like ``--plant``.
    out : str or Path, optional
        Also write the run folder (summary.json, run.mcap), replaced whole as by
        ``marc run --out``; nothing is written when None.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    RunResult

    Raises
    ------
    marc.config.ScenarioError
        If ``scenario`` is a path to an invalid file, or ``plant`` is not a plant kind.
    marc.runs.runner.RunFolderError
        If ``out`` cannot take the run.
    marc.sim.plant.PlantError
        If the plant cannot be built.
    """
    from marc.config import ScenarioError
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if plant not in (None, "bench", "ideal"):
        raise ScenarioError(f"plant: {plant!r} is not one of bench, ideal")
    if out is not None and not isinstance(out, (str, Path)):
        raise ScenarioError(f"out: {out!r} is not a folder path")
    recorders: dict[str, _Series] = {}

    def sinks_for(variant: str) -> tuple:
        recorders[variant] = _Series()
        return (recorders[variant],)

    summary = run_study(scenario, out, plant, progress, sinks_for)
    folder = Path(out) if out is not None else None
    if isinstance(summary, RunSummary):
        return _result(summary, recorders[""], folder)
    variants = {name: _result(s, recorders[name], folder / name if folder else None)
                for name, s in summary.variants.items()}
    return RunResult(scenario=summary.scenario, summary=None, controllers={},
                     variants=variants, out=folder)
