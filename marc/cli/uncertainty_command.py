"""``marc study``: an uncertainty study on local workers or Dask, and its report."""

from __future__ import annotations

import argparse
import io
import os
import sys
import time
from pathlib import Path

from marc.cli.common import EXIT_FAILED, EXIT_OK, check_pool, pool_options

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the command to the ``marc`` program.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The program's subparsers.
    """
    p = sub.add_parser("study", help="an uncertainty study: every controller over "
                                     "distributions of the plant, with its spread",
                       description="Draw the samples of STUDY.yaml (Sobol' points, a Latin "
                                   "hypercube, random points, Morris's trajectories, or "
                                   "Saltelli's design when indices are asked), "
                                   "run every chosen controller at each through the sweep "
                                   "machinery (resumable: points journaled in "
                                   "DIR/points.jsonl run once), and write DIR/study.csv, "
                                   "study.parquet, report.md, report.json and the figures "
                                   "distribution, influence and (when indices are asked) "
                                   "sobol, as PNG and SVG. Exit 0 when every point ran and "
                                   "every claim holds, 1 if a point failed, a claim's "
                                   "probability is not met or a file cannot be read or "
                                   "written, 2 for a study file or option that is wrong, "
                                   "130 on Ctrl-C.")
    p.add_argument("study", type=Path, help="study YAML file (docs/guide/studies.md)")
    pool_options(p, "study")
    p.add_argument("--report", action="store_true",
                   help="rebuild the report and figures from DIR/study.csv without running "
                        "anything (after a change to the report, not to the runs; give the "
                        "run's --out, if it had one)")
    p.set_defaults(func=_cmd_study)


MAX_STUDY_BYTES = 1 << 30
"""Largest ``study.csv`` that ``marc study --report`` reads [bytes]."""


def _read_table(study, out: Path):
    """DIR/study.csv, checked to be this study's design (RunFileError otherwise)."""
    import numpy as np
    import pandas as pd

    from marc.results import RunFileError
    from marc.system.files import FileRefused, read_regular
    path = out / "study.csv"
    if not os.path.lexists(path):
        raise RunFileError(f"{path}: no study table (run the study first, without "
                           f"--report)")
    try:
        raw = read_regular(path, MAX_STUDY_BYTES)
        text = raw.decode("utf-8")
        table = pd.read_csv(io.StringIO(text), keep_default_na=False, na_values=[""])
    except FileRefused as exc:
        raise RunFileError(str(exc)) from None
    except UnicodeDecodeError as exc:
        raise RunFileError(f"{path}: byte {exc.start} is not UTF-8 text (not a study table "
                           f"written by marc study)") from None
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RunFileError(f"{path}: not a CSV table ({first[:200]}); not a study table "
                           f"written by marc study") from None
    _check_cut(path, text)
    metrics = _table_metrics(study)
    missing = [c for c in ("sample", "design", *study.keys, "controller", *metrics, "error")
               if c not in table]
    if missing:
        raise RunFileError(f"{path}: no column {', '.join(missing)} (not a study table "
                           f"written by marc study)")
    _check_rows(path, text, table)
    table["error"] = [v if isinstance(v, str) else "" for v in table["error"]]
    from marc.sweep import METRICS
    _check_values(path, table, list(dict.fromkeys([*metrics, *(m for m in METRICS
                                                                if m in table)])))
    _check_journal(path, out / "points.jsonl", table)
    design = study.design[["sample", "design", *study.keys]]
    mine = table[["sample", "design", *study.keys]].drop_duplicates("sample")
    same = (len(mine) == len(design) and (mine["sample"].to_numpy() == design["sample"]).all()
            and all(np.array_equal(mine[k].to_numpy(), design[k].to_numpy())
                    for k in ["design", *study.keys]))
    if not same or set(table["controller"]) != set(study.controllers):
        raise RunFileError(f"{path}: is not this study's table (other samples, keys or "
                           f"controllers); run the study without --report")
    return table


