"""The figures of one run: the analogues of the paper's Figs. 6, 9, 10 and 11.

=====================  ==================================================================
file (PNG and SVG)     what it shows
=====================  ==================================================================
``trajectory``         the desired trajectory theta_d and its velocity and acceleration
                       (Fig. 6)
``errors``             the tracking error of each controller without an estimator against
                       the baseline (PID), one panel each (Fig. 9)
``errors_adaptive``    the same for the controllers with an estimator (Fig. 10)
``estimates``          the RLS estimates against the plant's values, one column per
                       adaptive controller, with the spans where (18) held and where the
                       RLS updated (Fig. 11)
``pe``                 theta_d and the PE index kappa of every adaptive controller with
                       the same spans and the kappa threshold as far as the log shows it
                       (Fig. 6)
``response``           theta_d and theta of every controller, the error and the external
                       torque, for a step or sine reference or a disturbance
                       (:mod:`marc.plots.response`)
``commands``           the torque command u, its parts u_ff and u_fb, the torque limit,
                       the coupling and disturbance torques and the controllers' own
                       signals, one panel per quantity (:mod:`marc.plots.commands`)
=====================  ==================================================================

A run without adaptive controllers has no ``errors_adaptive``, ``estimates`` or ``pe``. Every
controller keeps its style (:func:`marc.plots.style.controller_styles`) in every figure,
the two error figures share their y limits, and every time axis marks the velocity
reversals of the reference.

Plotting only reads ``summary.json`` and the MCAP log; it never changes them. The log is
streamed and each series decimated (:mod:`marc.plots.decimate`): a 600 s run plots in bounded
memory. On long runs the shaded spans are drawn at bucket resolution.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from marc.plots.commands import commands_figure
from marc.plots.response import response_figure
from marc.plots.series import DRAWN_MAX, RunSeries, estimated, read_series
from marc.plots.study import plot_study
from marc.plots.style import (BANDS, BUCKETS, COLUMN_WIDTH, ERROR, ESTIMATES, FONT, SMALL, TIME,
                              TRUTH, LineStyle, Quantity, band_handles, controller_styles, fit,
                              legend, mark_reversals, panel_letter, save, set_log, shade, tidy)
from marc.results import RunFileError, read_summary
from marc.results.summary import RunSummary, StudySummary
from marc.runs.folders import RUN_MARKER

__all__ = ["run_figures", "plot_run", "KAPPA_DECADES"]


_TRUE = {"J": "J", "D": "D", "U": "U", "Fc": "coulomb"}
"""Estimate -> the plant parameter of the summary it estimates."""

_REFERENCE = {"theta_d": Quantity(r"$\theta_d$", 1.0, "rad"),
              "omega_d": Quantity(r"$\dot{\theta}_d$", 1.0, "rad/s"),
              "alpha_d": Quantity(r"$\ddot{\theta}_d$", 1.0, "rad/s$^2$")}

_KAPPA = Quantity(r"$\kappa$ (eq. 8)", 1.0, "")

KAPPA_DECADES = 1e-7
"""The kappa axis of ``pe`` spans at most this ratio below its top: the first calls, while
the PE window fills, have kappa down to 1e-12 and would squeeze the rest."""


def _time_figure(summary: RunSummary, rows: int, what: str, row_height: float = 1.05
                 ) -> tuple[Figure, list[Axes]]:
    """A one-column figure of ``rows`` panels over the run's time, reversals marked."""
    fig = Figure(figsize=(COLUMN_WIDTH, 0.95 + row_height * rows), layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(rows, 1, sharex=True)))
    for ax in axes:
        tidy(ax)
        mark_reversals(ax, summary.reversals)
    axes[0].set_xlim(0.0, summary.duration)
    axes[-1].set_xlabel(TIME.label, fontsize=FONT)
    _title(fig, what, summary)
    return fig, axes


def _title(fig: Figure, what: str, summary: RunSummary) -> None:
    fig.suptitle(fit(f"{what}\n{summary.scenario}, {summary.plant} plant",
                     fig.get_figwidth() - 0.2), fontsize=FONT)


def _digits(x: float, significant: int = 3) -> str:
    """``x`` with ``significant`` digits, trailing zeros kept (3.90, 22.6, 123)."""
    magnitude = math.floor(math.log10(abs(x))) if x else 0
    return f"{x:.{max(0, significant - 1 - magnitude)}f}"


