"""The circle-criterion certificate over the J-U plane beside the bench's boundary (plots
stage). Takes the plain record of :func:`marc.studies.certify.certify_study`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from marc.plots.style import COLUMN_WIDTH, SMALL, legend, save, tidy

__all__ = ["certificate_figure", "plot_certificate"]

_CAUSES = {"unstable": ("o", "#D55E00", "bench: unstable beyond"),
           "limited by saturation": ("s", "#0072B2", "bench: limited by saturation beyond"),
           "not realizable": ("^", "0.45", "bench: not realizable beyond")}


def certificate_figure(record: dict[str, Any]) -> Figure:
    """J_true / J_nom (log) against U (log): the certified region shaded under its
    boundary, the bench's boundary points by what was met beyond them, the scenario's
    plant as a star.

    Parameters
    ----------
    record : dict
        The record of :func:`marc.studies.certify.certify_study`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(COLUMN_WIDTH * 1.35, 3.3), layout="constrained")
    ax = fig.subplots()
    cert = record["certificate"]
    r = np.array(cert["j_ratio"])
    U = np.array([np.nan if u is None else u for u in cert["U_max"]])
    floor = 0.5 * min(x for x in U if np.isfinite(x)) if np.isfinite(U).any() else 1e-3
    entries = []
    fill = ax.fill_between(r, floor, np.where(np.isfinite(U), U, floor), where=np.isfinite(U),
                           color="#009E73", alpha=0.25, linewidth=0)
    line, = ax.plot(r, U, color="#009E73", linewidth=1.2)
    entries.append(((fill, line), "circle criterion: certified"))
    seen = set()
    for b in record["bench"]["U"]:
        if b["boundary"] is None:
            continue
        marker, color, label = _CAUSES[b["cause"]]
        pt, = ax.plot(b["j_ratio"], b["boundary"], marker=marker, color=color, linestyle="none",
                      markersize=4)
        if b["cause"] not in seen:
            seen.add(b["cause"])
            entries.append((pt, label))
    U_s = record["scenario_point"]["U"]
    for side, b in record["bench"]["J_at_scenario_U"].items():
        if b.get("boundary") is not None:
            marker, color, label = _CAUSES[b["cause"]]
            pt, = ax.plot(b["boundary"], U_s, marker=marker, color=color, linestyle="none",
                          markersize=4, markerfacecolor="none")
            if b["cause"] not in seen:
                seen.add(b["cause"])
                entries.append((pt, label))
    star, = ax.plot(record["scenario_point"]["j_ratio"], U_s, marker="*", color="k",
                    linestyle="none", markersize=7)
    entries.append((star, "the scenario's plant"))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"$J_{true}/J_{nom}$ [-]", fontsize=SMALL)
    ax.set_ylabel(r"unbalance $U$ [N m]", fontsize=SMALL)
    ax.set_title(f"{record['controller']} loop of {record['scenario']}: certificate and "
                 f"{record['plant']} boundary", fontsize=SMALL)
    tidy(ax)
    legend(fig, entries, ncol=2)
    return fig


def plot_certificate(record: dict[str, Any], out: Path) -> list[Path]:
    """Write ``certificate.png`` and ``certificate.svg`` into ``out``.

    Parameters
    ----------
    record : dict
        See :func:`certificate_figure`.
    out : Path
        Folder.

    Returns
    -------
    list of Path
    """
    return save(certificate_figure(record), out / "certificate")