ALWAYS_MEASURED = ("rmsd", "max_abs_error", "wall_s")
"""Metrics every successful run has (the others, estimates and peaks, may be empty)."""


def _table_metrics(study) -> list[str]:
    """The metric columns the study's report reads: its metrics, their ratios and the
    metrics its claims name."""
    from marc.studies.study_run import ratio_column
    names = [*study.metrics, *(ratio_column(m) for m in study.metrics)]
    for claim in (*study.file.expect, *study.file.accept):
        names += [m for _, m in claim.terms()]
    return list(dict.fromkeys(names))


def _check_cut(path: Path, text: str) -> None:
    """Refuse a table cut off: not ending in a newline, or a line with fewer values than
    the header (marc writes every row whole, then a newline)."""
    import csv

    from marc.results import RunFileError
    lines = text.splitlines()
    if text and not text.endswith("\n"):
        raise RunFileError(f"{path}: line {len(lines)} is cut off (the file does not end "
                           f"with a newline; marc writes every row whole); run the study "
                           f"without --report")
    reader = csv.reader(io.StringIO(text))
    width = None
    for fields in reader:
        if width is None:
            width = len(fields)
        elif len(fields) != width:
            raise RunFileError(f"{path}: line {reader.line_num} is cut off ({len(fields)} "
                               f"values, expected {width} as in the header); run the study "
                               f"without --report")


def _check_values(path: Path, table, metrics: list[str]) -> None:
    """Refuse a metric column holding a value that is not a number, an infinite one, or no
    value in a row whose run succeeded (for the metrics every run has)."""
    import numpy as np
    import pandas as pd

    from marc.results import RunFileError
    for name in metrics:
        column = table[name]
        values = pd.to_numeric(column, errors="coerce").astype(float)
        bad = (values.isna() & column.notna()).to_numpy()
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise RunFileError(f"{path}: line {i + 2}, column {name}: {column.iloc[i]!r} is "
                               f"not a number; expected a number (empty for no value)")
        bad = np.isinf(values.to_numpy())
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise RunFileError(f"{path}: line {i + 2}, column {name}: {values.iloc[i]} is "
                               f"not finite; expected a finite number (empty for no value)")
        if name in ALWAYS_MEASURED:
            bad = (values.isna() & (table["error"] == "")).to_numpy()
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise RunFileError(f"{path}: line {i + 2}, column {name}: no value while "
                                   f"the row's error is empty; expected a number (a run "
                                   f"that succeeded has one)")
        bad = (values.notna() & (table["error"] != "")).to_numpy()
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise RunFileError(f"{path}: line {i + 2}, column {name}: {values.iloc[i]:g} in a "
                               f"row whose error is {table['error'].iloc[i]!r}; expected no "
                               f"value (marc writes none for a failed row)")
        table[name] = values


def _check_journal(path: Path, journal: Path, table) -> None:
    """Refuse a table whose metric or error differs from the journal's record of its point
    and controller (a table edited after the run); rows whose point the journal lacks, or a
    missing journal, are not checked."""
    import math

    from marc.results import RunFileError
    from marc.sweep import METRICS
    from marc.sweep.journal import read_journal
    records, _ = read_journal(journal, lambda text: None)
    rows = {(pid, r["controller"]): r for pid, rs in records.items() for r in rs}
    for i, row in enumerate(table.to_dict(orient="records")):
        mine = rows.get((str(row.get("point")), row["controller"]))
        if mine is None:
            continue
        for name in (*(m for m in METRICS if m in table), "error"):
            a, b = row[name], mine[name]
            if name == "error":
                same = a == (b or "")
            else:
                a = float(a) if a is not None else math.nan
                b = math.nan if b is None else float(b)
                same = (math.isnan(a) and math.isnan(b)) or math.isclose(a, b, rel_tol=1e-12,
                                                                         abs_tol=0.0)
            if not same:
                raise RunFileError(f"{path}: line {i + 2}, column {name}: {row[name]!r} is "
                                   f"not {b!r} as in {journal} (the table edited after the "
                                   f"run); run the study without --report to write the table "
                                   f"from the journal")