def _controller_entry(summary: RunSummary, name: str, style: LineStyle) -> tuple[Line2D, str]:
    r = summary.controllers[name]
    failed = name in summary.failed()
    note = " (failed)" if failed else f": RMSD {_digits(ERROR.scale * r.rmsd)} {ERROR.unit}"
    return Line2D([], [], **style.line()), name + note


def _reference_panel(ax: Axes, reference: dict[str, tuple[np.ndarray, np.ndarray]],
                     name: str) -> None:
    """One reference signal; theta_d gets a second axis in degrees."""
    q = _REFERENCE[name]
    t, v = reference[name]
    ax.plot(t, q.scale * v, color="0.15", linewidth=1.0, label=name)
    ax.set_ylabel(q.label, fontsize=FONT)
    if name == "theta_d":
        deg = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
        deg.set_ylabel("[deg]", fontsize=FONT)
        deg.tick_params(labelsize=SMALL, width=0.6, length=2.5)
        deg.yaxis.set_major_locator(MaxNLocator(nbins=4, steps=[1, 1.5, 3, 4.5, 9, 10]))


def _estimator_bands(ax: Axes, signals: dict[str, tuple[np.ndarray, np.ndarray]]) -> set[str]:
    """Shade one controller's estimator spans; the kinds shown."""
    return {kind for kind in BANDS if kind in signals and shade(ax, *signals[kind], kind)}


# --------------------------------------------------------------------------------------
# The figures
# --------------------------------------------------------------------------------------

def _trajectory(summary: RunSummary, series: RunSeries) -> Figure | None:
    names = [n for n in _REFERENCE if n in series.reference]
    if not names:
        return None
    fig, axes = _time_figure(summary, len(names),
                             "Desired trajectory (for the S-curve: cf. paper Fig. 6)",
                             row_height=0.95)
    for ax, name in zip(axes, names):
        _reference_panel(ax, series.reference, name)
    legend(fig, band_handles(reversals=summary.reversals), ncol=1)
    return fig


def _error_limits(summary: RunSummary, series: RunSeries) -> tuple[float, float]:
    """Common y limits of the two error figures [mrad]: those of the controllers that ran to
    the end (a diverged one leaves the axes rather than squeeze the others), else of all."""
    failed = summary.failed()
    kept = ([s for n, s in series.signals.items() if n not in failed]
            or list(series.signals.values()))
    values = np.concatenate([ERROR.scale * s["error"][1] for s in kept])
    lo, hi = float(values.min()), float(values.max())
    pad = 0.05 * (hi - lo or 1.0)
    return lo - pad, hi + pad


def _errors(summary: RunSummary, series: RunSeries, styles: dict[str, LineStyle],
            names: list[str], what: str, ylim: tuple[float, float]) -> Figure | None:
    """The baseline against each of ``names``, one panel each (the baseline alone when it is
    the only one of them)."""
    base = summary.baseline if summary.baseline in series.signals else None
    others = [n for n in names if n != base]
    panels = [[base, n] if base else [n] for n in others] or ([[base]] if base in names else [])
    if not panels:
        return None
    fig, axes = _time_figure(summary, len(panels), what)
    for i, (ax, panel) in enumerate(zip(axes, panels)):
        for z, n in enumerate(panel):
            t, e = series.signals[n]["error"]
            ax.plot(t, ERROR.scale * e, zorder=2 + z, label=n, **styles[n].line())
        ax.set_ylim(*ylim)
        ax.set_ylabel(ERROR.label, fontsize=FONT)
        ax.set_title(f"{panel_letter(i)} {' against '.join(panel[::-1])}", fontsize=FONT,
                     loc="left", pad=2)
    shown = list(dict.fromkeys(n for panel in panels for n in panel))
    legend(fig, [_controller_entry(summary, n, styles[n]) for n in shown]
            + band_handles(reversals=summary.reversals))
    return fig


