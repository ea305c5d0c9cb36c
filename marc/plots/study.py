"""Figures across runs: a study's variants, a sweep's points, bench against ideal.

* ``study.png`` (scenarios with variants): mean reversal peak and bias of the D estimate of
  every controller against the variable the variants change, with its value and unit when
  the summaries show it (one plant parameter), else by variant name;
* ``sweep.png`` (``marc sweep``): the sweep's metric against each axis, the mean over the
  other axes and the seeds with the min-max over the seeds as a band (points and bars for
  random samples and categories);
* ``compare.png`` (``marc compare``): bench and ideal tracking error of each controller,
  and bench minus ideal beside it, each column on one y scale.

Each is written as PNG and SVG; the builders (:func:`study_figure`, :func:`sweep_figure`,
:func:`compare_figure`) return the :class:`matplotlib.figure.Figure` unsaved.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from marc.plots.decimate import decimate
from marc.plots.style import (BUCKETS, COLUMN_WIDTH, DOUBLE_WIDTH, ERROR, ESTIMATES, FONT, SMALL,
                              TIME, LineStyle, Quantity, band_handles, controller_styles, fit,
                              legend, log_scale, mark_reversals, math_unit, panel_letter, save,
                              schema_unit, set_log, tidy)
from marc.results.summary import RunSummary, StudySummary

__all__ = ["study_figure", "plot_study", "variant_axis", "sweep_figure", "plot_sweep",
           "compare_figure", "plot_compare", "SWEEP_METRICS"]

_PEAK = Quantity("reversal peak", 1e3, "mrad")
_D_BIAS = Quantity(r"bias of $\hat{D}$", 100.0, r"% of $D$")

SWEEP_METRICS: dict[str, Quantity] = {
    "rmsd": Quantity(r"RMSD of $\theta_d - \theta$", 1e3, "mrad"),
    "max_abs_error": Quantity(r"max $|\theta_d - \theta|$", 1e3, "mrad"),
    "intersample_max_abs_error": Quantity(r"inter-sample max $|\theta_d - \theta|$", 1e3,
                                          "mrad"),
    "reversal_peak": _PEAK,
    **{f"{p}_estimate": Quantity(f"final {q.symbol}", q.scale, q.unit)
       for p, q in ESTIMATES.items()},
    "settled_rmsd": Quantity(r"settled RMSD of $\theta_d - \theta$", 1e3, "mrad"),
    "wall_s": Quantity("wall time", 1.0, "s"),
}
"""How each metric a sweep may plot (:data:`marc.sweep.METRICS`) is drawn."""


def _axis_quantity(key: str) -> Quantity:
    """A scenario key with its unit from the schema."""
    unit = schema_unit(key)
    return Quantity(key, 1.0, math_unit(unit) if unit is not None else "?")


def _draw(ax: Axes, name: str, style: LineStyle, x: list[float], mean: list[float],
          spread: tuple[list[float], list[float]] | None, joined: bool) -> None:
    """A controller's values over one axis: joined points with a shaded spread (values of
    a grid axis) or points with bars (samples, categories)."""
    ax.plot(x, mean, zorder=3, label=name, **style.points(joined))
    if spread is None:
        return
    lo, hi = spread
    if joined:
        ax.fill_between(x, lo, hi, color=style.color, alpha=0.15, linewidth=0, zorder=2)
    else:
        err = [np.subtract(mean, lo), np.subtract(hi, mean)]
        ax.errorbar(x, mean, yerr=err, fmt="none", ecolor=style.color, elinewidth=0.8,
                    capsize=2, zorder=2)


def _categories(ax: Axes, labels: list[str]) -> None:
    ax.set_xticks(range(len(labels)), labels, rotation=20 if len(labels) > 3 else 0,
                  ha="right" if len(labels) > 3 else "center")
    ax.set_xlim(-0.5, len(labels) - 0.5)


def _dodge(i: int, n: int) -> float:
    """Offset of the i-th of n controllers on a categorical axis, so bars do not overlap."""
    return (i - (n - 1) / 2) * min(0.12, 0.6 / n)


# --------------------------------------------------------------------------------------
# study.png
# --------------------------------------------------------------------------------------

def variant_axis(summary: StudySummary) -> tuple[Quantity, list[float]] | None:
    """The number the variants change, as far as their summaries show it.

    When every variant's ``set`` (kept in the summary) changes the same one key to a
    number, that key and its unit are the axis. Summaries written before the sets were
    kept fall back to the variants' effective plant (``plant_params``): when exactly one
    of those differs (the breakaway torque not counted where it follows the Coulomb
    torque, as it does when left null), that parameter is the axis.

    Parameters
    ----------
    summary : StudySummary
        The study.

    Returns
    -------
    (Quantity, list of float) or None
        The axis (``plant.KEY`` and its unit) and each variant's value, in the variants'
        order; None when no single plant parameter tells the variants apart.
    """
    sets = [summary.sets.get(name, {}) for name in summary.variants]
    keys = {key for s in sets for key in s}
    if len(keys) == 1 and all(len(s) == 1 for s in sets):
        (key,) = keys
        values = [s[key] for s in sets]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            return _axis_quantity(key), [float(v) for v in values]
    runs = list(summary.variants.values())
    varying = [k for k in runs[0].plant_params
               if len({r.plant_params.get(k) for r in runs}) > 1]
    if {"coulomb", "breakaway"} <= set(varying) and all(
            r.plant_params["breakaway"] == r.plant_params["coulomb"] for r in runs):
        varying.remove("breakaway")
    if len(varying) != 1:
        return None
    return _axis_quantity(f"plant.{varying[0]}"), [r.plant_params[varying[0]] for r in runs]


def study_figure(summary: StudySummary) -> Figure:
    """Mean reversal peak and D-estimate bias of every controller against the variants.

    Parameters
    ----------
    summary : StudySummary
        Summary with variants.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels over the variants' value (:func:`variant_axis`), or over their names in
        file order when it is not known.
    """
    runs = list(summary.variants.values())
    controllers = list(runs[0].controllers)
    styles = controller_styles(controllers)
    axis = variant_axis(summary)
    fig = Figure(figsize=(COLUMN_WIDTH, 4.2), layout="constrained")
    peak_ax, bias_ax = fig.subplots(2, 1, sharex=True)
    x = axis[1] if axis else list(range(len(runs)))
    drawn = []
    for i, n in enumerate(controllers):
        xs = x if axis else [v + _dodge(i, len(controllers)) for v in x]
        peaks = [getattr(r.controllers.get(n), "reversal_peak", None) for r in runs]
        biases = [(getattr(r.controllers.get(n), "estimate_error", None) or {}).get("D")
                  for r in runs]
        for ax, q, values in ((peak_ax, _PEAK, peaks), (bias_ax, _D_BIAS, biases)):
            if any(v is not None for v in values):
                _draw(ax, n, styles[n], xs, [q.scale * v if v is not None else np.nan
                                          for v in values], None, joined=axis is not None)
                drawn.append(n)
    for ax, q, empty in ((peak_ax, _PEAK, "no velocity reversal in the runs"),
                         (bias_ax, _D_BIAS, "no controller estimates D")):
        tidy(ax)
        ax.set_ylabel(q.label, fontsize=FONT)
        if not ax.lines:
            ax.text(0.5, 0.5, empty, transform=ax.transAxes, ha="center", va="center",
                    fontsize=SMALL, color="0.4")
    if axis:
        bias_ax.set_xlabel(axis[0].label, fontsize=FONT)
        if log_scale(x):
            set_log(bias_ax, "x")
    else:
        _categories(bias_ax, list(summary.variants))
        bias_ax.set_xlabel("variant", fontsize=FONT)
    peak_ax.set_title(fit(r"(a) mean peak of $|\theta_d - \theta|$ after the velocity "
                          r"reversals", fig.get_figwidth() - 0.6),
                      fontsize=FONT, loc="left", pad=2)
    bias_ax.set_title(r"(b) RLS bias of $\hat{D}$", fontsize=FONT, loc="left", pad=2)
    fig.suptitle(fit(f"{summary.scenario}: metrics by variant", fig.get_figwidth() - 0.2),
                 fontsize=FONT)
    legend(fig, [(Line2D([], [], **styles[n].points(True)), n)
                  for n in dict.fromkeys(drawn)], ncol=2)
    return fig


def plot_study(summary: StudySummary, out: Path) -> list[Path]:
    """Write :func:`study_figure` as ``study.png`` and ``study.svg``.

    Parameters
    ----------
    summary : StudySummary
        Summary with variants.
    out : Path
        Folder to write into.

    Returns
    -------
    list of Path
        The files written.
    """
    return save(study_figure(summary), Path(out) / "study")


# --------------------------------------------------------------------------------------
# sweep.png
# --------------------------------------------------------------------------------------

def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _seed_spread(rows: list[dict[str, Any]], x_of, metric: str
                 ) -> dict[Any, tuple[float, float, float]]:
    """x -> (mean over the seeds, min, max) of the metric's per-seed mean over the rows."""
    per_seed: dict[Any, dict[Any, list[float]]] = {}
    for r in rows:
        per_seed.setdefault(x_of(r), {}).setdefault(r.get("seed"), []).append(float(r[metric]))
    out = {}
    for x, seeds in per_seed.items():
        means = [float(np.mean(v)) for v in seeds.values()]
        out[x] = (float(np.mean(means)), min(means), max(means))
    return out


