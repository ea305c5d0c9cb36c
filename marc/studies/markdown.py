"""Markdown table cells for the reports of the studies stage (a study's ``report.md``,
``marc budget``'s table): a name or a message written into a table stays one cell."""

from __future__ import annotations

__all__ = ["cell"]


def cell(text: object) -> str:
    """``text`` as one Markdown table cell: ``|`` escaped, line breaks as spaces.

    Parameters
    ----------
    text : object
        A controller name, a claim or an error message.

    Returns
    -------
    str
    """
    return " ".join(str(text).split()).replace("|", "\\|")
