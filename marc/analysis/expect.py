"""The check of a scenario's ``expect`` block against a run's summary.

The metrics an expectation may name are the numbers of a controller's entry in
``summary.json``: the fields of :class:`~marc.results.summary.ControllerSummary`
(:data:`CONTROLLER_METRICS`, derived from the record). :func:`check_metric_names` checks a
scenario's expectations against them, and against what each controller can measure, when
its run is built; :func:`check_expectations` checks the claims after the run.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from typing import Any, Callable, Union

import typing_extensions

from marc.config import ControllerConfig, Expectation, MarcConfig, PythonConfig, Scenario
from marc.config.checks import METRIC_TERM
from marc.results.summary import ControllerSummary, FailedController, RunSummary, StudySummary
from marc.typed import InputError

__all__ = ["Outcome", "evaluate", "check_expectations", "check_metric_names",
           "CONTROLLER_METRICS"]

_FIELDS = frozenset(f.name for f in dataclasses.fields(ControllerSummary))

def _metric_names() -> frozenset[str]:
    """Every number of a controller's summary: its scalar fields, and a record's fields
    (``estimates.J``, ``estimate_error.Fc``, ...)."""
    hints = typing.get_type_hints(ControllerSummary)
    names = set()
    for f in dataclasses.fields(ControllerSummary):
        tp = hints[f.name]
        args = (set(typing.get_args(tp)) if typing.get_origin(tp) in (Union, types.UnionType)
                else {tp})
        if args & {int, float}:
            names.add(f.name)
        for a in args:
            if typing_extensions.is_typeddict(a):              # estimates.J, ...
                names.update(f"{f.name}.{p}" for p in typing.get_type_hints(a))
    return frozenset(names)


CONTROLLER_METRICS = _metric_names()
"""The metrics an ``expect`` may name, derived from :class:`ControllerSummary`."""


def _metric_missing(sc: Scenario, c: ControllerConfig, metric: str,
                    has_estimate: Callable[[ControllerConfig], bool]) -> str:
    """Why ``metric`` cannot exist for controller ``c`` in ``sc`` ("" when it can)."""
    runs = [v.scenario for v in sc.variants] or [sc]
    if metric.startswith(("estimates.", "estimate_error.")) or metric in ("rls_update_share",
                                                                          "kappa_min"):
        if isinstance(c, PythonConfig):
            if not has_estimate(c):
                return "needs an estimate(obs) hook (the class has none)"
        elif not (isinstance(c, MarcConfig) and c.adaptive):
            return "needs an adaptive controller (it has no estimator)"
        elif metric.endswith(".Fc") and not c.friction:
            return "needs friction: true (Fc is not estimated)"
    if metric == "recovery_time" and all(r.plant.load_change.time is None for r in runs):
        return "needs a plant.load_change (there is nothing to recover from)"
    if metric == "intersample_max_abs_error" and not all(r.analysis.record_substeps
                                                       for r in runs):
        return "needs analysis.record_substeps: true"
    for group, profile in (("step_response.", "step"), ("sine_response.", "sine")):
        if metric.startswith(group) and not all(r.trajectory.profile == profile
                                                for r in runs):
            return f"needs trajectory.profile: {profile}"
    if metric.startswith("sine_response.") and any(
            r.duration * 0.5 - r.timing.Tu < 1.0 / r.trajectory.frequency_hz for r in runs):
        return "needs a duration of more than two periods of the sine (the second half is measured)"
    return ""


def check_metric_names(sc: Scenario, has_estimate: Callable[[ControllerConfig], bool]) -> None:
    """Check that every metric an expectation names exists and its controller measures it.

    Parameters
    ----------
    sc : Scenario
        A loaded scenario (its expectations' form already checked).
    has_estimate : callable
        ``has_estimate(cfg)`` -> whether a ``kind: python`` controller's class has an
        ``estimate`` hook (its class is loaded when the run is built).

    Raises
    ------
    marc.typed.InputError
        ``expect[i].metric: ...`` naming the term and the reason.
    """
    controllers = {c.name: c for c in sc.controllers}
    for i, e in enumerate(sc.expect):
        for term in e.metric.split("/"):
            name, metric = METRIC_TERM.match(term).groups()
            if metric not in CONTROLLER_METRICS:
                raise InputError(f"expect[{i}].metric: {metric!r} is not a metric (one of "
                                 f"{', '.join(sorted(CONTROLLER_METRICS))})")
            why = _metric_missing(sc, controllers[name], metric, has_estimate)
            if why:
                raise InputError(f"expect[{i}].metric: {term.strip()} {why}")


@dataclass(frozen=True)
class Outcome:
    """One checked expectation.

    Attributes
    ----------
    expectation : Expectation
        What the scenario claimed.
    value : float or None
        The measured value (None when it could not be computed).
    ok : bool
        Whether the claim held.
    detail : str
        One line for the report.
    """

    expectation: Expectation
    value: float | None
    ok: bool
    detail: str


def _lookup(summary: RunSummary, term: str) -> float:
    name, _, path = term.strip().partition(".")
    result = summary.controllers.get(name)
    if result is None:
        raise KeyError(f"controller {name!r} has no result")
    if isinstance(result, FailedController):
        raise KeyError(f"controller {name!r} failed: {result.error}")
    metric, *keys = path.split(".")
    if metric not in _FIELDS:
        raise KeyError(f"{term.strip()} is not in the summary")
    node: Any = getattr(result, metric)
    for part in keys:
        if not isinstance(node, dict) or part not in node:
            raise KeyError(f"{term.strip()} is not in the summary")
        node = node[part]
    if node is None:
        raise KeyError(f"{term.strip()} is null")
    return float(node)


def evaluate(summary: RunSummary, metric: str) -> float:
    """Value of ``A.METRIC`` or ``A.METRIC / B.METRIC`` in a run summary.

    Parameters
    ----------
    summary : RunSummary
        One run's summary.
    metric : str
        The expression of an :class:`~marc.config.Expectation`.

    Returns
    -------
    float

    Raises
    ------
    KeyError
        If a controller or metric is missing or the controller failed.
    """
    terms = metric.split("/")
    value = _lookup(summary, terms[0])
    if len(terms) == 2:
        value /= _lookup(summary, terms[1])
    return value


def check_expectations(scenario: Scenario, summary: RunSummary | StudySummary) -> list[Outcome]:
    """Check every expectation of a scenario against a run summary.

    Bounds must hold in every variant (or in the expectation's ``variant``); a ``trend``
    must rise (fall) strictly from each variant to the next, in file order.

    Parameters
    ----------
    scenario : Scenario
        The scenario, with its ``expect`` block.
    summary : RunSummary or StudySummary
        The run's summary (one per variant when the scenario has variants).

    Returns
    -------
    list of Outcome
        One per expectation, in order.
    """
    runs = summary.runs()
    outcomes = []
    for e in scenario.expect:
        selected = {e.variant: runs[e.variant]} if e.variant else runs
        values: dict[str, float] = {}
        failure = ""
        for name, run_summary in selected.items():
            try:
                v = evaluate(run_summary, e.metric)
            except (KeyError, ZeroDivisionError) as exc:
                failure = f"{name + ': ' if name else ''}{exc}"
                break
            values[name] = abs(v) if e.abs else v
        label = f"|{e.metric}|" if e.abs else e.metric
        if failure:
            outcomes.append(Outcome(e, None, False, f"{label}: {failure}"))
            continue
        ok = all((e.min is None or v >= e.min) and (e.max is None or v <= e.max)
                 for v in values.values())
        seq = list(values.values())
        if e.trend:
            steps = [b - a for a, b in zip(seq, seq[1:])]
            ok = ok and all((d > 0) if e.trend == "increasing" else (d < 0) for d in steps)
        bounds = " and ".join(b for b in (f">= {e.min:g}" if e.min is not None else "",
                                          f"<= {e.max:g}" if e.max is not None else "",
                                          e.trend) if b)
        shown = ", ".join(f"{n}: {v:.4g}" if n else f"{v:.4g}" for n, v in values.items())
        value = seq[0] if len(seq) == 1 else None
        outcomes.append(Outcome(e, value, ok, f"{label} = {shown} (expected {bounds})"))
    return outcomes
