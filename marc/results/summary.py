"""The run summary as typed records: what ``summary.json`` holds, written and read here.

:func:`marc.runs.runner.run` builds a :class:`RunSummary` (a study with variants a
:class:`StudySummary`); :meth:`RunSummary.to_json` gives the JSON object written to
``summary.json``; :func:`read_summary` reads one back and checks it against the records
(with pydantic). The records are the one source: their JSON Schema (:func:`schema`, with
pydantic, each property described by its record's Attributes section) and the metric names
an ``expect`` may use (:data:`marc.analysis.expect.CONTROLLER_METRICS`) are generated from
them. The metrics are computed by :mod:`marc.analysis.metrics`; units are SI (rad, s, N m).
"""

from __future__ import annotations

import dataclasses
import errno
import inspect
import json
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Literal

from typing_extensions import NotRequired, TypedDict

from marc.results.mcap_file import RunFileError

__all__ = ["ControllerSummary", "FailedController", "RunSummary", "StudySummary", "from_json",
           "read_summary", "schema", "attribute_docs", "SummaryError"]

MAX_SUMMARY_BYTES = 64 << 20
"""Largest ``summary.json`` read [bytes] (64 MiB; a run's is about 1 kB a controller)."""



_RECORD = {"extra": "forbid"}
"""pydantic's config of every record (``__pydantic_config__``): a key marc does not write is
refused, and the schema says so."""


class Estimates(TypedDict):
    """Final estimates of an estimator.

    Attributes
    ----------
    J : float
        Inertia [kg m^2].
    D : float
        Viscous damping [N m s/rad].
    U : float
        Unbalance torque [N m].
    Fc : float
        Coulomb torque [N m] (with friction estimation only).
    """

    J: float
    D: float
    U: float
    Fc: NotRequired[float]


class EstimateErrors(TypedDict):
    """Relative errors of the final estimates against the plant's effective values (None
    where the true value is 0).

    Attributes
    ----------
    J, D, U, Fc : float or None
        (estimate - true) / true [-] (Fc with friction estimation only).
    """

    J: float | None
    D: float | None
    U: float | None
    Fc: NotRequired[float | None]


class StepResponseMetrics(TypedDict):
    """The response to a step reference (NaN where a metric is undefined: a response that
    never reaches 90 % has no rise time).

    Attributes
    ----------
    rise_time : float
        From 10 % to 90 % of the step [s].
    overshoot_percent : float
        Largest excursion beyond the final value, in % of the step [-].
    settling_time : float
        From the step until the response stays within 2 % of the step around the final
        value [s].
    steady_state_error : float
        Final value minus the mean of the last 10 % of the run [rad].
    """

    rise_time: float | None
    overshoot_percent: float | None
    settling_time: float | None
    steady_state_error: float | None


class SineResponseMetrics(TypedDict):
    """The tracking of a sine reference at its frequency, theta1 over theta_d, fitted over
    the second half of the run.

    Attributes
    ----------
    gain : float
        Amplitude ratio [-].
    phase_deg : float
        Phase of theta1 relative to theta_d [deg].
    """

    gain: float
    phase_deg: float


@dataclass
class ControllerSummary:
    """What one controller's run measured (see :mod:`marc.analysis.metrics` for each metric).

    Attributes
    ----------
    rmsd : float
        Root-mean-square tracking error theta_d - theta1 over the run [rad].
    settled_rmsd : float or None
        The same after the first period of the reference [rad] (None if the run is shorter).
    max_abs_error : float
        Largest |theta_d - theta1| at the ticks [rad].
    intersample_max_abs_error : float or None
        Largest |theta_d - theta1| over every physics substep [rad] (None if not recorded).
    reversal_peaks : list of float
        Largest |error| in the window after each velocity reversal [rad].
    reversal_peak : float or None
        Their mean [rad].
    reversal_share : float or None
        Share of the squared error inside the reversal windows [-].
    peak_ratio : float or None
        Largest error inside the windows over the largest outside [-].
    twist_rms, twist_max : float or None
        RMS and largest |theta2 - theta1| of the coupling [rad].
    coupling_torque_rms, coupling_torque_max : float or None
        RMS and largest |torque| through the coupling [N m].
    saturation_share : float
        Share of ticks at the torque limit [-].
    rls_update_share : float or None
        Share of estimator calls that updated the estimate (None without an estimator).
    kappa_min : float or None
        The PE threshold of eq. 8 the estimator used, an update needing kappa above it
        (None without an estimator, or a user's controller that does not say).
    recovery_time : float or None
        Time after a load change until J and U stay within 5 % [s].
    estimates : dict of str to float, or None
        Final J [kg m^2], D [N m s/rad], U [N m] (and Fc [N m]) of the estimator.
    estimate_error : dict of str to float or None, or None
        Their relative errors against the plant's effective values [-].
    wall_s : float
        Wall time of the loop [s].
    ticks : int
        Ticks of Tu that ran.
    step_response : StepResponseMetrics or None
        For a step reference: rise time, overshoot, settling time, steady-state error.
    sine_response : SineResponseMetrics or None
        For a sine reference: gain and phase of the tracking at its frequency.
    """

    __pydantic_config__ = _RECORD

    rmsd: float
    settled_rmsd: float | None
    max_abs_error: float
    intersample_max_abs_error: float | None
    reversal_peaks: list[float]
    reversal_peak: float | None
    reversal_share: float | None
    peak_ratio: float | None
    twist_rms: float | None
    twist_max: float | None
    coupling_torque_rms: float | None
    coupling_torque_max: float | None
    saturation_share: float
    rls_update_share: float | None
    kappa_min: float | None
    recovery_time: float | None
    estimates: Estimates | None
    estimate_error: EstimateErrors | None
    wall_s: float
    ticks: int
    step_response: StepResponseMetrics | None = None
    sine_response: SineResponseMetrics | None = None


