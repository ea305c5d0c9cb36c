"""The ``commands`` figure of a run: what each controller asked of the motor, and the other
torques on the table, one panel per quantity.

Panels, each only when the log has it:

* the torque command u applied (after the limit and the delay) of every controller, with
  the torque limit +-u_max when the commands come near it (else the title gives it);
* its feedforward part u_ff and its feedback part u_fb (of the controllers that report
  them);
* the coupling torque on motor 1's side, and the external disturbance torque
  (``plant.disturbances``), when they are not zero throughout;
* each of the controllers' own ``signals``, a panel per signal name.

Every controller keeps its style (:func:`marc.plots.style.controller_styles`), and each
time axis marks the velocity reversals of the reference, as in the other run figures.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from marc.plots.series import RunSeries
from marc.plots.style import (COLUMN_WIDTH, FONT, TIME, LineStyle, Quantity,
                              band_handles, fit, legend, mark_reversals, panel_letter, tidy)
from marc.results.summary import RunSummary

__all__ = ["commands_figure", "LIMIT_SHOWN"]

_PANELS = {"u": (r"$u$", "torque command applied"),
           "u_ff": (r"$u_{ff}$", "feedforward part of the command"),
           "u_fb": (r"$u_{fb}$", "feedback part of the command"),
           "coupling_torque": (r"$\tau_c$", "coupling torque on motor 1"),
           "disturbance": (r"$\tau_{ext}$", "external disturbance torque")}
"""Field -> (symbol, what the panel's title says)."""

_ZERO = {"coupling_torque": "coupling torque", "disturbance": "disturbance torque"}
"""How the legend names a torque that is zero throughout (the figure defines no symbol for
a panel it leaves out)."""

_LEFT = 0.75
"""Room the y axis's labels take left of a panel's title [in]: a title is wrapped to the
figure's width minus this."""

_LIMIT = {"color": "#B2182B", "linestyle": "--", "linewidth": 0.9, "label": "_torque_limit"}
"""How the torque limit +-u_max is drawn (red dashes: a bound, as kappa_min in ``pe``)."""

ROUNDOFF = 1e-12
"""A coupling or disturbance torque whose largest magnitude is below this [N m] is roundoff
(a symmetric bench's coupling does not twist: 1e-19 N m): the panel is left out, and the
figure's note says so."""

LIMIT_SHOWN = 0.5
"""The limit is drawn when the largest |u| reaches this share of it; below, the lines would
squeeze the commands to the axis, and the panel's title gives the limit instead."""


def _torque(peak: float) -> Quantity:
    """N m, or mN m for a panel whose largest value is below 0.1 N m."""
    return Quantity("", 1e3, "mN m") if 0 < peak < 0.1 else Quantity("", 1.0, "N m")


def _own(peak: float) -> tuple[float, str]:
    """Scale and label suffix of a controller's own signal: a power of 1000 that brings
    its largest magnitude into 0.01 .. 10000 (no offset text over the panel's title)."""
    if peak == 0 or 1e-2 <= peak < 1e4:
        return 1.0, ""
    exponent = 3 * int(np.floor(np.log10(peak) / 3))
    return 10.0**-exponent, f" [$\\times 10^{{{exponent}}}$]"


def _peak(curves: list[tuple[np.ndarray, np.ndarray]]) -> float:
    values = [np.nanmax(np.abs(v)) for _, v in curves if np.isfinite(v).any()]
    return float(max(values, default=0.0))


def _limit(ax: Axes, limit: float | None, drawn: bool, q: Quantity) -> str:
    """Draw +-u_max when it is in view; else the title's note of it [N m]."""
    if limit is None:
        return ""
    if drawn:
        for sign in (1.0, -1.0):
            ax.axhline(sign * q.scale * limit, zorder=2, **_LIMIT)
        return ""
    return f" (limit $\\pm${limit:.3g} N m)"


def _quantities(summary: RunSummary, series: RunSeries
                ) -> list[tuple[str, str, dict[str, tuple[np.ndarray, np.ndarray]]]]:
    """(field, title, controller -> curve) of every panel the log has, in panel order."""
    names = [n for n in summary.controllers if n in series.signals]
    panels = []
    for f, (_, what) in _PANELS.items():
        curves = {n: series.signals[n][f] for n in names if f in series.signals[n]}
        if f in ("coupling_torque", "disturbance") and _peak(list(curves.values())) < ROUNDOFF:
            continue                        # zero throughout (rigid plant, no disturbance):
        if curves:                          # the figure's note says so
            panels.append((f, what, curves))
    signals = dict.fromkeys(s for n in names for s in series.signals[n]
                            if s.startswith("signals."))
    for s in signals:
        curves = {n: series.signals[n][s] for n in names if s in series.signals[n]}
        owners = ", ".join(curves)
        panels.append((s, f"signal {s.removeprefix('signals.')} of {owners} (its own "
                          f"unit)", curves))
    return panels


def commands_figure(summary: RunSummary, series: RunSeries,
                    styles: dict[str, LineStyle]) -> Figure | None:
    """The ``commands`` figure of one run (see the module).

    Parameters
    ----------
    summary : RunSummary
        The run's summary (``torque_limit`` when it records one).
    series : RunSeries
        Its decimated signals, as :func:`marc.plots.series.read_series` gives them.
    styles : dict of str to LineStyle
        Every controller's style.

    Returns
    -------
    matplotlib.figure.Figure or None
        None when no controller has a logged command.
    """
    panels = _quantities(summary, series)
    if not panels or panels[0][0] != "u":
        return None
    fig = Figure(figsize=(COLUMN_WIDTH, 0.95 + 1.05 * len(panels)), layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(len(panels), 1, sharex=True)))
    limit_drawn = False
    for i, (ax, (field, what, curves)) in enumerate(zip(axes, panels)):
        tidy(ax)
        mark_reversals(ax, summary.reversals)
        peak = _peak(list(curves.values()))
        own = field.startswith("signals.")
        limit = summary.torque_limit if field == "u" else None
        drawn = limit is not None and peak >= LIMIT_SHOWN * limit
        if own:
            scale, suffix = _own(peak)
            q = Quantity(field.removeprefix("signals."), scale, "")
            label = q.symbol + suffix
        else:
            q = _torque(max(peak, limit) if drawn else peak)
            label = f"{_PANELS[field][0]} [{q.unit}]"
        for z, (name, (t, v)) in enumerate(curves.items()):
            ax.plot(t, q.scale * v, zorder=3 + z, label=name,
                    **styles[name].line(_width(z, len(curves))))
        ax.ticklabel_format(axis="y", useOffset=False)
        ax.set_ylabel(label, fontsize=FONT)
        note = _limit(ax, limit, drawn, q)
        ax.set_title(fit(f"{panel_letter(i)} {what}{note}", fig.get_figwidth() - _LEFT),
                     fontsize=FONT, loc="left", pad=2)
        limit_drawn |= drawn
    axes[0].set_xlim(0.0, summary.duration)
    axes[-1].set_xlabel(TIME.label, fontsize=FONT)
    left_out = "".join(f"\n{n}" for n in _left_out(series, [p[0] for p in panels]))
    fig.suptitle(fit(f"Torque commands and torques\n{summary.scenario}, {summary.plant} "
                     f"plant{left_out}", fig.get_figwidth() - 0.2), fontsize=FONT)
    shown = [n for n in summary.controllers if any(n in c for _, _, c in panels)]
    entries = [(Line2D([], [], **styles[n].line()), n) for n in shown]
    if limit_drawn:
        entries.append((Line2D([], [], **_LIMIT), r"torque limit $\pm u_{max}$"))
    legend(fig, entries + band_handles(reversals=summary.reversals))
    return fig


def _left_out(series: RunSeries, drawn: list[str]) -> list[str]:
    """A line for each torque the log has but the figure leaves out (zero to roundoff), for
    the title: as a legend entry its width would hold the legend to one column."""
    logged = {f for s in series.signals.values() for f in s}
    return [f"{_ZERO[f]} = 0: not drawn"
            for f in ("coupling_torque", "disturbance") if f in logged and f not in drawn]


def _width(z: int, n: int) -> float:
    """Line width [pt] of the ``z``-th of ``n`` curves of a panel: each drawn over the
    ones before it and thinner, so that equal commands (I and II on the ideal model) stay
    visible, the earlier as a wider band around the later."""
    return 1.0 if n == 1 else 1.5 - 0.9 * z / (n - 1)