def sweep_figure(sweep, rows: list[dict[str, Any]]) -> Figure:
    """The sweep's metric against each axis, one series per controller.

    Each panel shows, at each value of its axis, the mean over every other axis, the random
    samples and the seeds; with several seeds, the band (or bars) is the min-max over the
    seeds of the mean over the rest. Grid axes of numbers are joined lines, on a log scale
    where they span :data:`~marc.plots.style.LOG_RATIO`; random samples and categories
    (strings) are points. Failed rows are left out (the title counts them).

    Parameters
    ----------
    sweep : marc.sweep.Sweep
        The sweep (axes, random ranges, seeds, controllers, metric).
    rows : list of dict
        Its results table.

    Returns
    -------
    matplotlib.figure.Figure
    """
    metric, q = sweep.metric, SWEEP_METRICS[sweep.metric]
    keys: list[str | None] = list(sweep.axis_names) or [None]
    random_keys = {k for k, _, _ in sweep.random_ranges}
    ok = [r for r in rows if not r.get("error") and r.get(metric) is not None]
    styles = controller_styles(sweep.controllers)
    spread = len(sweep.seeds) > 1
    ncols = min(len(keys), 3)
    nrows = math.ceil(len(keys) / ncols)
    fig = Figure(figsize=(max(COLUMN_WIDTH, 2.4 * ncols), 1.2 + 2.0 * nrows),
                 layout="constrained")
    axes = fig.subplots(nrows, ncols, sharey=True, squeeze=False).ravel()
    plotted: list[float] = []
    widest = 0.0
    for i, (ax, key) in enumerate(zip(axes, keys)):
        tidy(ax)
        values = [r.get(key) for r in rows] if key else ["every point"] * len(rows)
        numeric = key is not None and all(_is_number(v) for v in values)
        order = {v: j for j, v in enumerate(dict.fromkeys(map(str, values)))}
        joined = numeric and key not in random_keys

        def x_of(r: dict[str, Any]) -> float:
            return float(r[key]) if numeric else order[str(r.get(key, "every point"))]

        for j, c in enumerate(sweep.controllers):
            stats = _seed_spread([r for r in ok if r["controller"] == c], x_of, metric)
            xs = sorted(stats)
            if not xs:
                continue
            mean = [q.scale * stats[x][0] for x in xs]
            band = ([q.scale * stats[x][1] for x in xs], [q.scale * stats[x][2] for x in xs])
            _draw(ax, c, styles[c], xs if numeric else [x + _dodge(j, len(sweep.controllers))
                                                      for x in xs],
                  mean, band if spread else None, joined)
            plotted += mean + band[0]
            widest = max(widest, *np.subtract(band[1], band[0]))
        _sweep_axis(ax, sweep, key, values if numeric else list(order), numeric)
        if i % ncols == 0:
            ax.set_ylabel(q.label, fontsize=FONT)
    for ax in axes[len(keys):]:
        ax.set_visible(False)
    if log_scale(plotted):
        set_log(axes[0], "y")
    n_fail = sum(1 for r in rows if r.get("error"))
    seeds = f"the {len(sweep.seeds)} seeds" if spread else "seed " + str(sweep.seeds[0])
    fig.suptitle(f"sweep {sweep.name}: {len(rows)} rows, {n_fail} failed\n"
                 f"mean over the other axes and {seeds}", fontsize=FONT)
    entries = [(Line2D([], [], **styles[c].points(True)), c) for c in sweep.controllers]
    if spread:
        entries.append((Patch(color="0.5", alpha=0.3, linewidth=0),
                        f"min-max over the {len(sweep.seeds)} seeds (at most "
                        f"{widest:.2g} {q.unit} wide)"))
    legend(fig, entries)
    return fig


