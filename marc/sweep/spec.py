"""A sweep file: the YAML read, validated and resolved into its points."""


from __future__ import annotations

import copy
import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from marc.config import ScenarioError, check_name, from_dict, override
from marc.sweep.points import MAX_POINTS, METRICS, WORKERS_PER_CORE, Sweep
from marc.typed import (Check, build, convert, describe, mapping, read_yaml_mapping,
                        spec)

__all__ = ["load_sweep", "check_workers", "cores", "compares", "COMPARES"]



# The file is described by the dataclasses below and built by the generic loader
# (marc.typed), which names the field of every error; a form no type expresses (an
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


COMPARES = ("names what is compared (the controllers, the baseline and the claims); expected "
            "a key of the plant, trajectory, timing or a controller's parameters (fix it in set)")
"""The refusal of a varied key that :func:`compares` names."""


def compares(key: str) -> bool:
    """Whether varying ``key`` in a sweep or study would rename, drop or re-judge what its
    controllers, baseline and claims name (a point whose PID is called X has no PID row).

    Parameters
    ----------
    key : str
        A dotted scenario key.

    Returns
    -------
    bool
    """
    parts = key.split(".")
    return (parts[0] in ("name", "description", "baseline", "expect", "variants")
            or key == "controllers"
            or (parts[0] == "controllers" and len(parts) == 3 and parts[2] in ("name", "kind")))


def _axes(value: Any, path: str) -> dict[str, list]:
    """``axes``: dotted keys to a list of values or a range {start, stop, num}."""
    axes = {}
    for key, axis in _dotted(value, path, "dotted keys to lists or ranges").items():
        where = f"{path}.{key}"
        if compares(key):
            raise ScenarioError(f"{where}: {COMPARES}")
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
        if compares(key):
            raise ScenarioError(f"{where}: {COMPARES}")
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
    controllers: Any = spec("names of the base's controllers run at each point (null: all)",
                            default=None)
    axes: dict[str, list] = spec("the grid: the Cartesian product of the axes", factory=dict,
                                 convert=_axes)
    random: _Random = spec("uniform random samples", factory=_Random)
    seeds: list[int] = spec("values of the scenario's seed", factory=lambda: [0],
                            convert=_seeds)
    metric: str = spec("metric plotted in sweep.png", default="rmsd", convert=_metric)


def select_controllers(value: Any, names: tuple[str, ...]) -> tuple[str, ...]:
    """The ``controllers`` key of a sweep or study against the base's controller ``names``.

    Parameters
    ----------
    value : list of str or None
        The key as read (None: every controller of the base).
    names : tuple of str
        The base scenario's controllers.

    Returns
    -------
    tuple of str
        The chosen ones, in the base's order.

    Raises
    ------
    ScenarioError
        For a value that is not a non-empty list of names, a name not in the base, or one
        named twice.
    """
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
        override(with_fixed, key, copy.deepcopy(value))
    base_sc = from_dict(with_fixed, Path(base).parent)   # the base must be valid on its own
    if base_sc.variants:
        raise ScenarioError(f"base: {base} has variants; a sweep's base must not")
    controllers = select_controllers(file.controllers, tuple(c.name for c in base_sc.controllers))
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
    n = cores()
    if workers is None:
        return n
    if workers < 1:
        raise ScenarioError(f"--workers: {workers} must be at least 1")
    cap = WORKERS_PER_CORE * n
    if workers > cap:
        raise ScenarioError(f"--workers: {workers} is more than {WORKERS_PER_CORE} per core "
                            f"({cap} on {n} cores)")
    return workers


def cores() -> int:
    """The cores this process may run on (its affinity; every core elsewhere than Linux).

    Returns
    -------
    int
    """
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:                            # not Linux
        return os.cpu_count() or 1
