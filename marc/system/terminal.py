"""Text for the terminal: what a file or a user named, with its control characters shown
as escapes, so a crafted name cannot move the cursor, set the title (an OSC sequence) or
hide the rest of a line."""

from __future__ import annotations

__all__ = ["printable"]


def printable(text: object) -> str:
    """``str(text)`` with every character that is not printable as its Python escape.

    Parameters
    ----------
    text : object
        A message, a name.

    Returns
    -------
    str
        The same text where it is printable; ``\\x1b``, ``\\n``, ``\\ud800`` (a lone
        surrogate) and the like where not. Spaces are kept.
    """
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in text)
