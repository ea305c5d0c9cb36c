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

It reads only ``run.mcap`` (channel ``ticks``: ``theta_d``, ``error``, ``disturbance``) and the
summary, streamed and decimated as the other run figures are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from marc.plots.decimate import MinMaxDecimator
from marc.plots.style import (BUCKETS, COLUMN_WIDTH, ERROR, FONT, TIME, LineStyle, legend,
                              panel_letter, tidy)
from marc.results import LogReader
from marc.results.summary import ControllerSummary, RunSummary

__all__ = ["Response", "read_response", "response_figure"]

_FIELDS = {"ticks": ("theta_d", "error", "disturbance")}


@dataclass
class Response:
    """Decimated signals of the ``response`` figure.

    Attributes
    ----------
    theta : dict of str to (ndarray, ndarray)
        Controller -> (t [s], theta = theta_d - e [rad]).
    error : dict of str to (ndarray, ndarray)
        Controller -> (t [s], theta_d - theta [rad]).
    reference : tuple of ndarray or None
        (t [s], theta_d [rad]) of one controller (the same for all).
    disturbance : tuple of ndarray or None
        (t [s], external torque [N m]) of one controller, None when it is zero throughout.
    """

    theta: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    error: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    reference: tuple[np.ndarray, np.ndarray] | None = None
    disturbance: tuple[np.ndarray, np.ndarray] | None = None


def _shows_response(summary: RunSummary) -> bool:
    """Whether any controller has step or sine metrics (a step or sine reference)."""
    return any(isinstance(r, ControllerSummary)
               and (r.step_response is not None or r.sine_response is not None)
               for r in summary.controllers.values())


def read_response(path: str | Path, summary: RunSummary, buckets: int = BUCKETS) -> Response:
    """Stream theta, the error, theta_d and the disturbance torque from a run's log.

    Parameters
    ----------
    path : str or Path
        The run's ``run.mcap``.
    summary : RunSummary
        Its summary (one run, not variants).
    buckets : int
        Time buckets per series (:class:`marc.plots.decimate.MinMaxDecimator`).

    Returns
    -------
    Response
        At most 4 * ``buckets`` points a series.

    Raises
    ------
    marc.results.RunFileError
        If the log is empty, not MCAP or corrupt.
    OSError
        If the log cannot be read.
    """
    decimators: dict[tuple[str, str], MinMaxDecimator] = {}
    loudest: dict[str, float] = {}
    for batch in LogReader(path).batches(_FIELDS):
        if batch.channel != "ticks" or batch.controller not in summary.controllers:
            continue
        v = batch.values
        series = {"theta": v["theta_d"] - v["error"], "error": v["error"],
                  "theta_d": v["theta_d"]}
        if "disturbance" in v:      # absent from logs older than plant.disturbances
            series["disturbance"] = v["disturbance"]
            finite = v["disturbance"][np.isfinite(v["disturbance"])]
            loudest[batch.controller] = max(loudest.get(batch.controller, 0.0),
                                            float(np.abs(finite).max(initial=0.0)))
        for name, values in series.items():
            key = (batch.controller, name)
            decimators.setdefault(key, MinMaxDecimator(buckets)).add(batch.t, values)
    out = Response()
    drawn = [c for c in summary.controllers if decimators.get((c, "error")) is not None
             and decimators[(c, "error")].count >= 2]
    for c in drawn:
        out.theta[c] = decimators[(c, "theta")].result()
        out.error[c] = decimators[(c, "error")].result()
    if drawn:
        source = next((c for c in drawn if c not in summary.failed()), drawn[0])
        out.reference = decimators[(source, "theta_d")].result()
        if loudest.get(source, 0.0) > 0.0:
            out.disturbance = decimators[(source, "disturbance")].result()
    return out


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


def response_figure(summary: RunSummary, response: Response,
                    styles: dict[str, LineStyle]) -> Figure | None:
    """The ``response`` figure, or None for a run with neither a step or sine reference nor a
    disturbance (the S-curve runs have ``errors`` for that).

    Parameters
    ----------
    summary : RunSummary
        The run's summary.
    response : Response
        Its signals, as :func:`read_response` gives them.
    styles : dict of str to LineStyle
        One style per controller (:func:`marc.plots.style.controller_styles`).

    Returns
    -------
    matplotlib.figure.Figure or None
    """
    if not response.theta or not (_shows_response(summary) or response.disturbance):
        return None
    rows = 3 if response.disturbance is not None else 2
    fig = Figure(figsize=(COLUMN_WIDTH, 1.5 + 1.25 * rows), layout="constrained")
    axes = list(fig.subplots(rows, 1, sharex=True))
    for ax in axes:
        tidy(ax)
    names = list(response.theta)
    t, ref = response.reference
    axes[0].plot(t, np.degrees(ref), color="0.55", linewidth=2.0, label="_reference")
    for z, n in enumerate(names):
        axes[0].plot(response.theta[n][0], np.degrees(response.theta[n][1]), zorder=2 + z,
                     **styles[n].line())
        axes[1].plot(response.error[n][0], ERROR.scale * response.error[n][1], zorder=2 + z,
                     **styles[n].line())
    axes[0].set_ylabel(r"$\theta$ [deg]", fontsize=FONT)
    axes[1].set_ylabel(ERROR.label, fontsize=FONT)
    titles = [r"$\theta_d$ (grey) and $\theta$", "tracking error"]
    if response.disturbance is not None:
        axes[2].plot(*response.disturbance, color="0.15", linewidth=1.0)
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
