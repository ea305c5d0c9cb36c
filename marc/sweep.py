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

Outputs in the sweep folder: ``points.jsonl`` (one line per finished point, appended and
flushed as points finish: re-running the same sweep into the same folder skips them),
``results.csv`` and ``results.parquet`` (one row per point x controller: the axis values,
seed, RMSD, max error, estimates, wall time, error message), ``sweep.png`` (metric vs each
axis, one line per controller, mean over the other axes and seeds).

The progress bar is tqdm's: small, no dependencies of its own, an ETA, and it writes to
stderr so the table on stdout stays clean.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from marc.plant import BenchPlant, PlantError, make_plant
from marc.scenario import Scenario, ScenarioError, load, read_yaml_mapping

__all__ = ["Sweep", "Point", "load_sweep", "run_point", "run_sweep", "COLUMNS"]

COLUMNS = ("point", "seed", "controller", "rmsd", "max_abs_error", "intersample_max_abs_error",
           "reversal_peak", "J_estimate", "D_estimate", "U_estimate", "Fc_estimate",
           "wall_s", "error")
"""Columns of the results table after the axis columns."""


@dataclass(frozen=True)
class Point:
    """One point of a sweep.

    Attributes
    ----------
    id : str
        Stable identifier (hash of the overrides): what resuming matches on.
    values : dict
        Axis key -> value (grid and random axes), and ``seed``.
    """

    id: str
    values: dict[str, Any]


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file.

    Attributes
    ----------
    name : str
        Sweep name (default output folder ``runs/<name>/``).
    base : Path
        Base scenario file.
    fixed : dict
        Overrides applied to every point.
    axes : list of (str, list)
        Grid axes with their values.
    random_ranges : list of (str, float, float)
        Random axes with their bounds.
    samples : int
        Random samples per grid point (1 without random axes).
    random_seed : int
        Seed of the random samples.
    seeds : list of int
        Values of the scenario's ``seed``.
    controllers : tuple of str
        Controllers run at each point (all of the base's by default).
    metric : str
        Metric plotted in ``sweep.png``.
    """

    name: str
    base: Path
    fixed: dict[str, Any]
    axes: list[tuple[str, list]]
    random_ranges: list[tuple[str, float, float]]
    samples: int
    random_seed: int
    seeds: list[int]
    controllers: tuple[str, ...]
    metric: str

    @property
    def axis_names(self) -> list[str]:
        """Grid and random axis keys, in table order."""
        return [k for k, _ in self.axes] + [k for k, _, _ in self.random_ranges]

    def points(self) -> list[Point]:
        """Every point: grid x random samples x seeds, in a fixed order."""
        rng = np.random.default_rng(self.random_seed)
        grid = list(itertools.product(*[values for _, values in self.axes])) or [()]
        samples = [[float(rng.uniform(lo, hi)) for _, lo, hi in self.random_ranges]
                   for _ in range(self.samples)]
        out = []
        for combo in grid:
            for sample in samples:
                for seed in self.seeds:
                    values = dict(zip([k for k, _ in self.axes], combo))
                    values.update(zip([k for k, _, _ in self.random_ranges], sample))
                    values["seed"] = seed
                    key = json.dumps(values, sort_keys=True, default=repr)
                    out.append(Point(hashlib.sha1(key.encode()).hexdigest()[:12], values))
        return out

    def scenario(self, point: Point) -> Scenario:
        """The validated scenario of one point (the chosen controllers, no expectations)."""
        sc = load(self.base, set_values={**self.fixed, **point.values})
        if sc.variants:
            raise ScenarioError(f"base: {self.base} has variants; a sweep's base must not")
        return dataclasses.replace(
            sc, expect=(), controllers=tuple(c for c in sc.controllers if c.name in self.controllers))


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where}: {value!r} is not a finite number")
    return float(value)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file; the base scenario is checked too.

    Parameters
    ----------
    path : str or Path
        The sweep YAML file.

    Returns
    -------
    Sweep

    Raises
    ------
    ScenarioError
        Naming the field, the value and what was expected.
    """
    path = Path(path)
    data = read_yaml_mapping(path)
    known = {"name", "description", "base", "set", "controllers", "axes", "random", "seeds",
             "metric"}
    for key in data:
        if key not in known:
            raise ScenarioError(f"{key}: unknown key (expected one of {', '.join(sorted(known))})")
    for key in ("name", "base"):
        if not isinstance(data.get(key), str) or not data[key]:
            raise ScenarioError(f"{key}: {data.get(key)!r} is not a non-empty string")
    base = (path.parent / data["base"]).resolve()
    fixed = data.get("set") or {}
    if not isinstance(fixed, dict):
        raise ScenarioError(f"set: {fixed!r} is not a mapping of dotted keys to values")
    axes = []
    for key, spec in (data.get("axes") or {}).items():
        where = f"axes.{key}"
        if isinstance(spec, list) and spec:
            axes.append((str(key), spec))
        elif isinstance(spec, dict) and set(spec) == {"start", "stop", "num"}:
            num = spec["num"]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise ScenarioError(f"{where}.num: {num!r} is not a positive integer")
            axes.append((str(key), np.linspace(_number(spec["start"], f"{where}.start"),
                                               _number(spec["stop"], f"{where}.stop"),
                                               num).tolist()))
        else:
            raise ScenarioError(f"{where}: {spec!r} is not a list of values or "
                                f"{{start, stop, num}}")
    rnd = data.get("random") or {}
    if not isinstance(rnd, dict) or set(rnd) - {"samples", "seed", "ranges"}:
        raise ScenarioError(f"random: {rnd!r} is not {{samples, seed, ranges}}")
    ranges = []
    for key, bounds in (rnd.get("ranges") or {}).items():
        if not (isinstance(bounds, list) and len(bounds) == 2):
            raise ScenarioError(f"random.ranges.{key}: {bounds!r} is not [low, high]")
        lo, hi = (_number(b, f"random.ranges.{key}") for b in bounds)
        if not lo < hi:
            raise ScenarioError(f"random.ranges.{key}: {lo:g} is not below {hi:g}")
        ranges.append((str(key), lo, hi))
    samples = rnd.get("samples", 1 if not ranges else None)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ScenarioError(f"random.samples: {samples!r} is not a positive integer")
    seeds = data.get("seeds", [0])
    if isinstance(seeds, int) and not isinstance(seeds, bool) and seeds >= 1:
        seeds = list(range(seeds))
    if not (isinstance(seeds, list) and seeds and all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)):
        raise ScenarioError(f"seeds: {data.get('seeds')!r} is not a count or a list of "
                            f"non-negative integers")
    keys = [k for k, _ in axes] + [k for k, _, _ in ranges]
    if len(set(keys)) != len(keys) or "seed" in keys:
        raise ScenarioError("axes: an axis is given twice (seed is the `seeds` key)")
    base_sc = load(base, set_values=fixed)          # the base must be valid on its own
    names = tuple(c.name for c in base_sc.controllers)
    chosen = data.get("controllers") or list(names)
    unknown = [c for c in chosen if c not in names]
    if unknown:
        raise ScenarioError(f"controllers: {', '.join(map(str, unknown))} not in the base "
                            f"scenario ({', '.join(names)})")
    sweep = Sweep(name=data["name"], base=base, fixed=fixed, axes=axes, random_ranges=ranges,
                  samples=samples, random_seed=int(rnd.get("seed", 0)), seeds=seeds,
                  controllers=tuple(chosen), metric=str(data.get("metric", "rmsd")))
    first = sweep.points()[0]
    sweep.scenario(first)                            # an axis value the schema rejects
    return sweep


