"""Texts in figures (plots stage): their drawn width, and user-chosen names that mathtext
cannot parse drawn as written."""

from __future__ import annotations

from matplotlib.figure import Figure
from matplotlib.textpath import TextPath

__all__ = ["text_width", "plain_text"]


def text_width(text: str, size: float) -> float:
    """Width of ``text`` drawn at ``size`` [pt]: as mathtext, or as written where mathtext
    cannot parse it (see :func:`plain_text`).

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
    try:
        return TextPath((0, 0), text, size=size).get_extents().width
    except ValueError:
        return TextPath((0, 0), text.replace("$", r"\$"), size=size).get_extents().width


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
    from matplotlib.mathtext import MathTextParser
    from matplotlib.text import Text
    parser = MathTextParser("path")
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
