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

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import signal
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import mujoco
import numpy as np

from marc import __version__
from marc.plant import BenchPlant, PlantError, make_plant
from marc.process import die_with_parent
from marc.scenario import Scenario, ScenarioError, check_name, from_dict
from marc.summary import FailedController
from marc.typed_yaml import (Check, apply_override, build, convert, describe, mapping,
                             read_yaml_mapping, spec)

__all__ = ["Sweep", "Point", "SweepExecutorError", "load_sweep", "point_identity",
           "run_point", "run_sweep", "check_workers", "failure_text",
           "read_journal", "COLUMNS", "METRICS",
           "MAX_POINTS", "DASK_CONNECT_TIMEOUT", "WORKERS_PER_CORE"]

METRICS = ("rmsd", "max_abs_error", "intersample_max_abs_error", "reversal_peak",
           "J_estimate", "D_estimate", "U_estimate", "Fc_estimate", "wall_s")
"""Numeric columns of the results table: the values ``metric:`` may name."""

COLUMNS = ("point", "seed", "controller") + METRICS + ("error",)
"""Columns of the results table after the axis columns."""

MAX_POINTS = 100_000
"""Most points a sweep may have (each runs every controller; at 0.5 s per point and
controller on one core that is about 14 hours per controller)."""

WORKERS_PER_CORE = 4
"""``--workers`` is capped at this many processes per core."""

DASK_CONNECT_TIMEOUT = 10.0
"""How long to wait for a Dask scheduler to answer [s]."""


class SweepExecutorError(RuntimeError):
    """The executor could not be started (e.g. no Dask scheduler at the address); one line."""


