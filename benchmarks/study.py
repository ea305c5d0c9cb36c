"""Throughput of an uncertainty study (issue 20, "Scale and speed"): plants per second on
local workers and on a real Dask cluster, the per-point overhead, and an extrapolation to
10^4 plants.

A point is one plant with every controller of the study. Its closed loops are the rows'
``wall_s`` (the scheduler's loop from the first tick to the last); everything else a point
pays (resolving its scenario, reconfiguring the worker's compiled bench, the metrics after
the loop, the journal, the pool's traffic) is the overhead:

    overhead = 1 - sum(wall_s) / (elapsed * workers)

so it also counts workers that wait at the end of the study for the last points, and a
fresh worker's first point (a Dask worker imports marc and compiles its bench then; a local
worker is forked from a process that has imported marc). The Dask cluster is a ``dask
scheduler`` and a ``dask worker`` process of N worker processes (one thread each) started
here on 127.0.0.1 and killed at the end; the clock starts once its N workers have
registered, as a standing cluster's would, and the cluster's own start-up is reported
beside it. The table also gives the closed loops per plant (a loop slowed by the cluster's
own processes on the same cores shows there, not in the overhead) and the CPU time the
client (this process: submitting, collecting, journaling) and the Dask scheduler spend per
plant: they bound how many Dask workers the extrapolation holds for.

Usage::

    python benchmarks/study.py                        # table3.yaml, 32 plants, 1 and 2 workers
    python benchmarks/study.py --samples 64 --dask 2  # also on a Dask cluster of 2 processes
"""

from __future__ import annotations

import argparse
import json
import os
import resource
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


def _cpu_s(pid: int) -> float | None:
    """CPU time (user + system) of process ``pid`` so far [s]; None without /proc."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _own_cpu_s() -> float:
    """CPU time of this process so far [s]."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


PROFILER_OFF = "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"
"""The environment variable that, set to False, turns off a Dask worker's statistical profiler
(it samples the running task's stack every 10 ms, under the GIL of the point's loop)."""


IDLE_S = 3.0
"""How long the benchmark watches an idle Dask scheduler, its workers registered [s]."""


class _Cluster:
    """A ``dask scheduler`` and one ``dask worker`` process of ``workers`` processes, on
    127.0.0.1, killed on exit; made once its ``workers`` workers have registered
    (``startup_s`` from the first process started to then), and the scheduler's CPU time a
    second while it waits with them for :data:`IDLE_S` (``idle_cpu_per_s``: heartbeats and
    ticks; None without /proc)."""

    def __init__(self, folder: Path, workers: int, timeout: float = 120.0,
                 profiler: bool = True) -> None:
        from dask.distributed import Client
        start = time.perf_counter()
        dask = os.path.join(os.path.dirname(sys.executable), "dask")
        info = folder / "scheduler.json"
        info.unlink(missing_ok=True)
        self._log = open(folder / "dask.log", "w")
        env = {**os.environ, **({} if profiler else {PROFILER_OFF: "False"})}
        common = {"start_new_session": True, "stdout": self._log, "stderr": self._log,
                  "env": env}
        self._procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port",
                                         "0", "--no-dashboard", "--scheduler-file",
                                         str(info)], **common)]
        try:
            deadline = time.monotonic() + timeout
            while not info.exists() and time.monotonic() < deadline:
                time.sleep(0.1)
            self.address = json.loads(info.read_text())["address"]
            self._procs.append(subprocess.Popen(
                [dask, "worker", "--scheduler-file", str(info), "--host", "127.0.0.1",
                 "--nworkers", str(workers), "--nthreads", "1", "--no-dashboard"], **common))
            with Client(self.address, timeout=timeout) as client:
                client.wait_for_workers(workers, timeout=timeout)
        except BaseException:
            self.__exit__()
            raise
        self.startup_s = time.perf_counter() - start
        idle, cpu = time.perf_counter(), self.scheduler_cpu_s()
        time.sleep(IDLE_S)
        self.idle_cpu_per_s = (None if cpu is None else
                               (self.scheduler_cpu_s() - cpu) / (time.perf_counter() - idle))

    def scheduler_cpu_s(self) -> float | None:
        """The scheduler process's CPU time so far [s]; None without /proc."""
        return _cpu_s(self._procs[0].pid)

    def __enter__(self) -> _Cluster:
        return self

    def __exit__(self, *exc) -> None:
        for p in reversed(self._procs):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        self._log.close()


