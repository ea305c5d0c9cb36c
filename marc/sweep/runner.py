"""Running a sweep: its points on an executor, journaled, and its tables and figure."""


from __future__ import annotations

import json
import os
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Callable

from marc.runs.folders import check_sweep_folder, sweep_folder
from marc.sweep.executors import START_METHOD, DaskPool, LocalPool, sigint_blocked
from marc.sweep.journal import read_journal
from marc.sweep.points import COLUMNS, DASK_CONNECT_TIMEOUT, Point, Sweep, failure_text
from marc.sweep.spec import cores
from marc.sweep.worker import error_rows, run_point
from marc.system.files import naming, replacing

__all__ = ["run_sweep"]



def _stderr_note(text: str) -> None:
    print(f"marc: note: {text}", file=sys.stderr)


def run_sweep(sweep: Sweep, out_dir: str | Path, workers: int | None = None,
              dask: str | None = None, progress: bool = True,
              on_point: Callable[[int], None] | None = None,
              note: Callable[[str], None] = _stderr_note,
              dask_timeout: float = DASK_CONNECT_TIMEOUT,
              tables: bool = True) -> list[dict[str, Any]]:
    """Run the points not yet in ``out_dir/points.jsonl`` and write the tables and plot.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    out_dir : str or Path
        Output folder (created). Points journaled there under their current id are kept
        and not run again; records of other ids (an earlier version of the sweep) are
        ignored.
    workers : int, optional
        Local worker processes (default: every core); with ``dask="local"`` the number of
        Dask workers. 1 runs in this process.
    dask : str, optional
        Address of a Dask scheduler, or ``"local"`` for a LocalCluster.
    progress : bool
        Show a progress bar with an ETA on stderr.
    on_point : callable, optional
        Called with the number of points finished so far, after each one is saved.
    note : callable
        Receives one-line notes (resuming, stale or cut-off journal lines); default stderr.
    dask_timeout : float
        How long to wait for the Dask scheduler [s].
    tables : bool
        Write ``results.csv``, ``results.parquet`` and ``sweep.png``; a study writes its
        own table and figures instead.

    Returns
    -------
    list of dict
        Every row of the sweep, in point order.

    Raises
    ------
    marc.runs.folders.RunFolderError
        If ``out_dir`` is not a folder a sweep may write (see
        :func:`marc.runs.folders.sweep_folder`: a user's folder, ``.``, a symbolic link, a
        run folder) or another sweep writes it.
    SweepExecutorError
        If the Dask scheduler cannot be reached.
    OSError
        If the folder or a file in it cannot be written.
    KeyboardInterrupt
        On Ctrl-C, after the workers are killed; finished points stay journaled.
    """
    out = Path(out_dir)
    check_sweep_folder(out)
    folder = ExitStack()
    if out.is_dir():                 # lock it before reading its journal; a new one is made
        folder.enter_context(sweep_folder(out))     # only once the workers are there
    try:
        return _run(sweep, out, workers, dask, progress, on_point, note, dask_timeout, folder,
                    tables)
    finally:
        folder.close()


def _run(sweep: Sweep, out: Path, workers: int | None, dask: str | None, progress: bool,
         on_point: Callable[[int], None] | None, note: Callable[[str], None],
         dask_timeout: float, folder: ExitStack, tables: bool) -> list[dict[str, Any]]:
    """:func:`run_sweep` in its checked folder (locked in ``folder``, or locked there once
    made)."""
    from tqdm import tqdm
    points = sweep.points()
    journal = out / "points.jsonl"
    done, resume_at = _resumed(journal, points, sweep, note)
    pending = [p for p in points if p.id not in done]
    runnable = [p for p in pending if p.scenario is not None]
    workers = workers or cores()
    lost: dict[str, list[dict]] = {}                  # failed by the executor, not journaled
    pool: LocalPool | DaskPool | None = None
    futures: dict = {}
    bar = None
    abort = True
    try:
        if runnable and (workers > 1 or dask is not None):
            # connect first: an unreachable scheduler writes nothing
            with sigint_blocked(dask is None or dask == "local",
                                 spawns=dask is not None or START_METHOD != "fork"):
                pool = (DaskPool(dask, workers, dask_timeout) if dask is not None
                        else LocalPool(workers))
                futures = {pool.submit(p): p for p in runnable}
        if not out.is_dir():
            folder.enter_context(sweep_folder(out))     # made, marked and locked
        if resume_at is not None:
            _cut_to_a_whole_record(journal, resume_at)
        append = os.O_WRONLY | os.O_APPEND | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
        with open(os.open(journal, append, 0o666), "a", encoding="utf-8") as log:

            def save(point: Point, rows: list[dict]) -> None:
                done[point.id] = rows
                with naming(journal):                 # a full disk says where
                    log.write(json.dumps({"point": point.id, "rows": rows}) + "\n")
                    log.flush()
                if bar is not None:
                    bar.update(1)
                if on_point is not None:
                    on_point(len(done))

            bar = tqdm(total=len(points), initial=len(points) - len(pending), unit="point",
                       desc=sweep.name, disable=not progress, file=sys.stderr,
                       mininterval=0.5)
            for p in pending:
                if pool is None or p.scenario is None:
                    save(p, run_point(p))             # serial, or a point that is invalid
            if pool is not None:
                _collect(pool, futures, save, lambda point, rows: (
                    lost.__setitem__(point.id, rows), bar.update(1)))
        abort = False
    finally:
        if bar is not None:
            bar.close()
        if pool is not None:
            pool.close(abort)
    if lost:
        note(f"{len(lost)} point{'s' if len(lost) > 1 else ''} lost with a worker; not "
             f"journaled, so the next run retries them")
    rows = [row for p in points for row in (done[p.id] if p.id in done else lost[p.id])]
    if tables:
        _write_tables(sweep, rows, out)
    return rows