def _sweep_axis(ax: Axes, sweep, key: str | None, values: list, numeric: bool) -> None:
    """The x axis of one panel of a sweep: a quantity with its unit (log when its values
    span decades) and, for a random range, its bounds; or the categories."""
    if numeric:
        ax.set_xlabel(_axis_quantity(key).label, fontsize=FONT)
        if log_scale(float(v) for v in values):
            set_log(ax, "x")
    else:
        _categories(ax, values)
        ax.set_xlabel(key or "", fontsize=FONT)
    for k, lo, hi in sweep.random_ranges:
        if k == key:
            ax.set_xlim(lo, hi)
            ax.set_title(f"{sweep.samples} random samples in {lo:g} .. {hi:g}", fontsize=SMALL,
                         loc="left", pad=2)


def plot_sweep(sweep, rows: list[dict[str, Any]], path: Path) -> list[Path]:
    """Write :func:`sweep_figure` as ``path`` (PNG) and beside it as SVG.

    Parameters
    ----------
    sweep : marc.sweep.Sweep
        The sweep (axes, metric).
    rows : list of dict
        Its results table.
    path : Path
        PNG file to write (``sweep.png``).

    Returns
    -------
    list of Path
        The files written.
    """
    return save(sweep_figure(sweep, rows), Path(path).with_suffix(""))