def study_throughput(study_path: Path, samples: int, workers: tuple[int, ...] = (1, 2),
                     dask: int = 0, progress: bool = False, repeat: int = 1,
                     quiet_dask: bool = False) -> list[dict]:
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
    repeat : int
        Rounds of all the runs, interleaved (local 1, local 2, Dask, local 1, ...), so that
        a shared machine's load weighs on each alike.
    quiet_dask : bool
        Also a Dask run whose workers start with their profiler off (:data:`PROFILER_OFF`).

    Returns
    -------
    list of dict
        One row per run: ``where``, ``workers``, ``plants``, ``elapsed_s``, ``plants_per_s``,
        ``loop_s`` (sum of the closed loops), ``overhead`` (fraction), ``client_cpu_s`` (this
        process's CPU time in the run; None for 1 local worker, which runs the loops here),
        ``scheduler_cpu_s`` (the Dask scheduler's beyond its idle rate, None elsewhere or
        without /proc), ``scheduler_idle`` (its idle rate, CPU s a second),
        ``startup_s`` (the Dask cluster's start-up, not in ``elapsed_s``), and the table.
    """
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        study = load_study(_resized(study_path, samples, Path(tmp)))
        runs = [("local", w) for w in workers] + ([("dask", dask)] if dask else [])
        runs += [("dask, profiler off", dask)] if dask and quiet_dask else []
        for round_, (where, w) in ((r, run) for r in range(repeat) for run in runs):
            if progress:
                print(f"{study_path.name}: {samples} plants, {where}, {w} worker(s)",
                      file=sys.stderr)
            rows.append(_timed(study, Path(tmp), f"{where}{w}-{round_}", where, w, progress))
    for r in rows:
        r["plants"] = samples
        r["plants_per_s"] = samples / r["elapsed_s"]
        r["overhead"] = 1.0 - r["loop_s"] / (r["elapsed_s"] * r["workers"])
    return rows


def _timed(study, tmp: Path, name: str, where: str, w: int, progress: bool) -> dict:
    """One timed run of ``study`` in ``tmp/name``."""
    row: dict = {"where": where, "workers": w, "scheduler_cpu_s": None, "startup_s": None,
                 "scheduler_idle": None}
    if where.startswith("dask"):
        with _Cluster(tmp, w, profiler=where == "dask") as cluster:
            sched, cpu = cluster.scheduler_cpu_s(), _own_cpu_s()
            start = time.perf_counter()
            table = run_study(study, tmp / name, dask=cluster.address, workers=w,
                              progress=progress)
            row["elapsed_s"] = time.perf_counter() - start
            row["client_cpu_s"] = _own_cpu_s() - cpu
            if sched is not None:               # beyond what it spends idle
                row["scheduler_cpu_s"] = max(0.0, cluster.scheduler_cpu_s() - sched
                                             - cluster.idle_cpu_per_s * row["elapsed_s"])
                row["scheduler_idle"] = cluster.idle_cpu_per_s
            row["startup_s"] = cluster.startup_s
    else:
        cpu = _own_cpu_s()
        start = time.perf_counter()
        table = run_study(study, tmp / name, workers=w, progress=progress)
        row["elapsed_s"] = time.perf_counter() - start
        row["client_cpu_s"] = _own_cpu_s() - cpu if w > 1 else None
    row["loop_s"] = float(table["wall_s"].sum())
    row["table"] = table.drop(columns=["wall_s"])
    return row


def _ms(seconds: float | None, plants: int) -> str:
    return "-" if seconds is None else f"{1e3 * seconds / plants:.1f} ms"


def _extrapolation(rows: list[dict], plants: float) -> list[str]:
    """What ``plants`` plants would take, from the best run of each kind (lines to print)."""
    lines = [f"extrapolated to {plants:.0e} plants (not measured: the rates above, times "
             f"{plants:.0e} plants):"]
    best: dict = {}
    for r in rows:
        key = (r["where"], r["workers"])
        if key not in best or r["plants_per_s"] > best[key]["plants_per_s"]:
            best[key] = r
    for (where, w), r in best.items():
        lines.append(f"  {where}, {w} worker{'s' if w > 1 else ''}: "
                     f"{plants / r['plants_per_s'] / 3600:.2f} h")
    dask = [r for (where, _), r in best.items() if where.startswith("dask")]
    if dask:
        r = max(dask, key=lambda r: r["plants_per_s"])
        per_worker = r["elapsed_s"] * r["workers"] / r["plants"]     # s of a worker a plant
        bounds = [(name, per_worker * r["plants"] / cpu) for name, cpu in
                  (("scheduler", r["scheduler_cpu_s"]), ("client", r["client_cpu_s"]))
                  if cpu]
        limit = min(n for _, n in bounds) if bounds else None
        lines.append(
            f"  {r['where']}, N workers: {r['startup_s']:.0f} s start-up + "
            f"{plants * per_worker / 3600:.2f} h / N ({per_worker:.2f} s of a worker a plant)"
            + (", while the scheduler and the client keep up: they spent "
               + " and ".join(f"{_ms(r[n + '_cpu_s'], r['plants'])} of CPU a plant ({n})"
                              for n, _ in bounds)
               + f" here (fixed costs included), so a core each keeps up with N of at least "
                 f"about {limit:.0f}" if limit
               else ""))
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", type=Path, nargs="?", default=REPO / "studies" / "table3.yaml")
    parser.add_argument("--samples", type=int, default=32, help="plants (default 32)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                        help="local worker counts (default 1 2)")
    parser.add_argument("--dask", type=int, nargs="?", const=2, default=0, metavar="N",
                        help="also on a Dask cluster of N worker processes (default 2)")
    parser.add_argument("--quiet-dask", action="store_true",
                        help="also on Dask workers with their profiler off")
    parser.add_argument("--repeat", type=int, default=1,
                        help="rounds of all the runs, interleaved (default 1)")
    parser.add_argument("--plants", type=float, default=1e4,
                        help="extrapolate to this many plants (default 1e4)")
    args = parser.parse_args(argv)
    rows = study_throughput(args.study, args.samples, tuple(args.workers), args.dask,
                            progress=sys.stderr.isatty(), repeat=args.repeat,
                            quiet_dask=args.quiet_dask)
    print(f"{args.study.name}: {args.samples} plants x {rows[0]['table'].controller.nunique()} "
          f"controllers")
    print("| where | workers | plants/s | closed loops / (elapsed x workers) | overhead "
          "| loops a plant | client CPU | scheduler CPU | start-up |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['where']} | {r['workers']} | {r['plants_per_s']:.3f} | "
              f"{r['loop_s']:.1f} s / ({r['elapsed_s']:.1f} s x {r['workers']}) | "
              f"{100 * r['overhead']:.1f} % | {r['loop_s'] / r['plants']:.2f} s | "
              f"{_ms(r['client_cpu_s'], r['plants'])} | {_ms(r['scheduler_cpu_s'], r['plants'])}"
              f" | {'-' if r['startup_s'] is None else format(r['startup_s'], '.1f') + ' s'} |")
    first = rows[0]["table"].reset_index(drop=True)
    same = all(r["table"].reset_index(drop=True).equals(first) for r in rows[1:])
    print(f"tables equal across runs (wall_s aside): {same}")
    idle = [r["scheduler_idle"] for r in rows if r["scheduler_idle"] is not None]
    print("(client CPU: this process's, a plant's share; scheduler CPU: a plant's share "
          "beyond the scheduler's idle rate"
          + (f" ({1e3 * min(idle):.0f}-{1e3 * max(idle):.0f} ms a second)" if idle else "")
          + "; start-up: the Dask cluster's, from its first process to its workers "
          f"registered, not in the time above; load average at the end "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    print("\n".join(_extrapolation(rows, args.plants)))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
