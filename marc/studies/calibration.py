"""Calibrate a bench scenario to the paper's Table 3 (a calibration, not a prediction).

The paper gives five numbers for its hardware (Table 3): the PID's RMSD, 0.0226 rad, and the
RMSD of I, II, I-adaptive and II-adaptive relative to it, 0.717, 0.708, 0.473, 0.469. It
does not give the true inertia, unbalance and friction of its bench, nor the timing of its
S-curve. This module fits at most five such free parameters of a scenario (by default the
four of :data:`FREE`) to the five numbers with :func:`scipy.optimize.least_squares` (trust
region on the logarithms of the parameters, each number's residual divided by its
tolerance), then reports the fit, the sensitivity of every number to every parameter
(d ln number / d ln parameter, central differences) and what the five numbers cannot
identify (the singular values of the scaled sensitivity matrix).

Usage::

    marc calibrate scenarios/paper_hardware.yaml [--out DIR] [--evaluations N]

It prints the result and writes ``DIR/calibration.json`` (default ``runs/calibration/``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from marc.config import Scenario, ScenarioError, load
from marc.runs.build import build_run
from marc.runs.runner import run
from marc.sim.description import PlantError

__all__ = ["Parameter", "TABLE3", "FREE", "table3_numbers", "calibrate", "format_report"]

TABLE3 = {"PID.rmsd": 0.0226, "I / PID": 0.717, "II / PID": 0.708,
          "I-adaptive / PID": 0.473, "II-adaptive / PID": 0.469}
"""The paper's Table 3 (hardware): PID RMSD [rad] and the RMSD ratios to PID."""

TOLERANCE = {"PID.rmsd": 0.15 * 0.0226, "I / PID": 0.05, "II / PID": 0.05,
             "I-adaptive / PID": 0.05, "II-adaptive / PID": 0.05}
"""The calibration's tolerances (PID's RMSD within 15 %, ratios within 0.05): each
residual's scale."""


@dataclass(frozen=True)
class Parameter:
    """A free parameter: the scenario keys it sets and its bounds.

    Attributes
    ----------
    name : str
        Label in the report.
    short : str
        Column heading in the sensitivity table.
    keys : tuple of (str, float)
        Dotted scenario keys and the factor of the value each receives (e.g. breakaway
        = 1.25 x coulomb).
    low, high : float
        Bounds of the value.
    unit : str
        SI unit.
    offset : tuple of (str, float)
        Keys set to ``total - value`` (the dwell that keeps a move every second).
    follow : tuple of str
        Keys that keep their ratio to the first key as the scenario has it (the breakaway
        to the Coulomb level); :meth:`bound_to` turns them into factors.
    """

    name: str
    short: str
    keys: tuple[tuple[str, float], ...]
    low: float
    high: float
    unit: str
    offset: tuple[tuple[str, float], ...] = ()
    follow: tuple[str, ...] = ()

    def bound_to(self, scenario: Scenario) -> Parameter:
        """This parameter with each ``follow`` key's factor its ratio in ``scenario``.

        Parameters
        ----------
        scenario : Scenario
            The scenario whose values give the ratios.

        Returns
        -------
        Parameter

        Raises
        ------
        ScenarioError
            If the first key is 0 while a follow key is not (no ratio to keep).
        """
        key = self.keys[0][0]
        first = _value(scenario, key)
        factors = []
        for k in self.follow:
            value = _value(scenario, k, default=first)     # null: equal to the first
            if first == 0.0 and value != 0.0:
                raise ScenarioError(f"{k}: {value:g} {self.unit} with {key} 0; expected {key} "
                                    f"above 0, since calibrate keeps {k} in its ratio to it")
            factors.append((k, 1.0 if first == 0.0 else value / first))
        return replace(self, keys=self.keys + tuple(factors), follow=())

    def overrides(self, value: float) -> dict[str, float]:
        """Scenario overrides for one value.

        Parameters
        ----------
        value : float
            The parameter's value, in its unit.

        Returns
        -------
        dict of str to float
            Dotted key -> value.
        """
        out = {key: factor * value for key, factor in self.keys}
        out.update({key: total - value for key, total in self.offset})
        return out


FREE = (
    Parameter("J (true inertia)", "J", (("plant.J", 1.0),), 20e-4, 120e-4, "kg m^2"),
    Parameter("U (true unbalance)", "U", (("plant.U", 1.0),), 0.05, 0.3, "N m"),
    Parameter("Coulomb friction (breakaway in its ratio)", "Coulomb",
              (("plant.coulomb", 1.0),), 0.002, 0.1, "N m", follow=("plant.breakaway",)),
    Parameter("move time (a move every second)", "move time",
              (("trajectory.move_time", 1.0),), 0.35, 1.0, "s",
              offset=(("trajectory.dwell", 1.0),)),
)
"""The four free parameters of ``scenarios/paper_hardware.yaml`` that Table 3 sees. The
cogging amplitude is not among them: over the Table 3 posterior (docs/reports/robust.md) a
bench without cogging fits as well as one with it."""