_PLANTS: dict[tuple, Any] = {}
"""Per-process plant cache: one compiled bench per (substeps, Tu), reconfigured per point."""


def _plant(scenario: Scenario):
    cfg = scenario.plant
    if cfg.kind != "bench":
        return make_plant(cfg, scenario.timing.Tu, scenario.seed)
    key = (cfg.substeps, scenario.timing.Tu)
    plant = _PLANTS.get(key)
    if plant is None:
        plant = _PLANTS[key] = BenchPlant(cfg, scenario.timing.Tu, scenario.seed)
    else:
        plant.reconfigure(cfg, scenario.seed)
    return plant


def run_point(sweep: Sweep, point: Point) -> list[dict[str, Any]]:
    """Run every chosen controller at one point; a failure becomes rows with its message.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    point : Point
        The point.

    Returns
    -------
    list of dict
        One row per controller (axis columns, then :data:`COLUMNS`).
    """
    from marc.runner import run                      # workers import lazily
    axes = {k: point.values[k] for k in sweep.axis_names}
    base = {**axes, "point": point.id, "seed": point.values["seed"]}
    try:
        scenario = sweep.scenario(point)
        summary = run(scenario, plant=_plant(scenario))
    except (ScenarioError, PlantError, ValueError) as exc:
        return [{**base, "controller": c, "error": str(exc)} for c in sweep.controllers]
    rows = []
    for name, r in summary["controllers"].items():
        row = {**base, "controller": name, "error": r.get("error", "")}
        if "error" not in r:
            est = r.get("estimates") or {}
            row.update({k: r[k] for k in ("rmsd", "max_abs_error", "intersample_max_abs_error",
                                          "reversal_peak", "wall_s")})
            row.update({f"{p}_estimate": est.get(p) for p in ("J", "D", "U", "Fc")})
        rows.append(row)
    return rows


