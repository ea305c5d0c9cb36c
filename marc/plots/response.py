"""The ``response`` figure of one run: the angle of every controller against the reference,
its tracking error and the external torque, for runs with a step or sine reference or a
disturbance (issue 22: what an engineer looks at first on a new axis).

=====================  ==================================================================
panel                  what it shows
=====================  ==================================================================
a                      theta_d and theta = theta_d - e of every controller [deg]; for a
                       step or sine, each legend entry carries the run's metrics
b                      the tracking error theta_d - theta [mrad]
c                      the external torque of ``plant.disturbances`` [N m], when any
=====================  ==================================================================

It draws the signals the other run figures draw (:func:`marc.plots.series.read_series`:
``theta_d``, ``theta``, ``error`` and ``disturbance`` of the channel ``ticks``).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from marc.plots.series import RunSeries, reference_source
from marc.plots.style import (COLUMN_WIDTH, ERROR, FONT, TIME, LineStyle, legend,
                              panel_letter, tidy)
from marc.results.summary import ControllerSummary, RunSummary

__all__ = ["response_figure"]


def _shows_response(summary: RunSummary) -> bool:
    """Whether any controller has step or sine metrics (a step or sine reference)."""
    return any(isinstance(r, ControllerSummary)
               and (r.step_response is not None or r.sine_response is not None)
               for r in summary.controllers.values())


def _disturbance(summary: RunSummary, series: RunSeries) -> tuple | None:
    """(t [s], external torque [N m]) of the reference's controller, None when zero
    throughout (a min/max decimation keeps every bucket's extremes, so a torque that is
    nonzero anywhere is nonzero in the decimated series)."""
    d = series.signals.get(reference_source(summary), {}).get("disturbance")
    if d is None or not np.any(np.nan_to_num(d[1]) != 0.0):
        return None
    return d


def _metrics_note(r: ControllerSummary) -> str:
    """The step or sine metrics of one controller for its legend entry."""
    def ms(x: float | None) -> str:
        return "-" if x is None or not math.isfinite(x) else f"{1e3 * x:.0f} ms"
    if r.step_response is not None:
        s = r.step_response
        over = s["overshoot_percent"]
        over_text = "-" if over is None or not math.isfinite(over) else f"{over:.1f} %"
        return (f": rise {ms(s['rise_time'])}, overshoot {over_text}, "
                f"2 % settling {ms(s['settling_time'])}")
    if r.sine_response is not None:
        g = r.sine_response
        return f": gain {g['gain']:.3f}, phase {g['phase_deg']:.1f} deg"
    return f": RMSD {ERROR.scale * r.rmsd:.3g} {ERROR.unit}"


def response_figure(summary: RunSummary, series: RunSeries,
                    styles: dict[str, LineStyle]) -> Figure | None:
    """The ``response`` figure, or None for a run with neither a step or sine reference nor a
    disturbance (the S-curve runs have ``errors`` for that).

    Parameters
    ----------
    summary : RunSummary
        The run's summary.
    series : RunSeries
        Its signals, as :func:`marc.plots.series.read_series` gives them.
    styles : dict of str to LineStyle
        One style per controller (:func:`marc.plots.style.controller_styles`).

    Returns
    -------
    matplotlib.figure.Figure or None
    """
    names = [n for n in summary.controllers if "theta" in series.signals.get(n, {})]
    disturbance = _disturbance(summary, series)
    if not names or "theta_d" not in series.reference \
            or not (_shows_response(summary) or disturbance is not None):
        return None
    rows = 3 if disturbance is not None else 2
    fig = Figure(figsize=(COLUMN_WIDTH, 1.5 + 1.25 * rows), layout="constrained")
    axes = list(fig.subplots(rows, 1, sharex=True))
    for ax in axes:
        tidy(ax)
    t, ref = series.reference["theta_d"]
    axes[0].plot(t, np.degrees(ref), color="0.55", linewidth=2.0, label="_reference")
    for z, n in enumerate(names):
        theta, error = series.signals[n]["theta"], series.signals[n]["error"]
        axes[0].plot(theta[0], np.degrees(theta[1]), zorder=2 + z, **styles[n].line())
        axes[1].plot(error[0], ERROR.scale * error[1], zorder=2 + z, **styles[n].line())
    axes[0].set_ylabel(r"$\theta$ [deg]", fontsize=FONT)
    axes[1].set_ylabel(ERROR.label, fontsize=FONT)
    titles = [r"$\theta_d$ (grey) and $\theta$", "tracking error"]
    if disturbance is not None:
        axes[2].plot(*disturbance, color="0.15", linewidth=1.0)
        axes[2].set_ylabel(r"$\tau_{ext}$ [N m]", fontsize=FONT)
        titles.append("external torque (plant.disturbances)")
    for i, (ax, title) in enumerate(zip(axes, titles)):
        ax.set_title(f"{panel_letter(i)} {title}", fontsize=FONT, loc="left", pad=2)
    axes[0].set_xlim(0.0, summary.duration)
    axes[-1].set_xlabel(TIME.label, fontsize=FONT)
    fig.suptitle(f"Response\n{summary.scenario}, {summary.plant} plant", fontsize=FONT)
    entries = []
    for n in names:
        r = summary.controllers[n]
        note = _metrics_note(r) if isinstance(r, ControllerSummary) else " (failed)"
        entries.append((fig.axes[0].lines[1 + names.index(n)], n + note))
    legend(fig, entries, ncol=1)
    return fig
