"""Metrics of a run and the check of a scenario's ``expect`` block.

Controller metrics in ``summary.json`` (all on the true angle of motor 1, sampled at every
tick of Tu; the encoder reading is logged beside it):

``rmsd``            root-mean-square of theta_d - theta1 [rad]
``max_abs_error``   largest |theta_d - theta1| [rad]
``wall_s``          wall-clock time of the closed loop [s]
``ticks``           ticks of Tu that ran
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from marc.scenario import Expectation, Scenario

__all__ = ["Outcome", "evaluate", "check_expectations"]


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


def _lookup(summary: dict[str, Any], term: str) -> float:
    name, _, path = term.strip().partition(".")
    node: Any = summary["controllers"].get(name)
    if node is None:
        raise KeyError(f"controller {name!r} has no result")
    if "error" in node:
        raise KeyError(f"controller {name!r} failed: {node['error']}")
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(f"{term.strip()} is not in the summary")
        node = node[part]
    if node is None:
        raise KeyError(f"{term.strip()} is null")
    return float(node)


def evaluate(summary: dict[str, Any], metric: str) -> float:
    """Value of ``A.METRIC`` or ``A.METRIC / B.METRIC`` in a run summary.

    Parameters
    ----------
    summary : dict
        As written to ``summary.json``.
    metric : str
        The expression of an :class:`~marc.scenario.Expectation`.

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


def check_expectations(scenario: Scenario, summary: dict[str, Any]) -> list[Outcome]:
    """Check every expectation of a scenario against a run summary.

    Parameters
    ----------
    scenario : Scenario
        The scenario, with its ``expect`` block.
    summary : dict
        The run's summary.

    Returns
    -------
    list of Outcome
        One per expectation, in order.
    """
    outcomes = []
    for e in scenario.expect:
        bounds = " and ".join(b for b in (f">= {e.min:g}" if e.min is not None else "",
                                          f"<= {e.max:g}" if e.max is not None else "") if b)
        try:
            value = evaluate(summary, e.metric)
        except (KeyError, ZeroDivisionError) as exc:
            outcomes.append(Outcome(e, None, False, f"{e.metric}: {exc}"))
            continue
        ok = (e.min is None or value >= e.min) and (e.max is None or value <= e.max)
        outcomes.append(Outcome(e, value, ok, f"{e.metric} = {value:.4g} (expected {bounds})"))
    return outcomes
