"""Bode figures of measured frequency responses beside their models (plots stage).

One figure per plant and operating angle: magnitude (top row, dB) and phase (bottom row,
deg) against frequency (log, Hz) of the plant P (torque to angle), the sensitivity S, the
complementary sensitivity T and the reference-to-error response E / Theta_d. Measured
values are markers, one style per controller (:func:`marc.plots.style.controller_styles`);
models are lines. The data come as plain arrays (:attr:`marc.studies.frf_study.FrfResult.
panels`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from marc.plots.style import DOUBLE_WIDTH, SMALL, controller_styles, legend, save, tidy

__all__ = ["bode_figure", "plot_frf"]

_TITLES = {"P": r"plant $P$: torque $\to\theta$ [rad/(N m)]", "S": r"sensitivity $S$",
           "T": r"complementary sensitivity $T$", "E": r"reference to error $E/\Theta_d$"}
_MODEL_STYLES = {
    "true plant model": {"color": "0.6", "linewidth": 2.0, "linestyle": "-"},
    "nominal model": {"color": "#D55E00", "linewidth": 1.0, "linestyle": (0, (4.0, 1.5))},
    "rigid model": {"color": "#0072B2", "linewidth": 1.0, "linestyle": (0, (1.0, 1.2))},
    "rigid + friction's describing function": {"color": "#009E73", "linewidth": 1.0,
                                               "linestyle": (0, (6.0, 1.5, 1.5, 1.5))}}
"""Model curves by label; in S, T and E the label names the plant the PID loop closes on."""


_ANCHOR = {"P": 0, "T": 0, "S": -1, "E": -1}
"""The point whose phase lies in (-180, 180] after unwrapping: the low end for P and T,
the high end for S and E (which tend to 1 there)."""


def _phase(H: np.ndarray, near: np.ndarray | None = None, anchor: int = 0) -> np.ndarray:
    """Phase [deg], unwrapped along frequency: with point ``anchor`` within (-180, 180], or,
    given ``near`` [deg], the whole curve shifted by the whole turns that bring it closest to
    ``near`` on average (a point half a turn from the model is not flipped on its own)."""
    p = np.degrees(np.unwrap(np.angle(H)))
    if not p.size:
        return p
    if near is not None:
        return p - 360.0 * np.round(float(np.mean(p - near)) / 360.0)
    return p - 360.0 * np.round(p[anchor] / 360.0)


def _hz_axis(ax: Any) -> None:
    """Log frequency ticks at 1, 2 and 5 per decade, labelled plainly (3, 20, 500), without
    minor labels: readable on a narrow band as on a wide one."""
    ax.xaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())


def bode_figure(panel: dict[str, Any]) -> Figure:
    """The Bode figure of one plant and angle.

    Parameters
    ----------
    panel : dict
        ``plant``, ``theta0_deg``, ``dense_hz`` (model frequencies [Hz]), ``measured``
        (response -> controller -> (f [Hz], H)), ``models`` (response -> label -> H on
        ``dense_hz``), optionally ``zoom`` ((f, H) of the dense test about the mode),
        ``mode_hz`` and ``refined_hz`` [Hz], ``friction`` (bool).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(DOUBLE_WIDTH, 4.1), layout="constrained")
    axes = fig.subplots(2, 4, sharex=True)
    names = list(dict.fromkeys(n for m in panel["measured"].values() for n in m))
    styles = controller_styles(names)
    entries: dict[str, Any] = {}
    f = panel["dense_hz"]
    for col, key in enumerate(("P", "S", "T", "E")):
        mag, ph = axes[0, col], axes[1, col]
        reference = None
        for label, H in panel["models"][key].items():
            style = _MODEL_STYLES[label]
            line, = mag.semilogx(f, 20.0 * np.log10(np.abs(H)), **style)
            phase = _phase(H, anchor=_ANCHOR[key])
            ph.semilogx(f, phase, **style)
            reference = (f, phase) if reference is None else reference
            entries.setdefault(label, line)
        for name, (fm, H) in panel["measured"][key].items():
            st = styles[name]
            kw = {"color": st.color, "marker": st.marker, "markersize": 2.6, "linestyle": "none",
                  "markerfacecolor": "none", "markeredgewidth": 0.7}
            pt, = mag.semilogx(fm, 20.0 * np.log10(np.abs(H)), **kw)
            near = None if reference is None else np.interp(np.log(fm), np.log(reference[0]),
                                                            reference[1])
            ph.semilogx(fm, _phase(H, near, _ANCHOR[key]), **kw)
            entries.setdefault(f"measured, {name}", pt)
        if key == "P" and panel.get("zoom") is not None:
            fz, Hz = panel["zoom"]
            z, = mag.semilogx(fz, 20.0 * np.log10(np.abs(Hz)), color="k", linewidth=0.8)
            near = np.interp(np.log(fz), np.log(reference[0]), reference[1])
            ph.semilogx(fz, _phase(Hz, near), color="k", linewidth=0.8)
            mode = panel["refined_hz"]
            entries.setdefault("measured, dense about the mode " + (
                f"({mode:.1f} Hz)" if mode is not None else "(none resolved)"), z)
        mag.set_title(_TITLES[key], fontsize=SMALL)
        mag.set_ylabel("magnitude [dB]" if col == 0 else "", fontsize=SMALL)
        ph.set_ylabel("phase [deg]" if col == 0 else "", fontsize=SMALL)
        ph.set_xlabel("frequency [Hz]", fontsize=SMALL)
        for ax in (mag, ph):
            tidy(ax)
            _hz_axis(ax)
            ax.grid(True, which="both", linewidth=0.3, color="0.85")
    if panel.get("mode_hz"):
        for ax in axes[:, 0]:
            ax.axvline(panel["mode_hz"], color="0.45", linewidth=0.6, linestyle=(0, (1, 1.5)))
    friction = "the scenario's friction" if panel.get("friction") else "no bearing friction"
    fig.suptitle(f"{panel['plant']} plant at $\\theta_0$ = {panel['theta0_deg']:g} deg, "
                 f"{friction}; models of S, T, E: the PID loop on the model named",
                 fontsize=SMALL + 1)
    legend(fig, [(h, label) for label, h in entries.items()], ncol=4)
    return fig


def plot_frf(panels: list[dict[str, Any]], out: Path) -> list[Path]:
    """Write ``frf_<plant>_<angle>deg.png`` and ``.svg`` for every panel.

    Parameters
    ----------
    panels : list of dict
        See :func:`bode_figure`.
    out : Path
        Folder.

    Returns
    -------
    list of Path
    """
    paths = []
    for panel in panels:
        stem = out / f"frf_{panel['plant']}_{panel['theta0_deg']:g}deg"
        paths += save(bode_figure(panel), stem)
    return paths
