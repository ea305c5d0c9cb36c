"""The run summary as typed records: what ``summary.json`` holds, written and read here.

:func:`marc.runner.run` builds a :class:`RunSummary` (a study with variants a
:class:`StudySummary`); :meth:`RunSummary.to_json` gives the JSON object written to
``summary.json`` and :func:`from_json` reads one back. The file is described by the JSON
Schema ``summary.schema.json`` beside this module (:func:`schema`), against which the
test suite validates every summary it writes. The metrics are defined in
:mod:`marc.metrics`; units are SI (rad, s, N m).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

__all__ = ["ControllerSummary", "FailedController", "RunSummary", "StudySummary", "from_json",
           "schema", "SCHEMA_PATH"]

SCHEMA_PATH = Path(__file__).with_name("summary.schema.json")
"""The JSON Schema of ``summary.json``."""


@dataclass
class ControllerSummary:
    """What one controller's run measured (see :mod:`marc.metrics` for each metric).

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
    """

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
    estimates: dict[str, float] | None
    estimate_error: dict[str, float | None] | None
    wall_s: float
    ticks: int


@dataclass
class FailedController:
    """A controller whose run stopped (a divergence, a hook that raised, a plant error).

    Attributes
    ----------
    error : str
        One line naming the time, the tick or signal, and the cause.
    """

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
    """

    scenario: str
    plant: str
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

    scenario: str
    variants: dict[str, RunSummary]
    sets: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``summary.json``."""
        return dataclasses.asdict(self)

    def runs(self) -> dict[str, RunSummary]:
        """Variant name -> its run."""
        return self.variants


def _controller(data: dict[str, Any]) -> ControllerSummary | FailedController:
    if "error" in data:
        return FailedController(error=data["error"])
    names = [f.name for f in dataclasses.fields(ControllerSummary)]
    return ControllerSummary(**{n: data.get(n) for n in names})


def _run(data: dict[str, Any]) -> RunSummary:
    names = [f.name for f in dataclasses.fields(RunSummary)]
    fields = {n: data.get(n) for n in names}
    fields["controllers"] = {name: _controller(c) for name, c in data["controllers"].items()}
    return RunSummary(**fields)


def from_json(data: dict[str, Any]) -> RunSummary | StudySummary:
    """A summary read back from its JSON object (as :func:`marc.log.read_summary` checks it).

    Parameters
    ----------
    data : dict
        A ``summary.json`` object; keys older summaries lack are None.

    Returns
    -------
    RunSummary or StudySummary
    """
    if "variants" in data:
        return StudySummary(scenario=data["scenario"],
                            variants={n: _run(v) for n, v in data["variants"].items()},
                            sets=data.get("sets") or {})
    return _run(data)


@cache
def schema() -> dict[str, Any]:
    """The JSON Schema of ``summary.json`` (draft 2020-12)."""
    return json.loads(SCHEMA_PATH.read_text())