@dataclass(frozen=True)
class Point:
    """One point of a sweep.

    Attributes
    ----------
    id : str
        Hash of the point's identity (:func:`point_identity`): what resuming matches on.
    values : dict
        Axis key -> value (grid and random axes, in table order), then ``seed``.
    controllers : tuple of str
        Controllers run at the point, in the base's order.
    scenario : Scenario or None
        The fully resolved, validated scenario of the point; None if it is invalid.
    error : str
        Why the scenario is invalid (one line), or "".
    """

    id: str
    values: dict[str, Any]
    controllers: tuple[str, ...] = ()
    scenario: Scenario | None = None
    error: str = ""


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
        Controllers run at each point (all of the base's by default), in the base's order.
    metric : str
        Metric plotted in ``sweep.png``, one of :data:`METRICS`.
    base_data : dict
        The base scenario as read at load (every point starts from this copy).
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
    base_data: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    _points: list[Point] = field(default_factory=list, init=False, repr=False, compare=False)

    @property
    def axis_names(self) -> list[str]:
        """Grid and random axis keys, in table order."""
        return [k for k, _ in self.axes] + [k for k, _, _ in self.random_ranges]

    @property
    def size(self) -> int:
        """Number of points: grid x random samples x seeds."""
        return math.prod(len(v) for _, v in self.axes) * self.samples * len(self.seeds)

    def points(self) -> list[Point]:
        """Every point, resolved: grid x random samples x seeds, in a fixed order.

        Computed once per sweep (about 1 ms per point) and kept.

        Returns
        -------
        list of Point
        """
        if not self._points:
            self._points.extend(self._resolve())
        return list(self._points)

    def _resolve(self) -> Iterator[Point]:
        rng = np.random.default_rng(self.random_seed)
        grid = list(itertools.product(*[values for _, values in self.axes]))
        samples = [[float(rng.uniform(lo, hi)) for _, lo, hi in self.random_ranges]
                   for _ in range(self.samples)]
        for combo in grid:
            for sample in samples:
                for seed in self.seeds:
                    values = dict(zip([k for k, _ in self.axes], combo))
                    values.update(zip([k for k, _, _ in self.random_ranges], sample))
                    values["seed"] = seed
                    yield self._point(values)

    def _point(self, values: dict[str, Any]) -> Point:
        """Resolve and validate one point's scenario; an invalid one keeps its message."""
        data = copy.deepcopy(self.base_data)
        try:
            for key, value in {**self.fixed, **values}.items():
                apply_override(data, str(key), copy.deepcopy(value))
            if isinstance(data.get("controllers"), list):
                # only the chosen controllers are built and run; the base's expectations
                # name the others and belong to the base
                data["controllers"] = [c for c in data["controllers"]
                                       if isinstance(c, dict) and c.get("name") in self.controllers]
            data.pop("expect", None)
            scenario = from_dict(data, Path(self.base).parent)
        except Exception as exc:                      # noqa: BLE001 - the point fails, not the sweep
            return Point(point_identity(values, self.controllers, data), values,
                         self.controllers, None, failure_text(exc))
        return Point(point_identity(values, self.controllers, scenario), values,
                     self.controllers, scenario)


@functools.cache
def _code_hash() -> str:
    """SHA-256 of marc's own source and model files, so that an edited checkout (the version
    unchanged) or an edited bench.xml does not reuse results."""
    import marc
    from marc.plant import model_path
    root = Path(marc.__file__).parent
    files = sorted(root.rglob("*.py")) + sorted(model_path("bench.xml").parent.glob("*.xml"))
    digest = hashlib.sha256()
    for f in files:
        digest.update(f.name.encode() + b"\0" + f.read_bytes())
    return digest.hexdigest()[:16]


def point_identity(values: dict[str, Any], controllers: Iterable[str],
                   scenario: Scenario | dict[str, Any]) -> str:
    """Hash of everything that determines a point's result.

    Parameters
    ----------
    values : dict
        The point's axis values and seed (they are the table's axis columns).
    controllers : iterable of str
        The controllers run at the point.
    scenario : Scenario or dict
        The resolved scenario, or for a point whose scenario is invalid the data it was
        built from.

    Returns
    -------
    str
        16 hex digits of the SHA-256 of a canonical JSON (sorted keys) of the values, the
        controller names, the scenario (``dataclasses.asdict``, without ``name`` and
        ``description``), the marc and MuJoCo versions and a hash of marc's source and
        model files.
    """
    data = dataclasses.asdict(scenario) if isinstance(scenario, Scenario) else scenario
    data = {k: v for k, v in data.items() if k not in ("name", "description")}
    payload = {"marc": __version__, "code": _code_hash(), "mujoco": mujoco.__version__,
               "values": values,
               "controllers": list(controllers), "scenario": data,
               "valid": isinstance(scenario, Scenario)}
    try:
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=repr)
    except (TypeError, ValueError):                  # keys of mixed types in invalid data
        text = repr(payload)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def failure_text(exc: BaseException) -> str:
    """One line describing an exception: the message, with the type unless it is marc's own.

    Parameters
    ----------
    exc : BaseException
        The exception.

    Returns
    -------
    str
        At most 500 characters.
    """
    text = " ".join(str(exc).split())
    if not isinstance(exc, (ScenarioError, PlantError)) or not text:
        text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return text if len(text) <= 500 else text[:497] + "..."


# --------------------------------------------------------------------------------------
# Loading and validating a sweep file
# --------------------------------------------------------------------------------------
# The file is described by the dataclasses below and built by the generic loader
# (marc.typed_yaml), which names the field of every error; a form no type expresses (an
# axis is a list or a range, seeds a count or a list) has a converter of its own.

def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


_COUNT = Check("count", lambda v: "is not a positive integer" if v < 1 else
               f"is more than the {MAX_POINTS} points a sweep may have" if v > MAX_POINTS
               else "")
"""A count of points: a positive integer, at most :data:`MAX_POINTS`."""


def _dotted(value: Any, path: str, of: str) -> dict:
    """A mapping (None: empty) whose keys are dotted keys of the scenario."""
    return mapping(value, path, lambda k: isinstance(k, str) and bool(k.strip()),
                   "a dotted key", of)


def _base(value: Any, path: str) -> str:
    """``base``: a non-empty path."""
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError(f"{path}: {describe(value)} is not a non-empty string (the base "
                            f"scenario file, relative to the sweep file)")
    return value