def table3_numbers(summary: dict) -> dict[str, float]:
    """The five Table 3 numbers of a run (NaN where a controller failed).

    Parameters
    ----------
    summary : RunSummary
        A run summary with controllers PID, I, II, I-adaptive and II-adaptive.

    Returns
    -------
    dict
        The keys of :data:`TABLE3`: PID RMSD [rad] and the four RMSD ratios to it [-].
    """
    c = summary.controllers

    def rmsd(name: str) -> float:
        return getattr(c.get(name), "rmsd", math.nan)

    pid = rmsd("PID")
    return {"PID.rmsd": pid, "I / PID": rmsd("I") / pid, "II / PID": rmsd("II") / pid,
            "I-adaptive / PID": rmsd("I-adaptive") / pid,
            "II-adaptive / PID": rmsd("II-adaptive") / pid}


def _evaluate(path: Path, values: Sequence[float], free: Sequence[Parameter]) -> dict[str, float]:
    overrides: dict[str, float] = {"analysis.record_substeps": False}
    for p, v in zip(free, values):
        overrides.update(p.overrides(float(v)))
    try:
        scenario = load(path, set_values=overrides)
        return table3_numbers(run(build_run(scenario)))
    except (ScenarioError, PlantError):       # a trial point outside what the bench allows
        return {k: math.nan for k in TABLE3}


def _residuals(numbers: dict[str, float]) -> np.ndarray:
    r = np.array([(numbers[k] - TABLE3[k]) / TOLERANCE[k] for k in TABLE3])
    return r if np.all(np.isfinite(r)) else np.full(len(TABLE3), 1e3)


def _cost(numbers: dict[str, float]) -> float:
    return float(np.sum(np.square(_residuals(numbers))))


def calibrate(path: Path, free: Sequence[Parameter] = FREE, evaluations: int = 120,
              progress=None) -> dict:
    """Fit the free parameters of the scenario at ``path`` to Table 3.

    Parameters
    ----------
    path : Path
        Scenario file; its values of the free parameters are the starting point.
    free : sequence of Parameter
        At most five free parameters.
    evaluations : int
        Largest number of scenario runs the optimizer may make.
    progress : callable, optional
        Called with (evaluation, cost) after each run.

    Returns
    -------
    dict
        ``parameters`` (name -> fitted value, unit, bounds), ``numbers`` (fitted, paper,
        tolerance), ``cost``, ``sensitivity`` (number -> parameter -> d ln number / d ln
        parameter), ``singular_values`` and ``weakest`` (the parameter combination the
        five numbers identify least), ``evaluations``.
    """
    if len(free) > 5:
        raise ValueError("at most five free parameters")
    base = load(path)
    for p in free:
        for key, _ in p.keys:
            try:
                _value(base, key, default=0.0)
            except AttributeError:
                raise ScenarioError(f"{key}: not a key of this scenario (trajectory profile "
                                    f"{base.trajectory.profile}); expected a scenario that has "
                                    f"it, since calibrate fits {p.name}") from None
    free = [p.bound_to(base) for p in free]
    missing = [n for n in ("PID", "I", "II", "I-adaptive", "II-adaptive")
               if n not in {c.name for c in base.controllers}]
    if missing:
        raise ScenarioError(f"controllers: {', '.join(missing)} missing (Table 3's five "
                            f"controllers are named PID, I, II, I-adaptive, II-adaptive)")
    start = [min(max(_current(base, p), p.low), p.high) for p in free]
    overrides: dict[str, float] = {}
    for p, v in zip(free, start):
        overrides.update(p.overrides(v))
    load(path, set_values=overrides)            # every free parameter must be settable
    lo = np.log([p.low for p in free])
    hi = np.log([p.high for p in free])
    count = [0]

    def residuals(x: np.ndarray) -> np.ndarray:
        r = _residuals(_evaluate(path, np.exp(x), free))
        count[0] += 1
        if progress is not None:
            progress(count[0], float(r @ r))
        return r

    x0 = np.clip(np.log(start), lo, hi)
    # diff_step 0.02: a 2 % step in each parameter is well above the run-to-run noise of
    # the numbers (deterministic, but friction sticking makes them step-wise smooth)
    result = least_squares(residuals, x0, bounds=(lo, hi), diff_step=0.02,
                           max_nfev=evaluations, x_scale=1.0)
    best = np.exp(result.x)
    numbers = _evaluate(path, best, free)
    sens, sv, vt = _sensitivities(path, best, free)
    return {
        "scenario": str(path),
        "parameters": {p.name: {"value": float(v), "unit": p.unit, "low": p.low, "high": p.high,
                                "start": float(s)} for p, v, s in zip(free, best, start)},
        "numbers": {k: {"fitted": numbers[k], "paper": TABLE3[k], "tolerance": TOLERANCE[k]}
                    for k in TABLE3},
        "cost": _cost(numbers),
        "sensitivity": sens,
        "singular_values": None if sv is None else sv.tolist(),
        "weakest": None if vt is None else {p.name: float(c) for p, c in zip(free, vt[-1])},
        "short": {p.name: p.short for p in free},
        "evaluations": count[0] + 2 * len(free) + 1,
    }


