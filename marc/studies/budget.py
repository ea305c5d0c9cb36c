"""Error budget of a hardware-like scenario: each effect of the bench alone.

Starting from the scenario with every non-ideal effect off (a rigid, frictionless,
symmetric bench with an exact encoder and an instant actuator, but the scenario's true J,
D, U and trajectory), each effect is turned on alone at the scenario's value, then all of
them together. For every case the RMSD and mean reversal peak of the chosen controllers are
measured, and each effect's share of the error is its increase of the mean square error
over the case it adds to (the baseline, or for two effects the case they build on, see
:data:`EFFECTS`) divided by the increase with every effect on,
``(rmsd_effect^2 - rmsd_over^2) / (rmsd_all^2 - rmsd_none^2)``, and its share of the mean
reversal peak likewise, linearly. The shares add up to 1 when the effects do not interact;
the table's "sum of the shares" row says how far they do. The baseline's own row gives what
is left with no effect at all: ``rmsd_none^2 / rmsd_all^2`` and ``peak_none / peak_all``.

Usage::

    marc budget scenarios/paper_hardware.yaml [--out DIR]

It prints the table and writes ``DIR/budget.json`` and ``DIR/budget.png``/``.svg``
(default ``runs/budget/``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from marc.config import Actuator, Coupling, PlantConfig, Scenario, ScenarioError, Side
from marc.results.summary import FailedController
from marc.runs.build import build_run
from marc.runs.runner import run
from marc.sim.description import sides_of
from marc.studies.markdown import cell

__all__ = ["EFFECTS", "baseline_plant", "budget", "failed_cases", "format_budget",
           "plot_budget"]

STIFF = 2e4
"""Coupling stiffness of the baseline [N m/rad]: rigid for the 5 Hz loop (a mode near
600 Hz at J = 60e-4) and stable at the default 4 substeps."""


def baseline_plant(p: PlantConfig) -> PlantConfig:
    """The plant with every effect of :data:`EFFECTS` off, its J, D, U kept.

    Parameters
    ----------
    p : PlantConfig
        The full plant.

    Returns
    -------
    PlantConfig
        Rigid (:data:`STIFF`), frictionless, two equal sides carrying the full plant's
        total J, D, U (its sides' sums), exact encoder, instant actuator.
    """
    s1, s2 = sides_of(p)
    return dataclasses.replace(
        p, J=s1.J + s2.J, D=s1.D + s2.D, U=s1.U + s2.U, coulomb=0.0, breakaway=None,
        motor1_share=0.5, side1=Side(), side2=Side(),
        coupling=Coupling(STIFF, p.coupling.damping),
        encoder=dataclasses.replace(p.encoder, counts_per_rev=0, noise=0.0),
        actuator=Actuator())


def _friction(p: PlantConfig) -> tuple[float, float]:
    """Total Coulomb and breakaway friction of a plant's sides [N m]."""
    s1, s2 = sides_of(p)
    return s1.coulomb + s2.coulomb, s1.breakaway + s2.breakaway


def _sides_without_friction(p: PlantConfig) -> dict[str, Side]:
    return {n: dataclasses.replace(getattr(p, n), coulomb=None, breakaway=None)
            for n in ("side1", "side2")}


@dataclass(frozen=True)
class Effect:
    """One effect: its name, how to turn it on from the full plant, and the case it adds to.

    Attributes
    ----------
    name : str
        Row of the table.
    on : callable
        ``on(baseline, full) -> PlantConfig`` of the case.
    over : str
        The case this one adds the effect to ("none": the baseline); the share is the
        increase over that case, so that the shares do not count an effect twice.
    inert : callable, optional
        ``inert(full) -> bool``: the plant has the effect's keys but not the effect (cogging
        of amplitude 0); by default, when its case's plant is the baseline's.
    """

    name: str
    on: Callable[[PlantConfig, PlantConfig], PlantConfig]
    over: str = "none"
    inert: Callable[[PlantConfig], bool] | None = None

    def present(self, baseline: PlantConfig, full: PlantConfig) -> bool:
        """Whether ``full`` has this effect, so that its case differs from the baseline."""
        if self.inert is not None and self.inert(full):
            return False
        return self.on(baseline, full) != baseline


EFFECTS = (
    Effect("Coulomb friction", lambda b, p: dataclasses.replace(b, coulomb=_friction(p)[0])),
    Effect("breakaway / Stribeck", lambda b, p: dataclasses.replace(
        b, coulomb=_friction(p)[0], breakaway=_friction(p)[1],
        stribeck_velocity=p.stribeck_velocity), over="Coulomb friction",
        inert=lambda p: _friction(p)[1] == _friction(p)[0]),     # no breakaway: no Stribeck
    Effect("side asymmetry", lambda b, p: dataclasses.replace(
        b, motor1_share=p.motor1_share, coupling=p.coupling, **_sides_without_friction(p)),
        over="coupling compliance"),
    Effect("coupling compliance", lambda b, p: dataclasses.replace(b, coupling=p.coupling),
           inert=lambda p: p.kind == "ideal"),                   # one rigid body
    Effect("computation delay", lambda b, p: dataclasses.replace(
        b, actuator=dataclasses.replace(b.actuator, delay_samples=p.actuator.delay_samples))),
    Effect("current loop", lambda b, p: dataclasses.replace(
        b, actuator=dataclasses.replace(b.actuator, current_loop_hz=p.actuator.current_loop_hz))),
    Effect("quantization", lambda b, p: dataclasses.replace(b, encoder=p.encoder)),
    Effect("cogging", lambda b, p: dataclasses.replace(
        b, actuator=dataclasses.replace(b.actuator, cogging=p.actuator.cogging)),
        inert=lambda p: p.actuator.cogging.amplitude == 0.0),
)
"""The effects of the error budget, in order. "breakaway / Stribeck" runs the whole
friction law (Coulomb with breakaway, the sides' totals, at plant.stribeck_velocity) and
counts its increase over "Coulomb friction"; "side asymmetry" runs the sides' own J, D, U,
shares and torque gains (without their friction) on the compliant coupling, as a rigid one
would not let the sides move apart, and counts its increase over "coupling compliance"."""


def budget(scenario: Scenario, controllers: Sequence[str] = ("PID", "I-adaptive"),
           progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the baseline, each effect alone and all effects on.

    Parameters
    ----------
    scenario : Scenario
        A scenario without variants; its plant holds the effects' values.
    controllers : sequence of str
        Controllers to run (names in the scenario).
    progress : callable, optional
        Called with each case's name before it runs.

    Returns
    -------
    dict
        ``{"scenario", "controllers", "cases": {case: {controller: {"rmsd",
        "reversal_peak"}}}, "shares": {case: {controller: {"rmsd", "reversal_peak"}}},
        "absent": [effect, ...]}`` with the shares of the module docstring ("none": the
        baseline's). An effect the scenario does not have (its case would be the baseline's
        plant, e.g. cogging of amplitude 0) is not run and is listed in ``absent``.
    """
    controllers = tuple(dict.fromkeys(controllers))
    if scenario.variants:
        raise ScenarioError("variants: the budget runs one scenario; pick a variant's values "
                            "with the scenario's own keys")
    missing = [c for c in controllers if c not in {k.name for k in scenario.controllers}]
    if missing:
        raise ScenarioError(f"--controllers: {', '.join(missing)} not in the scenario (it has "
                            f"{', '.join(c.name for c in scenario.controllers)})")
    chosen = tuple(c for c in scenario.controllers if c.name in controllers)
    full = scenario.plant
    base = baseline_plant(full)
    present = [e for e in EFFECTS if e.present(base, full)]
    cases = {"none": base, **{e.name: e.on(base, full) for e in present}, "all": full}
    results: dict[str, dict[str, dict[str, Any]]] = {}
    for name, plant in cases.items():
        if progress is not None:
            progress(name)
        sc = dataclasses.replace(scenario, plant=plant, controllers=chosen, expect=())
        summary = run(build_run(sc)).controllers
        results[name] = {c: ({"error": summary[c].error}
                             if isinstance(summary[c], FailedController) else
                             {"rmsd": summary[c].rmsd, "reversal_peak": summary[c].reversal_peak})
                         for c in controllers}

    def share(value: float | None, over: float | None, full: float | None,
              none: float | None, power: int) -> float | None:
        if None in (value, over, full, none) or full**power == none**power:
            return None
        return (value**power - over**power) / (full**power - none**power)

    def get(case: str, c: str, metric: str) -> float | None:
        return results[case if case in results else "none"][c].get(metric)

    shares: dict[str, dict[str, dict[str, float | None]]] = {"none": {}}
    for c in controllers:
        r0, ra = get("none", c, "rmsd"), get("all", c, "rmsd")
        p0, pa = get("none", c, "reversal_peak"), get("all", c, "reversal_peak")
        shares["none"][c] = {"rmsd": r0**2 / ra**2 if r0 is not None and ra else None,
                             "reversal_peak": p0 / pa if p0 is not None and pa else None}
        for e in present:
            shares.setdefault(e.name, {})[c] = {
                "rmsd": share(get(e.name, c, "rmsd"), get(e.over, c, "rmsd"), ra, r0, 2),
                "reversal_peak": share(get(e.name, c, "reversal_peak"),
                                       get(e.over, c, "reversal_peak"), pa, p0, 1)}
    return {"scenario": scenario.name, "controllers": list(controllers), "cases": results,
            "shares": shares, "absent": [e.name for e in EFFECTS if e not in present]}


def failed_cases(result: dict[str, Any]) -> list[str]:
    """``case/controller`` of every run that failed.

    Parameters
    ----------
    result : dict
        As returned by :func:`budget`.

    Returns
    -------
    list of str
    """
    return [f"{case}/{c}: {r['error']}" for case, row in result["cases"].items()
            for c, r in row.items() if "error" in r]


def format_budget(result: dict[str, Any]) -> str:
    """The budget as a Markdown table: RMSD and mean reversal peak with their shares.

    Parameters
    ----------
    result : dict
        As returned by :func:`budget`.

    Returns
    -------
    str
    """
    cs = result["controllers"]
    head = " | ".join(f"{cell(c)} RMSD [mrad] | share | {cell(c)} rev. peak [mrad] | share"
                      for c in cs)
    lines = [f"| case | {head} |", "|---" * (1 + 4 * len(cs)) + "|"]
    def mrad(value: float | None) -> str:
        return "" if value is None else f"{1e3 * value:.2f}"

    def percent(value: float | None) -> str:
        return "" if value is None else f"{round(100 * value):d} %"

    for case, row in result["cases"].items():
        cells = []
        for c in cs:
            r = row[c]
            if "error" in r:
                cells += ["FAILED", "", "", ""]
                continue
            share = result["shares"].get(case, {}).get(c) or {}
            cells += [mrad(r["rmsd"]), percent(share.get("rmsd")),
                      mrad(r["reversal_peak"]), percent(share.get("reversal_peak"))]
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    cells = []
    effects = [k for k in result["shares"] if k != "none"]
    for c in cs:
        for metric in ("rmsd", "reversal_peak"):
            values = [result["shares"][e][c][metric] for e in effects]
            cells += ["", percent(sum(values) if None not in values else None)]
    lines.append("| sum of the shares | " + " | ".join(cells) + " |")
    if result.get("absent"):
        lines.append(f"\nnot in the scenario, not run: {', '.join(result['absent'])}")
    return "\n".join(lines)


def plot_budget(result: dict[str, Any], out: Path) -> list[Path]:
    """Bar chart of each effect's RMSD and reversal peak per controller, PNG and SVG.

    Parameters
    ----------
    result : dict
        As returned by :func:`budget`.
    out : Path
        Folder for ``budget.png`` and ``budget.svg``.

    Returns
    -------
    list of Path
        The files written.
    """
    import numpy as np
    from matplotlib.figure import Figure

    cases = list(result["cases"])
    cs = result["controllers"]
    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    y = np.arange(len(cases))
    h = 0.8 / len(cs)
    for ax, metric, label in ((axes[0], "rmsd", "RMSD [mrad]"),
                              (axes[1], "reversal_peak", "mean reversal peak [mrad]")):
        for i, c in enumerate(cs):
            values = [1e3 * (result["cases"][k][c].get(metric) or 0.0) for k in cases]
            ax.barh(y + (i - (len(cs) - 1) / 2) * h, values, height=h, label=c)
        ax.set_xlabel(label)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, cases)
    axes[0].invert_yaxis()
    fig.suptitle(f"{result['scenario']}: a rigid, ideal bench (none), each effect added alone, "
                 f"and the full bench (all)", fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(cs), fontsize=8,
               frameon=False)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "budget.png", out / "budget.svg"]
    for p in paths:
        fig.savefig(p, dpi=150)
    return paths
