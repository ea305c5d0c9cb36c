"""The look every marc figure shares: a fixed style per controller, print sizes, units, files.

* :func:`controller_styles`: one colour and line style per controller, the same in every
  figure (PID always black and solid); a controller of any other name gets a style from a
  hash of its name, so it looks the same in every run that has it.
* Sizes for print at one column (:data:`COLUMN_WIDTH`, fonts of :data:`FONT` and
  :data:`SMALL` pt); :func:`tidy` applies them to an axes.
* Units: :func:`schema_unit` looks a dotted scenario key's unit up in the schema
  (:mod:`marc.config`'s field metadata), :func:`math_unit` typesets one, and
  :class:`Quantity` is a plotted quantity's symbol, display scale and unit.
* :func:`save` writes a figure as PNG and as SVG.

Only :class:`matplotlib.figure.Figure` objects are used (no pyplot, no backend chosen).
"""

from __future__ import annotations

import itertools
import os
import re
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import NullFormatter

from marc.config.keys import schema_unit
from marc.plots.text import plain_text, text_width

__all__ = ["LineStyle", "Quantity", "controller_styles", "KNOWN_STYLES", "schema_unit",
           "math_unit", "log_scale", "tidy", "legend", "panel_letter", "mark_reversals",
           "shade", "band_handles", "save", "BUCKETS", "COLUMN_WIDTH", "DOUBLE_WIDTH", "FONT",
           "SMALL", "DPI", "LOG_RATIO", "MAX_REVERSALS", "BANDS", "REVERSAL", "TRUTH", "ERROR",
           "TIME", "ESTIMATES", "fit"]

COLUMN_WIDTH = 3.5
"""Width of a one-column figure [in] (a two-column paper's column)."""

DOUBLE_WIDTH = 7.16
"""Width of a figure across both columns [in]."""

FONT = 8.0
"""Font size of labels and titles [pt]: readable printed at :data:`COLUMN_WIDTH`."""

SMALL = 7.0
"""Font size of tick labels and legends [pt]."""

DPI = 300
"""Resolution of the PNG files [dots per inch]: print quality at the figure's size."""

BUCKETS = 2000
"""Time buckets per series in the time figures: about two per pixel column of a
:data:`COLUMN_WIDTH` figure at :data:`DPI`. Each keeps its first, min, max and last sample
(:mod:`marc.plots.decimate`)."""

LOG_RATIO = 10.0
"""A numeric axis whose positive values span at least this ratio (a decade) is drawn on a
log scale."""


@dataclass(frozen=True)
class LineStyle:
    """How one controller's curves are drawn.

    Attributes
    ----------
    color : str
        Matplotlib colour.
    linestyle : str or tuple
        Matplotlib line style (``"-"`` or an ``(offset, dashes)`` tuple).
    marker : str
        Marker of its points in the study and sweep figures.
    """

    color: str
    linestyle: str | tuple[float, tuple[float, ...]]
    marker: str

    def line(self, width: float = 1.0) -> dict[str, Any]:
        """Keyword arguments of ``Axes.plot`` for a line of this style.

        Parameters
        ----------
        width : float
            Line width [pt].

        Returns
        -------
        dict
        """
        return {"color": self.color, "linestyle": self.linestyle, "linewidth": width}

    def points(self, joined: bool) -> dict[str, Any]:
        """Keyword arguments of ``Axes.plot`` for markers, joined by a line or not.

        Parameters
        ----------
        joined : bool
            Whether a line joins the markers (values of one numeric axis).

        Returns
        -------
        dict
        """
        return {"color": self.color, "marker": self.marker, "markersize": 3.5,
                "linestyle": self.linestyle if joined else "none", "linewidth": 1.0}


_DASHED = (0, (5.0, 2.0))
_DASH_DOT = (0, (5.0, 1.5, 1.5, 1.5))
_LONG_DASH = (0, (8.0, 2.0))
_DASH_DOT_DOT = (0, (4.0, 1.2, 1.2, 1.2, 1.2, 1.2))