@dataclass
class FailedController:
    """A controller whose run stopped (a divergence, a hook that raised, a plant error).

    Attributes
    ----------
    error : str
        One line naming the time, the tick or signal, and the cause.
    """

    __pydantic_config__ = _RECORD

    error: str


@dataclass
class RunSummary:
    """One scenario's run: the plant, the reference's facts and every controller's result.

    Attributes
    ----------
    scenario : str
        Scenario name.
    plant : str
        ``bench`` or ``ideal``.
    ticks : int
        Ticks of Tu per controller.
    wall_s : float
        Wall time of all controllers' loops [s].
    duration : float
        Simulated time per controller [s].
    seed : int
        The scenario's seed.
    plant_params : dict of str to float
        The plant's effective J, D, U, coulomb, breakaway at the end of the run.
    coupling_frequency_hz : float or None
        The coupling's mode [Hz] (None: rigid).
    settle_time : float
        Start of the settled window [s].
    baseline : str
        The controller the ratios are taken against.
    reversals : list of float
        Velocity reversal instants of the reference [s].
    controllers : dict of str to ControllerSummary or FailedController
        By name, in the scenario's order.
    torque_limit : float or None
        The plant's torque bound u_max [N m] (None in summaries written before it).
    """

    __pydantic_config__ = _RECORD

    scenario: str
    plant: Literal["bench", "ideal"]
    ticks: int
    wall_s: float
    duration: float
    seed: int
    plant_params: dict[str, float]
    coupling_frequency_hz: float | None
    settle_time: float
    baseline: str
    reversals: list[float]
    controllers: dict[str, ControllerSummary | FailedController]
    torque_limit: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``summary.json`` (keys in this record's order)."""
        return dataclasses.asdict(self)

    def runs(self) -> dict[str, "RunSummary"]:
        """``{"": self}``: the runs of this summary, as for a study (variant -> run)."""
        return {"": self}

    def failed(self) -> dict[str, str]:
        """Name -> error of the controllers whose run stopped."""
        return {n: c.error for n, c in self.controllers.items()
                if isinstance(c, FailedController)}

    def failure_note(self) -> str:
        """``"; NAME failed: ERROR (and N more)"`` for a message, or "" when none failed."""
        failed = list(self.failed().items())
        if not failed:
            return ""
        more = f" (and {len(failed) - 1} more)" if len(failed) > 1 else ""
        return f"; {failed[0][0]} failed: {failed[0][1]}{more}"


@dataclass
class StudySummary:
    """A scenario with variants: one :class:`RunSummary` per variant.

    Attributes
    ----------
    scenario : str
        Scenario name.
    variants : dict of str to RunSummary
        By variant name, in the scenario's order.
    sets : dict of str to dict
        Each variant's ``set``: dotted key -> value (empty in summaries written before it).
    """

    __pydantic_config__ = _RECORD

    scenario: str
    variants: dict[str, RunSummary]
    sets: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``summary.json``."""
        return dataclasses.asdict(self)

    def runs(self) -> dict[str, RunSummary]:
        """Variant name -> its run."""
        return self.variants


def _fill(data: Any, record: type) -> Any:
    """``data`` with the keys of ``record`` that it lacks as None (a summary written before
    they were added), when it is a mapping."""
    if not isinstance(data, dict):
        return data
    return {**{f.name: None for f in dataclasses.fields(record)}, **data}


def _validated(record: type, data: Any, where: str) -> Any:
    """``record`` built from ``data`` by pydantic, in its strict JSON mode (a number is not
    a string), or :class:`SummaryError` naming the first wrong key."""
    from pydantic import ValidationError
    try:
        return _adapter(record).validate_json(json.dumps(data), strict=True)
    except ValidationError as exc:
        e = exc.errors()[0]
        loc = ".".join(str(p) for p in (where, *e["loc"]) if p != "")
        got = "null" if e.get("input") is None else type(e.get("input")).__name__
        raise SummaryError(f"{loc or 'the top level'}: {e['msg'][:1].lower()}{e['msg'][1:]}, "
                           f"got {got}") from None


@cache
def _adapter(record: type) -> Any:
    """pydantic's validator of a record, built once."""
    from pydantic import TypeAdapter
    return TypeAdapter(record)


class SummaryError(ValueError):
    """A summary object that is not what marc writes; the message names the key."""


def _run(data: Any, where: str) -> RunSummary:
    if not isinstance(data, dict):
        return _validated(RunSummary, data, where)
    controllers = data.get("controllers")
    if not isinstance(controllers, dict):
        _validated(dict, controllers, f"{where}.controllers".lstrip("."))
    entries = {}
    for name, c in controllers.items():
        failed = isinstance(c, dict) and "error" in c
        record = FailedController if failed else ControllerSummary
        entries[name] = _validated(record, _fill(c, record),
                                   f"{where}.controllers.{name}".lstrip("."))
    fields = {**_fill(data, RunSummary), "controllers": {}}
    run = _validated(RunSummary, fields, where)
    return dataclasses.replace(run, controllers=entries)


def from_json(data: Any) -> RunSummary | StudySummary:
    """A summary read back from its JSON object, checked against the records.

    Parameters
    ----------
    data : dict
        A ``summary.json`` object; keys older summaries lack are None.

    Returns
    -------
    RunSummary or StudySummary

    Raises
    ------
    SummaryError
        Naming the first key whose value is not what marc writes.
    """
    if isinstance(data, dict) and "variants" in data:
        variants = data["variants"]
        if not isinstance(variants, dict):
            _validated(dict, variants, "variants")
        study = _validated(StudySummary, {**data, "variants": {}}, "")
        return dataclasses.replace(study, variants={
            n: _run(v, f"variants.{n}") for n, v in variants.items()})
    return _run(data, "")


def read_summary(path: str | Path) -> RunSummary | StudySummary:
    """Read and check a run's ``summary.json`` (as written by :func:`marc.runs.runner.run`).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    RunSummary or StudySummary
        The summary: one run's, or one per variant.

    Raises
    ------
    marc.results.mcap_file.RunFileError
        If it is empty, not UTF-8 JSON, or not what marc writes (the message names the key).
    OSError
        If it cannot be read.
    """
    from marc.system.files import FileRefused, read_regular
    path = Path(path)
    try:
        data = read_regular(path, MAX_SUMMARY_BYTES, " (a summary marc writes is far smaller)")
    except FileRefused as exc:
        if not os.path.lexists(path):
            raise FileNotFoundError(errno.ENOENT, "no such file", str(path)) from None
        raise RunFileError(str(exc)) from None
    if not data.strip():
        raise RunFileError(f"{path}: empty file, not a summary written by marc run")
    try:
        text = data.decode("utf-8")
        summary = json.loads(text)
    except UnicodeDecodeError as exc:
        raise RunFileError(f"{path}: byte {exc.start} is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        early = "; the file ends early" if exc.pos >= len(text.rstrip()) else ""
        raise RunFileError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno} column "
                           f"{exc.colno}{early})") from None
    except RecursionError:
        raise RunFileError(f"{path}: JSON nested deeper than Python can read (not a summary "
                           f"written by marc run)") from None
    try:
        return from_json(summary)
    except SummaryError as exc:
        raise RunFileError(f"{path}: {exc} (not a summary written by marc run)") from None


