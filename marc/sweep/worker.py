"""Running one point of a sweep, in a worker process (or Dask worker).

Each point's user code (a ``kind: python`` or ``kind: external`` controller) runs in a child
of the worker (:func:`marc.system.isolate.call`; a fork costs 15-50 ms per point on this
project's machine, so a point of marc's own controllers runs in the worker itself):
the worker keeps its compiled bench (one per thread: a Dask worker may run several points
at once), reconfigured for the point before the child forks, and never runs a user's code
itself, so a point starts from the same state on any worker
(results do not depend on ``--workers``), and a controller that ends its process, leaves a
thread running or forks ends only that point, as a failed point naming it. A Dask worker
runs its tasks in threads, where forking is not safe: there the point runs in the task's
thread (Dask restarts a worker that exits).
"""


from __future__ import annotations

import re
import threading
from typing import Any

from marc.config import ExternalConfig, PythonConfig
from marc.results.summary import FailedController
from marc.runs.build import build_run
from marc.runs.runner import run
from marc.sim.description import PlantDescription
from marc.sim.description import describe_plant
from marc.sim.plant import BenchPlant, Plant, make_plant
from marc.sweep.points import METRICS, Point, failure_text
from marc.system import isolate, supervise

__all__ = ["run_point", "error_rows", "from_environment"]

_ENVIRONMENT = re.compile(r"cannot import |raised (ModuleNotFoundError|ImportError|"
                          r"FileNotFoundError|PermissionError|IsADirectoryError)\b|"
                          r"\(tick 0\): cannot start |: no such file \(|not found in PATH")
"""A failure that comes from the machine, not from the scenario: an import, a file, a
program that cannot start (the messages of :mod:`marc.control.user`, :mod:`marc.runs.build`
and :mod:`marc.control.external`)."""


def from_environment(error: str) -> bool:
    """Whether a point's failure comes from the environment (retried on resume), not from
    the scenario (a divergence: a result).

    Parameters
    ----------
    error : str
        A row's ``error``.

    Returns
    -------
    bool
    """
    return bool(error) and _ENVIRONMENT.search(error) is not None


def _marked(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``rows``, each whose failure comes from the environment marked ``"retry": True``
    (the journal's reader runs its point again on resume)."""
    for row in rows:
        if from_environment(row.get("error") or ""):
            row["retry"] = True
    return rows



_PLANTS = threading.local()
"""Per-thread plant cache (``benches``): one compiled bench per (substeps, Tu) and thread,
reconfigured per point. A Dask worker of several threads (``dask worker``'s default is one
per core) runs several points at once in one process; a bench shared between them would mix
their states."""


def _plant(kind: str, desc: PlantDescription, Tu: float, seed: int) -> Plant:
    """The plant of a point: the thread's compiled bench, reconfigured, or a new plant."""
    if kind != "bench":
        return make_plant(kind, desc, Tu, seed)
    benches: dict[tuple, BenchPlant] = _PLANTS.__dict__.setdefault("benches", {})
    key = (desc.substeps, Tu)
    plant = benches.get(key)
    if plant is None:
        plant = benches[key] = BenchPlant(desc, Tu, seed)
    else:
        plant.reconfigure(desc, seed)
    return plant


def error_rows(point: Point, message: str) -> list[dict[str, Any]]:
    """The rows of a point that failed: one per controller, every metric empty.

    Parameters
    ----------
    point : Point
        The point.
    message : str
        Why it failed, one line.

    Returns
    -------
    list of dict
    """
    base = {**point.values, "point": point.id}
    return [{**base, "controller": c, **dict.fromkeys(METRICS), "error": message}
            for c in point.controllers]


def run_point(point: Point) -> list[dict[str, Any]]:
    """Run every controller at one point; any failure becomes rows with its message.

    Parameters
    ----------
    point : Point
        The point, with its resolved scenario.

    Returns
    -------
    list of dict
        One row per controller (axis columns, then :data:`COLUMNS`).
    """
    return _marked(_rows(point))


def _rows(point: Point) -> list[dict[str, Any]]:
    """The rows of :func:`run_point`, unmarked."""
    if point.scenario is None:
        return error_rows(point, point.error)
    if not supervise.available() or not any(isinstance(c, (PythonConfig, ExternalConfig))
                                            for c in point.scenario.controllers):
        return _run_here(point, _plant)                # marc's own controllers only
    scenario = point.scenario
    try:                                              # no user code: the worker's bench
        plant = _plant(scenario.plant.kind, describe_plant(scenario.plant, scenario.timing.Tu),
                       scenario.timing.Tu, scenario.seed)
    except Exception as exc:                          # noqa: BLE001 - the point fails, not the sweep
        return error_rows(point, failure_text(exc))
    try:
        return isolate.call(_run_here, point, lambda *args: plant)
    except supervise.Ended as exc:
        return error_rows(point, str(exc))


def _run_here(point: Point, plant_for) -> list[dict[str, Any]]:
    """The rows of a point, run in this process on the plant ``plant_for`` gives."""
    try:
        summary = run(build_run(point.scenario, plant_for=plant_for))
    except Exception as exc:                          # noqa: BLE001 - the point fails, not the sweep
        return error_rows(point, failure_text(exc))
    rows = []
    base = {**point.values, "point": point.id}
    for name, r in summary.controllers.items():
        failed = isinstance(r, FailedController)
        row = {**base, "controller": name, **dict.fromkeys(METRICS),
               "error": r.error if failed else ""}
        if not failed:
            est = r.estimates or {}
            row.update({k: getattr(r, k) for k in ("rmsd", "max_abs_error",
                                                    "intersample_max_abs_error",
                                                    "reversal_peak", "settled_rmsd",
                                                    "wall_s")})
            row.update({f"{p}_estimate": est.get(p) for p in ("J", "D", "U", "Fc")})
        rows.append(row)
    return rows