def _axis_values(values: list, where: str) -> list:
    """A non-empty list of distinct values of one kind: finite numbers, strings or booleans."""
    if not values:
        raise ScenarioError(f"{where}: [] is empty (expected at least one value)")
    kinds = set()
    for v in values:
        if isinstance(v, bool):
            kinds.add("bool")
        elif isinstance(v, (int, float)):
            convert(float, v, where)                  # finite (the value itself is kept)
            kinds.add("number")
        elif isinstance(v, str):
            kinds.add("string")
        else:
            raise ScenarioError(f"{where}: {describe(v)} is not a number, a string or "
                                f"true/false (an axis value is one table cell)")
    if len(kinds) > 1:
        raise ScenarioError(f"{where}: {describe(values)} mixes {' and '.join(sorted(kinds))} "
                            f"values (expected one kind per axis)")
    seen: list = []
    for v in values:
        if v in seen:
            raise ScenarioError(f"{where}: {describe(v)} is given twice (each point once)")
        seen.append(v)
    return list(values)


@dataclass(frozen=True)
class _Range:
    """An axis written as a range: ``num`` values from ``start`` to ``stop``, both included."""

    start: float = spec("first value of the range")
    stop: float = spec("last value of the range")
    num: int = spec("number of values of the range, both ends included", check=_COUNT)


def _axes(value: Any, path: str) -> dict[str, list]:
    """``axes``: dotted keys to a list of values or a range {start, stop, num}."""
    axes = {}
    for key, axis in _dotted(value, path, "dotted keys to lists or ranges").items():
        where = f"{path}.{key}"
        if isinstance(axis, dict):
            r = build(_Range, axis, where)
            axis = np.linspace(r.start, r.stop, r.num).tolist()
        elif not isinstance(axis, list):
            raise ScenarioError(f"{where}: {describe(axis)} is not a list of values or "
                                f"{{start, stop, num}}")
        axes[key] = _axis_values(axis, where)
    return axes


def _ranges(value: Any, path: str) -> dict[str, tuple[float, float]]:
    """``random.ranges``: dotted keys to [low, high], low below high."""
    ranges = {}
    for key, bounds in _dotted(value, path, "dotted keys to [low, high]").items():
        where = f"{path}.{key}"
        if not (isinstance(bounds, list) and len(bounds) == 2):
            raise ScenarioError(f"{where}: {describe(bounds)} is not [low, high]")
        lo, hi = (convert(float, b, where) for b in bounds)
        if not lo < hi:
            raise ScenarioError(f"{where}: {lo:g} is not below {hi:g}")
        ranges[key] = (lo, hi)
    return ranges


def _seed(value: Any, path: str) -> int:
    """A seed: a non-negative integer, as written (``2.0`` is not one)."""
    if not _is_int(value) or value < 0:
        raise ScenarioError(f"{path}: {describe(value)} is not a non-negative integer")
    return value


@dataclass(frozen=True)
class _Random:
    """``random``: uniform random samples of the ``ranges`` at every grid point."""

    samples: int | None = spec("random samples per grid point (required with ranges)",
                               check=_COUNT, default=None)
    seed: int = spec("seed of the random samples", default=0, convert=_seed)
    ranges: dict[str, tuple[float, float]] = spec("dotted keys to [low, high], sampled "
                                                  "uniformly", factory=dict, convert=_ranges)

    def per_point(self) -> int:
        """Random samples per grid point: ``samples`` with ranges, 1 without.

        Returns
        -------
        int

        Raises
        ------
        ScenarioError
            If ``samples`` is missing with ranges, or is not 1 without.
        """
        if self.ranges:
            if self.samples is None:
                raise ScenarioError("random.samples: missing (required with random.ranges)")
            return self.samples
        if self.samples not in (None, 1):
            raise ScenarioError(f"random.samples: {describe(self.samples)} without "
                                f"random.ranges (every sample would be the same point; "
                                f"expected 1)")
        return 1


