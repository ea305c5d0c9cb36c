"""Running one point of a sweep, in a worker process (or Dask worker)."""


from __future__ import annotations

from typing import Any

from marc.results.summary import FailedController
from marc.runs.build import build_run
from marc.runs.runner import run
from marc.sim.description import PlantDescription
from marc.sim.plant import BenchPlant, Plant, make_plant
from marc.sweep.points import METRICS, Point, failure_text

__all__ = ["run_point", "error_rows"]



_PLANTS: dict[tuple, BenchPlant] = {}
"""Per-process plant cache: one compiled bench per (substeps, Tu), reconfigured per point."""


def _plant(kind: str, desc: PlantDescription, Tu: float, seed: int) -> Plant:
    """The plant of a point: the process's compiled bench, reconfigured, or a new plant."""
    if kind != "bench":
        return make_plant(kind, desc, Tu, seed)
    key = (desc.substeps, Tu)
    plant = _PLANTS.get(key)
    if plant is None:
        plant = _PLANTS[key] = BenchPlant(desc, Tu, seed)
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
    if point.scenario is None:
        return error_rows(point, point.error)
    try:
        summary = run(build_run(point.scenario, plant_for=_plant))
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