def _estimates(summary: RunSummary, series: RunSeries,
               styles: dict[str, LineStyle]) -> Figure | None:
    adaptive = [n for n in estimated(summary) if "J" in series.signals.get(n, {})]
    if not adaptive:
        return None
    params = [p for p in ESTIMATES if any(p in series.signals[n] for n in adaptive)]
    fig = Figure(figsize=(max(COLUMN_WIDTH, 1.75 * len(adaptive)), 1.25 + 0.95 * len(params)),
                 layout="constrained")
    axes = fig.subplots(len(params), len(adaptive), sharex=True, sharey="row", squeeze=False)
    shown: set[str] = set()
    for j, name in enumerate(adaptive):
        signals = series.signals[name]
        for i, p in enumerate(params):
            ax, q = axes[i, j], ESTIMATES[p]
            tidy(ax)
            shown |= _estimator_bands(ax, signals)
            mark_reversals(ax, summary.reversals)
            ax.axhline(q.scale * summary.plant_params[_TRUE[p]], zorder=2, **TRUTH)
            if p in signals:
                t, v = signals[p]
                ax.plot(t, q.scale * v, zorder=3, label=name, **styles[name].line())
            else:
                ax.text(0.5, 0.5, "not estimated", transform=ax.transAxes, ha="center",
                        va="center", fontsize=SMALL, color="0.4",
                        bbox={"facecolor": "white", "edgecolor": "none", "pad": 1.0})
        axes[0, j].set_title(name, fontsize=FONT, pad=2)
        axes[-1, j].set_xlabel(TIME.label, fontsize=FONT)
    for i, p in enumerate(params):
        axes[i, 0].set_ylabel(ESTIMATES[p].label, fontsize=FONT)
    axes[0, 0].set_xlim(0.0, summary.duration)
    _title(fig, "RLS estimates (cf. paper Fig. 11)", summary)
    legend(fig, [(Line2D([], [], **styles[n].line()), n) for n in adaptive]
            + [(Line2D([], [], **TRUTH), "plant's value")]
           + band_handles(shown, summary.reversals))
    return fig


def _sci(x: float, digits: int = 2) -> str:
    """``x`` in mathtext, ``m \\times 10^{e}`` with ``digits`` significant digits (without
    the dollars)."""
    mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
    return rf"{mantissa} \times 10^{{{int(exponent)}}}"


_KAPPA_MIN = {"color": "#B2182B", "linestyle": "--", "linewidth": 1.0, "label": "_kappa_min"}
_REFUSED = {"color": "#B2182B", "linestyle": "-", "linewidth": 0.8, "label": "_kappa_refused"}
_UPDATED = {"color": "#B2182B", "linestyle": (0, (1.0, 1.0)), "linewidth": 0.8,
            "label": "_kappa_updated"}


def _threshold(ax: Axes, kappa_min: float | None, refused: float | None,
               updated: float | None) -> str:
    """Draw the threshold kappa_min of eq. 8 when the summary has it (a line when it is
    above 0), or else the bracket the log shows (the largest kappa refused under (18) and
    the smallest one updated); return a short note, with the digits that tell the two
    bounds apart."""
    if kappa_min is not None:
        if kappa_min > 0:
            ax.axhline(kappa_min, zorder=2, **_KAPPA_MIN)
            return rf"$\kappa_{{min}} = {_sci(kappa_min, 2)}$"
        return r"$\kappa_{min} = 0$: any $\kappa > 0$ may update"
    lower = refused is not None and refused > 0
    if lower:
        ax.axhline(refused, zorder=2, **_REFUSED)
    if updated is not None:
        ax.axhline(updated, zorder=2, **_UPDATED)
    digits = next((d for d in range(2, 6) if not lower or updated is None
                   or _sci(refused, d) != _sci(updated, d)), 6)
    bounds = ([_sci(refused, digits), r"\leq"] if lower else []) + [r"\kappa_{min}"] \
        + (["<", _sci(updated, digits)] if updated is not None else [])
    return f"${' '.join(bounds)}$" if len(bounds) > 1 else "no update"


