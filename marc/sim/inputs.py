"""Input rules of references and disturbances: numbers, tables.

Symbols
-------
t : sample times of a table [s], strictly increasing

A number a constructor takes is checked by :func:`finite` or :func:`positive`, which raise
a :class:`ValueError` such as ``frequency_hz: -1.0 Hz must be positive``.

A table file is read only if it is a regular file (not a directory, FIFO, socket or device)
of at most :data:`MAX_TABLE_BYTES`, in UTF-8 (a byte-order mark allowed). Blank lines and
lines whose first non-blank character is ``#`` are skipped. The first other line is the
header: comma-separated column names. Every later line is a row of numbers, one per column.

A header name is a column's name, optionally followed by its unit as ``name[unit]`` or
``name_unit``; in the second form an underscore in the unit reads as ``/`` (``omega_deg_s``
is ``omega[deg/s]``). Names and units are case-insensitive and spaces in a unit are ignored
(``N m`` is ``Nm``). A column without a unit is in SI units; each column accepts the units
its reader lists, and values are converted to SI as they are read.

Every error is a :class:`ValueError` with one line that starts with the file (or the
constructor) and names the line or row and the column.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from marc.system.files import read_regular

__all__ = ["MAX_TABLE_BYTES", "read_input_file",
           "read_columns", "check_samples", "Limit"]

MAX_TABLE_BYTES = 64 << 20
"""Largest table file read [bytes] (64 MiB)."""


class Limit(NamedTuple):
    """The largest magnitude a column may have: a bound checked at load, so a value that
    would overflow later (a spline's slope, the loop's arithmetic) is named where it is."""

    value: float
    """The bound [SI unit of the column]."""
    unit: str
    """The SI unit, for the message."""
    why: str
    """Why the bound, for the message."""


_HEADER = re.compile(r"^\s*([A-Za-z]+)\s*(?:\[([^\]]*)\]|_(\S+))?\s*$")


def read_input_file(path: str | Path, limit: int = MAX_TABLE_BYTES) -> str:
    """Read a regular UTF-8 text file of at most ``limit`` bytes.

    The file rules are :func:`marc.system.files.read_regular`'s.

    Parameters
    ----------
    path : str or Path
        The file.
    limit : int
        Largest size read [bytes].

    Returns
    -------
    str
        Its text.

    Raises
    ------
    ValueError
        ``PATH: cause`` if it does not exist, cannot be read, is not a regular file, is
        larger than ``limit`` or is not UTF-8.
    """
    raw = read_regular(path, limit)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: byte {exc.start} is not UTF-8 text") from None


def _normal_unit(unit: str) -> str:
    return "".join(unit.split()).lower()


def _parse_header(path: str | Path, cells: Sequence[str],
                  columns: Mapping[str, Mapping[str, float]]) -> list[tuple[str, float]]:
    """(column name, factor to SI) of each header cell."""
    parsed: list[tuple[str, float]] = []
    for cell in cells:
        match = _HEADER.match(cell)
        name = match.group(1).lower() if match else None
        if name not in columns:
            raise ValueError(f"{path}: column {cell.strip()!r} is not one of "
                             f"{', '.join(columns)} (with an optional unit: name[unit])")
        if name in (p[0] for p in parsed):
            raise ValueError(f"{path}: column {name} appears twice in the header")
        units = columns[name]
        if match.group(2) is not None:
            unit = match.group(2)
        elif match.group(3) is not None:
            unit = match.group(3).replace("_", "/")
        else:
            unit = next(iter(units))
        factors = {_normal_unit(u): f for u, f in units.items()}
        if _normal_unit(unit) not in factors:
            raise ValueError(f"{path}: column {cell.strip()!r}: unit {unit.strip()!r} is not "
                             f"understood (expected {' or '.join(units)})")
        parsed.append((name, factors[_normal_unit(unit)]))
    return parsed


def read_columns(path: str | Path, columns: Mapping[str, Mapping[str, float]],
                 required: Sequence[str], min_rows: int,
                 text: str | None = None,
                 limits: Mapping[str, Limit] | None = None) -> dict[str, np.ndarray]:
    """Read a numeric CSV table with an increasing ``t`` column.

    Parameters
    ----------
    path : str or Path
        The file (see the module docstring for its format and the file rules); with
        ``text``, only the name messages give it.
    columns : mapping of str to mapping of str to float
        The columns allowed, each with its units and their factors to SI; the first unit
        is the one of a header name without a unit, e.g.
        ``{"t": {"s": 1.0, "ms": 1e-3}, "theta": {"rad": 1.0, "deg": pi / 180}}``.
        It must contain ``t``.
    required : sequence of str
        The columns that must be present (``t`` among them).
    min_rows : int
        Fewest rows accepted.
    text : str, optional
        The file's text, read already (a scenario's table travels with it to workers).
    limits : mapping of str to Limit, optional
        The largest magnitude of a column, in SI units (see :func:`check_samples`).

    Returns
    -------
    dict of str to ndarray, shape (n,)
        The columns present, in SI units.

    Raises
    ------
    ValueError
        One line naming the file, and the line and column where there is one: the file
        cannot be read (:func:`read_input_file`), no header, a column not in ``columns``,
        twice or missing, a unit not understood, a row with too few or too many values, a
        value that is not a finite number or is beyond its limit, ``t`` not strictly
        increasing, fewer than ``min_rows`` rows.
    """
    if text is None:
        text = read_input_file(path)
    header: list[tuple[str, float]] | None = None
    values: list[list[float]] = []
    lines: list[int] = []
    reader = csv.reader(text.splitlines())
    for cells in _rows(path, reader):
        number = reader.line_num
        if not cells or (len(cells) == 1 and not cells[0].strip()) \
                or cells[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = _parse_header(path, cells, columns)
            missing = [c for c in required if c not in (h[0] for h in header)]
            if missing:
                raise ValueError(f"{path}: no column {', '.join(missing)} in the header "
                                 f"(expected {', '.join(required)}; the header has "
                                 f"{', '.join(h[0] for h in header)})")
            continue
        if len(cells) != len(header):
            raise ValueError(f"{path}: line {number}: {len(cells)} values, expected "
                             f"{len(header)} ({', '.join(h[0] for h in header)})")
        row = []
        for cell, (name, factor) in zip(cells, header):
            try:
                value = float(cell)
            except ValueError:
                shown = cell.strip()
                shown = repr(shown) if len(shown) <= 40 else f"{shown[:40]!r}... ({len(shown)} "\
                    f"characters)"
                raise ValueError(f"{path}: line {number}, column {name}: {shown} is not a "
                                 f"number") from None
            row.append(value * factor)
        values.append(row)
        lines.append(number)
    if header is None:
        raise ValueError(f"{path}: no header line (expected column names such as "
                         f"{', '.join(required)})")
    table = np.array(values, dtype=float).reshape(len(values), len(header))
    data = {name: table[:, i] for i, (name, _) in enumerate(header)}
    t = data.pop("t")
    check_samples(str(path), t, data, min_rows, lambda i: f"line {lines[i]}", limits)
    return {"t": t, **data}


def _rows(path: str | Path, reader: Any) -> Iterator[list[str]]:
    """The rows of a ``csv.reader``, its errors (a field over the csv module's field limit,
    a NUL byte) as one ValueError naming the file and line."""
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise ValueError(f"{path}: line {reader.line_num}: not a CSV row ({exc}); expected "
                             f"numbers separated by commas") from None
        yield cells


def check_samples(source: str, t: np.ndarray, values: Mapping[str, np.ndarray],
                  min_rows: int, row: Callable[[int], str],
                  limits: Mapping[str, Limit] | None = None) -> None:
    """Check sampled columns: finite, within their limits, one length, ``t`` increasing.

    Parameters
    ----------
    source : str
        What the samples come from, first in a message (a file, a constructor).
    t : ndarray, shape (n,)
        Sample times [s].
    values : mapping of str to ndarray, shape (n,)
        The other columns by name.
    min_rows : int
        Fewest rows accepted.
    row : callable
        ``row(i)`` names row ``i`` in a message (``"line 7"``, ``"row 3"``).
    limits : mapping of str to Limit, optional
        Column name -> the largest magnitude it may have (SI units), its unit and why.

    Raises
    ------
    ValueError
        ``SOURCE: ROW, column NAME: ...`` for a value that is not finite or beyond its
        limit, or a time not after the previous one, ``SOURCE: ...`` for a column that is
        not one-dimensional or not as long as ``t`` and for fewer than ``min_rows`` rows.
    """
    for name, column in {"t": t, **values}.items():
        if np.ndim(column) != 1:
            raise ValueError(f"{source}: column {name} has shape {np.shape(column)}, "
                             f"expected (n,)")
        if len(column) != len(t):
            raise ValueError(f"{source}: column {name} has {len(column)} rows, t has "
                             f"{len(t)}")
        bad = np.flatnonzero(~np.isfinite(column))
        if bad.size:
            i = bad[0]
            raise ValueError(f"{source}: {row(i)}, column {name}: {float(column[i])!r} is not "
                             f"finite (expected a finite number)")
        if limits and name in limits:
            bound = limits[name]
            bad = np.flatnonzero(np.abs(column) > bound.value)
            if bad.size:
                i = bad[0]
                raise ValueError(f"{source}: {row(i)}, column {name}: {float(column[i]):g} "
                                 f"{bound.unit} is beyond +-{bound.value:g} {bound.unit} "
                                 f"({bound.why})")
    bad = np.flatnonzero(np.diff(t) <= 0.0)
    if bad.size:
        i = bad[0] + 1
        raise ValueError(f"{source}: {row(i)}, column t: {float(t[i])!r} s is not after "
                         f"the previous row's {float(t[i - 1])!r} s (t must increase strictly)")
    if len(t) < min_rows:
        raise ValueError(f"{source}: {len(t)} rows, expected at least {min_rows}")