def _seeds(value: Any, path: str) -> list[int]:
    """``seeds``: a count n (seeds 0 .. n-1) or a list of distinct non-negative integers."""
    expected = "a count or a list of distinct non-negative integers"
    if _is_int(value):
        if value < 1:
            raise ScenarioError(f"{path}: {value} is not {expected}")
        _COUNT.apply(value, path)
        return list(range(value))
    if not isinstance(value, list) or not value:
        raise ScenarioError(f"{path}: {describe(value)} is not {expected}")
    for s in value:
        if not _is_int(s) or s < 0:
            raise ScenarioError(f"{path}: {describe(s)} is not a non-negative integer "
                                f"(expected {expected})")
    if len(set(value)) != len(value):
        raise ScenarioError(f"{path}: {describe(value)} gives a seed twice (expected {expected})")
    if len(value) > MAX_POINTS:
        raise ScenarioError(f"{path}: {len(value)} seeds are more than the {MAX_POINTS} points "
                            f"a sweep may have")
    return list(value)


def _metric(value: Any, path: str) -> str:
    """``metric``: one of :data:`METRICS`."""
    if not isinstance(value, str) or value not in METRICS:
        raise ScenarioError(f"{path}: {describe(value)} is not a column of the table "
                            f"(expected one of {', '.join(METRICS)})")
    return value


@dataclass(frozen=True, kw_only=True)
class _SweepFile:
    """A sweep file as written (its format is in the module docstring)."""

    name: str = spec("the sweep's name", convert=check_name)
    description: str = spec("what the sweep shows", default="")
    base: str = spec("the base scenario file, relative to the sweep file", convert=_base)
    set: dict[str, Any] = spec("overrides of the base at every point", factory=dict,
                               convert=functools.partial(_dotted, of="dotted keys to values"))
    controllers: Any = spec("names of the base's controllers run at each point (null: all); "
                            "checked against the base by _controllers", default=None)
    axes: dict[str, list] = spec("the grid: the Cartesian product of the axes", factory=dict,
                                 convert=_axes)
    random: _Random = spec("uniform random samples", factory=_Random)
    seeds: list[int] = spec("values of the scenario's seed", factory=lambda: [0],
                            convert=_seeds)
    metric: str = spec("metric plotted in sweep.png", default="rmsd", convert=_metric)


