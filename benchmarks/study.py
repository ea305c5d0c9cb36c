"""Throughput of an uncertainty study (issue 20, "Scale and speed"): plants per second on
local workers and on a real Dask cluster, the per-point overhead, and what 10^4 plants
would take.

A point is one plant with every controller of the study. Its closed loops are the rows'
``wall_s`` (the scheduler's loop from the first tick to the last); everything else a point
pays (resolving its scenario, reconfiguring the worker's compiled bench, the metrics after
the loop, the journal, the pool's traffic) is the overhead:

    overhead = 1 - sum(wall_s) / (elapsed * workers)

so it also counts workers that wait at the end of the study for the last points. The Dask
cluster is a ``dask scheduler`` and a ``dask worker`` process started here on 127.0.0.1 and
killed at the end.

Usage::

    python benchmarks/study.py                      # table3.yaml, 32 plants, 1 and 2 workers
    python benchmarks/study.py --samples 64 --dask  # also on a Dask cluster of 2 processes
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from marc.studies.study_file import load_study  # noqa: E402
from marc.studies.study_run import run_study  # noqa: E402

__all__ = ["study_throughput"]


def _resized(study_path: Path, samples: int, folder: Path) -> Path:
    """A copy of the study file with ``samples`` plants, no inert-key points, its base
    scenario named by absolute path."""
    data = yaml.safe_load(study_path.read_text())
    data["base"] = str((study_path.parent / data["base"]).resolve())
    data["samples"] = samples
    data["inert_check"] = False
    out = folder / study_path.name
    out.write_text(yaml.safe_dump(data))
    return out


class _Cluster:
    """A ``dask scheduler`` and one ``dask worker`` process of ``workers`` processes, on
    127.0.0.1, killed on exit."""

    def __init__(self, folder: Path, workers: int) -> None:
        dask = os.path.join(os.path.dirname(sys.executable), "dask")
        info = folder / "scheduler.json"
        self._log = open(folder / "dask.log", "w")
        common = {"start_new_session": True, "stdout": self._log, "stderr": self._log}
        self._procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port",
                                         "0", "--no-dashboard", "--scheduler-file",
                                         str(info)], **common)]
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        self.address = json.loads(info.read_text())["address"]
        self._procs.append(subprocess.Popen(
            [dask, "worker", "--scheduler-file", str(info), "--host", "127.0.0.1",
             "--nworkers", str(workers), "--nthreads", "1", "--no-dashboard"], **common))

    def __enter__(self) -> _Cluster:
        return self

    def __exit__(self, *exc) -> None:
        for p in reversed(self._procs):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        self._log.close()


def study_throughput(study_path: Path, samples: int, workers: tuple[int, ...] = (1, 2),
                     dask: int = 0, progress: bool = False) -> list[dict]:
    """Time the study at ``samples`` plants with each worker count (and on Dask).

    Parameters
    ----------
    study_path : Path
        Study file.
    samples : int
        Plants (a power of two for Sobol').
    workers : tuple of int
        Local worker counts.
    dask : int
        Dask worker processes (0: no Dask run).
    progress : bool
        Say on stderr what runs.

    Returns
    -------
    list of dict
        One row per run: ``where``, ``workers``, ``plants``, ``elapsed_s``, ``plants_per_s``,
        ``loop_s`` (sum of the closed loops), ``overhead`` (fraction), and the table.
    """
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        study = load_study(_resized(study_path, samples, Path(tmp)))
        runs = [("local", w) for w in workers] + ([("dask", dask)] if dask else [])
        for where, w in runs:
            if progress:
                print(f"{study_path.name}: {samples} plants, {where}, {w} worker(s)",
                      file=sys.stderr)
            out = Path(tmp) / f"{where}{w}"
            if where == "dask":
                with _Cluster(Path(tmp), w) as cluster:
                    start = time.perf_counter()
                    table = run_study(study, out, dask=cluster.address, workers=w,
                                      progress=progress)
                    elapsed = time.perf_counter() - start
            else:
                start = time.perf_counter()
                table = run_study(study, out, workers=w, progress=progress)
                elapsed = time.perf_counter() - start
            loop = float(table["wall_s"].sum())
            rows.append({"where": where, "workers": w, "plants": samples,
                         "elapsed_s": elapsed, "plants_per_s": samples / elapsed,
                         "loop_s": loop, "overhead": 1.0 - loop / (elapsed * w),
                         "table": table.drop(columns=["wall_s"])})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", type=Path, nargs="?", default=REPO / "studies" / "table3.yaml")
    parser.add_argument("--samples", type=int, default=32, help="plants (default 32)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                        help="local worker counts (default 1 2)")
    parser.add_argument("--dask", type=int, nargs="?", const=2, default=0, metavar="N",
                        help="also on a Dask cluster of N worker processes (default 2)")
    parser.add_argument("--plants", type=float, default=1e4,
                        help="extrapolate to this many plants (default 1e4)")
    args = parser.parse_args(argv)
    rows = study_throughput(args.study, args.samples, tuple(args.workers), args.dask,
                            progress=sys.stderr.isatty())
    print(f"{args.study.name}: {args.samples} plants x {rows[0]['table'].controller.nunique()} "
          f"controllers")
    print("| where | workers | plants/s | closed loops / (elapsed x workers) | overhead "
          f"| {args.plants:.0e} plants |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        hours = args.plants / r["plants_per_s"] / 3600
        print(f"| {r['where']} | {r['workers']} | {r['plants_per_s']:.3f} | "
              f"{r['loop_s']:.1f} s / ({r['elapsed_s']:.1f} s x {r['workers']}) | "
              f"{100 * r['overhead']:.1f} % | {hours:.2f} h |")
    first = rows[0]["table"].reset_index(drop=True)
    same = all(r["table"].reset_index(drop=True).equals(first) for r in rows[1:])
    print(f"tables equal across runs (wall_s aside): {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