def _check_rows(path: Path, text: str, table) -> None:
    """Refuse a table with its header again in a later line, or a sample's row for a
    controller twice (a table pasted into itself): each would count a sample twice."""
    import numpy as np

    from marc.results import RunFileError
    lines = text.splitlines()
    again = [n for n, line in enumerate(lines[1:], 2) if line == lines[0]]
    if again:
        raise RunFileError(f"{path}: line {again[0]} repeats the header (a table written "
                           f"twice); expected one header line, then one row per sample and "
                           f"controller")
    twice = table.duplicated(["sample", "controller"], keep=False).to_numpy()
    if twice.any():
        first, second = np.flatnonzero(twice)[:2]
        row = table.iloc[second]
        raise RunFileError(f"{path}: line {second + 2} repeats line {first + 2} (sample "
                           f"{row['sample']}, controller {row['controller']}); expected one "
                           f"row per sample and controller")


def _study_folder(out: Path):
    """The study folder checked, marked and locked (as a sweep's) while its report is
    written."""
    from marc.runs.folders import sweep_folder
    return sweep_folder(out)


def _cmd_study(args: argparse.Namespace) -> int:
    workers = check_pool(args)                       # at once, before anything slow
    from marc.plots.uncertainty import plot_uncertainty
    from marc.studies.study_file import load_study
    from marc.studies.study_report import report_markdown, study_report, write_report
    from marc.studies.study_run import run_study
    from marc.runs.folders import check_sweep_folder
    from marc.sweep import SweepExecutorError
    study = load_study(args.study)
    out = args.out if args.out is not None else Path("runs") / study.name
    check_sweep_folder(out)                           # a study folder is a sweep folder
    if args.report:
        print(f"study {study.name}: the report of {out / 'study.csv'}", flush=True)
    else:
        print(f"study {study.name}: {study.sweep.size} points x {len(study.controllers)} "
              f"controllers -> {out}", flush=True)
    start = time.perf_counter()
    try:
        table = (_read_table(study, out) if args.report else
                 run_study(study, out, workers=workers, dask=args.dask,
                           progress=sys.stderr.isatty()))
        report = study_report(study, table)
        with _study_folder(out):
            figures = plot_uncertainty(table[table["design"] == study.kind], report, out)
            written = write_report(report, out, [p.name for p in figures if p.suffix == ".png"])
            written += figures
    except KeyboardInterrupt:
        print(f"interrupted: finished points are in {out / 'points.jsonl'}; run the same "
              f"command again to resume", file=sys.stderr)
        return 130
    except SweepExecutorError as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    print(report_markdown(report), end="")
    for w in report["inert"]:
        print(f"marc: warning: {w['key']} moves no metric: {w['reason']}", file=sys.stderr)
    errors = set(table["error"])
    if len(table) and len(errors) == 1 and "" not in errors:    # said once, not per row
        print(f"marc: error: every one of the {len(table)} rows failed the same way: "
              f"{errors.pop()}", file=sys.stderr)
    for c in report["claims"]:
        if c.get("n_no_value"):
            print(f"marc: warning: claim {c['metric']}: {c['n_no_value']} of {c['n']} samples "
                  f"ran without a value of it (the runs measured none: a settled metric needs "
                  f"a run past the reference's first period, a reversal peak a direction "
                  f"change, an estimate an adaptive controller); they count as the claim not "
                  f"holding", file=sys.stderr)
    failed = report["rows"]["failed"]
    missed = [c for c in report["claims"] if c["holds"] is False]
    tables = [] if args.report else [n for n in ("study.csv", "study.parquet")
                                     if (out / n).is_file()]
    names = ", ".join(tables + [p.name for p in written])
    print(f"{len(table)} rows ({failed} failed) in {time.perf_counter() - start:.1f} s; "
          f"wrote in {out}: {names}")
    return EXIT_FAILED if failed or missed else EXIT_OK
