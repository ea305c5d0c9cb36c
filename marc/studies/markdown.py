"""Markdown for the reports of the studies stage (a study's ``report.md``, ``marc budget``'s
table): a name, key or message written into a table stays one cell, and the table of a
study's failed rows."""

from __future__ import annotations

from typing import Any

__all__ = ["cell", "code", "failures_table"]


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


def code(key: str) -> str:
    """A key as inline code in one table cell (a controller's name in it may hold ``|``).

    Parameters
    ----------
    key : str
        A dotted scenario key.

    Returns
    -------
    str
    """
    return cell(f"`{key}`")


def failures_table(failures: dict[str, dict[str, Any]]) -> list[str]:
    """The Failed rows section of a study's report: each controller's commonest errors.

    Parameters
    ----------
    failures : dict
        Controller -> ``{"rows", "errors": [{"error", "rows", "sample"}, ...]}`` (the
        report's ``failures``).

    Returns
    -------
    list of str
        Markdown lines; none without failures.
    """
    if not failures:
        return []
    lines = ["## Failed rows", "", "| controller | failed rows | error (its rows, first sample) |",
             "|---|---|---|"]
    for c, f in failures.items():
        for i, e in enumerate(f["errors"]):
            lines.append(f"| {cell(c) if i == 0 else ''} | {f['rows'] if i == 0 else ''} | "
                         f"{cell(e['error'])} ({e['rows']}, sample {e['sample']}) |")
    return lines + ["", "Every row's error is in `study.csv`'s `error` column.", ""]
