"""``marc sweep``: a parameter sweep on local workers or Dask."""

from __future__ import annotations

import argparse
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
    p_sweep = sub.add_parser("sweep", help="run a parameter sweep on every core or on Dask",
                             description="Run every point of SWEEP.yaml (grid axes, random "
                                         "samples, seeds) with every chosen controller; write "
                                         "DIR/results.csv, results.parquet, sweep.png and "
                                         "points.jsonl. "
                                         "Re-running into the same DIR runs only the points "
                                         "not journaled there under their current identity "
                                         "(resolved scenario, controllers, marc version): a "
                                         "changed set, base or controller list runs its "
                                         "points again. A sweep has "
                                         "at most 100000 points; Ctrl-C stops it within 2 s "
                                         "(exit 130), what finished stays journaled. Exit 0 "
                                         "when every point ran, 1 if a point failed or a "
                                         "file cannot be read or written, 2 for a sweep file "
                                         "or option that is wrong.")
    p_sweep.add_argument("sweep", type=Path,
                         help="sweep YAML file (docs/guide/sweeps.md; an uncertainty study's "
                              "file is for marc study)")
    pool_options(p_sweep, "sweep")
    p_sweep.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args: argparse.Namespace) -> int:
    workers = check_pool(args)                       # at once, before anything slow
    from marc.sweep import SweepExecutorError, load_sweep, run_sweep
    sweep = load_sweep(args.sweep)
    from marc.sweep.inert import sweep_inert_axes
    known = sweep_inert_axes(sweep)
    for key, why in known.items():
        print(f"marc: warning: {key} moves no metric: {why}", file=sys.stderr)
    out = args.out if args.out is not None else Path("runs") / sweep.name
    print(f"sweep {sweep.name}: {sweep.size} points x {len(sweep.controllers)} controllers "
          f"-> {out}", flush=True)
    start = time.perf_counter()
    try:
        rows = run_sweep(sweep, out, workers=workers, dask=args.dask,
                         progress=sys.stderr.isatty())
    except KeyboardInterrupt:
        import signal
        signal.signal(signal.SIGINT, signal.SIG_IGN)     # a second Ctrl-C: no traceback
        print(f"interrupted: finished points are in {out / 'points.jsonl'}; run the same "
              f"command again to resume", file=sys.stderr)
        return 130
    except SweepExecutorError as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"marc: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    for key in _inert_axes(sweep, rows):
        if key not in known:
            print(f"marc: warning: {key} moves no metric (relative change below 1e-9 of "
                  f"each metric's range at every pair of points that differ in it alone)",
                  file=sys.stderr)
    failed = sum(1 for r in rows if r.get("error"))
    print(f"{len(rows)} rows ({failed} failed) in {time.perf_counter() - start:.1f} s; wrote "
          f"{out / 'results.csv'}, {out / 'results.parquet'}, {out / 'sweep.png'}")
    if failed:
        first = next(r for r in rows if r.get("error"))
        cause = " ".join(str(first["error"]).split())
        print(f"marc: error: {failed} of {len(rows)} rows failed (results.csv has each); the "
              f"first, point {first.get('point')} {first.get('controller')}: "
              f"{cause[:300]}{'...' if len(cause) > 300 else ''}", file=sys.stderr)
    return EXIT_FAILED if failed else EXIT_OK


def _inert_axes(sweep, rows: list[dict]) -> list[str]:
    """The sweep's axes that moved no metric in ``rows`` (:func:`inert_keys`); none where
    some axis has no pair of points that differ in it alone (two random ranges)."""
    import pandas as pd

    from marc.studies.statistics import inert_keys
    from marc.sweep import METRICS
    axes = [k for k in sweep.axis_names if k != "seed"]
    ok = pd.DataFrame([r for r in rows if not r.get("error")])
    if ok.empty or not axes:
        return []
    ok = ok.rename(columns={"point": "sample"})
    seeds = ["seed"] if ok["seed"].nunique() > 1 else []   # a full factor, or left out
    samples = ok[["sample", *axes, *seeds]].drop_duplicates("sample")
    if any(not pd.api.types.is_numeric_dtype(samples[k]) for k in axes):
        samples = samples.astype({k: str for k in axes})
    metrics = ok[["sample", "controller", *[m for m in METRICS if m != "wall_s"]]]
    metrics = metrics.loc[:, metrics.notna().any()]
    metrics = metrics.astype({m: float for m in metrics.columns
                              if m not in ("sample", "controller")})
    try:
        return [k for k in inert_keys(samples, metrics) if k in axes]
    except ValueError:                                # an axis with no pair (random ranges)
        return []