def _controllers(value: Any, names: tuple[str, ...]) -> tuple[str, ...]:
    """``controllers`` against the base's controller ``names``: in the base's order."""
    if value is None:
        return names
    if not isinstance(value, list) or not value or not all(isinstance(c, str) for c in value):
        raise ScenarioError(f"controllers: {describe(value)} is not a non-empty list of "
                            f"controller names of the base ({', '.join(names)})")
    unknown = [c for c in value if c not in names]
    if unknown:
        raise ScenarioError(f"controllers: {', '.join(unknown)} not in the base "
                            f"scenario ({', '.join(names)})")
    if len(set(value)) != len(value):
        raise ScenarioError(f"controllers: {describe(value)} names a controller twice")
    return tuple(n for n in names if n in value)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file, its base scenario and every point's scenario.

    Parameters
    ----------
    path : str or Path
        The sweep YAML file.

    Returns
    -------
    Sweep
        With its points resolved (:meth:`Sweep.points`).

    Raises
    ------
    ScenarioError
        Naming the field, the value and what was expected; also when no point's scenario
        is valid (the first point's message).
    """
    path = Path(path)
    file = build(_SweepFile, read_yaml_mapping(path))
    axes = list(file.axes.items())
    ranges = [(key, lo, hi) for key, (lo, hi) in file.random.ranges.items()]
    samples, seeds = file.random.per_point(), file.seeds
    keys = [k for k, _ in axes] + [k for k, _, _ in ranges]
    for key in keys:
        if key == "seed":
            raise ScenarioError("axes.seed: the scenario's seed is swept by the `seeds` key")
        if keys.count(key) > 1:
            raise ScenarioError(f"random.ranges.{key}: also a grid axis (an axis is given "
                                f"once)")
    size = math.prod(len(v) for _, v in axes) * samples * len(seeds)
    if size > MAX_POINTS:
        parts = ([f"{len(v)} ({k})" for k, v in axes]
                 + [f"{samples} random sample{'s' if samples > 1 else ''}",
                    f"{len(seeds)} seed{'s' if len(seeds) > 1 else ''}"])
        raise ScenarioError(f"axes: {' x '.join(parts)} = {size} points is more than the "
                            f"{MAX_POINTS} a sweep may have")
    base = (path.parent / file.base).resolve()
    base_data = read_yaml_mapping(base)
    with_fixed = copy.deepcopy(base_data)
    for key, value in file.set.items():
        apply_override(with_fixed, key, copy.deepcopy(value))
    base_sc = from_dict(with_fixed, Path(base).parent)   # the base must be valid on its own
    if base_sc.variants:
        raise ScenarioError(f"base: {base} has variants; a sweep's base must not")
    controllers = _controllers(file.controllers, tuple(c.name for c in base_sc.controllers))
    sweep = Sweep(name=file.name, base=base, fixed=file.set, axes=axes, random_ranges=ranges,
                  samples=samples, random_seed=file.random.seed, seeds=seeds,
                  controllers=controllers, metric=file.metric, base_data=base_data)
    points = sweep.points()
    if all(p.scenario is None for p in points):
        raise ScenarioError(points[0].error)         # nothing would run: bad input
    return sweep


def check_workers(workers: int | None) -> int:
    """The number of local worker processes: default every core, at most 4 per core.

    Parameters
    ----------
    workers : int or None
        As asked (``--workers``); None for every core.

    Returns
    -------
    int

    Raises
    ------
    ScenarioError
        Below 1 or above :data:`WORKERS_PER_CORE` times the cores.
    """
    cores = _cores()
    if workers is None:
        return cores
    if workers < 1:
        raise ScenarioError(f"--workers: {workers} must be at least 1")
    cap = WORKERS_PER_CORE * cores
    if workers > cap:
        raise ScenarioError(f"--workers: {workers} is more than {WORKERS_PER_CORE} per core "
                            f"({cap} on {cores} cores)")
    return workers


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:                            # not Linux
        return os.cpu_count() or 1


# --------------------------------------------------------------------------------------
# Running one point (in a worker)
# --------------------------------------------------------------------------------------

_PLANTS: dict[tuple, Any] = {}
"""Per-process plant cache: one compiled bench per (substeps, Tu), reconfigured per point."""


def _plant(scenario: Scenario) -> Any:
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


def _error_rows(point: Point, message: str) -> list[dict[str, Any]]:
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
        return _error_rows(point, point.error)
    from marc.runner import run                      # workers import lazily
    try:
        summary = run(point.scenario, plant=_plant(point.scenario))
    except Exception as exc:                          # noqa: BLE001 - the point fails, not the sweep
        return _error_rows(point, failure_text(exc))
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
                                                    "reversal_peak", "wall_s")})
            row.update({f"{p}_estimate": est.get(p) for p in ("J", "D", "U", "Fc")})
        rows.append(row)
    return rows


# --------------------------------------------------------------------------------------
# The journal
# --------------------------------------------------------------------------------------

def _row_ok(row: Any, required: Iterable[str]) -> bool:
    """Whether a journaled row has the table's columns, each of its kind."""
    if not isinstance(row, dict) or not isinstance(row.get("controller"), str):
        return False
    if any(k not in row for k in (*COLUMNS, *required)):
        return False
    for k in METRICS:
        v = row[k]
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))
                              or not math.isfinite(v)):
            return False
    return row["error"] is None or isinstance(row["error"], str)