# --------------------------------------------------------------------------------------
# compare.png
# --------------------------------------------------------------------------------------

_DIFFERENCE = Quantity(r"$\Delta(\theta_d - \theta)$", 1e3, "mrad")
_IDEAL = {"color": "0.6", "linestyle": (0, (3.0, 2.0)), "linewidth": 0.9, "label": "ideal"}


def _decimated(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return decimate(t, y, BUCKETS)


def compare_figure(bench: RunSummary, ideal: RunSummary, bench_log: dict,
                   ideal_log: dict) -> Figure:
    """Each controller's error on the bench and on the ideal plant, and their difference.

    One row per controller; the left column (bench in the controller's colour, ideal dashed
    on top) shares one y scale, the right one (bench minus ideal) another.

    Parameters
    ----------
    bench, ideal : RunSummary
        Summaries of the two runs.
    bench_log, ideal_log : dict
        Their logs as read by :func:`marc.results.read_log`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = [n for n in bench.controllers if n in bench_log and n in ideal_log]
    styles = controller_styles(bench.controllers)
    fig = Figure(figsize=(DOUBLE_WIDTH, 1.1 + 1.0 * len(names)), layout="constrained")
    axes = fig.subplots(len(names), 2, sharex=True, sharey="col", squeeze=False)
    for i, n in enumerate(names):
        b, d = bench_log[n], ideal_log[n]
        m = min(len(b["t"]), len(d["t"]))
        t = b["t"][:m]
        left, right = axes[i]
        for ax in (left, right):
            tidy(ax)
            mark_reversals(ax, bench.reversals)
        left.plot(*_decimated(t, ERROR.scale * b["error"][:m]), zorder=2, label="bench",
                  **{**styles[n].line(1.6), "linestyle": "-"})
        left.plot(*_decimated(t, ERROR.scale * d["error"][:m]), zorder=3, **_IDEAL)
        right.plot(*_decimated(t, _DIFFERENCE.scale * (b["error"][:m] - d["error"][:m])),
                   zorder=3, label="bench - ideal", **{**styles[n].line(), "linestyle": "-"})
        left.set_ylabel(ERROR.label, fontsize=FONT)
        right.set_ylabel(_DIFFERENCE.label, fontsize=FONT)
        left.set_title(f"{panel_letter(2 * i)} {n}: bench and ideal", fontsize=FONT,
                       loc="left", pad=2)
        right.set_title(f"{panel_letter(2 * i + 1)} {n}: bench $-$ ideal", fontsize=FONT,
                        loc="left", pad=2)
    for ax in axes[-1]:
        ax.set_xlabel(TIME.label, fontsize=FONT)
    axes[0, 0].set_xlim(0.0, bench.duration)
    fig.suptitle(f"{bench.scenario}: the MuJoCo bench against the ideal model (one rigid "
                 f"body, the same friction and drives)", fontsize=FONT)
    legend(fig, [(Line2D([], [], color="0.55", linewidth=1.6),
                   "bench (the controller's colour)"), (Line2D([], [], **_IDEAL), "ideal")]
            + band_handles(reversals=bench.reversals), ncol=3)
    return fig


def plot_compare(bench: RunSummary, ideal: RunSummary, bench_log: dict, ideal_log: dict,
                 out: Path) -> list[Path]:
    """Write :func:`compare_figure` as ``compare.png`` and ``compare.svg``.

    Parameters
    ----------
    bench, ideal : RunSummary
        Summaries of the two runs.
    bench_log, ideal_log : dict
        Their logs as read by :func:`marc.results.read_log`.
    out : Path
        Folder to write into.

    Returns
    -------
    list of Path
        The files written.
    """
    return save(compare_figure(bench, ideal, bench_log, ideal_log), Path(out) / "compare")
