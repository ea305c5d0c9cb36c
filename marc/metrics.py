"""Metrics of a run and the check of a scenario's ``expect`` block.

Controller metrics in ``summary.json`` (all on the true angle of motor 1, sampled at every
tick of Tu; the encoder reading is logged beside it):

``rmsd``                       root-mean-square of e = theta_d - theta1 [rad]
``settled_rmsd``               the same after the first period of the reference (from
                               t = 2 (move_time + dwell) on), without the start-up [rad]
``max_abs_error``              largest |e| at the ticks [rad]
``intersample_max_abs_error``  largest |e| over every physics substep, between the ticks
                               too [rad] (``analysis.record_substeps``)
``reversal_peaks``             per velocity reversal of the reference (the start of every
                               move but the first), the largest |e| in the window
                               [t_r, t_r + ``analysis.reversal_window``) [rad]
``reversal_peak``              their mean [rad]
``reversal_share``             share of the run's sum of e^2 inside those windows [-]
``peak_ratio``                 largest |e| inside the windows / largest |e| outside [-]
``saturation_share``           share of ticks with the applied torque at the limit [-]
``rls_update_share``           share of RLS periods that updated (null without an estimator)
``recovery_time``              after a load change (``plant.load_change``), the time until
                               the J and U estimates are within 5 % of the new values for
                               good [s] (null if they never are or there is no change)
``twist_rms``, ``twist_max``   RMS and largest |theta2 - theta1| of the coupling [rad]
``coupling_torque_rms``,       RMS and largest |torque| the coupling carries [N m]
``coupling_torque_max``        (0 on the ideal plant, one rigid body)
``estimates``                  final RLS J, D, U (null without an estimator)
``estimate_error``             (estimate - true) / true per parameter [-]
``wall_s``                     wall-clock time of the closed loop [s]
``ticks``                      ticks of Tu that ran
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from marc.scenario import Expectation, Scenario
from marc.summary import ControllerSummary, FailedController, RunSummary, StudySummary

if TYPE_CHECKING:
    from marc.control.interface import EstimatorRecord
    from marc.scheduler import Chunk

__all__ = ["ReversalWindows", "CouplingLoad", "EstimatorTrace", "Outcome", "evaluate",
           "check_expectations"]

_METRICS = frozenset(f.name for f in dataclasses.fields(ControllerSummary))

RECOVERY_BAND = 0.05
"""Relative band around the new J and U that counts as recovered after a load change."""


@dataclass
class ReversalWindows:
    """Friction-peak metrics after the velocity reversals; a scheduler sink.

    Parameters
    ----------
    reversals : ndarray
        Reversal instants of the reference [s].
    window : float
        Window length after each reversal [s].
    """

    reversals: np.ndarray
    window: float
    _peaks: dict[str, np.ndarray] = field(default_factory=dict, init=False)
    _acc: dict[str, list[float]] = field(default_factory=dict, init=False)

    def write(self, controller: str, chunk: Chunk) -> None:
        """Accumulate the chunk's errors inside and outside the windows.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.scheduler.Chunk
            Its next ticks.
        """
        e = np.abs(chunk.theta_d - chunk.theta1)
        t = chunk.t
        idx = np.searchsorted(self.reversals, t, side="right") - 1
        inside = (idx >= 0) & (t < self.reversals[np.maximum(idx, 0)] + self.window) \
            if len(self.reversals) else np.zeros(len(e), dtype=bool)
        peaks = self._peaks.setdefault(controller, np.zeros(len(self.reversals)))
        acc = self._acc.setdefault(controller, [0.0, 0.0, 0.0, 0.0])   # sq in, sq all, max in, max out
        if inside.any():
            np.maximum.at(peaks, idx[inside], e[inside])
            acc[0] += float(e[inside] @ e[inside])
            acc[2] = max(acc[2], float(e[inside].max()))
        if (~inside).any():
            acc[3] = max(acc[3], float(e[~inside].max()))
        acc[1] += float(e @ e)

    def summary(self, controller: str) -> dict[str, Any]:
        """The metrics of one controller (see the module docstring).

        Parameters
        ----------
        controller : str
            Controller name.

        Returns
        -------
        dict
            ``reversal_peaks``, ``reversal_peak``, ``reversal_share``, ``peak_ratio``.
        """
        peaks = self._peaks.get(controller, np.zeros(0))
        sq_in, sq_all, max_in, max_out = self._acc.get(controller, [0.0, 0.0, 0.0, 0.0])
        return {"reversal_peaks": peaks.tolist(),
                "reversal_peak": float(peaks.mean()) if len(peaks) else None,
                "reversal_share": sq_in / sq_all if sq_all else None,
                "peak_ratio": max_in / max_out if max_out else None}


class CouplingLoad:
    """RMS and peak of the coupling's twist and torque; a scheduler sink."""

    def __init__(self) -> None:
        self._acc: dict[str, list[float]] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Accumulate the chunk's twist and coupling torque.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.scheduler.Chunk
            Its next ticks.
        """
        twist = chunk.theta2 - chunk.theta1
        torque = chunk.coupling_torque
        acc = self._acc.setdefault(controller, [0, 0.0, 0.0, 0.0, 0.0])  # n, sq, max, sq, max
        acc[0] += len(twist)
        acc[1] += float(twist @ twist)
        acc[2] = max(acc[2], float(np.max(np.abs(twist))))
        acc[3] += float(torque @ torque)
        acc[4] = max(acc[4], float(np.max(np.abs(torque))))

    def summary(self, controller: str) -> dict[str, Any]:
        """``twist_rms``, ``twist_max`` [rad], ``coupling_torque_rms``, ``_max`` [N m]."""
        n, sq_tw, max_tw, sq_tc, max_tc = self._acc.get(controller, [0, 0.0, 0.0, 0.0, 0.0])
        if not n:
            return {"twist_rms": None, "twist_max": None, "coupling_torque_rms": None,
                    "coupling_torque_max": None}
        return {"twist_rms": float(np.sqrt(sq_tw / n)), "twist_max": max_tw,
                "coupling_torque_rms": float(np.sqrt(sq_tc / n)), "coupling_torque_max": max_tc}


class EstimatorTrace:
    """RLS update share, the recovery after a load change and the last estimate; a
    scheduler sink.

    Parameters
    ----------
    change_time : float or None
        Time of the load change [s].
    after : tuple of 2 floats or None
        True J [kg m^2] and U [N m] after the change.
    """

    def __init__(self, change_time: float | None, after: tuple[float, float] | None) -> None:
        self.change_time, self.after = change_time, after
        self._calls: dict[str, int] = {}
        self._updates: dict[str, int] = {}
        self._last_out: dict[str, float] = {}
        self._last: dict[str, EstimatorRecord] = {}

    def write(self, controller: str, chunk: Chunk) -> None:
        """Count the chunk's estimator calls and updates; track the last time outside the
        band after the change; keep the last estimate.

        Parameters
        ----------
        controller : str
            Name of the controller the chunk belongs to.
        chunk : marc.scheduler.Chunk
            Its next ticks.
        """
        for event in chunk.estimator:
            rec = event.record
            self._calls[controller] = self._calls.get(controller, 0) + 1
            self._updates[controller] = self._updates.get(controller, 0) + bool(rec.updated)
            self._last[controller] = rec
            t = event.t
            if self.change_time is not None and t >= self.change_time:
                J, U = rec.J, rec.U
                J_true, U_true = self.after
                inside = (abs(J - J_true) <= RECOVERY_BAND * J_true
                          and abs(U - U_true) <= RECOVERY_BAND * max(U_true, 1e-12))
                if not inside or controller not in self._last_out:
                    self._last_out[controller] = t if not inside else self.change_time

    def summary(self, controller: str, duration: float) -> dict[str, Any]:
        """``rls_update_share`` and ``recovery_time`` of one controller."""
        calls = self._calls.get(controller, 0)
        share = self._updates.get(controller, 0) / calls if calls else None
        recovery = None
        if calls and self.change_time is not None and controller in self._last_out:
            last_out = self._last_out[controller]
            if last_out < duration - 0.25:           # inside for (at least) the last 0.25 s
                recovery = last_out - self.change_time
        return {"rls_update_share": share, "recovery_time": recovery}

    def estimates(self, controller: str) -> dict[str, float] | None:
        """The last estimate of ``controller`` (None without estimator calls)."""
        rec = self._last.get(controller)
        return rec.estimates if rec is not None else None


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
    if metric not in _METRICS:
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
