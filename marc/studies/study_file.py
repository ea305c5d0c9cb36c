"""An uncertainty study file (``marc study``): read, validated and resolved into its design.

A study file (YAML)::

    name: table3
    base: ../scenarios/paper_hardware.yaml   # relative to the study file
    set: {duration: 4.0}                      # fixed overrides of the base
    controllers: [PID, I, I-adaptive]         # subset of the base's (default: all)
    baseline: PID                             # ratios are taken to it (default: the base's)
    metrics: [rmsd, reversal_peak]            # reported (the table has every column)
    vary:                                     # distributions over any scenario keys
      plant.J: {uniform: [60e-4, 90e-4]}
      plant.coulomb: {truncated_normal: [0.075, 0.01, 0.05, 0.1]}
      plant.actuator.cogging.periods_per_rev: {choice: [0, 24, 36]}
    samples: 64                               # a power of two for sobol
    sampler: sobol                            # sobol | lhs | random | morris
    seed: 0
    indices: false                            # true: Saltelli's design, Sobol' indices
    inert_check: true                         # 2 D + 1 probe points for the inert-key check
    expect:
      - {metric: I-adaptive.rmsd / I.rmsd, max: 1.0, probability: 0.9,
         why: "adaptive MARC beats MARC on 90 % of the plausible hardware"}
    accept:                                   # optional: keep the samples that meet these
      - {metric: PID.rmsd, min: 0.0192, max: 0.0260, why: "Table 3 within 15 %"}

The distributions are those of :mod:`marc.studies.distributions` (their YAML form). The
file is validated whole at load, before anything runs, like a scenario and a sweep: unknown
keys, wrong types, a distribution with ``low >= high`` or a negative ``std``, a ``vary``
key that is not a scenario key, a sample count that is not a power of two for Sobol' points,
fewer samples than SALib needs for the indices, a probability outside [0, 1]; each error is
one line naming the field, its value and what was expected.

The design: with ``sampler: morris``, Morris's ``samples`` trajectories of ``levels`` levels
(``design = morris``, one noise seed) for screening; else ``samples`` draws (``design =
draw``, each with its own noise seed, :func:`~marc.studies.sampling.noise_seeds`), or with
``indices`` Saltelli's ``samples * (D + 2)`` rows (``design = saltelli``, one noise seed for
all: common random numbers, so the indices see the keys alone). With ``inert_check`` (and a
draw design), 2 D + 1 probe points (``design = probe``): every key at its median and each
key alone at its 5 % and 95 % quantiles, with one noise seed, for
:func:`~marc.studies.statistics.inert_keys`. With ``accept``, the report adds the spread
over the samples that meet every condition (rejection sampling of a posterior: the prior is
``vary``, the data the conditions). Each point runs through the sweep machinery
(:class:`marc.sweep.Sweep`, explicit points), so a study is resumable, every point has its
identity and a failed point is kept as rows.
"""

from __future__ import annotations

import copy
import functools
import numbers
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from marc.config import ScenarioError, check_name, from_dict, override
from marc.config.checks import METRIC_TERM
from marc.studies.distributions import Dist, from_spec
from marc.studies.sampling import MAX_MORRIS_LEVELS, METHODS, draw, morris, noise_seeds, saltelli
from marc.studies.sensitivity import MIN_BASE_SAMPLES
from marc.studies.statistics import check_probability
from marc.studies.study_checks import (built, check_claim_metrics, check_keys, check_overlap,
    plain as _plain, refuse_output)
from marc.sweep import METRICS, MAX_POINTS, Sweep
from marc.sweep.spec import COMPARES, compares, select_controllers
from marc.typed import build, describe, mapping, read_yaml_mapping, spec

__all__ = ["Claim", "Study", "load_study", "STUDY_METRICS", "PROBE_QUANTILES"]

STUDY_METRICS = tuple(m for m in METRICS if m != "wall_s")
"""The metrics a study reports and its claims may name: the sweep table's numeric columns."""

PROBE_QUANTILES = (0.05, 0.5, 0.95)
"""Quantiles of each key at the inert-key check's probe points (the middle one: the base)."""


