"""Figures of an uncertainty study (``marc study``), PNG and SVG.

* ``distribution``: the ECDF of every controller's ratio to the baseline, one panel per
  reported metric, the median marked, failed rows left out (the legend counts them);
* ``sobol``: first- (S1) and total-order (ST) Sobol' indices of each ratio as bars with
  their confidence intervals, one panel per controller (with ``indices``);
* ``influence``: each ratio against its most influential key, one panel per controller.

The builders take the study's tidy table (a DataFrame, one row per sample and controller)
and the report's numbers (:func:`marc.studies.study_report.study_report`, a plain dict), so
this stage stays below the studies and imports nothing of theirs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from marc.plots.style import (COLUMN_WIDTH, DOUBLE_WIDTH, FONT, SMALL, controller_styles,
                              legend, math_unit, save, schema_unit, tidy)

__all__ = ["distribution_figure", "sobol_figure", "influence_figure", "plot_uncertainty"]

_NAMES = {"rmsd": "RMSD", "settled_rmsd": "settled RMSD", "max_abs_error": "max |error|",
          "reversal_peak": "reversal peak",
          "intersample_max_abs_error": "inter-sample max |error|"}


def _ratio_label(metric: str, baseline: str) -> str:
    return f"{_NAMES.get(metric, metric)} / {baseline}'s"


def _key_label(key: str) -> str:
    unit = schema_unit(key)
    return f"{key} [{math_unit(unit)}]" if unit else key


def _ok(values: Any) -> np.ndarray:
    x = np.asarray(values, dtype=float)
    return x[np.isfinite(x)]


def distribution_figure(table, report: dict[str, Any]) -> Figure:
    """The ECDF of each controller's ratio to the baseline, per reported metric.

    Parameters
    ----------
    table : pandas.DataFrame
        The study's rows used for statistics (draws, or Saltelli's rows).
    report : dict
        The study's report.

    Returns
    -------
    matplotlib.figure.Figure
    """
    metrics = list(report["ratios"])
    others = [c for c in report["controllers"] if c != report["baseline"]]
    styles = controller_styles(report["controllers"])
    fig = Figure(figsize=(max(COLUMN_WIDTH, 2.6 * len(metrics)), 2.6), layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False).ravel()
    entries: dict[str, tuple] = {}
    for ax, m in zip(axes, metrics):
        tidy(ax)
        for c in others:
            x = np.sort(_ok(table[table["controller"] == c][f"{m}_ratio"]))
            if not x.size:
                continue
            p = np.arange(1, x.size + 1) / x.size
            ax.step(x, p, where="post", **styles[c].line(1.2))
            s = report["ratios"][m][c]
            median = {"marker": styles[c].marker, "color": styles[c].color, "markersize": 5,
                      "markeredgecolor": "k", "markeredgewidth": 0.5}
            ax.plot([s["median"]], [0.5], linestyle="none", **median)
            failed = f", {s['n_failed']} without a value" if s["n_failed"] else ""
            entries.setdefault(c, (Line2D([], [], **{**styles[c].line(1.2), **median}),
                                   f"{c} (n = {s['n_ok']}{failed})"))
        if not ax.lines:
            ax.text(0.5, 0.5, "no values: every row\nfailed or measured none",
                    transform=ax.transAxes, ha="center", va="center", fontsize=FONT)
        ax.axhspan(0.05, 0.95, color="0.9", zorder=0, linewidth=0)
        ax.set_xlabel(_ratio_label(m, report["baseline"]), fontsize=FONT)
        ax.set_ylim(0, 1.02)
    axes[0].set_ylabel("share of samples (ECDF)", fontsize=FONT)
    fig.suptitle(f"study {report['name']}: {report['samples']} samples; marker: median, "
                 f"grey: 5-95 %", fontsize=FONT)
    if entries:
        legend(fig, list(entries.values()))
    return fig


def sobol_figure(report: dict[str, Any], metric: str) -> Figure | None:
    """S1 and ST of each key for each controller's ratio, with confidence intervals.

    Parameters
    ----------
    report : dict
        The study's report (with indices).
    metric : str
        The metric whose ratios' indices are drawn.

    Returns
    -------
    matplotlib.figure.Figure or None
        None if no index was computed.
    """
    per = {c: ind["table"] for c, ind in report["indices"].get(metric, {}).items()
           if "table" in ind}
    if not per:
        return None
    keys = report["keys"]
    ncols = min(len(per), 2)
    nrows = math.ceil(len(per) / ncols)
    fig = Figure(figsize=(DOUBLE_WIDTH if ncols > 1 else COLUMN_WIDTH,
                          0.9 + (0.35 * len(keys) + 0.6) * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True).ravel()
    y = np.arange(len(keys))
    for i, (ax, (c, rows)) in enumerate(zip(axes, per.items())):
        tidy(ax)
        by = {r["parameter"]: r for r in rows}
        for shift, (index, colour) in zip((-0.18, 0.18), (("S1", "#0072B2"),
                                                           ("ST", "#E69F00"))):
            ax.barh(y + shift, [by[k][index] for k in keys], height=0.34, color=colour,
                    xerr=[by[k][f"{index}_conf"] for k in keys], label=index,
                    error_kw={"elinewidth": 0.7, "capsize": 1.5})
        if i % ncols == 0:                            # the keys once per row of panels
            ax.set_yticks(y, keys, fontsize=SMALL)
            ax.invert_yaxis()
        ax.axvline(0, color="0.4", linewidth=0.6)
        ax.set_title(f"{c} / {report['baseline']}", fontsize=FONT)
    for ax in axes[len(per):]:
        ax.set_visible(False)
    for ax in axes[len(per) - ncols:len(per)]:
        ax.set_xlabel(f"Sobol' index of the {_NAMES.get(metric, metric)} ratio",
                      fontsize=FONT)
    handles, labels = axes[0].get_legend_handles_labels()
    legend(fig, list(zip(handles, [f"{lab} (95 % interval)" for lab in labels])))
    return fig


def influence_figure(table, report: dict[str, Any], metric: str) -> Figure | None:
    """Each controller's ratio against its most influential key.

    Parameters
    ----------
    table : pandas.DataFrame
        The study's rows used for statistics.
    report : dict
        The study's report.
    metric : str
        The metric whose ratios are drawn.

    Returns
    -------
    matplotlib.figure.Figure or None
        None if no key was found influential.
    """
    chosen = {c: k for c, k in report["influential"].get(metric, {}).items() if k}
    if not chosen:
        return None
    styles = controller_styles(report["controllers"])
    ncols = min(len(chosen), 2)
    nrows = math.ceil(len(chosen) / ncols)
    fig = Figure(figsize=(DOUBLE_WIDTH if ncols > 1 else COLUMN_WIDTH, 0.6 + 2.2 * nrows),
                 layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, (c, key) in zip(axes, chosen.items()):
        tidy(ax)
        mine = table[table["controller"] == c]
        ax.plot(mine[key], mine[f"{metric}_ratio"].astype(float),
                linestyle="none", marker=styles[c].marker, markersize=2.5,
                color=styles[c].color, alpha=0.7)
        ax.set_xlabel(_key_label(key), fontsize=FONT)
        ax.set_ylabel(f"{c}: {_ratio_label(metric, report['baseline'])}", fontsize=FONT)
    for ax in axes[len(chosen):]:
        ax.set_visible(False)
    fig.suptitle(f"study {report['name']}: each ratio against its most influential key",
                 fontsize=FONT)
    return fig


def plot_uncertainty(table, report: dict[str, Any], out: Path) -> list[Path]:
    """Write the study's figures into ``out``.

    Parameters
    ----------
    table : pandas.DataFrame
        The study's rows used for statistics.
    report : dict
        The study's report.
    out : Path
        The study folder.

    Returns
    -------
    list of Path
        The files written (PNG then SVG of each figure).
    """
    metric = next(iter(report["ratios"]))
    paths = save(distribution_figure(table, report), Path(out) / "distribution")
    for stem, fig in (("sobol", sobol_figure(report, metric)),
                      ("influence", influence_figure(table, report, metric))):
        if fig is not None:
            paths += save(fig, Path(out) / stem)
    return paths