def _done(path: Path) -> dict[str, list[dict]]:
    """Finished points of an earlier run of the sweep (a cut-off last line is ignored)."""
    done: dict[str, list[dict]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue
            done[entry["point"]] = entry["rows"]
    return done


def _executor(workers: int, dask: str | None):
    """(submit(fn, *args) -> future, as_completed, close) for local processes or Dask."""
    if dask is not None:
        from dask.distributed import Client, LocalCluster, as_completed
        cluster = None
        if dask == "local":
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        else:
            client = Client(dask)

        def close() -> None:
            client.close()
            if cluster is not None:
                cluster.close()
        return (lambda fn, *a: client.submit(fn, *a, pure=False)), as_completed, close
    from concurrent.futures import ProcessPoolExecutor, as_completed
    pool = ProcessPoolExecutor(max_workers=workers)
    return pool.submit, as_completed, lambda: pool.shutdown(wait=False, cancel_futures=True)


def run_sweep(sweep: Sweep, out_dir: str | Path, workers: int | None = None,
              dask: str | None = None, progress: bool = True,
              on_point: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
    """Run the points not yet in ``out_dir/points.jsonl`` and write the tables and plot.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    out_dir : str or Path
        Output folder (created; an earlier run's finished points are kept and skipped).
    workers : int, optional
        Local worker processes (default: every core); with ``dask="local"`` the number of
        Dask workers. 1 runs in this process.
    dask : str, optional
        Address of a Dask scheduler, or ``"local"`` for a LocalCluster.
    progress : bool
        Show a progress bar with an ETA on stderr.
    on_point : callable, optional
        Called with the number of points finished so far, after each one is saved.

    Returns
    -------
    list of dict
        Every row of the sweep, in point order.
    """
    from tqdm import tqdm
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = sweep.points()
    journal = out / "points.jsonl"
    done = _done(journal)
    pending = [p for p in points if p.id not in done]
    workers = workers or os.cpu_count() or 1
    bar = tqdm(total=len(points), initial=len(points) - len(pending), unit="point",
               desc=sweep.name, disable=not progress, file=sys.stderr, mininterval=0.5)
    with open(journal, "a") as log:
        def save(point: Point, rows: list[dict]) -> None:
            done[point.id] = rows
            log.write(json.dumps({"point": point.id, "rows": rows}) + "\n")
            log.flush()
            bar.update(1)
            if on_point is not None:
                on_point(len(done))
        try:
            if workers == 1 and dask is None:
                for p in pending:
                    save(p, run_point(sweep, p))
            elif pending:
                submit, as_completed, close = _executor(workers, dask)
                try:
                    futures = {submit(run_point, sweep, p): p for p in pending}
                    for fut in as_completed(futures):
                        save(futures[fut], fut.result())
                finally:
                    close()
        finally:
            bar.close()
    rows = [row for p in points for row in done[p.id]]
    _write_tables(sweep, rows, out)
    return rows


def _write_tables(sweep: Sweep, rows: list[dict], out: Path) -> None:
    import csv
    columns = sweep.axis_names + list(COLUMNS)
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({c: ("" if row.get(c) is None else row.get(c, "")) for c in columns})
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass                                          # Parquet only where pyarrow is installed
    else:
        table = pa.table({c: [row.get(c) for row in rows] for c in columns})
        pq.write_table(table, out / "results.parquet")
    from marc.plots import plot_sweep
    plot_sweep(sweep, rows, out / "sweep.png")
