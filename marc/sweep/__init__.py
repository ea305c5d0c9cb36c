"""Parameter sweeps: every point of a grid (plus random samples and seeds) runs every
controller of a base scenario, on all local cores or on a Dask cluster.

A sweep file (YAML)::

    name: degradation
    base: ../scenarios/table3_bench.yaml    # relative to the sweep file
    set: {duration: 2.0}                     # fixed overrides of the base
    controllers: [PID, I-adaptive]           # subset (default: all)
    axes:                                    # grid: the Cartesian product of the axes
      plant.coulomb: [0.0, 0.01, 0.02]       # a list of values
      plant.J: {start: 40e-4, stop: 80e-4, num: 5}   # or a range (endpoints included)
    random:                                  # uniform random samples (optional)
      samples: 2
      seed: 7
      ranges: {plant.coupling.stiffness: [400, 1600]}
    seeds: 5                                 # seeds 0..4 (or a list)
    metric: rmsd                             # plotted in sweep.png

The file is validated whole at load, before anything runs, like a scenario: unknown keys,
wrong types, bad names, a ``metric`` that is not a column, more than :data:`MAX_POINTS`
points; each error is one line naming the field. Every point's scenario is resolved (base,
``set``, the point's values) and validated at load too; a point whose scenario is invalid
is a failed point (its rows carry the message), unless no point is valid at all.

Identity and resuming: a point's id is a hash of everything that determines its result:
the fully resolved scenario (minus the base's ``name`` and ``description``, which reach
neither the run nor the table), the point's axis values, the controller set, and the marc
and MuJoCo versions (:func:`point_identity`). ``points.jsonl`` journals each finished point
under its id, appended and flushed as points finish. Re-running into the same folder runs
only the points whose id is not in the journal, i.e. new points and points whose identity
changed (another ``set``, base scenario, controller list or marc version); the table is
built only from journal records whose id matches a current point, so old numbers are never
reported as current. A cut-off last line (a crash mid-write) is skipped with a note and the
next record starts on a fresh line.

Failures: a point that raises (any exception) becomes rows carrying its one-line message,
is journaled, and the sweep goes on, in every executor. A lost worker (killed by the OS, a
Dask worker gone) fails its points without journaling them, so the next run retries them.

Processes: local workers die with the sweep (``PR_SET_PDEATHSIG`` on Linux, a watchdog
thread elsewhere) and ignore SIGINT; on Ctrl-C the sweep kills them and returns at once,
what finished staying journaled.

The progress bar is tqdm's: small, no dependencies of its own, an ETA, and it writes to
stderr so the table on stdout stays clean.
"""

from marc.sweep.journal import read_journal
from marc.sweep.points import (COLUMNS, DASK_CONNECT_TIMEOUT, MAX_POINTS, METRICS, WORKERS_PER_CORE,
                               Point, Sweep, SweepExecutorError, failure_text, point_identity)
from marc.sweep.runner import run_sweep
from marc.sweep.spec import check_workers, load_sweep
from marc.sweep.worker import run_point

__all__ = ["Sweep", "Point", "SweepExecutorError", "load_sweep", "point_identity",
           "run_point", "run_sweep", "check_workers", "failure_text", "read_journal",
           "COLUMNS", "METRICS", "MAX_POINTS", "DASK_CONNECT_TIMEOUT", "WORKERS_PER_CORE"]
