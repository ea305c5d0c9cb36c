"""A run folder read back: its summary, and per controller its logged series as arrays and
as pandas DataFrames indexed by t [s] (the data behind :func:`marc.read_run` and ``marc
export``).

What is read, and how:

* ``summary.json`` with :func:`marc.results.summary.read_summary` (a killed run has none:
  its metrics are then unknown);
* ``run.mcap`` with marc's :class:`~marc.results.log_reader.LogReader`, which also reads the
  logs of older versions (:mod:`marc.results.legacy`) and a log cut short by a crash up to
  its last complete chunk. A chunk that is corrupt stops the reading there: what came before
  it is kept and :attr:`StoredRun.stopped` says where and why.

The per-tick frame (``ticks``) holds the fields of :data:`~marc.results.log_format.TICK_FIELDS`
(those the log has), the substeps as ``theta1_substep_<i>`` and the controller's own signals
as ``signals.<name>``; the estimator frame (``estimator``) holds
:data:`~marc.results.log_format.ESTIMATOR_FIELDS`, one row per call (every T_rls). Each
frame's ``attrs["units"]`` maps every column (and the index ``t``) to its SI unit, and
``attrs["meaning"]`` to its meaning. pandas is imported only when a frame is built.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from marc.results.log_format import ESTIMATOR_FIELDS, TICK_FIELDS, UNITS
from marc.results.log_reader import Batch, LogReader, arrays_of
from marc.results.mcap_file import RunFileError
from marc.results.summary import RunSummary, StudySummary, read_summary

__all__ = ["StoredRun", "RunInputError", "read_folder", "frame", "tick_columns",
           "estimator_columns", "column_units", "LOG_PRECISION", "run_folder"]

LOG_PRECISION = 2.0**-21
"""Relative precision of marc's own signals in the log (21 significant bits; see
:data:`marc.results.log_format.SIGNIFICANT_BITS`). Logs of marc 0.3.1 to 0.3.x stored single
precision (2**-24) and those of 0.3.0 and earlier full doubles."""

class RunInputError(ValueError):
    """A path that is not a run marc can read (a folder without its files, a compare or
    study folder given where one run is expected), or a controller the run does not have:
    bad input (exit 2). The message names the path and what to give instead."""


@dataclass
class StoredRun:
    """One run folder's files, read.

    Attributes
    ----------
    folder : Path
        The run folder.
    scenario : str
        Scenario name (from summary.json; for a killed run, from the log's metadata, else
        "unknown").
    summary : RunSummary or None
        The summary (None for a run that was killed before writing it).
    arrays : dict of str to dict of str to ndarray
        Controller -> the log's arrays, as :func:`marc.results.log_reader.read_log` names
        them (``t``, the tick fields, ``t_estimator`` and the estimator's fields,
        ``signals.<name>``).
    complete : bool
        The log ends with an intact footer and summary, every message counted.
    stopped : str or None
        Where and why the log stops, when it is not complete, and per controller where its
        series stops (or that it is not in the log).
    controllers : list of str
        The run's controllers, in order: summary.json's, else the log's metadata (those
        not in the log included), else the log's.
    failures : dict of str to str or None
        For a run without summary.json: controller -> why it has no metrics (None when
        its series holds every tick of the run).
    """

    folder: Path
    scenario: str
    summary: RunSummary | None
    arrays: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    complete: bool = True
    stopped: str | None = None
    controllers: list[str] = field(default_factory=list)
    failures: dict[str, str | None] = field(default_factory=dict)


def _read_log(path: Path) -> tuple[dict[str, dict[str, np.ndarray]], LogReader, str | None]:
    """The arrays of a log, its reader (``complete``, ``cut_at``, ``metadata``) and the
    error that stopped the reading (None when none did).

    A corrupt chunk ends the reading: the batches before it are kept. A log with nothing
    readable raises RunFileError."""
    reader = LogReader(path)
    batches: list[Batch] = []
    stopped = None
    try:
        for batch in reader.batches():
            batches.append(batch)
    except RunFileError as exc:
        if not batches:
            raise
        stopped = str(exc)
    return arrays_of(batches), reader, stopped


def _logged(names: list[str], arrays: dict[str, dict[str, np.ndarray]],
            ticks: int | None) -> dict[str, tuple[str, str | None]]:
    """Controller -> (where its series stops, its failure when the run left no
    summary.json: None when it ran all its ticks). Controllers are logged one after
    another, so one cut short while a later one has ticks stopped on its own (failed)."""
    out: dict[str, tuple[str, str | None]] = {}
    counts = {n: len(arrays.get(n, {}).get("t", ())) for n in names}
    for i, name in enumerate(names):
        n = counts[name]
        later = any(counts[m] for m in names[i + 1:])
        of = f" of {ticks}" if ticks is not None else ""
        if n == 0:
            out[name] = ("not in the log", "not in the log: the run was killed before this "
                         "controller began (no summary.json)")
            continue
        end = f"t = {arrays[name]['t'][-1]:.6g} s"
        if ticks is not None and n >= ticks:
            out[name] = (f"all {n} ticks, to {end}", None)
        elif ticks is None:
            out[name] = (f"read up to {end} ({n} ticks)", "no summary.json (the run did not "
                         "finish); the log does not say whether this controller ran to its end")
        elif later:
            out[name] = (f"read up to {end} ({n}{of} ticks)",
                         f"stopped at {end} (tick {n}{of}) and the next controller ran: it "
                         f"failed, and why was in the summary.json the killed run never wrote")
        else:
            out[name] = (f"read up to {end} ({n}{of} ticks)",
                         f"no summary.json (the run was killed): its series stops at {end} "
                         f"(tick {n}{of})")
    return out


def run_folder(path: str | Path) -> Path:
    """The run folder of a path given for a run: the folder itself, or the folder of its
    ``run.mcap`` or ``summary.json``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Path
    """
    given = Path(path)
    return given.parent if _a_runs_file(given) else given


def _a_runs_file(path: Path) -> bool:
    """Whether ``path`` is a run's own file (its log or its summary.json): the run is its
    folder."""
    return path.is_file() and (path.suffix == ".mcap" or path.name == "summary.json")


def _refuse_odd(path: Path) -> None:
    """Refuse a run's file that exists but is no regular file (a FIFO, a device, a folder,
    a link loop), saying what it is: not "missing"."""
    if os.path.lexists(path) and not path.is_file():
        from marc.system.files import FileRefused, open_regular
        try:
            open_regular(path).close()
        except FileRefused as exc:
            raise RunFileError(str(exc)) from None


def read_folder(path: str | Path) -> StoredRun:
    """Read one run folder (or its ``run.mcap`` or ``summary.json``): summary and log.

    Parameters
    ----------
    path : str or Path
        A folder written by ``marc run`` (or a variant's folder, or the hidden
        ``.NAME.partial-XXXX`` folder of a killed run), or its ``run.mcap`` (read
        instead of the folder's) or its ``summary.json``.

    Returns
    -------
    StoredRun

    Raises
    ------
    RunInputError
        If it is not a run folder, or a folder of several runs (a study's, a compare's:
        the message names the runs to read instead).
    RunFileError
        If summary.json or the log is unusable (nothing readable in it).
    OSError
        If a file cannot be read.
    """
    given = Path(path)
    folder = given.parent if _a_runs_file(given) else given
    if not given.is_dir():
        _refuse_odd(given)                            # a FIFO, a device given as the run
    if given.is_file() and folder == given:
        raise RunInputError(f"{given}: a file, not a run (give the run folder, its run.mcap "
                            f"or its summary.json)")
    if not folder.is_dir():
        raise RunInputError(f"{given}: no such run folder")
    if (folder / "compare.json").is_file():
        runs = [str(folder / n) for n in ("bench", "ideal", "ideal_frictionless")
                if (folder / n / "summary.json").is_file()]
        raise RunInputError(f"{given}: a folder of marc compare, not one run: read its runs "
                            f"{', '.join(runs)}")
    summary = read_summary(folder / "summary.json") if os.path.lexists(
        folder / "summary.json") else None            # a FIFO, a device: refused, named
    if isinstance(summary, StudySummary):
        raise RunInputError(f"{given}: a scenario with variants, not one run: read its "
                            f"variants {', '.join(str(folder / v) for v in summary.variants)}")
    log = given if given.suffix == ".mcap" and given.is_file() else folder / "run.mcap"
    _refuse_odd(log)
    if not log.is_file():
        what = ("summary.json but no run.mcap" if summary is not None
                else "neither summary.json nor run.mcap")
        raise RunInputError(f"{given}: not a folder written by marc run ({what})")
    arrays, reader, error = _read_log(log)
    meta = reader.metadata.get("marc", {})
    ticks = int(meta["ticks"]) if meta.get("ticks", "").isdigit() else None
    if summary is not None:
        names = list(summary.controllers)
        ticks = summary.ticks
    else:
        names = _meta_names(meta)
    names += [n for n in arrays if n not in names]
    logged = _logged(names, arrays, ticks)
    complete = error is None and reader.complete
    stopped = None
    if not complete:
        if error is not None:
            stopped = error
        elif reader.ended:
            stopped = (f"{log}: the log's data end at byte {reader.cut_at}, but no footer "
                       f"ends the file at byte {reader.size} (its summary cut short, or "
                       f"{reader.size - reader.cut_at} bytes added after the log; expected "
                       f"its footer at its end)")
        elif summary is None:
            stopped = (f"{log}: the log has no footer (a run that did not finish): read up to "
                       f"byte {reader.cut_at} of {reader.size}")
        else:
            stopped = (f"{log}: the log has no footer although summary.json says the run "
                       f"finished (the file was cut or damaged after it was written): read "
                       f"up to byte {reader.cut_at} of {reader.size}")
        stopped += "; per controller: " + "; ".join(f"{n} {w}" for n, (w, _) in logged.items())
    scenario = summary.scenario if summary is not None else _scenario_name(folder, meta)
    return StoredRun(folder=folder, scenario=scenario, summary=summary, arrays=arrays,
                     complete=complete, stopped=stopped, controllers=names,
                     failures={n: f for n, (_, f) in logged.items()} if summary is None else {})


def _meta_names(meta: dict[str, str]) -> list[str]:
    """The controllers the log's metadata lists (logs of marc 0.5.0 and earlier: none)."""
    try:
        names = json.loads(meta.get("controllers", "[]"))
    except ValueError:
        return []
    return [str(n) for n in names] if isinstance(names, list) else []


def _scenario_name(folder: Path, meta: dict[str, str]) -> str:
    """A killed run's scenario name: the log's metadata record (written before the first
    chunk), else "unknown" (the folder is named for ``--out``, not for the scenario)."""
    return meta.get("scenario") or "unknown"


def tick_columns(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The per-tick columns of one controller's log arrays, in the log's order: the tick
    fields it has, the substeps, then ``signals.<name>``.

    Parameters
    ----------
    arrays : dict of str to ndarray
        One controller's arrays (:attr:`StoredRun.arrays`).

    Returns
    -------
    dict of str to ndarray
        Column -> shape (n,) values; ``t`` [s] first.
    """
    out = {"t": arrays.get("t", np.zeros(0))}
    out.update({f: arrays[f] for f in TICK_FIELDS if f in arrays})
    sub = arrays.get("theta1_substeps")
    if sub is not None:
        out.update({f"theta1_substep_{i + 1}": sub[:, i] for i in range(sub.shape[1])})
    out.update({f: v for f, v in arrays.items() if f.startswith("signals.")})
    return out


def estimator_columns(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The estimator's columns of one controller's log arrays (empty without estimator).

    Parameters
    ----------
    arrays : dict of str to ndarray
        One controller's arrays (:attr:`StoredRun.arrays`).

    Returns
    -------
    dict of str to ndarray
        ``t`` [s] of each call first, then :data:`ESTIMATOR_FIELDS` that the log has.
    """
    if "t_estimator" not in arrays:
        return {}
    return {"t": arrays["t_estimator"], **{f: arrays[f] for f in ESTIMATOR_FIELDS if f in arrays}}


def column_units(columns: list[str] | tuple[str, ...]) -> dict[str, tuple[str, str]]:
    """Column -> (SI unit, meaning) of a frame's columns (a user signal's unit is not
    known: "").

    Parameters
    ----------
    columns : sequence of str
        Column names, as :func:`tick_columns` and :func:`estimator_columns` give them.

    Returns
    -------
    dict of str to (str, str)
    """
    out = {}
    for c in columns:
        if c in UNITS:
            out[c] = UNITS[c]
        elif c.startswith("theta1_substep_"):
            out[c] = ("rad", f"motor 1's angle after physics substep {c.rsplit('_', 1)[1]}")
        elif c.startswith("signals."):
            out[c] = ("", "the controller's own signal (unit as the controller defines it)")
        elif c == "t":
            out[c] = ("s", "simulated time")
        else:
            out[c] = ("", "")
    return out


def frame(columns: dict[str, np.ndarray], extra: dict[str, Any] | None = None) -> Any:
    """A pandas DataFrame of columns, indexed by their ``t`` [s], units in its attrs.

    Parameters
    ----------
    columns : dict of str to ndarray
        ``t`` [s] and the other columns, each of shape (n,); boolean columns stay bool.
    extra : dict, optional
        More entries of ``attrs`` (e.g. the controller's name).

    Returns
    -------
    pandas.DataFrame
        Index ``t`` [s]; ``attrs["units"]`` and ``attrs["meaning"]`` map every column and
        ``t`` to its unit and meaning.
    """
    import pandas as pd
    t = np.asarray(columns.get("t", np.zeros(0)), dtype=float)
    data = {c: np.asarray(v) for c, v in columns.items() if c != "t"}
    df = pd.DataFrame(data, index=pd.Index(t, name="t"))
    units = column_units(["t", *data])
    df.attrs["units"] = {c: u for c, (u, _) in units.items()}
    df.attrs["meaning"] = {c: m for c, (_, m) in units.items()}
    df.attrs.update(extra or {})
    return df