def read_journal(path: Path, note: Callable[[str], None],
                 required: Iterable[str] = ()) -> tuple[dict[str, list[dict]], int | None]:
    """Finished points of earlier runs: id -> rows, skipping lines that are not records.

    Parameters
    ----------
    path : Path
        ``points.jsonl`` (need not exist).
    note : callable
        Receives one line about the skipped lines (a cut-off last line, a garbled line).
    required : iterable of str
        Columns every row must have besides :data:`COLUMNS` (the sweep's axes); a record
        with a row that lacks a column or has a value of the wrong kind is skipped like a
        garbled line, and its point runs again.

    Returns
    -------
    dict
        Point id -> rows; a later record of an id wins.
    int or None
        Where the next record must start [bytes from the file's start] if the file does
        not end with a newline: after a whole last record, or where a cut-off last line
        begins (that half record is to be cut). None if the file ends with a newline.

    Raises
    ------
    OSError
        If the file exists but cannot be read.
    """
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return {}, None
    done: dict[str, list[dict]] = {}
    bad = []
    required = tuple(required)
    lines = raw.split(b"\n")
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except ValueError:                            # JSON or UTF-8
            entry = None
        if not (isinstance(entry, dict) and isinstance(entry.get("point"), str)
                and isinstance(entry.get("rows"), list) and entry["rows"]
                and all(_row_ok(r, required) for r in entry["rows"])):
            bad.append(number)
            continue
        done[entry["point"]] = entry["rows"]
    resume_at = None
    if raw and not raw.endswith(b"\n"):
        torn = bad[-1:] == [len(lines)]
        resume_at = raw.rfind(b"\n") + 1 if torn else len(raw)
        if torn:
            bad.pop()
            note(f"{path}: its last line is cut off (a write interrupted); skipped, and cut "
                 f"before the next record (that point runs again)")
    if bad:
        shown = ", ".join(map(str, bad[:10])) + (" ..." if len(bad) > 10 else "")
        note(f"{path}: line{'s' if len(bad) > 1 else ''} {shown} "
             f"{'are' if len(bad) > 1 else 'is'} not a whole record; skipped (those points "
             f"run again)")
    return done, resume_at


# --------------------------------------------------------------------------------------
# Executors: local processes or Dask
# --------------------------------------------------------------------------------------

