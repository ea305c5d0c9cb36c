"""The journal of a sweep: ``points.jsonl``, a record per finished point, appended as it
finishes."""


from __future__ import annotations

import errno
import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Iterable

from marc.sweep.points import COLUMNS, METRICS
from marc.system.files import FileRefused, read_regular

__all__ = ["read_journal", "MAX_JOURNAL_BYTES"]

MAX_JOURNAL_BYTES = 1 << 30
"""Largest ``points.jsonl`` read [bytes] (1 GiB; 100,000 points of 4 controllers take
about 400 MB)."""



def _row_ok(row: Any, required: Iterable[str]) -> bool:
    """Whether a journaled row has the table's columns, each of its kind."""
    if not isinstance(row, dict) or not isinstance(row.get("controller"), str):
        return False
    if any(k not in row for k in (*COLUMNS, *required)):
        return False
    for k in METRICS:
        v = row[k]
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                              or not math.isfinite(v)):
            return False
    return row["error"] is None or isinstance(row["error"], str)


def read_journal(path: Path, note: Callable[[str], None],
                 required: Iterable[str] = ()) -> tuple[dict[str, list[dict]], int | None]:
    """Finished points of earlier runs: id -> rows, skipping lines that are not records.

    Parameters
    ----------
    path : Path
        ``points.jsonl`` (need not exist).
    note : callable
        Receives one line about the skipped lines (a cut-off last line, a garbled line).
    required : iterable of str
        Columns every row must have besides :data:`COLUMNS` (the sweep's axes); a record
        with a row that lacks a column or has a value of the wrong kind is skipped like a
        garbled line, and its point runs again.

    Returns
    -------
    dict
        Point id -> rows; a later record of an id wins. A record with a row marked
        ``"retry": true`` (a failure from the environment,
        :func:`marc.sweep.worker.from_environment`) is left out: its point runs again.
    int or None
        Where the next record must start [bytes from the file's start] if the file does
        not end with a newline: after a whole last record, or where a cut-off last line
        begins (that half record is to be cut). None if the file ends with a newline.

    Raises
    ------
    OSError
        If the file exists but cannot be read.
    """
    if not os.path.lexists(path):
        return {}, None
    try:
        raw = read_regular(path, MAX_JOURNAL_BYTES)
    except FileRefused as exc:
        raise OSError(errno.EINVAL, str(exc).removeprefix(f"{path}: "), str(path)) from None
    done: dict[str, list[dict]] = {}
    bad = []
    retry: set[str] = set()
    required = tuple(required)
    lines = raw.split(b"\n")
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except (ValueError, RecursionError):          # JSON or UTF-8, or nested too deep
            entry = None
        if not (isinstance(entry, dict) and isinstance(entry.get("point"), str)
                and isinstance(entry.get("rows"), list) and entry["rows"]
                and all(_row_ok(r, required) for r in entry["rows"])):
            bad.append(number)
            continue
        if any(isinstance(r, dict) and r.get("retry") is True for r in entry["rows"]):
            retry.add(entry["point"])                 # a later record of it may be whole
            done.pop(entry["point"], None)
            continue
        retry.discard(entry["point"])
        done[entry["point"]] = entry["rows"]
    if retry:
        note(f"{path}: {len(retry)} point{'s' if len(retry) > 1 else ''} failed for a reason "
             f"outside the scenario (an import, a file, a program that cannot start); "
             f"running {'them' if len(retry) > 1 else 'it'} again")
    resume_at = None
    if raw and not raw.endswith(b"\n"):
        torn = bad[-1:] == [len(lines)]
        resume_at = raw.rfind(b"\n") + 1 if torn else len(raw)
        if torn:
            bad.pop()
            note(f"{path}: its last line is cut off (a write interrupted); skipped, and cut "
                 f"before the next record (that point runs again)")
    if bad:
        shown = ", ".join(map(str, bad[:10])) + (" ..." if len(bad) > 10 else "")
        note(f"{path}: line{'s' if len(bad) > 1 else ''} {shown} "
             f"{'are' if len(bad) > 1 else 'is'} not a whole record; skipped (those points "
             f"run again)")
    return done, resume_at