@cache
def schema() -> dict[str, Any]:
    """The JSON Schema of ``summary.json`` (draft 2020-12), generated from the records: each
    property described by its record's Attributes section.

    Returns
    -------
    dict
    """
    from pydantic import TypeAdapter
    out = TypeAdapter(RunSummary | StudySummary).json_schema()
    out["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    out["title"] = "marc summary.json"
    for name, definition in out.get("$defs", {}).items():
        doc = globals()[name].__doc__ or ""
        described = attribute_docs(doc)
        definition["description"] = doc.strip().split("\n\n")[0]
        for key, prop in definition.get("properties", {}).items():
            if key in described:
                prop["description"] = described[key]
    return out


def attribute_docs(doc: str) -> dict[str, str]:
    """Field -> description of a numpydoc ``Attributes`` section (``a, b : type`` gives both).

    Parameters
    ----------
    doc : str
        A docstring.

    Returns
    -------
    dict of str to str
    """
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, str] = {}
    try:
        i = lines.index("Attributes") + 2
    except ValueError:
        return out
    names: list[str] = []
    for line in lines[i:]:
        if line and not line[0].isspace():
            if set(line.strip()) == {"-"}:
                break
            names = [n.strip() for n in line.split(" : ")[0].split(",")]
            for n in names:
                out[n] = ""
        elif line.strip():
            for n in names:
                out[n] = (out[n] + " " + line.strip()).strip()
    return out
