"""``marc export``: a stored run's series as CSV or Parquet files, one per controller or one
long table, with a ``units.json`` sidecar.

Files (per run; a scenario with variants gets a folder per variant):

* per controller (default): ``<name>.<ext>``, every per-tick signal indexed by ``t`` [s],
  and ``<name>.estimator.<ext>`` with one row per estimator call, when it has one;
* ``--long``: ``ticks.<ext>`` and ``estimator.<ext>``, a ``controller`` column first;
* ``units.json``: for every file, each column's SI unit and meaning, the index, the log's
  precision and where the values come from.

The export is written into a hidden sibling folder and renamed into place when complete:
an earlier export in the folder is replaced whole; a failure leaves nothing half-written,
and the part of a damaged or cut log never replaces an earlier export.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from marc.cli.common import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from marc.system.files import read_regular

__all__ = ["register", "export_run", "MARKER"]

MARKER = "marc export"
"""The ``written_by`` of every ``units.json`` of an export: marc replaces only such folders."""

MAX_SIDECAR_BYTES = 16 << 20
"""Largest ``units.json`` of an earlier export that is read [bytes] (marc's own are kB)."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``marc export`` to the ``marc`` program.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The program's subparsers.
    """
    p = sub.add_parser(
        "export", help="write a run's time series as CSV or Parquet files",
        description="Write a stored run's time series (the log's values: marc's own signals "
                    "to 21 significant bits) as CSV or Parquet: one file per controller "
                    "(NAME.EXT, and NAME.estimator.EXT with a row per estimator call), or "
                    "with --long one table of every controller (ticks.EXT, estimator.EXT) "
                    "with a controller column. Every file is indexed by t [s]; units.json "
                    "beside them gives each column's SI unit and meaning. A killed run's log "
                    "is exported up to its last complete chunk (exit 1, saying where it "
                    "stops).")
    p.add_argument("run", type=Path, metavar="RUN_DIR",
                   help="folder written by marc run (or a variant's folder, or the hidden "
                        ".NAME.partial-XXXX folder of a killed run)")
    p.add_argument("--format", choices=("csv", "parquet"), default="csv",
                   help="file format (default csv)")
    p.add_argument("--controller", action="append", default=None, metavar="NAME",
                   help="export this controller (repeatable; default: all)")
    p.add_argument("--long", action="store_true",
                   help="one long table of every controller instead of a file per controller")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output folder (default: RUN_DIR/csv or RUN_DIR/parquet), replaced "
                        "whole if it holds an earlier export")
    p.set_defaults(func=_cmd_export)


def _tables(result, long: bool) -> dict[str, object]:
    """File stem -> DataFrame of one run."""
    if long:
        tables = {"ticks": result.table("ticks")}
        if any("estimator" in c.frames for c in result.controllers.values()):
            tables["estimator"] = result.table("estimator")
        return tables
    tables = {}
    for name, c in result.controllers.items():
        tables[name] = c.frames["ticks"]
        if "estimator" in c.frames:
            tables[f"{name}.estimator"] = c.frames["estimator"]
    return tables


def _write(result, folder: Path, fmt: str, long: bool) -> dict[str, dict]:
    """Write one run's files into ``folder``; file name -> its units entry."""
    folder.mkdir(parents=True, exist_ok=True)
    entries = {}
    for stem, df in _tables(result, long).items():
        name = f"{stem}.{fmt}"
        if fmt == "csv":
            df.to_csv(folder / name, index_label="t")   # floats as repr: round-trip exact
        else:
            df.to_parquet(folder / name, engine="pyarrow")
        entries[name] = {"index": "t", "units": df.attrs["units"],
                         "meaning": df.attrs["meaning"]}
    return entries


def export_run(run_dir: Path, out: Path, fmt: str, controllers: list[str] | None,
               long: bool) -> tuple[list[Path], str | None]:
    """Export a stored run (each variant of a study into its own folder).

    Parameters
    ----------
    run_dir : Path
        The run folder.
    out : Path
        The output folder, replaced whole when it holds an earlier export.
    fmt : {"csv", "parquet"}
        File format.
    controllers : list of str, optional
        Only these controllers.
    long : bool
        One long table instead of a file per controller.

    Returns
    -------
    files : list of Path
        The files written, at their final place.
    stopped : str or None
        Where the log stops, when it was cut short or damaged.

    Raises
    ------
    marc.results.stored.RunInputError
        If ``run_dir`` is not a run, a controller is not in it, or ``out`` holds something
        that is not an export.
    marc.results.RunFileError
        If the run's files are unusable, or its log stops early while ``out`` holds an
        earlier export (kept).
    OSError
        If ``out`` cannot be written.
    """
    import marc
    from marc.results.stored import LOG_PRECISION, RunInputError
    result = marc.read_run(run_dir, controllers)
    runs = result.variants or {"": result}
    target = Path(os.path.abspath(out))
    if Path(out).is_symlink():
        raise RunInputError(f"{out}: is a symbolic link; marc export replaces its folder "
                            f"whole, so give the folder itself")
    if target.exists() and not _is_export(target):
        raise RunInputError(f"{out}: exists and is not a folder of marc export alone (an "
                            f"export replaces its folder whole); choose another --out")
    existing = next(p for p in target.parents if p.exists())
    if not existing.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(existing))
    stopped = next((r.stopped for r in runs.values() if r.stopped), None)
    if stopped is not None and target.is_dir() and any(target.iterdir()):
        from marc.results import RunFileError
        raise RunFileError(f"{stopped}; the earlier export in {out} is kept (a part of a "
                           f"log does not replace it; give another --out for what is "
                           f"readable)")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(stage, 0o777 & ~umask)      # mkdtemp makes 0700; a run folder's mode
    except OSError as exc:
        raise _unwritable(exc, out) from None
    try:
        files = {}
        for variant, r in runs.items():
            for name, entry in _write(r, stage / variant, fmt, long).items():
                files[str(Path(variant) / name)] = entry
        sidecar = {"written_by": MARKER, "source": str(run_dir), "format": fmt,
                   "precision": f"marc's own signals to 21 significant bits (relative "
                                f"{LOG_PRECISION:.3g}), 0 below 2**-50; logs of marc 0.3 "
                                f"in single precision",
                   "complete": result.complete, "stopped": result.stopped, "files": files}
        (stage / "units.json").write_text(json.dumps(sidecar, indent=2) + "\n")
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.rename(target, old / "export")
            os.rename(stage, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(stage, target)
    except OSError as exc:
        shutil.rmtree(stage, ignore_errors=True)
        raise _unwritable(exc, out) from None
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    written = [out / name for name in files] + [out / "units.json"]
    return written, stopped


def _unwritable(exc: OSError, out: Path) -> OSError:
    """The OSError of an output that cannot be written, naming the path the user gave (not
    the hidden folder the export is staged in) and the cause."""
    return OSError(exc.errno, f"cannot write an export here ({exc.strerror or exc})", str(out))


def _is_export(folder: Path) -> bool:
    """Whether ``folder`` is empty or an export marc wrote and nothing else: its units.json
    says so, and lists every file and folder in it (a user's file beside an export would go
    with the export when it is replaced whole)."""
    if not folder.is_dir():
        return False
    names = {p.name for p in folder.iterdir()}
    if not names:
        return True
    try:
        sidecar = json.loads(read_regular(folder / "units.json", MAX_SIDECAR_BYTES))
        listed = {Path(name).parts[0] for name in sidecar.get("files", {})}
        return sidecar.get("written_by") == MARKER and names <= listed | {"units.json"}
    except (OSError, ValueError, AttributeError, TypeError, IndexError):
        return False


def _cmd_export(args: argparse.Namespace) -> int:
    if args.run.name in ("run.mcap", "summary.json") and args.run.is_file():
        args.run = args.run.parent                   # a run's file names its folder, as in read_run
    out = args.out if args.out is not None else args.run / args.format
    if args.out is None and not args.run.is_dir():
        what = "not a folder" if args.run.exists() else "no such run folder"
        print(f"marc: error: {args.run}: {what} (expected a run folder, or its run.mcap or "
              f"summary.json)", file=sys.stderr)
        return EXIT_USAGE
    files, stopped = export_run(args.run, out, args.format, args.controller, args.long)
    for path in files:
        print(f"wrote {path}")
    if stopped is not None:
        print(f"marc: error: {stopped}; exported what is readable", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