def _sensitivities(path: Path, best: np.ndarray, free: Sequence[Parameter]
                   ) -> tuple[dict[str, dict[str, float]], np.ndarray | None, np.ndarray | None]:
    """d ln(number) / d ln(parameter) at ``best`` by differences of +-5 % kept inside the
    bounds, and the singular values and right singular vectors of the matrix with each row
    scaled by its number's relative tolerance (None, None where a run failed: nan)."""
    sens: dict[str, dict[str, float]] = {k: {} for k in TABLE3}
    h = 0.05
    for i, p in enumerate(free):
        up, down = best.copy(), best.copy()
        up[i] = min(up[i] * math.exp(h), p.high)      # inside the bounds: a move time of 1 s
        down[i] = max(down[i] * math.exp(-h), p.low)  # leaves no dwell to step into
        a, b = _evaluate(path, up, free), _evaluate(path, down, free)
        for k in TABLE3:
            sens[k][p.name] = ((math.log(a[k]) - math.log(b[k])) / math.log(up[i] / down[i])
                               if a[k] > 0 and b[k] > 0 else math.nan)   # nan: a run failed
    # Each row scaled by the number's relative tolerance: a unit singular value moves the
    # numbers by one tolerance per unit change of ln(parameter).
    S = np.array([[sens[k][p.name] * abs(TABLE3[k]) / TOLERANCE[k] for p in free]
                  for k in TABLE3])
    if not np.all(np.isfinite(S)):                    # a failed run: no identifiability
        return sens, None, None
    _, sv, vt = np.linalg.svd(S)
    return sens, sv, vt


def _value(scenario: Scenario, key: str, default: float | None = None) -> float:
    """A dotted key's value in ``scenario``; ``default`` where it is null."""
    node = scenario
    for part in key.split("."):
        node = getattr(node, part)
    return float(default if node is None else node)


def _current(scenario: Scenario, p: Parameter) -> float:
    key, factor = p.keys[0]
    return _value(scenario, key) / factor


def format_report(result: dict) -> str:
    """The calibration as text: parameters, fit, sensitivities, identifiability.

    Parameters
    ----------
    result : dict
        As returned by :func:`calibrate`.

    Returns
    -------
    str
    """
    lines = [f"calibration of {result['scenario']} to the paper's Table 3 "
             f"({result['evaluations']} runs); cost {result['cost']:.3g} "
             "(sum of squared residuals in tolerances)", "", "fitted parameters:"]
    for name, p in result["parameters"].items():
        lines.append(f"  {name:<38} {p['value']:.4g} {p['unit']}  (start {p['start']:.4g}, "
                     f"bounds {p['low']:g}..{p['high']:g})")
    lines += ["", f"  {'number':<20} {'fitted':>9} {'paper':>9} {'tolerance':>10}"]
    for k, n in result["numbers"].items():
        ok = abs(n["fitted"] - n["paper"]) <= n["tolerance"]
        lines.append(f"  {k:<20} {n['fitted']:>9.4g} {n['paper']:>9.4g} {n['tolerance']:>10.3g}"
                     f"  {'within' if ok else 'OUTSIDE'}")
    names = list(result["parameters"])
    lines += ["", "sensitivity d ln(number) / d ln(parameter):",
              "  " + " " * 20 + "".join(f"{result['short'][n]:>11}" for n in names)]
    for k, row in result["sensitivity"].items():
        lines.append(f"  {k:<20}" + "".join(f"{row[n]:>11.3f}" for n in names))
    sv = result["singular_values"]
    if sv is None:
        lines += ["", "singular values: not computed (a run of the sensitivity step failed or "
                      "measured nothing: nan above)"]
        return "\n".join(lines)
    lines += ["", "singular values of the scaled sensitivity: "
              + ", ".join(f"{v + 0.0:.3g}" for v in sv),
              "least identified combination (d ln parameter): "
              + ", ".join(f"{result['short'][n]} {c:+.2f}" for n, c in result["weakest"].items())]
    return "\n".join(lines)