def _worker_init(parent: int) -> None:
    """Tie a local worker to the sweep process: die with it, leave Ctrl-C to it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent stops the sweep
    if not die_with_parent(parent):                   # pragma: no cover - not Linux
        def watch() -> None:
            while os.getppid() == parent:
                threading.Event().wait(0.5)
            os._exit(1)
        threading.Thread(target=watch, daemon=True).start()


@contextlib.contextmanager
def _sigint_blocked(block: bool = True, spawns: bool = True) -> Iterator[None]:
    """Block SIGINT in this thread while worker processes start.

    Processes started meanwhile, and threads that start them later (Dask's event loop),
    inherit the blocked signal, so the terminal's Ctrl-C, sent to the whole process group,
    reaches only this process (no traceback from every worker); a Ctrl-C that comes
    meanwhile is delivered when the block ends, not lost.

    Parameters
    ----------
    block : bool
        False does nothing.
    spawns : bool
        The workers are started by spawn, not fork: start multiprocessing's resource
        tracker first, as starting it unblocks SIGINT.
    """
    if not block or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    if spawns:
        from multiprocessing import resource_tracker
        resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


_START = "fork" if sys.platform.startswith("linux") else None
"""Start method of the local workers: fork on Linux, where a worker starts in ~20 ms
instead of ~0.7 s (spawn, forkserver); the pool starts before the progress bar, so no
thread of marc's is forked. The platform's default elsewhere."""


class _LocalPool:
    """A process pool whose workers die with the sweep and are killed when it stops."""

    def __init__(self, workers: int) -> None:
        from concurrent.futures import ProcessPoolExecutor
        context = multiprocessing.get_context(_START)
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                        initializer=_worker_init, initargs=(os.getpid(),))

    def submit(self, point: Point) -> Any:
        return self.pool.submit(run_point, point)

    def as_completed(self, futures: dict) -> Iterable[Any]:
        from concurrent.futures import as_completed
        return as_completed(futures)

    def close(self, abort: bool) -> None:
        if not abort:
            self.pool.shutdown(wait=True)
            return
        # the running points cannot be cancelled: kill the workers so the process can exit
        kill = getattr(self.pool, "kill_workers", None)          # Python >= 3.14
        if kill is not None:
            kill()
        else:
            for process in list((getattr(self.pool, "_processes", None) or {}).values()):
                process.kill()
        self.pool.shutdown(wait=False, cancel_futures=True)


def _connect(client_class: type, address: str, timeout: float) -> Any:
    """``Client(address)`` with a deadline that also covers a server that accepts the TCP
    connection and never answers (Dask's own timeout waits for it forever): the client is
    made in a daemon thread, abandoned after ``timeout`` + 2 s."""
    import threading
    made: dict[str, Any] = {}

    def target() -> None:
        try:
            made["client"] = client_class(address, timeout=timeout)
        except BaseException as exc:              # noqa: BLE001 - handed to the caller
            made["error"] = exc

    thread = threading.Thread(target=target, name="marc-dask-connect", daemon=True)
    thread.start()
    thread.join(timeout + 2.0)
    if "error" in made:
        raise made["error"]
    if "client" not in made:
        raise TimeoutError(f"no answer from {address}")
    return made["client"]


class _DaskPool:
    """A Dask client, on a LocalCluster (``"local"``) or a scheduler's address."""

    def __init__(self, address: str, workers: int, timeout: float) -> None:
        import logging

        from dask.distributed import Client, LocalCluster
        self.cluster = None
        try:
            if address == "local":
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                            processes=True, dashboard_address=None,
                                            silence_logs=logging.CRITICAL)
                self.client = Client(self.cluster, timeout=timeout)
            else:
                self.client = _connect(Client, address, timeout)
        except Exception as exc:                      # noqa: BLE001 - reported in one line
            if self.cluster is not None:
                self.cluster.close()
            cause = failure_text(exc)
            if isinstance(exc, (OSError, TimeoutError)):
                cause = f"no Dask scheduler answered within {timeout:g} s ({cause})"
            elif isinstance(exc, ValueError):
                cause = f"not a Dask scheduler address ({' '.join(str(exc).split())})"
            raise SweepExecutorError(f"--dask {address}: {cause}") from None
        self.futures: list = []

    def submit(self, point: Point) -> Any:
        future = self.client.submit(run_point, point, pure=False)
        self.futures.append(future)
        return future

    def as_completed(self, futures: dict) -> Iterable[Any]:
        from dask.distributed import as_completed
        return as_completed(futures)

    def close(self, abort: bool) -> None:
        if abort and self.cluster is not None:
            # a running task cannot be cancelled, and a graceful close waits for it: tell
            # our own cluster's nannies not to restart their workers, then kill those
            for nanny in list(self.cluster.workers.values()):
                pid = getattr(nanny, "pid", None)
                if hasattr(nanny, "close_gracefully") and pid:
                    nanny.close_gracefully(reason="marc sweep interrupted")
                    with contextlib.suppress(OSError):
                        os.kill(pid, signal.SIGKILL)
        elif abort:                                   # someone else's scheduler
            self.client.cancel(self.futures, force=True)
        timeout = 1 if abort else None
        with contextlib.ExitStack() as stack:
            if abort:                                 # the comms to the killed workers break
                stack.enter_context(_quiet("distributed"))
            with contextlib.suppress(TimeoutError, OSError):
                self.client.close(timeout=timeout)
            if self.cluster is not None:
                with contextlib.suppress(TimeoutError, OSError):
                    self.cluster.close(timeout=timeout)


@contextlib.contextmanager
def _quiet(name: str) -> Iterator[None]:
    """Only critical messages from the logger ``name`` meanwhile."""
    import logging
    logger = logging.getLogger(name)
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        logger.setLevel(level)


# --------------------------------------------------------------------------------------
# Running a sweep
# --------------------------------------------------------------------------------------

def _stderr_note(text: str) -> None:
    print(f"marc: note: {text}", file=sys.stderr)


def run_sweep(sweep: Sweep, out_dir: str | Path, workers: int | None = None,
              dask: str | None = None, progress: bool = True,
              on_point: Callable[[int], None] | None = None,
              note: Callable[[str], None] = _stderr_note,
              dask_timeout: float = DASK_CONNECT_TIMEOUT) -> list[dict[str, Any]]:
    """Run the points not yet in ``out_dir/points.jsonl`` and write the tables and plot.

    Parameters
    ----------
    sweep : Sweep
        The sweep.
    out_dir : str or Path
        Output folder (created). Points journaled there under their current id are kept
        and not run again; records of other ids (an earlier version of the sweep) are
        ignored.
    workers : int, optional
        Local worker processes (default: every core); with ``dask="local"`` the number of
        Dask workers. 1 runs in this process.
    dask : str, optional
        Address of a Dask scheduler, or ``"local"`` for a LocalCluster.
    progress : bool
        Show a progress bar with an ETA on stderr.
    on_point : callable, optional
        Called with the number of points finished so far, after each one is saved.
    note : callable
        Receives one-line notes (resuming, stale or cut-off journal lines); default stderr.
    dask_timeout : float
        How long to wait for the Dask scheduler [s].

    Returns
    -------
    list of dict
        Every row of the sweep, in point order.

    Raises
    ------
    SweepExecutorError
        If the Dask scheduler cannot be reached.
    OSError
        If the folder or a file in it cannot be written.
    KeyboardInterrupt
        On Ctrl-C, after the workers are killed; finished points stay journaled.
    """
    from tqdm import tqdm
    out = Path(out_dir)
    points = sweep.points()
    journal = out / "points.jsonl"
    journaled, resume_at = read_journal(journal, note, sweep.axis_names)
    current = {p.id for p in points}
    done = {pid: rows for pid, rows in journaled.items() if pid in current}
    stale = len(journaled) - len(done)
    if stale:
        note(f"{journal}: {stale} journaled point{'s' if stale > 1 else ''} no longer in this "
             f"sweep (its set, base scenario, controllers or axes, or the marc version "
             f"changed); ignored")
    if done:
        rest = len(points) - len(done)
        note(f"{journal}: {len(done)} of {len(points)} points already done; "
             + (f"running the other {rest}" if rest else "nothing to run"))
    pending = [p for p in points if p.id not in done]
    runnable = [p for p in pending if p.scenario is not None]
    workers = workers or _cores()
    lost: dict[str, list[dict]] = {}                  # failed by the executor, not journaled
    pool: _LocalPool | _DaskPool | None = None
    futures: dict = {}
    bar = None
    abort = True
    try:
        if runnable and (workers > 1 or dask is not None):
            # connect first: an unreachable scheduler writes nothing
            with _sigint_blocked(dask is None or dask == "local",
                                 spawns=dask is not None or _START != "fork"):
                pool = (_DaskPool(dask, workers, dask_timeout) if dask is not None
                        else _LocalPool(workers))
                futures = {pool.submit(p): p for p in runnable}
        out.mkdir(parents=True, exist_ok=True)
        if resume_at is not None:                     # a record starts on a fresh line
            with open(journal, "r+b") as f:
                f.truncate(resume_at)                 # the half record, if any, goes
                if resume_at:
                    f.seek(resume_at - 1)
                    if f.read(1) != b"\n":
                        f.write(b"\n")                # a whole last record gets its newline
        with open(journal, "a", encoding="utf-8") as log:

            def save(point: Point, rows: list[dict]) -> None:
                done[point.id] = rows
                log.write(json.dumps({"point": point.id, "rows": rows}) + "\n")
                log.flush()
                if bar is not None:
                    bar.update(1)
                if on_point is not None:
                    on_point(len(done))

            bar = tqdm(total=len(points), initial=len(points) - len(pending), unit="point",
                       desc=sweep.name, disable=not progress, file=sys.stderr,
                       mininterval=0.5)
            for p in pending:
                if pool is None or p.scenario is None:
                    save(p, run_point(p))             # serial, or a point that is invalid
            if pool is not None:
                for fut in pool.as_completed(futures):
                    point = futures[fut]
                    try:
                        rows = fut.result()
                    except Exception as exc:          # noqa: BLE001 - the worker, not the point
                        lost[point.id] = _error_rows(point, f"worker lost: {failure_text(exc)}")
                        bar.update(1)
                        continue
                    save(point, rows)
        abort = False
    finally:
        if bar is not None:
            bar.close()
        if pool is not None:
            pool.close(abort)
    if lost:
        note(f"{len(lost)} point{'s' if len(lost) > 1 else ''} lost with a worker; not "
             f"journaled, so the next run retries them")
    rows = [row for p in points for row in (done[p.id] if p.id in done else lost[p.id])]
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
