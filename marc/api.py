"""The Python API: load a scenario, run it or read a stored run back, and get its metrics and
time series as numpy arrays and pandas DataFrames.

.. code-block:: python

    import marc

    sc = marc.load_scenario("scenarios/table3_bench.yaml", overrides={"duration": 2.0})
    result = marc.run(sc)                        # or marc.run(sc, plant="ideal", out="runs/x")
    pid = result.controllers["PID"]
    pid.rmsd, pid.max_abs_error                  # the metrics of summary.json [rad]
    pid.t, pid.theta_d, pid.theta1, pid.u        # the time series [s], [rad], [N m]
    pid.tracking_error                           # theta_d - theta1 [rad]
    pid.frames["ticks"]                          # a DataFrame indexed by t [s]

    stored = marc.read_run("runs/x")             # the same type, from the run folder

The numbers are those ``marc run`` prints and writes, to the bit: both call
:func:`marc.runs.runner.run_study`. A stored run's series are the log's: marc's own signals
to 21 significant bits (:data:`marc.results.stored.LOG_PRECISION`), the metrics those of
summary.json.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from marc.config import Scenario, load
from marc.results.stored import (RunInputError, estimator_columns, frame, read_folder,
                                 run_folder, tick_columns)
from marc.results.summary import (ControllerSummary, FailedController, RunSummary, StudySummary,
                                  read_summary)
from marc.runs.runner import run_study
from marc.sim.chunks import SIGNALS, Chunk, Series

__all__ = ["load_scenario", "run", "read_run", "RunResult", "ControllerResult", "Summary"]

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


class Summary(dict):
    """A run's summary.json: the JSON object itself (``json.dumps(summary)`` works), whose
    attributes are those of its typed record (:class:`marc.results.summary.RunSummary`:
    ``summary.controllers``, ``summary.plant_params``, ``summary.to_json()``, ...).

    Parameters
    ----------
    record : RunSummary
        The typed summary.

    Attributes
    ----------
    record : RunSummary
        The typed summary.
    """

    def __init__(self, record: RunSummary) -> None:
        super().__init__(record.to_json())
        self.__dict__["record"] = record

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.__dict__["record"], name)

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(dir(self.__dict__["record"])))


@dataclass(kw_only=True, frozen=True)
class ControllerResult(Series):
    """One controller's run: its metrics as attributes and its time series as arrays and
    DataFrames.

    Every metric of summary.json is an attribute (``rmsd``, ``max_abs_error``,
    ``estimates``, ...; see :class:`marc.results.summary.ControllerSummary`, and
    ``dir()``); for a run that stopped they raise AttributeError naming the cause, and the
    series end at the tick before it. The time series are those of
    :class:`marc.sim.chunks.Series` (``t`` [s], ``theta_d``, ``omega_d``, ``alpha_d``,
    ``y``, ``theta1``, ``theta2`` [rad], ``coupling_torque``, ``u``, ``u_ff``, ``u_fb``,
    ``disturbance`` [N m]; NaN where an older log lacks one), and:

    Attributes
    ----------
    name : str
        Controller name.
    failure : str or None
        Why the run stopped (None when it completed; read from a killed run, None when its
        series holds every tick, else where it stops and why, or that it is not in the
        log). ``error``, its former name, still
        works for one release, with a DeprecationWarning.
    metrics : ControllerSummary or None
        The metrics (None when the run stopped, or a killed run has no summary.json).
    signals : dict of str to ndarray
        The controller's own ``signals``, one value per tick.
    estimator : dict of str to ndarray
        At each estimator call: ``t`` [s], ``J``, ``D``, ``U`` (and ``Fc``), ``kappa``,
        ``gate``, ``updated`` (empty without an estimator).
    tracking_error : ndarray, shape (n,)
        theta_d - theta1 at each tick [rad] (the log's ``error``).
    twist : ndarray, shape (n,)
        theta2 - theta1 at each tick [rad].
    frames : dict of str to pandas.DataFrame
        ``"ticks"``: every per-tick signal (the log's ``ticks`` fields and the controller's
        ``signals.<name>``); ``"estimator"``: one row per estimator call (absent without
        one). Indexed by ``t`` [s]; ``attrs["units"]`` gives every column's SI unit.
    """

    name: str
    failure: str | None
    metrics: ControllerSummary | None
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    estimator: dict[str, np.ndarray] = field(default_factory=dict)
    tracking_error: np.ndarray | None = None
    twist: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.tracking_error is None:
            object.__setattr__(self, "tracking_error", self.theta_d - self.theta1)
        if self.twist is None:
            object.__setattr__(self, "twist", self.theta2 - self.theta1)

    @property
    def error(self) -> str | None:
        """Why the run stopped: deprecated, use ``failure`` (the tracking error is
        ``tracking_error``)."""
        warnings.warn("ControllerResult.error is renamed ControllerResult.failure (why the "
                      "run stopped); the tracking error is ControllerResult.tracking_error",
                      DeprecationWarning, stacklevel=2)
        return self.failure

    def __getattr__(self, name: str) -> Any:
        if name in _METRICS:
            metrics = self.__dict__.get("metrics")
            failure = self.__dict__.get("failure")
            if metrics is None and failure is None:       # read from a killed run
                raise AttributeError(f"{self.__dict__.get('name')}: no {name}: it ran to its "
                                     f"end, but the run was killed before it wrote "
                                     f"summary.json")
            if metrics is None:
                raise AttributeError(f"{self.__dict__.get('name')}: no {name}, the run "
                                     f"stopped ({failure})")
            return getattr(metrics, name)
        raise AttributeError(name)

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | _METRICS)

    def columns(self) -> dict[str, np.ndarray]:
        """The per-tick columns, in the log's order: ``t`` [s], the log's tick fields, then
        ``signals.<name>``.

        Returns
        -------
        dict of str to ndarray
        """
        arrays = {s: getattr(self, s) for s in SIGNALS}
        arrays.update(error=self.tracking_error, twist=self.twist)
        arrays.update({f"signals.{s}": v for s, v in self.signals.items()})
        return tick_columns(arrays)

    @cached_property
    def frames(self) -> dict[str, Any]:
        """The series as DataFrames indexed by t [s] (see the class's Attributes)."""
        out = {"ticks": frame(self.columns(), {"controller": self.name})}
        if self.estimator:
            out["estimator"] = frame(dict(self.estimator), {"controller": self.name})
        return out


@dataclass
class RunResult:
    """A scenario's run, as :func:`run` returns it and :func:`read_run` reads it back.

    Attributes
    ----------
    scenario : str
        Scenario name.
    summary : Summary or None
        The run's summary.json (a dict, with the typed record's attributes; None for a
        study with variants, or a killed run).
    controllers : dict of str to ControllerResult
        By name (empty for a study with variants).
    variants : dict of str to RunResult
        For a scenario with variants, one result per variant.
    out : Path or None
        The run folder, when written (or read).
    complete : bool
        Every controller ran and was logged to the end (False for a killed run's log).
    stopped : str or None
        Where and why a stored log stops, when it is not complete.
    """

    scenario: str
    summary: Summary | None
    controllers: dict[str, ControllerResult]
    variants: dict[str, "RunResult"]
    out: Path | None
    complete: bool = True
    stopped: str | None = None

    def table(self, channel: str = "ticks") -> Any:
        """One long DataFrame of every controller: a ``controller`` column and the frame
        of ``channel`` (see :attr:`ControllerResult.frames`), indexed by t [s].

        Parameters
        ----------
        channel : {"ticks", "estimator"}
            Which frames.

        Returns
        -------
        pandas.DataFrame
            Units in ``attrs["units"]``.
        """
        import pandas as pd
        parts = [c.frames[channel].assign(controller=n)
                 for n, c in self.controllers.items() if channel in c.frames]
        if not parts:
            return frame({})
        out = pd.concat([p[["controller", *p.columns[:-1]]] for p in parts])
        units = {k: v for p in parts for k, v in p.attrs["units"].items()}
        out.attrs = {"units": {"controller": "", **units},
                     "meaning": {"controller": "controller name",
                                 **{k: v for p in parts for k, v in p.attrs["meaning"].items()}}}
        return out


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
        return ControllerResult(name=name, failure=entry.error if failed else None,
                                metrics=None if failed else entry, signals=signals,
                                estimator=estimator, **arrays)


def _result(summary: RunSummary, series: _Series, out: Path | None) -> RunResult:
    return RunResult(scenario=summary.scenario, summary=Summary(summary),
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


def _stored(name: str, arrays: dict[str, np.ndarray], entry: Any) -> ControllerResult:
    """A controller's result from its log arrays and its summary entry (None: unknown)."""
    n = len(arrays.get("t", ()))
    series = {s: np.asarray(arrays[s], dtype=float) if s in arrays else np.full(n, np.nan)
              for s in SIGNALS}
    series["t"] = np.asarray(arrays.get("t", np.zeros(0)), dtype=float)
    est = estimator_columns(arrays)
    if "Fc" in est and np.isnan(est["Fc"]).all():
        del est["Fc"]
    for f in ("gate", "updated"):
        if f in est:
            est[f] = est[f] > 0.5
    failure = entry if isinstance(entry, str) else (
        entry.error if isinstance(entry, FailedController) else None)
    return ControllerResult(
        name=name, failure=failure,
        metrics=entry if isinstance(entry, ControllerSummary) else None,
        signals={f.removeprefix("signals."): v for f, v in arrays.items()
                 if f.startswith("signals.")},
        estimator=est, tracking_error=arrays.get("error"), twist=arrays.get("twist"),
        **series)


def read_run(path: str | Path, controllers: list[str] | str | None = None) -> RunResult:
    """Read a run folder back: the same :class:`RunResult` as :func:`run` returns.

    Reads runs of every marc version (:mod:`marc.results.legacy`), a killed run's hidden
    ``.NAME.partial-XXXX`` folder (no summary.json: no metrics; the log up to its last
    complete chunk), and a scenario with variants (one result per variant).

    Parameters
    ----------
    path : str or Path
        A folder written by ``marc run`` (or ``marc.run(..., out=...)``), or its run.mcap
        or summary.json.
    controllers : list of str, or str, optional
        Only these controllers (default: all); a str is one name.

    Returns
    -------
    RunResult
        ``complete`` is False and ``stopped`` says where the log ends when it is cut short
        or damaged; what comes before is read.

    Raises
    ------
    marc.RunInputError
        If ``path`` is not a run folder, its run.mcap or summary.json (a marc compare
        folder: the message names its bench/ and ideal/ runs), or a controller is not in
        the run.
    marc.RunFileError
        If summary.json or the log is unusable (nothing readable: empty, not MCAP, cut or
        damaged before its first complete chunk). A log damaged later is read up to there
        (``complete`` False, ``stopped`` saying where).
    OSError
        If a file cannot be read.
    """
    if isinstance(controllers, str):                  # one name, not its characters
        controllers = [controllers]
    folder = run_folder(path)
    if (folder / "summary.json").is_file() and not (folder / "compare.json").is_file():
        study = read_summary(folder / "summary.json")
        if isinstance(study, StudySummary):
            variants = {v: read_run(folder / v, controllers) for v in study.variants}
            return RunResult(scenario=study.scenario, summary=None, controllers={},
                             variants=variants, out=folder,
                             complete=all(v.complete for v in variants.values()),
                             stopped=next((v.stopped for v in variants.values() if v.stopped),
                                          None))
    stored = read_folder(path)
    entries: dict[str, Any] = dict(stored.summary.controllers) if stored.summary else {}
    if stored.summary is None:
        entries = dict(stored.failures)
    for n in stored.controllers:
        entries.setdefault(n, None)
    names = list(entries)
    unknown = [n for n in controllers or () if n not in entries]
    if unknown:
        raise RunInputError(f"{folder}: no controller {unknown[0]!r} in this run (it has "
                            f"{', '.join(names)})")
    chosen = [n for n in names if controllers is None or n in controllers]
    return RunResult(
        scenario=stored.scenario,
        summary=Summary(stored.summary) if stored.summary is not None else None,
        controllers={n: _stored(n, stored.arrays.get(n, {}), entries[n]) for n in chosen},
        variants={}, out=stored.folder, complete=stored.complete, stopped=stored.stopped)
