"""A point's closed loops on a Dask worker against a local worker (issue 20, "Scale and
speed"): the same point of a study run alternately on one local worker process and on one
Dask worker (a ``dask scheduler`` and a ``dask worker`` process started here, one thread),
the Dask worker with its statistical profiler on, off, and with every periodic callback but
its heartbeats stopped, in a shuffled order each round so that a shared machine's load
weighs on each alike. Prints the median over the rounds of each Dask loop's ratio to the
local loop of its round.

Usage::

    python benchmarks/dask_loop.py                # studies/table3.yaml's first plant, 24 rounds
    python benchmarks/dask_loop.py --rounds 8
"""

from __future__ import annotations

import argparse
import random
import statistics
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

from study import _Cluster, _resized  # noqa: E402

from marc.studies.study_file import load_study  # noqa: E402
from marc.sweep.executors import LocalPool  # noqa: E402
from marc.sweep.worker import run_point  # noqa: E402

__all__ = ["loop_ratios"]

MODES = ("profiler on", "profiler off", "callbacks off")


def _set_mode(mode: str, dask_worker) -> None:
    """Start the worker's periodic callbacks, then stop those ``mode`` names."""
    for name, callback in dask_worker.periodic_callbacks.items():
        if mode == "callbacks off":
            stop = "heartbeat" not in name and "keep-alive" not in name
        else:
            stop = mode == "profiler off" and name in ("profile", "profile-cycle")
        if stop:
            callback.stop()
        elif not callback.is_running():     # start() on a running one adds a second chain
            callback.start()


def loop_ratios(study_path: Path, rounds: int, seed: int = 0) -> dict[str, list[float]]:
    """Each mode's Dask loop over the local loop of the same round.

    Parameters
    ----------
    study_path : Path
        Study file; its first point runs.
    rounds : int
        Rounds (each runs the point once locally and once per mode).
    seed : int
        Seed of the shuffled order.

    Returns
    -------
    dict
        Mode -> ratio per round (sum of the point's ``wall_s`` on Dask / locally).
    """
    from dask.distributed import Client
    order = random.Random(seed)
    with tempfile.TemporaryDirectory() as tmp:
        point = load_study(_resized(study_path, 2, Path(tmp))).sweep.points()[0]
        pool = LocalPool(1)
        try:
            with _Cluster(Path(tmp), 1) as cluster, Client(cluster.address) as client:
                def loop(where: str) -> float:
                    if where == "local":
                        rows = pool.submit(point).result()
                    else:
                        client.run(_set_mode, where)
                        rows = client.submit(run_point, point, pure=False).result()
                    return sum(r["wall_s"] for r in rows)
                loop("local"), loop("profiler on")               # both warm
                ratios: dict[str, list[float]] = {m: [] for m in MODES}
                for _ in range(rounds):
                    runs = ["local", *MODES]
                    order.shuffle(runs)
                    took = {where: loop(where) for where in runs}
                    for m in MODES:
                        ratios[m].append(took[m] / took["local"])
        finally:
            pool.close(abort=False)
    return ratios


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study", type=Path, nargs="?", default=REPO / "studies" / "table3.yaml")
    parser.add_argument("--rounds", type=int, default=24, help="rounds (default 24)")
    args = parser.parse_args(argv)
    ratios = loop_ratios(args.study, args.rounds)
    print(f"{args.study.name}, its first plant: Dask loop / local loop, {args.rounds} rounds")
    print("| Dask worker | median | 25-75 % |")
    print("|---|---|---|")
    for mode, r in ratios.items():
        q = statistics.quantiles(r, n=4) if len(r) > 1 else [r[0], r[0], r[0]]
        print(f"| {mode} | {statistics.median(r):.3f} | {q[0]:.3f}-{q[2]:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
