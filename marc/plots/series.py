"""The signals the run figures draw, streamed from a run's log and decimated: bounded
memory whatever the run's length."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from marc.plots.decimate import MinMaxDecimator
from marc.plots.style import BUCKETS, ESTIMATES
from marc.results import LogReader, RunFileError
from marc.results.summary import RunSummary

__all__ = ["RunSeries", "Series", "read_series", "estimated", "reference_source",
           "REFERENCE", "COMMANDS"]

REFERENCE = ("theta_d", "omega_d", "alpha_d")
"""The reference's signals a figure draws (of one controller: the same for all)."""

COMMANDS = ("u", "u_ff", "u_fb", "coupling_torque", "disturbance")
"""The torques the ``commands`` figure draws, of every controller [N m]."""

_READ = {"ticks": None, "estimator": (*ESTIMATES, "kappa", "gate", "updated"),
         "signals": None}
"""The channels and fields the figures read (every field of ``ticks``: logs written before
``disturbance`` was logged lack it)."""

Series = dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]
"""controller -> field -> (t [s], values), decimated."""

DRAWN_MAX = 1e100
"""Largest magnitude drawn: a value beyond it (an estimator that diverged to 1e308) is drawn
at +-1e100, where the axis limits, their margins and a log axis's ticks stay finite; NaN
stays a gap."""


@dataclass
class RunSeries:
    """The decimated signals the run figures draw.

    Attributes
    ----------
    signals : dict
        controller -> field -> (t [s], values): ``error`` [rad] of every controller with
        two logged ticks, its angle ``theta`` = theta_d - error [rad], its torques
        (:data:`COMMANDS` [N m]; ``u_ff`` and ``u_fb`` only where the controller reports
        them) and its own signals as ``signals.<name>``; for the adaptive ones the
        estimates (``J``, ``D``, ``U``, ``Fc``),
        ``kappa`` and the disjoint 0/1 flags ``held`` ((18) held, no update) and
        ``updated``, at the estimator's calls.
    reference : dict
        ``theta_d`` [rad], ``omega_d`` [rad/s], ``alpha_d`` [rad/s^2] -> (t [s], values),
        of one controller that ran to the end (the reference is the same for all).
    kappa_refused : dict of str to float
        Adaptive controller -> the largest kappa of a call where (18) held and the RLS did
        not update: its threshold kappa_min is at least this.
    kappa_updated : dict of str to float
        Adaptive controller -> the smallest kappa of an update: kappa_min is below it.
    """

    signals: Series
    reference: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    kappa_refused: dict[str, float] = field(default_factory=dict)
    kappa_updated: dict[str, float] = field(default_factory=dict)


def estimated(summary: RunSummary) -> list[str]:
    """Controllers with final estimates (an estimator).

    Parameters
    ----------
    summary : RunSummary
        A run's summary.

    Returns
    -------
    list of str
    """
    return [n for n, r in summary.controllers.items() if getattr(r, "estimates", None)]


def reference_source(summary: RunSummary) -> str:
    """The controller whose reference is read: the first that did not stop, else the first.

    Parameters
    ----------
    summary : RunSummary
        A run's summary.

    Returns
    -------
    str
    """
    failed = summary.failed()
    return next((n for n in summary.controllers if n not in failed),
                next(iter(summary.controllers)))


def _extreme(into: dict[str, float], key: str, values: np.ndarray, largest: bool) -> None:
    """Keep in ``into[key]`` the largest (smallest) finite value seen so far."""
    values = values[np.isfinite(values)]
    if values.size:
        v = float(values.max() if largest else values.min())
        into[key] = v if key not in into else (max if largest else min)(into[key], v)


def read_series(path: str | Path, summary: RunSummary, buckets: int = BUCKETS,
                notes: list[str] | None = None) -> RunSeries:
    """Stream the signals the run figures show from a log, decimated.

    Reads the tracking error of every controller, the reference of one, and for the
    adaptive ones (those with estimates in the summary) the RLS estimates and the PE
    index and gate, bracketing each one's kappa threshold on the way. Memory stays bounded
    whatever the run's length.

    Parameters
    ----------
    path : str or Path
        The run's ``run.mcap``.
    summary : RunSummary
        Its summary (one run, not variants).
    buckets : int
        Time buckets per series (:class:`marc.plots.decimate.MinMaxDecimator`).
    notes : list of str, optional
        Receives a line for each part of the log not read (see
        :attr:`marc.results.LogReader.notes`).

    Returns
    -------
    RunSeries
        At most 4 * ``buckets`` points a series, for the controllers of the summary that
        have at least two logged ticks.

    Raises
    ------
    marc.results.RunFileError
        If the log is empty, not MCAP or corrupt, or no controller has two logged ticks
        (the message gives the first controller's failure from the summary).
    OSError
        If the log cannot be read.
    """
    adaptive = estimated(summary)
    source = reference_source(summary)
    wanted = {"ticks": set(summary.controllers), "estimator": set(adaptive),
              "signals": set(summary.controllers)}

    def pick(controller: str, channel: str, t: np.ndarray) -> np.ndarray:
        return np.full(len(t), controller in wanted[channel])

    decimators: dict[tuple[str, str], MinMaxDecimator] = {}
    out = RunSeries(signals={})
    reader = LogReader(path)
    for batch in reader.batches(_READ, pick):
        values = {f: np.clip(v, -DRAWN_MAX, DRAWN_MAX) for f, v in batch.values.items()}
        if batch.channel == "ticks":
            theta = {"theta": values["theta_d"] - values["error"]} if "theta_d" in values else {}
            values = {f: v for f, v in values.items()
                      if f == "error" or f in COMMANDS and not np.isnan(v).all()
                      or f in REFERENCE and batch.controller == source} | theta
        elif batch.channel == "signals":
            values = {f"signals.{f}": v for f, v in values.items()}
        else:
            gate, updated, kappa = values["gate"] > 0.5, values["updated"] > 0.5, values["kappa"]
            _extreme(out.kappa_refused, batch.controller, kappa[gate & ~updated], True)
            _extreme(out.kappa_updated, batch.controller, kappa[updated], False)
            values = {**{p: v for p, v in values.items() if p in ESTIMATES}, "kappa": kappa,
                      "held": (gate & ~updated).astype(float), "updated": updated.astype(float)}
        for name, v in values.items():
            key = (batch.controller, name)
            if key not in decimators:
                decimators[key] = MinMaxDecimator(buckets)
            decimators[key].add(batch.t, v)
    if notes is not None:
        notes.extend(reader.notes)
    plotted = {c for (c, f), d in decimators.items() if f == "error" and d.count >= 2}
    if not plotted:
        raise RunFileError(f"{path}: nothing to plot: no controller of the summary has two "
                           f"logged ticks{summary.failure_note()}")
    for (controller, name), d in decimators.items():
        if name in REFERENCE:
            if d.count >= 2:
                out.reference[name] = d.result()
        elif controller in plotted:
            out.signals.setdefault(controller, {})[name] = d.result()
    return out


# --------------------------------------------------------------------------------------
# Figure parts
# --------------------------------------------------------------------------------------