def _dotted(value: Any, path: str, of: str) -> dict:
    return mapping(value, path, lambda k: isinstance(k, str) and bool(k.strip()),
                   "a dotted key", of)


def _base(value: Any, path: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError(f"{path}: {describe(value)} is not a non-empty string (the base "
                            f"scenario file, relative to the study file)")
    return value


def _vary(value: Any, path: str) -> dict[str, Dist]:
    """``vary``: dotted keys to distributions (:func:`marc.studies.distributions.from_spec`)."""
    keys = _dotted(value, path, "dotted keys to distributions")
    if not keys:
        raise ScenarioError(f"{path}: {describe(value)} is empty; expected at least one key "
                            f"with a distribution")
    dists = {}
    for key, form in keys.items():
        if key in ("seed", "sample", "design"):
            raise ScenarioError(f"{path}.{key}: is not a key a study may vary (each sample "
                                f"has its own noise seed); expected a scenario key")
        if compares(key):
            raise ScenarioError(f"{path}.{key}: {COMPARES}")
        try:
            dists[key] = from_spec(form, f"{path}.{key}")
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
    return dists


def _count(value: Any, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ScenarioError(f"{path}: {describe(value)} is not a positive integer; expected "
                            f"the number of samples")
    return int(value)


def _levels(value: Any, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ScenarioError(f"{path}: {describe(value)} is not a positive integer; expected "
                            f"an even number of grid levels of morris (typically 4 to 10)")
    return int(value)


def _seed(value: Any, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 0:
        raise ScenarioError(f"{path}: {describe(value)} is not a non-negative integer")
    return int(value)


SAMPLERS = (*METHODS, "morris")
"""The study file's samplers: the draws of :func:`marc.studies.sampling.draw` and Morris's
screening design."""


def _sampler(value: Any, path: str) -> str:
    if value not in SAMPLERS:
        raise ScenarioError(f"{path}: {describe(value)} is not a sampler; expected one of "
                            f"{', '.join(SAMPLERS)}")
    return value


def _metrics(value: Any, path: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise ScenarioError(f"{path}: {describe(value)} is not a non-empty list of metrics "
                            f"(expected some of {', '.join(STUDY_METRICS)})")
    for m in value:
        if m not in STUDY_METRICS:
            raise ScenarioError(f"{path}: {describe(m)} is not a metric of the table "
                                f"(expected one of {', '.join(STUDY_METRICS)})")
    return tuple(dict.fromkeys(value))


def _probability(value: Any, path: str) -> float | None:
    if value is None:
        return None
    try:
        return check_probability(value, path)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


@dataclass(frozen=True)
class Claim:
    """A claim of a study: a bound on a metric or a ratio, and how often it must hold.

    ``metric`` is ``CONTROLLER.METRIC`` or ``A.METRIC / B.METRIC`` with a metric of
    :data:`STUDY_METRICS`; the claim holds in a sample when the value is within ``min`` and
    ``max``. A failed row counts as the claim not holding.
    """

    metric: str = spec("CONTROLLER.METRIC or A.METRIC / B.METRIC (METRIC a column of the "
                       "table: rmsd, reversal_peak, ...)")
    min: float | None = spec("lower bound (inclusive)", default=None)
    max: float | None = spec("upper bound (inclusive)", default=None)
    probability: float | None = spec("least share of the samples in which the claim holds "
                                     "(null: only report the share; expect only, not "
                                     "accept)", default=None,
                                     convert=_probability)
    why: str = spec("where the claim comes from", default="")

    def terms(self) -> list[tuple[str, str]]:
        """The (controller, metric) of each term: one, or two for a ratio."""
        return [METRIC_TERM.match(t).groups() for t in self.metric.split("/")]


def _claims(value: Any, path: str, condition: bool = False) -> tuple[Claim, ...]:
    if value is None:
        return ()
    if not isinstance(value, list):
        raise ScenarioError(f"{path}: {describe(value)} is not a list of claims")
    claims = []
    for i, item in enumerate(value):
        where = f"{path}[{i}]"
        c = build(Claim, item, where)
        terms = c.metric.split("/")
        if len(terms) > 2 or not all(METRIC_TERM.match(t) for t in terms):
            raise ScenarioError(f"{where}.metric: {describe(c.metric)} is not "
                                f"CONTROLLER.METRIC or A.METRIC / B.METRIC")
        for _, metric in c.terms():
            if metric not in STUDY_METRICS:
                raise ScenarioError(f"{where}.metric: {describe(metric)} is not a metric of "
                                    f"the table (expected one of {', '.join(STUDY_METRICS)})")
        if c.min is None and c.max is None:
            raise ScenarioError(f"{where}: needs min or max")
        if c.min is not None and c.max is not None and c.min > c.max:
            raise ScenarioError(f"{where}.max: {c.max!r} is below min ({c.min!r}), so the "
                                f"claim can never hold; expected min <= max")
        if condition and c.probability is not None:
            raise ScenarioError(f"{where}.probability: {c.probability!r} on a condition; "
                                f"expected none (a condition holds or not in each sample)")
        claims.append(c)
    return tuple(claims)


@dataclass(frozen=True, kw_only=True)
class _StudyFile:
    """A study file as written (its format is in the module docstring)."""

    name: str = spec("the study's name (default output folder runs/<name>/)",
                     convert=check_name)
    description: str = spec("what the study shows", default="")
    base: str = spec("the base scenario file, relative to the study file", convert=_base)
    set: dict[str, Any] = spec("overrides of the base at every sample", factory=dict,
                               convert=functools.partial(_dotted, of="dotted keys to values"))
    controllers: Any = spec("names of the base's controllers run at each sample (null: all)",
                            default=None)
    baseline: str | None = spec("the controller the ratios are taken to (null: the base's "
                                "baseline)", default=None)
    metrics: tuple[str, ...] = spec("metrics reported, each with its ratio to the baseline",
                                    factory=lambda: ("rmsd",), convert=_metrics)
    vary: dict[str, Dist] = spec("dotted scenario keys to distributions: uniform, "
                                 "log_uniform, normal, truncated_normal, choice",
                                 convert=_vary)
    samples: int = spec("number of samples (base samples N of Saltelli's design with "
                        "indices, trajectories r of morris); a power of two for sobol",
                        convert=_count)
    sampler: str = spec("sobol, lhs, random, or morris (screening: r (D + 1) points, "
                        "Morris's mu_star and sigma of each ratio)", default="sobol",
                        convert=_sampler)
    levels: int = spec("grid levels p of morris, even", default=4, convert=_levels)
    seed: int = spec("seed of the design and of the noise seeds", default=0, convert=_seed)
    indices: bool = spec("Sobol' indices of the ratios (Saltelli's design of samples * "
                         "(D + 2) rows)", default=False)
    inert_check: bool = spec("probe points (2 D + 1) that find keys moving no metric",
                             default=True)
    expect: tuple[Claim, ...] = spec("claims, each with the share of samples it must hold "
                                     "in", factory=tuple, convert=_claims)
    accept: tuple[Claim, ...] = spec("conditions a sample must meet to be kept (rejection "
                                     "on measured numbers): the report adds the spread over "
                                     "the accepted samples, a posterior", factory=tuple,
                                     convert=functools.partial(_claims, condition=True))


@dataclass(frozen=True)
class Study:
    """A validated study: its design and the sweep that runs it.

    Attributes
    ----------
    name, description : str
    path : Path
        The study file.
    dists : dict of str to Dist
        The distribution of each key, in file order.
    design : pandas.DataFrame
        One row per point: ``sample``, ``design`` (draw, saltelli or probe), each key's
        value and ``seed`` (the run's noise seed).
    problem : dict or None
        SALib's problem of Saltelli's or Morris's design, else None.
    unit : numpy.ndarray or None
        Morris's points in the unit hypercube (the X of its analysis), else None.
    sweep : Sweep
        The explicit points, run by :func:`marc.sweep.run_sweep`.
    controllers : tuple of str
    baseline : str
    metrics : tuple of str
    claims : tuple of Claim
    base_scenario : Scenario
        The base with ``set`` applied (for the inert-key reasons).
    file : _StudyFile
        The file as read.
    """

    name: str
    description: str
    path: Path
    dists: dict[str, Dist]
    design: pd.DataFrame = field(repr=False)
    problem: dict | None
    unit: Any = field(repr=False)
    sweep: Sweep = field(repr=False)
    controllers: tuple[str, ...]
    baseline: str
    metrics: tuple[str, ...]
    claims: tuple[Claim, ...]
    base_scenario: Any = field(repr=False)
    file: Any = field(repr=False)

    @property
    def kind(self) -> str:
        """The design the statistics are over: ``saltelli``, ``morris`` or ``draw``."""
        if self.file.indices:
            return "saltelli"
        return "morris" if self.file.sampler == "morris" else "draw"

    @property
    def keys(self) -> list[str]:
        """The varied keys, in file order."""
        return list(self.dists)


def _check_counts(file: _StudyFile) -> None:
    """The sample count against the sampler and the indices (one line naming ``samples``)."""
    n = file.samples
    if file.indices and file.sampler != "sobol":
        raise ScenarioError(f"sampler: {file.sampler} with indices: true, whose Saltelli design "
                            f"is drawn from Sobol' points; expected sampler: sobol, or no "
                            f"indices" + (" (morris screens by itself)"
                                          if file.sampler == "morris" else ""))
    sobol = file.sampler == "sobol" or file.indices
    if n > MAX_POINTS:                                # before the nearest powers: both over
        raise ScenarioError(f"samples: {n} is more than the {MAX_POINTS} points a study may "
                            f"have")
    if sobol and n & (n - 1):
        lower = 1 << (n.bit_length() - 1)
        raise ScenarioError(f"samples: {n} is not a power of two; expected a power of two "
                            f"for Sobol' points (nearest: {lower} or {2 * lower})")
    if file.indices and n < MIN_BASE_SAMPLES:
        raise ScenarioError(f"samples: {n} base samples are fewer than SALib needs for the "
                            f"indices asked; expected at least {MIN_BASE_SAMPLES} (indices: "
                            f"true)")
    if file.sampler == "morris" and file.levels > MAX_MORRIS_LEVELS:
        raise ScenarioError(f"levels: {file.levels} is more than {MAX_MORRIS_LEVELS}; "
                            f"expected an even number of grid levels of morris, at most "
                            f"{MAX_MORRIS_LEVELS} (typically 4 to 10)")
    if file.sampler == "morris" and not file.indices:
        if n < 2:
            raise ScenarioError(f"samples: {n} trajectories; expected at least 2 for morris")
        if file.levels % 2:
            raise ScenarioError(f"levels: {file.levels} is odd; expected an even number of "
                                f"grid levels for morris (typically 4 to 10)")
    rows = (n * (len(file.vary) + 2) if file.indices else
            n * (len(file.vary) + 1) if file.sampler == "morris" else n)
    if rows > MAX_POINTS:
        raise ScenarioError(f"samples: {n} make {rows} points, more than the {MAX_POINTS} a "
                            f"study may have")


def _design(file: _StudyFile) -> tuple[pd.DataFrame, dict | None, Any]:
    """The points' table (sample, design, keys, seed), and SALib's problem and Morris's unit
    points if any."""
    dists = file.vary
    unit = None
    if file.indices or file.sampler == "morris":
        d = (saltelli(dists, file.samples, file.seed) if file.indices else
             morris(dists, file.samples, file.levels, file.seed))
        kind = "saltelli" if file.indices else "morris"
        table, problem = d.samples.assign(design=kind), d.problem
        unit = None if file.indices else d.unit
        table["seed"] = int(noise_seeds(file.seed, 1)[0])
    else:
        table, problem = draw(dists, file.samples, file.sampler, file.seed), None
        table = table.assign(design="draw", seed=noise_seeds(file.seed, len(table)))
    parts = [table]
    if file.inert_check and problem is None:
        lo, mid, hi = PROBE_QUANTILES
        rows = [{k: mid for k in dists}]
        for k in dists:
            rows += [{**rows[0], k: lo}, {**rows[0], k: hi}]
        unit = pd.DataFrame(rows)
        probes = pd.DataFrame({k: dist.ppf(unit[k].to_numpy()) for k, dist in dists.items()})
        probes.insert(0, "sample", np.arange(len(table), len(table) + len(probes)))
        parts.append(probes.assign(design="probe", seed=int(noise_seeds(file.seed, 1)[0])))
    out = pd.concat(parts, ignore_index=True)
    return out[["sample", "design", *dists, "seed"]], problem, unit


def _in_set(text: str, fixed: dict[str, Any]) -> str:
    """A scenario's refusal ``text`` with ``set.`` before its path when the study's ``set``
    gave the value it names (as ``vary.`` is put before a varied key's)."""
    where = text.split(": ", 1)[0]
    for key, value in fixed.items():
        if where != key and not where.startswith((f"{key}.", f"{key}[")):
            continue
        for part in where[len(key):].lstrip(".").split("."):
            if not part or "[" in part:
                break                                 # into a list: the set gave it whole
            if not (isinstance(value, dict) and part in value):
                return text                           # the base's value, not the set's
            value = value[part]
        return f"set.{text}"
    return text


def load_study(path: str | Path) -> Study:
    """Read and validate a study file, its base scenario and its design.

    Parameters
    ----------
    path : str or Path
        The study YAML file.

    Returns
    -------
    Study

    Raises
    ------
    ScenarioError
        One line naming the field, the value and what was expected.
    """
    path = Path(path)
    refuse_output(path)
    file = build(_StudyFile, read_yaml_mapping(path))
    _check_counts(file)
    base = (path.parent / file.base).resolve()
    base_data = read_yaml_mapping(base)
    if "base" in base_data:                           # a scenario has no base
        what = "study" if "vary" in base_data else "sweep"
        raise ScenarioError(f"base: {base} is a {what} file, not a scenario; expected a "
                            f"scenario YAML file such as scenarios/pid_ideal.yaml")
    with_fixed = copy.deepcopy(base_data)
    for key, value in file.set.items():
        override(with_fixed, key, copy.deepcopy(value))
    try:
        base_sc = from_dict(with_fixed, base.parent)
        built(with_fixed, base.parent)                # the plant and reference marc run builds
    except ScenarioError as exc:
        raise ScenarioError(_in_set(str(exc), file.set)) from None
    if base_sc.variants:
        raise ScenarioError(f"base: {base} has variants; a study's base must not")
    controllers = select_controllers(file.controllers, tuple(c.name for c in base_sc.controllers))
    baseline = file.baseline if file.baseline is not None else base_sc.baseline_name
    if baseline not in controllers:
        raise ScenarioError(f"baseline: {describe(baseline)} is not among the controllers "
                            f"run ({', '.join(controllers)})")
    for field_name in ("expect", "accept"):
        for i, claim in enumerate(getattr(file, field_name)):
            for name, _ in claim.terms():
                if name not in controllers:
                    raise ScenarioError(f"{field_name}[{i}].metric: controller {name!r} is "
                                        f"not among the controllers run "
                                        f"({', '.join(controllers)})")
    check_claim_metrics({"expect": file.expect, "accept": file.accept}, base_sc)
    check_overlap(file.set, file.vary)
    design, problem, unit = _design(file)
    check_keys(base_data, file.set, file.vary, design, base.parent)
    explicit = tuple({c: _plain(v) for c, v in row.items()}
                     for row in design.to_dict(orient="records"))
    sweep = Sweep(name=file.name, base=base, fixed=file.set, axes=[], random_ranges=[],
                  samples=1, random_seed=file.seed, seeds=[], controllers=controllers,
                  metric=file.metrics[0], base_data=base_data, explicit=explicit,
                  labels=("sample", "design"))
    return Study(name=file.name, description=file.description, path=path, dists=file.vary,
                 design=design, problem=problem, unit=unit, sweep=sweep, controllers=controllers,
                 baseline=baseline, metrics=file.metrics, claims=file.expect,
                 base_scenario=base_sc, file=file)
