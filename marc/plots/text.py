"""Texts in figures (plots stage): their drawn width, and user-chosen names that mathtext
cannot parse drawn as written."""

from __future__ import annotations

import functools

from matplotlib import cbook
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.textpath import text_to_path

__all__ = ["text_width", "plain_text"]


def text_width(text: str, size: float) -> float:
    """Width of ``text`` drawn at ``size`` [pt]: as mathtext, or as written where mathtext
    cannot parse it (see :func:`plain_text`).

    The advance width from the font's metrics (what matplotlib lays text out by), not the
    extent of the glyphs' outlines, which costs a hundred times more to compute.

    Parameters
    ----------
    text : str
        The text.
    size : float
        Font size [pt].

    Returns
    -------
    float
        Width [pt].
    """
    prop = FontProperties(size=size)
    try:
        return text_to_path.get_text_width_height_descent(text, prop,
                                                          cbook.is_math_text(text))[0]
    except ValueError:
        return text_to_path.get_text_width_height_descent(text, prop, False)[0]


@functools.cache
def _parser():
    """One mathtext parser for every figure: matplotlib caches its parses per parser."""
    from matplotlib.mathtext import MathTextParser
    return MathTextParser("path")


def plain_text(fig: Figure, draw: bool = False) -> None:
    """Draw as plain text every text of ``fig`` that mathtext cannot parse.

    marc's own labels use mathtext (``$\\kappa$``); a name a user chose may hold dollar
    signs (a controller ``PID $5_$10``), which matplotlib would read as mathtext and fail
    on when it draws. Such a text, and only such a one, is drawn as it is written.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure, changed in place.
    draw : bool
        Draw the figure first: tick labels (a sweep's categories) are made at drawing time.
    """
    from matplotlib.text import Text
    parser = _parser()
    if draw:
        try:
            fig.canvas.draw()
        except ValueError:                # a text mathtext cannot parse; it is there now
            pass
    for text in fig.findobj(Text):
        s = text.get_text()
        if "$" not in s or not text.get_parse_math():
            continue
        try:
            parser.parse(s, 72, text.get_fontproperties())
        except ValueError:
            text.set_parse_math(False)
