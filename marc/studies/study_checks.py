"""Checks of a study file beyond its fields: a key both set and varied, a range whose ends
the scenario refuses, and marc's own output given where a study file is expected. Each
refusal is one :class:`~marc.config.ScenarioError` line naming the field, the value and what
was expected."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from marc.analysis.expect import _metric_missing
from marc.config import ScenarioError, from_dict, override
from marc.runs.folders import RUN_MARKER, STUDY_FILES, SWEEP_FILES
from marc.sim.description import PlantError, describe_plant
from marc.sim.trajectory import make_reference
from marc.studies.distributions import Choice, Dist

__all__ = ["plain", "built", "check_keys", "check_overlap", "refuse_output", "check_claim_metrics"]


def plain(v: Any) -> Any:
    """A table cell ``v`` as a plain Python value (JSON, the journal, the identity)."""
    return v.item() if isinstance(v, np.generic) else v


def _ends(dist: Dist, values: pd.Series) -> list[tuple[str, Any]]:
    """The values of a key to try the scenario at: each choice, or the range's ends (its
    lowest and highest samples if it has none), then its middle sample and one that is not
    a whole number (a continuous distribution on an integer key). The ends come
    first, so a range that crosses what the key can take is named at its end whatever the
    draw (the middle sample of uniform [-1, 1] may be either side of 0)."""
    middle = [("its middle sample", plain(values.iloc[len(values) // 2]))]
    if isinstance(dist, Choice):
        return [("its choice", plain(v)) for v in dist.support] + middle
    fraction = values[(values % 1) != 0]               # Sobol' points are dyadic: the ends
    if len(fraction):                                  # and middle of [10, 40] are whole,
        middle.append(("a sample that is not whole",   # which an integer key takes
                       plain(fraction.iloc[0])))
    low, high = dist.support
    if not (math.isfinite(low) and math.isfinite(high)):
        return [("its lowest sample", plain(values.min())),
                ("its highest sample", plain(values.max()))] + middle
    return [("the range's low end", low), ("the range's high end", high)] + middle


def built(data: dict, where: Path) -> None:
    """Load a scenario and build what ``marc run`` builds before its first tick: the plant's
    description (its physics' stability checks) and the reference (a CSV table read)."""
    sc = from_dict(data, where)
    try:
        describe_plant(sc.plant, sc.timing.Tu)
    except PlantError as exc:
        raise ScenarioError(str(exc)) from None
    try:
        make_reference(sc.trajectory)
    except ValueError as exc:
        raise ScenarioError(f"trajectory: {exc}") from None


def check_keys(base_data: dict, fixed: dict, vary: dict[str, Dist], design: pd.DataFrame,
               where: Path) -> None:
    """Check that each varied key exists in the scenario and takes its whole range: set
    alone to its middle sample, to each end of its range (its lowest and highest samples if
    unbounded) or to each of its choices, the scenario loads and its plant's description
    and reference build (what ``marc run`` refuses before its first tick).

    Parameters
    ----------
    base_data : dict
        The base scenario as read.
    fixed : dict
        The study's ``set``: dotted keys to values.
    vary : dict of str to Dist
        The study's ``vary``.
    design : pandas.DataFrame
        The points, a column per key.
    where : Path
        The base scenario's folder (its relative paths).

    Raises
    ------
    ScenarioError
        ``vary.KEY: ...`` naming the value the scenario refuses and where in the range it
        is, or a sample that is not finite.
    """
    for key, dist in vary.items():
        values = design[key]
        bad = values[~np.isfinite(values)] if values.dtype.kind == "f" else values[:0]
        if len(bad):
            raise ScenarioError(f"vary.{key}: sample {plain(design['sample'][bad.index[0]])} "
                                f"is {plain(bad.iloc[0])!r} (the distribution overflows); "
                                f"expected finite values: narrow the distribution")
        for which, value in _ends(dist, values):
            data = copy.deepcopy(base_data)
            for k, v in fixed.items():
                override(data, k, copy.deepcopy(v))
            try:
                override(data, key, value)
                built(data, where)
            except ScenarioError as exc:
                text = str(exc)
                text = text[len(key) + 2:] if text.startswith(f"{key}: ") else text
                tail = "" if which == "its middle sample" else (
                    f" (at {which}, {value!r}; expected a distribution whose every value the "
                    f"key can take)")
                raise ScenarioError(f"vary.{key}: {text}{tail}") from None


def check_overlap(fixed_keys: dict[str, Any], vary: dict[str, Dist]) -> None:
    """Refuse a key both set and varied: one would silently undo the other.

    Parameters
    ----------
    fixed_keys : dict
        The study's ``set``: dotted keys to values (a mapping value may set the key inside).
    vary : dict of str to Dist
        The study's ``vary``.

    Raises
    ------
    ScenarioError
        ``set.KEY: sets KEY, which vary.KEY varies; ...``.
    """
    for key in vary:
        for fixed, value in fixed_keys.items():
            inner = key.removeprefix(f"{fixed}.").split(".") if key.startswith(
                f"{fixed}.") else None
            while inner and isinstance(value, dict) and inner[0] in value:
                value, inner = value[inner[0]], inner[1:]
            if fixed == key or fixed.startswith(f"{key}.") or inner == []:
                raise ScenarioError(f"set.{fixed}: sets {key}, which vary.{key} varies; "
                                    f"expected each key in set or in vary, not both")


def refuse_output(path: Path) -> None:
    """Refuse what marc wrote (a study, sweep or run folder, a study's table or journal)
    given where a study file is expected, saying what it is.

    Parameters
    ----------
    path : Path
        What was given as the study file.

    Raises
    ------
    ScenarioError
        ``PATH: is a study folder ..., not a study file; expected a study YAML file ...``.
    """
    expected = "expected a study YAML file such as studies/table3.yaml"
    if not path.exists():
        return                                        # said by the reader: no such file
    if path.is_dir():
        names = {p.name for p in path.iterdir()}
        if "study.csv" in names:
            raise ScenarioError(f"{path}: is a study folder (marc study's output), not a study "
                                f"file; {expected} (to rebuild this folder's report: marc "
                                f"study STUDY.yaml --out {path} --report)")
        what = ("a sweep folder (marc sweep's output)" if names & SWEEP_FILES else
                "a run folder (marc run's output)" if names & {RUN_MARKER, "summary.json"}
                else None)
        if what:
            raise ScenarioError(f"{path}: is {what}, not a study file; {expected}")
        return
    kinds = {".csv": "a table", ".parquet": "a table", ".jsonl": "a journal",
             ".png": "a figure", ".svg": "a figure", ".md": "a report", ".json": "a report"}
    if path.name in STUDY_FILES | SWEEP_FILES:
        raise ScenarioError(f"{path}: is {kinds.get(path.suffix, 'a file')} marc study or "
                            f"marc sweep writes, not a study file; {expected}")
    if path.suffix in (".csv", ".jsonl", ".parquet"):
        raise ScenarioError(f"{path}: is {kinds[path.suffix]} ({path.suffix}), not a study "
                            f"file; {expected}")


def check_claim_metrics(claims: dict[str, tuple], base: Any) -> None:
    """Refuse a claim on an estimate its controller never produces (a controller without an
    estimator, or Fc without friction), or on a settled metric of runs that end within the
    reference's first period, as ``marc run`` refuses such an expectation.

    Parameters
    ----------
    claims : dict
        Field name (``expect``, ``accept``) -> its claims (each with ``terms()``).
    base : Scenario
        The study's base scenario with its ``set`` applied.

    Raises
    ------
    ScenarioError
        ``expect[0].metric: PID.J_estimate needs an adaptive controller (it has no
        estimator)``.
    """
    configs = {c.name: c for c in base.controllers}
    period = base.trajectory.period
    for field_name, items in claims.items():
        for i, claim in enumerate(items):
            for name, metric in claim.terms():
                if metric.startswith("settled_") and period is not None and \
                        base.duration <= period:
                    raise ScenarioError(f"{field_name}[{i}].metric: {name}.{metric} is measured "
                                        f"after the reference's first period ({period:g} s), "
                                        f"and duration {base.duration:g} s leaves nothing "
                                        f"after it; expected a longer duration in set")
                if not metric.endswith("_estimate"):
                    continue
                # a kind: python class is loaded only when a run is built: assume its hook
                why = _metric_missing(base, configs[name],
                                      f"estimates.{metric.removesuffix('_estimate')}",
                                      lambda cfg: True)
                if why:
                    raise ScenarioError(f"{field_name}[{i}].metric: {name}.{metric} {why}; "
                                        f"expected a metric the controller produces")
