"""Running an uncertainty study: its points through the sweep machinery, and its table.

The table (``study.csv`` and ``study.parquet``) is tidy: one row per point
and controller, with ``sample``, ``design`` (draw, saltelli or probe), each varied key,
``seed``, ``controller``, the sweep's metrics (:data:`marc.sweep.METRICS`), for each
reported metric its ratio to the baseline controller in the same sample
(``rmsd_ratio``: NaN where either row failed), ``error`` ("" when the run succeeded) and
``point`` (the point's identity, :func:`marc.sweep.point_identity`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from marc.runs.folders import sweep_folder
from marc.studies.study_file import Study
from marc.sweep import METRICS, run_sweep
from marc.system.files import replacing

__all__ = ["run_study", "study_table", "write_table", "ratio_column"]


def ratio_column(metric: str) -> str:
    """The table's column of ``metric``'s ratio to the baseline (``rmsd_ratio``).

    Parameters
    ----------
    metric : str

    Returns
    -------
    str
    """
    return f"{metric}_ratio"


def study_table(study: Study, rows: list[dict]) -> pd.DataFrame:
    """The study's tidy table from the sweep's rows.

    Parameters
    ----------
    study : Study
        The study.
    rows : list of dict
        Every row of :func:`marc.sweep.run_sweep`, one per point and controller.

    Returns
    -------
    pandas.DataFrame
        The columns of the module docstring, rows in point order then controller order.
    """
    columns = ["sample", "design", *study.keys, "seed", "controller", *METRICS]
    table = pd.DataFrame(rows)
    for c in [*METRICS, *study.keys]:
        if c in table and table[c].dtype == object and c in METRICS:
            table[c] = pd.to_numeric(table[c])
    table["error"] = table["error"].fillna("").astype(str)
    table = table[[*columns, "error", "point"]].copy()
    base = table[table["controller"] == study.baseline].set_index("sample")
    for m in study.metrics:
        denominator = table["sample"].map(base[m]).astype(float)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = table[m].astype(float) / denominator
        table.insert(table.columns.get_loc("error"), ratio_column(m),
                     ratio.where(np.isfinite(ratio)))
    return table


def write_table(table: pd.DataFrame, out: Path) -> list[Path]:
    """Write ``study.csv`` and ``study.parquet``.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`study_table`.
    out : Path
        The study folder.

    Returns
    -------
    list of Path
        The files written.
    """
    written = [out / "study.csv"]
    with replacing(written[0]) as tmp:                # a failure keeps the earlier table
        table.to_csv(tmp, index=False)
    with replacing(out / "study.parquet") as tmp, open(tmp, "wb") as f:
        table.to_parquet(f, index=False)
    return written + [out / "study.parquet"]


def run_study(study: Study, out_dir: str | Path, workers: int | None = None,
              dask: str | None = None, progress: bool = True,
              note: Callable[[str], None] | None = None) -> pd.DataFrame:
    """Run the points of a study not yet journaled in ``out_dir``, and write its table.

    Parameters
    ----------
    study : Study
        The study.
    out_dir : str or Path
        The study folder: ``points.jsonl`` (the sweep's journal), ``study.csv``,
        ``study.parquet``.
    workers : int, optional
        Local worker processes (default every core; 1 runs in this process).
    dask : str, optional
        A Dask scheduler's address, or ``"local"``.
    progress : bool
        Show a progress bar on stderr.
    note : callable, optional
        Receives the sweep's one-line notes (resuming, stale records).

    Returns
    -------
    pandas.DataFrame
        :func:`study_table`.

    Raises
    ------
    As :func:`marc.sweep.run_sweep` (Ctrl-C: KeyboardInterrupt, what finished journaled).
    """
    out = Path(out_dir)
    kwargs = {} if note is None else {"note": note}
    rows = run_sweep(study.sweep, out, workers=workers, dask=dask, progress=progress,
                     tables=False, **kwargs)
    table = study_table(study, rows)
    with sweep_folder(out):                           # checked again and locked: no symlinks
        write_table(table, out)
    return table