def _pe(summary: RunSummary, series: RunSeries, styles: dict[str, LineStyle]) -> Figure | None:
    adaptive = [n for n in estimated(summary) if "kappa" in series.signals.get(n, {})]
    if not adaptive:
        return None
    top = ["theta_d"] if "theta_d" in series.reference else []
    fig, axes = _time_figure(summary, len(top) + len(adaptive),
                             "Trajectory, PE index and RLS updates (cf. paper Fig. 6)",
                             row_height=0.95)
    if top:
        _reference_panel(axes[0], series.reference, "theta_d")
    kappa_axes = axes[len(top):]
    shown: set[str] = set()
    drawn: list[float] = []
    known: list[float] = []                 # thresholds from the summary
    bracket: list[float] = []               # bounds on unknown thresholds, from the log
    for i, (ax, name) in enumerate(zip(kappa_axes, adaptive)):
        signals = series.signals[name]
        if ax is not kappa_axes[0]:
            ax.sharey(kappa_axes[0])
        shown |= _estimator_bands(ax, signals)
        t, kappa = signals["kappa"]
        positive = kappa > 0              # a log axis cannot draw 0: it goes on the floor below
        ax.plot(t, kappa, zorder=3, label=name, **styles[name].line())
        if positive.any():                # else a linear axis: kappa = 0 throughout
            set_log(ax, "y")
        ax.set_ylabel(_KAPPA.label, fontsize=FONT)
        kappa_min = getattr(summary.controllers[name], "kappa_min", None)
        if kappa_min is None:
            refused, updated = series.kappa_refused.get(name), series.kappa_updated.get(name)
        else:
            refused = updated = None
            known.append(kappa_min)
        note = _threshold(ax, kappa_min, refused, updated)
        ax.set_title(f"{panel_letter(i)} {name}: {note}", fontsize=FONT, loc="left", pad=2)
        bracket += [v for v in (refused, updated) if v is not None]
        drawn += [*kappa[positive], *(v for v in (refused, updated, kappa_min)
                                      if v is not None and v > 0)]
    if drawn:
        drawn = np.minimum(drawn, DRAWN_MAX)         # finite margins, also for kappa = 1e308
        top_kappa = 3.0 * max(drawn)
        floor = max(min(drawn) / 3.0, top_kappa * KAPPA_DECADES)
        kappa_axes[0].set_ylim(floor, top_kappa)
        for ax in kappa_axes:                  # what lies below the floor rides on it
            for line in ax.get_lines():
                if not line.get_label().startswith("_"):
                    line.set_ydata(np.maximum(line.get_ydata(), floor))
        kappa_axes[-1].annotate(r"$\kappa$ below the axis drawn on it", xy=(1.0, 0.0),
                                xycoords="axes fraction", ha="right", va="bottom",
                                fontsize=SMALL, color="0.4")
    entries = [(Line2D([], [], **styles[n].line()), rf"$\kappa$ of {n}") for n in adaptive]
    if any(v > 0 for v in known):
        entries.append((Line2D([], [], **_KAPPA_MIN), r"threshold $\kappa_{min}$ (eq. 8)"))
    if bracket and any(v > 0 for v in series.kappa_refused.values()):
        entries.append((Line2D([], [], **_REFUSED),
                        r"largest $\kappa$ refused under (18) ($\kappa_{min}$ at or above)"))
    if bracket and series.kappa_updated:
        entries.append((Line2D([], [], **_UPDATED),
                        r"smallest $\kappa$ of an update ($\kappa_{min}$ below)"))
    legend(fig, entries + band_handles(shown, summary.reversals))
    return fig


def run_figures(summary: RunSummary, series: RunSeries) -> dict[str, Figure]:
    """Build the figures of one run (the table of the module), not yet saved.

    Parameters
    ----------
    summary : RunSummary
        The run's summary.
    series : RunSeries
        Its signals, as :func:`read_series` gives them.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        File stem -> figure, for the figures the run has.
    """
    styles = controller_styles(summary.controllers)
    adaptive = set(estimated(summary))
    plotted = [n for n in summary.controllers if n in series.signals]
    ylim = _error_limits(summary, series)
    figures = {
        "trajectory": _trajectory(summary, series),
        "errors": _errors(summary, series, styles, [n for n in plotted if n not in adaptive],
                          "Tracking error without adaptation (cf. paper Fig. 9)", ylim),
        "errors_adaptive": _errors(summary, series, styles,
                                   [n for n in plotted if n in adaptive],
                                   "Tracking error with adaptation (cf. paper Fig. 10)", ylim),
        "estimates": _estimates(summary, series, styles),
        "pe": _pe(summary, series, styles),
        "commands": commands_figure(summary, series, styles),
    }
    return {stem: fig for stem, fig in figures.items() if fig is not None}


