"""Sweep points: a point's scenario, its identity, and what a failed point says."""


from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

import mujoco
import numpy as np

from marc import _version
from marc._version import __version__
from marc.config import Scenario, ScenarioError, from_dict, override
from marc.sim.description import describe_plant
from marc.sim.plant import PlantError, model_path

__all__ = ["Point", "Sweep", "SweepExecutorError", "point_identity", "failure_text", "COLUMNS",
           "METRICS", "MAX_POINTS", "DASK_CONNECT_TIMEOUT", "WORKERS_PER_CORE"]



METRICS = ("rmsd", "max_abs_error", "intersample_max_abs_error", "reversal_peak",
           "J_estimate", "D_estimate", "U_estimate", "Fc_estimate", "settled_rmsd", "wall_s")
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
    explicit : tuple of dict
        Points given value by value instead of by axes (a study's design): each maps its
        table columns to values, ``seed`` among them; empty for a grid sweep.
    labels : tuple of str
        Columns of ``explicit`` that label a point (``sample``, ``design``) and are not
        scenario keys: in the table and the identity, not applied to the scenario.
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
    explicit: tuple[dict[str, Any], ...] = field(default=(), repr=False, compare=False)
    labels: tuple[str, ...] = ()
    _points: list[Point] = field(default_factory=list, init=False, repr=False, compare=False)

    @property
    def axis_names(self) -> list[str]:
        """Grid and random axis keys (or the explicit points' columns), in table order."""
        if self.explicit:
            return [k for k in self.explicit[0] if k != "seed"]
        return [k for k, _ in self.axes] + [k for k, _, _ in self.random_ranges]

    @property
    def size(self) -> int:
        """Number of points: grid x random samples x seeds (or the explicit points)."""
        if self.explicit:
            return len(self.explicit)
        return math.prod(len(v) for _, v in self.axes) * self.samples * len(self.seeds)

    def points(self) -> list[Point]:
        """Every point, resolved: grid x random samples x seeds, in a fixed order.

        Computed once per sweep and kept.

        Returns
        -------
        list of Point
        """
        if not self._points:
            self._points.extend(self._resolve())
        return list(self._points)

    def _resolve(self) -> Iterator[Point]:
        if self.explicit:
            yield from (self._point(dict(values)) for values in self.explicit)
            return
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
                if key in self.labels:
                    continue
                override(data, str(key), copy.deepcopy(value))
            if isinstance(data.get("controllers"), list):
                # only the chosen controllers are built and run; the base's expectations
                # name the others and belong to the base
                data["controllers"] = [c for c in data["controllers"]
                                       if isinstance(c, dict) and c.get("name") in self.controllers]
            data.pop("expect", None)
            scenario = from_dict(data, Path(self.base).parent)
            describe_plant(scenario.plant, scenario.timing.Tu)    # its physics, checked too
        except Exception as exc:                      # noqa: BLE001 - the point fails, not the sweep
            return Point(point_identity(values, self.controllers, data), values,
                         self.controllers, None, failure_text(exc))
        return Point(point_identity(values, self.controllers, scenario), values,
                     self.controllers, scenario)


@functools.cache
def _code_hash() -> str:
    """SHA-256 of marc's own source and model files, so that an edited checkout (the version
    unchanged) or an edited bench.xml does not reuse results."""
    root = Path(_version.__file__).parent
    models = model_path("bench.xml").parent
    files = sorted(root.rglob("*.py")) + sorted(models.glob("*.xml"))
    digest = hashlib.sha256()
    for f in files:
        name = f.relative_to(root if f.is_relative_to(root) else models)
        digest.update(str(name).encode() + b"\0" + f.read_bytes())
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