def _collect(pool: LocalPool | DaskPool, futures: dict, save: Callable,
             lose: Callable) -> None:
    """``save(point, rows)`` each point as its future finishes; ``lose(point, rows)`` the
    failed rows of a point whose worker was lost (not journaled: the next run retries it)."""
    for fut in pool.as_completed(futures):
        point = futures[fut]
        try:
            rows = fut.result()
        except Exception as exc:                      # noqa: BLE001 - the worker, not the point
            lose(point, error_rows(point, f"worker lost: {failure_text(exc)}"))
            continue
        save(point, rows)


def _resumed(journal: Path, points: list[Point], sweep: Sweep, note: Callable[[str], None]
             ) -> tuple[dict[str, list[dict]], int | None]:
    """The rows of the points the journal already holds under their current id, and where a
    cut-off last record starts (None: none); says what it keeps and ignores."""
    journaled, resume_at = read_journal(journal, note, sweep.axis_names)
    current = {p.id: p for p in points}
    done = {pid: rows for pid, rows in journaled.items() if pid in current}
    stale = len(journaled) - len(done)
    wrong = [pid for pid, rows in done.items() if not _rows_match(current[pid], rows)]
    if wrong:
        for pid in wrong:
            del done[pid]
        whose = "points'" if len(wrong) > 1 else "point's"
        note(f"{journal}: {len(wrong)} journaled {whose} rows "
             f"do not match their point (first {wrong[0]}: a row twice, or a value or "
             f"controller not the point's); running {'them' if len(wrong) > 1 else 'it'} "
             f"again")
    if stale:
        note(f"{journal}: {stale} journaled point{'s' if stale > 1 else ''} no longer in this "
             f"sweep or study (its set, base scenario, controllers, axes or distributions, or "
             f"the marc version changed); ignored")
    if done:
        rest = len(points) - len(done)
        note(f"{journal}: {len(done)} of {len(points)} points already done; "
             + (f"running the other {rest}" if rest else "nothing to run"))
    return done, resume_at


def _rows_match(point: Point, rows: list[dict]) -> bool:
    """Whether a journaled record's rows are the point's: one per controller of the point,
    in its order, each with the point's id and axis values (as JSON gives them back, of the
    same JSON type: ``true`` or ``1.0`` is not the sample ``1``)."""
    if [r["controller"] for r in rows] != list(point.controllers):
        return False
    values = json.loads(json.dumps({**point.values, "point": point.id}, default=str))
    return all(type(r.get(k)) is type(v) and r.get(k) == v
               for r in rows for k, v in values.items())


def _cut_to_a_whole_record(journal: Path, resume_at: int) -> None:
    """Drop the half record from ``resume_at`` on, so that the next starts on a fresh line."""
    with open(journal, "r+b") as f:
        f.truncate(resume_at)
        if resume_at:
            f.seek(resume_at - 1)
            if f.read(1) != b"\n":
                f.write(b"\n")                        # a whole last record gets its newline


def _write_tables(sweep: Sweep, rows: list[dict], out: Path) -> None:
    import csv
    columns = sweep.axis_names + list(COLUMNS)
    with replacing(out / "results.csv") as tmp, open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({c: ("" if row.get(c) is None else row.get(c, "")) for c in columns})
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pa.table({c: [row.get(c) for row in rows] for c in columns})
    with replacing(out / "results.parquet") as tmp, open(tmp, "wb") as f:
        pq.write_table(table, f)             # a file, not a path: pyarrow cannot take every path
    from marc.plots import plot_sweep
    plot_sweep(sweep, rows, out / "sweep.png")