KNOWN_STYLES: dict[str, LineStyle] = {
    "PID": LineStyle("#000000", "-", "o"),
    "I": LineStyle("#0072B2", _DASHED, "s"),
    "II": LineStyle("#D55E00", _DASH_DOT, "D"),
    "I-adaptive": LineStyle("#009E73", _LONG_DASH, "^"),
    "II-adaptive": LineStyle("#CC79A7", _DASH_DOT_DOT, "v"),
}
"""The paper's five controllers (Table 3), by name: the colour-blind-safe Okabe-Ito colours."""

_OTHER_COLORS = ("#E69F00", "#332288", "#999933", "#882255")
_OTHER_LINES = ("-", (0, (3.0, 1.2)), (0, (7.0, 1.5, 1.5, 1.5)))
_OTHER_MARKERS = ("X", "P", "h", "d", "p", "*")
_OTHER = [LineStyle(c, ls, _OTHER_MARKERS[i % len(_OTHER_MARKERS)])
          for i, (ls, c) in enumerate((ls, c) for ls in _OTHER_LINES for c in _OTHER_COLORS)]


def _extra(j: int) -> LineStyle:
    """The j-th style beyond the 12 others, when a run has more controllers of other names:
    the same colours, each dash pattern longer than the last, so none repeats."""
    dash = (0, (2.0 + j // len(_OTHER_COLORS), 1.0 + 0.5 * (j // len(_OTHER_COLORS))))
    return LineStyle(_OTHER_COLORS[j % len(_OTHER_COLORS)], dash,
                     _OTHER_MARKERS[j % len(_OTHER_MARKERS)])


def controller_styles(names: Iterable[str]) -> dict[str, LineStyle]:
    """The style of every controller of a run, fixed by name.

    The names of :data:`KNOWN_STYLES` have theirs; any other name takes the style its
    CRC-32 picks from 12 others (no grey, dotted or red line: those mark reversals, true
    values and thresholds), or the next one whose colour no other controller of the run
    has, or else the next one no other has (beyond 12, dash patterns of their own). So
    every controller of a run has a style of its own, the same in every figure of the run
    (give every controller of the run), and in every run unless its colour collides with
    another's.

    Parameters
    ----------
    names : iterable of str
        Controller names.

    Returns
    -------
    dict of str to LineStyle
        In the order of ``names``.
    """
    names = list(dict.fromkeys(names))
    out = {n: KNOWN_STYLES[n] for n in names if n in KNOWN_STYLES}
    colors = {s.color for s in out.values()}
    for name in sorted(n for n in names if n not in KNOWN_STYLES):
        start = zlib.crc32(name.encode("utf-8")) % len(_OTHER)
        order = [_OTHER[(start + i) % len(_OTHER)] for i in range(len(_OTHER))]
        taken = set(out.values())
        out[name] = next((s for s in order if s.color not in colors),
                         next((s for s in order if s not in taken), None)
                         or next(s for s in map(_extra, itertools.count()) if s not in taken))
        colors.add(out[name].color)
    return {n: out[n] for n in names}


@dataclass(frozen=True)
class Quantity:
    """A plotted quantity: its symbol, the scale it is drawn at and the unit of that scale.

    Attributes
    ----------
    symbol : str
        Mathtext or text (``r"$\\theta_d - \\theta$"``).
    scale : float
        Factor from the SI value to the drawn one (1e3 for rad to mrad).
    unit : str
        Unit of the drawn value, mathtext allowed ("" for dimensionless).
    """

    symbol: str
    scale: float
    unit: str

    @property
    def label(self) -> str:
        """``"symbol [unit]"`` (``[-]`` when dimensionless)."""
        return f"{self.symbol} [{self.unit or '-'}]"


ERROR = Quantity(r"$\theta_d - \theta$", 1e3, "mrad")
"""The tracking error of motor 1."""

TIME = Quantity("$t$", 1.0, "s")
"""Simulated time."""

ESTIMATES: dict[str, Quantity] = {
    "J": Quantity(r"$\hat{J}$", 1e3, "g m$^2$"),
    "D": Quantity(r"$\hat{D}$", 1e3, "mN m s/rad"),
    "U": Quantity(r"$\hat{U}$", 1.0, "N m"),
    "Fc": Quantity(r"$\hat{F}_c$", 1e3, "mN m"),
}
"""The RLS estimates, by the summary's name of the parameter."""


_EXPONENT = re.compile(r"\^(-?\d+)")


def math_unit(unit: str) -> str:
    """A schema unit typeset with mathtext exponents (``kg m^2`` -> ``kg m$^{2}$``).

    Parameters
    ----------
    unit : str
        A unit as the schema writes it ("" or "-" for dimensionless).

    Returns
    -------
    str
        "" for a dimensionless unit.
    """
    return "" if unit in ("", "-") else _EXPONENT.sub(r"$^{\1}$", unit)


def log_scale(values: Iterable[float]) -> bool:
    """Whether values are drawn on a log axis: all positive and spanning :data:`LOG_RATIO`.

    Parameters
    ----------
    values : iterable of float
        The finite values of the axis.

    Returns
    -------
    bool
    """
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    return v.size > 1 and bool(np.all(v > 0)) and v.max() / v.min() >= LOG_RATIO


def set_log(ax: Axes, axis: str) -> None:
    """A log scale on ``axis`` ("x" or "y") with labels at the decades only (the 2, 3, 5
    ... ticks in between are unlabelled: at print size their labels overlap).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    axis : {"x", "y"}
        Which axis.
    """
    getattr(ax, f"set_{axis}scale")("log")
    getattr(ax, f"{axis}axis").set_minor_formatter(NullFormatter())


def tidy(ax: Axes) -> None:
    """Print sizes and a light grid on one axes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    """
    ax.tick_params(labelsize=SMALL, width=0.6, length=2.5)
    ax.grid(alpha=0.3, linewidth=0.5)
    for spine in ax.spines.values():
        spine.set_linewidth(0.6)


REVERSAL = {"color": "0.45", "linestyle": (0, (1.0, 1.5)), "linewidth": 0.7, "label": "_reversal"}
"""How velocity reversals of the reference are marked (vertical lines; the label, hidden
from legends, tells them from data)."""

TRUTH = {"color": "0.72", "linestyle": "-", "linewidth": 2.2, "label": "_truth"}
"""How a true value is drawn: a broad light line under the estimate, which stays visible
whatever its own style when the two agree."""

BANDS = {"held": ("#F0E442", 0.55, "(18) holds, no update"),
         "updated": ("#56B4E9", 0.35, "(18) holds, RLS updated")}
"""Shaded spans of the estimator's calls: flag -> (colour, alpha, legend label). The two are
disjoint (an update needs (18)), so no span shows a colour the legend lacks."""


def panel_letter(i: int) -> str:
    """``(a)``, ``(b)``, ... for the i-th panel of a figure (from 0).

    Parameters
    ----------
    i : int
        Panel index.

    Returns
    -------
    str
    """
    return f"({chr(ord('a') + i)})"


MAX_REVERSALS = 50
"""Most velocity reversals marked in one figure: more (a long run) would grey the panels."""


def _marked(times: Iterable[float] | None) -> list[float]:
    """The reversals a figure marks: all of them, or none beyond :data:`MAX_REVERSALS`."""
    times = [] if times is None else list(times)
    return times if len(times) <= MAX_REVERSALS else []


def mark_reversals(ax: Axes, times: Iterable[float] | None) -> None:
    """Vertical lines at the velocity reversals of the reference (none beyond
    :data:`MAX_REVERSALS`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (time on x [s]).
    times : iterable of float or None
        Reversal instants [s] (None: an older summary without them).
    """
    for t in _marked(times):
        ax.axvline(t, zorder=1, **REVERSAL)


def shade(ax: Axes, t: np.ndarray, flag: np.ndarray, kind: str) -> bool:
    """Shade the spans where a 0/1 flag of the estimator is 1, over the axes' height.

    Each call's flag holds until the next call (the last one for as long as the one before).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes (time on x [s]).
    t : ndarray, shape (n,)
        Times of the estimator's calls [s], increasing.
    flag : ndarray, shape (n,)
        The flag at those calls.
    kind : {"held", "updated"}
        Which of :data:`BANDS`.

    Returns
    -------
    bool
        Whether any span was shaded.
    """
    edges = np.diff(np.r_[0, (flag > 0.5).astype(np.int8), 0])
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    if not starts.size:
        return False
    until = np.r_[t[1:], 2 * t[-1] - t[-2] if len(t) > 1 else t[-1]]
    color, alpha, _ = BANDS[kind]
    ax.broken_barh([(t[a], until[b - 1] - t[a]) for a, b in zip(starts, stops)], (0, 1),
                   transform=ax.get_xaxis_transform(), facecolors=color, alpha=alpha,
                   linewidth=0, zorder=0)
    return True


def band_handles(shown: Iterable[str] = (),
                 reversals: Iterable[float] | None = ()) -> list[tuple[Any, str]]:
    """Legend handles and labels of the estimator bands and the reversal lines drawn.

    Parameters
    ----------
    shown : iterable of str
        Kinds of :data:`BANDS` drawn somewhere in the figure (as :func:`shade` reports).
    reversals : iterable of float or None
        The reversals given to :func:`mark_reversals` [s].

    Returns
    -------
    list of (artist, str)
    """
    shown = set(shown)
    out: list[tuple[Any, str]] = [(Patch(color=color, alpha=alpha, linewidth=0), label)
                                  for kind, (color, alpha, label) in BANDS.items()
                                  if kind in shown]
    if _marked(reversals):
        out.append((Line2D([], [], **REVERSAL), r"reversal of $\dot\theta_d$"))
    return out


def legend(fig: Figure, entries: list[tuple[Any, str]], ncol: int = 3) -> None:
    """One legend for the whole figure, below the panels (never over a curve), in as many
    columns (up to ``ncol``) as the figure's width holds.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure with ``layout="constrained"``.
    entries : list of (artist, str)
        Handles and labels (none: no legend).
    ncol : int
        Most columns.
    """
    if not entries:
        return
    handles, labels = zip(*entries)
    text = max(text_width(label, SMALL) for label in labels)
    column = (text + 3.4 * SMALL) / 72.0       # text, handle (2.2 em) and pads (1.2 em) [in]
    fits = int((fig.get_figwidth() - 0.2) // (column + SMALL / 72.0))
    fig.legend(handles, labels, loc="outside lower center", fontsize=SMALL, frameon=False,
               ncol=max(1, min(ncol, len(entries), fits)), handlelength=2.2,
               columnspacing=1.0)


def fit(text: str, width: float, size: float = FONT) -> str:
    """``text`` with line breaks at spaces so that each line is at most ``width`` wide.

    A title wider than its figure is cut at both edges (the figure is one column wide, a
    variant's name can be long); its lines are measured as drawn (mathtext included).

    Parameters
    ----------
    text : str
        The text; its own line breaks are kept.
    width : float
        Room for a line [in].
    size : float
        Font size [pt].

    Returns
    -------
    str
    """
    def wide(line: str) -> float:
        return text_width(line, size) / 72.0

    out = []
    for line in text.split("\n"):
        words, current = line.split(" "), ""
        for word in words:
            trial = f"{current} {word}" if current else word
            if current and wide(trial) > width and trial.count("$") % 2 == 0 \
                    and current.count("$") % 2 == 0:
                out.append(current)
                current = word
            else:
                current = trial
        out.append(current)
    return "\n".join(out)


def save(fig: Figure, stem: Path) -> list[Path]:
    """Write a figure as ``stem.png`` and ``stem.svg`` (no date inside: the same figure
    gives the same files).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    stem : Path
        Path without suffix.

    Returns
    -------
    list of Path
        The PNG, then the SVG.
    """
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    for path, options in zip(paths, ({"dpi": DPI, "metadata": {"Software": None}},
                                     {"metadata": {"Date": None, "Creator": None}})):
        # through a temporary file: a symbolic link planted as the figure is replaced,
        # never written through, and no half figure is left
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                try:
                    fig.savefig(f, format=path.suffix[1:], **options)
                except ValueError:        # a name mathtext cannot parse: once more
                    plain_text(fig, draw=True)
                    f.seek(0)
                    f.truncate()
                    fig.savefig(f, format=path.suffix[1:], **options)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    return paths