def plot_run(run_dir: str | Path, buckets: int = BUCKETS,
             notes: list[str] | None = None) -> list[Path]:
    """Make the figures of one run (or of every variant and the study) in its folder.

    The log is streamed and every series decimated to at most 4 * ``buckets`` points
    (first, min, max and last of each time bucket), so a long run takes time in
    proportion to its log and bounded memory.

    Parameters
    ----------
    run_dir : str or Path
        Folder with ``summary.json`` and ``run.mcap`` (as written by ``marc run``).
    buckets : int
        Time buckets per series.
    notes : list of str, optional
        Receives a line for each part of a log not read (a run cut short, a chunk out of
        order).

    Returns
    -------
    list of Path
        The files written, each figure as PNG then SVG.

    Raises
    ------
    marc.results.RunFileError
        If ``summary.json`` or the log is unusable (not JSON or not a summary, empty, not
        MCAP, corrupt), or no controller has two logged ticks to draw; nothing is written.
    OSError
        If a file cannot be read (``FileNotFoundError`` for a missing ``summary.json`` or
        ``run.mcap``) or a figure cannot be written.
    """
    run_dir = Path(run_dir)
    if not os.path.lexists(run_dir / "summary.json") and (run_dir / RUN_MARKER).is_file():
        summary = partial_summary(run_dir / "run.mcap")      # a killed run's partial folder
        if notes is not None:
            notes.append(f"{run_dir}: no summary.json (a run that did not finish): drawn "
                         f"from its log alone, every controller marked as stopped")
    else:
        summary = read_summary(run_dir / "summary.json")
    if isinstance(summary, StudySummary):
        written = []
        for name, variant in summary.variants.items():
            values = ", ".join(f"{k} = {v}" for k, v in summary.sets.get(name, {}).items())
            titled = dataclasses.replace(variant, scenario=f"{summary.scenario} [{name}"
                                         + (f": {values}]" if values else "]"))
            written += _plot_one(run_dir / name, titled, buckets, notes)
        return written + plot_study(summary, run_dir)
    return _plot_one(run_dir, summary, buckets, notes)


def partial_summary(mcap: Path) -> RunSummary:
    """A summary for the log of a run that did not finish (a partial folder): its scenario,
    plant and period from the log's metadata, each controller stopped where its log ends.

    Parameters
    ----------
    mcap : Path
        The partial folder's ``run.mcap``.

    Returns
    -------
    RunSummary

    Raises
    ------
    marc.results.RunFileError
        If the log cannot be read or holds no tick.
    """
    from marc.results import LogReader
    from marc.results.summary import FailedController
    reader = LogReader(mcap)
    ends: dict[str, float] = {}
    for batch in reader.batches({"ticks": ("error",)}):
        ends[batch.controller] = float(batch.t[-1])
    if not ends:
        raise RunFileError(f"{mcap}: nothing to plot: no controller has a logged tick")
    meta = reader.metadata.get("marc", {})
    try:
        Tu, ticks = float(meta.get("Tu", "nan")), int(meta.get("ticks", "0"))
    except ValueError:
        Tu, ticks = math.nan, 0
    duration = Tu * ticks if math.isfinite(Tu) and ticks > 0 else max(ends.values())
    return RunSummary(
        scenario=f"{meta.get('scenario', mcap.parent.name)} (did not finish)",
        plant="ideal" if meta.get("plant") == "ideal" else "bench", ticks=ticks, wall_s=0.0,
        duration=duration, seed=0, plant_params={}, coupling_frequency_hz=None,
        settle_time=0.0, baseline=next(iter(ends)), reversals=[],
        controllers={n: FailedController(error=f"the run did not finish: its log ends at "
                                                 f"t = {t:.4f} s") for n, t in ends.items()})


def _plot_one(run_dir: Path, summary: RunSummary, buckets: int,
              notes: list[str] | None = None) -> list[Path]:
    """The figures of one run folder (not a study's)."""
    mcap = run_dir / "run.mcap"
    if not os.path.lexists(mcap):
        raise RunFileError(f"{mcap}: missing, though {run_dir / 'summary.json'} is there "
                           f"(the run's log was moved or deleted)")
    series = read_series(mcap, summary, buckets, notes)
    figures = run_figures(summary, series)
    response = response_figure(summary, series, controller_styles(summary.controllers))
    if response is not None:
        figures["response"] = response
    return [p for stem, fig in figures.items() for p in save(fig, run_dir / stem)]
