"""Error budget of a hardware-like scenario: each effect of the bench alone.

Starting from the scenario with every non-ideal effect off (a rigid, frictionless,
symmetric bench with an exact encoder and an instant actuator, but the scenario's true J,
D, U and trajectory), each effect is turned on alone at the scenario's value, then all of
them together. For every case the RMSD and mean reversal peak of the chosen controllers are
measured, and each effect's share of the error is its increase of the mean square error
over the baseline divided by the increase with every effect on,
``(rmsd_effect^2 - rmsd_none^2) / (rmsd_all^2 - rmsd_none^2)`` (shares add up to 1 when the
effects do not interact), and its share of the mean reversal peak likewise, linearly,
``(peak_effect - peak_none) / (peak_all - peak_none)``. The baseline's own row gives what is
left with no effect at all: ``rmsd_none^2 / rmsd_all^2`` and ``peak_none / peak_all``.

Usage::

    python -m marc.budget scenarios/paper_hardware.yaml [--out DIR]

It prints the table and writes ``DIR/budget.json`` and ``DIR/budget.png``/``.svg``
(default ``runs/budget/``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from marc.runner import run, write_json_atomic
from marc.scenario import Actuator, Coupling, PlantConfig, Scenario, ScenarioError, Side, load

__all__ = ["EFFECTS", "baseline_plant", "budget", "format_budget", "plot_budget", "main"]

STIFF = 2e4
"""Coupling stiffness of the baseline [N m/rad]: rigid for the 5 Hz loop (a mode near
600 Hz at J = 60e-4) and stable at the default 4 substeps."""


def baseline_plant(p: PlantConfig) -> PlantConfig:
    """The plant with every effect of :data:`EFFECTS` off, its J, D, U and totals kept.

    Parameters
    ----------
    p : PlantConfig
        The full plant.

    Returns
    -------
    PlantConfig
        Rigid (:data:`STIFF`), frictionless, symmetric, exact encoder, instant actuator.
    """
    return dataclasses.replace(
        p, coulomb=0.0, breakaway=None, motor1_share=0.5, side1=Side(), side2=Side(),
        coupling=Coupling(STIFF, p.coupling.damping),
        encoder=dataclasses.replace(p.encoder, counts_per_rev=0, noise=0.0),
        actuator=Actuator())


@dataclass(frozen=True)
class Effect:
    """One effect: its name and how to turn it on in the baseline from the full plant."""

    name: str
    on: Callable[[PlantConfig, PlantConfig], PlantConfig]


EFFECTS = (
    Effect("Coulomb friction", lambda b, p: dataclasses.replace(b, coulomb=p.coulomb)),
    Effect("breakaway / Stribeck", lambda b, p: dataclasses.replace(
        b, coulomb=p.coulomb, breakaway=p.breakaway, stribeck_velocity=p.stribeck_velocity)),
    Effect("side asymmetry", lambda b, p: dataclasses.replace(
        b, motor1_share=p.motor1_share, side1=p.side1, side2=p.side2,
        coupling=p.coupling)),
    Effect("coupling compliance", lambda b, p: dataclasses.replace(b, coupling=p.coupling)),
    Effect("computation delay", lambda b, p: dataclasses.replace(
        b, actuator=dataclasses.replace(b.actuator, delay_samples=p.actuator.delay_samples))),
    Effect("current loop", lambda b, p: dataclasses.replace(
        b, actuator=dataclasses.replace(b.actuator, current_loop_hz=p.actuator.current_loop_hz))),
    Effect("quantization", lambda b, p: dataclasses.replace(b, encoder=p.encoder)),
    Effect("cogging", lambda b, p: dataclasses.replace(
        b, actuator=dataclasses.replace(b.actuator, cogging=p.actuator.cogging))),
)
"""The effects of issue 10's error budget, in order. "breakaway / Stribeck" is the whole
friction law (Coulomb with breakaway); its increase over "Coulomb friction" is what the
breakaway adds. "side asymmetry" needs the compliant coupling to show (with a rigid one
the sides cannot differ in motion), so it carries the scenario's coupling."""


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
        "reversal_peak"}}}, "shares": {case: {controller: {"rmsd", "reversal_peak"}}}}``
        with the shares of the module docstring ("none": the baseline's).
    """
    chosen = tuple(c for c in scenario.controllers if c.name in controllers)
    if len(chosen) != len(controllers):
        missing = set(controllers) - {c.name for c in chosen}
        raise ScenarioError(f"controllers: {', '.join(sorted(missing))} not in the scenario")
    full = scenario.plant
    base = baseline_plant(full)
    cases = {"none": base, **{e.name: e.on(base, full) for e in EFFECTS},
             "all": full}
    results: dict[str, dict[str, dict[str, float]]] = {}
    for name, plant in cases.items():
        if progress is not None:
            progress(name)
        sc = dataclasses.replace(scenario, plant=plant, controllers=chosen, expect=())
        summary = run(sc)["controllers"]
        results[name] = {c: {"rmsd": summary[c]["rmsd"],
                             "reversal_peak": summary[c]["reversal_peak"]} for c in controllers}
    shares: dict[str, dict[str, dict[str, float]]] = {"none": {}}
    for c in controllers:
        r0, ra = results["none"][c]["rmsd"], results["all"][c]["rmsd"]
        p0, pa = results["none"][c]["reversal_peak"], results["all"][c]["reversal_peak"]
        shares["none"][c] = {"rmsd": r0**2 / ra**2, "reversal_peak": p0 / pa}
        for e in EFFECTS:
            r1, p1 = results[e.name][c]["rmsd"], results[e.name][c]["reversal_peak"]
            shares.setdefault(e.name, {})[c] = {"rmsd": (r1**2 - r0**2) / (ra**2 - r0**2),
                                               "reversal_peak": (p1 - p0) / (pa - p0)}
    return {"scenario": scenario.name, "controllers": list(controllers), "cases": results,
            "shares": shares}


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
    head = " | ".join(f"{c} RMSD [mrad] | share | {c} rev. peak [mrad] | share" for c in cs)
    lines = [f"| case | {head} |", "|---" * (1 + 4 * len(cs)) + "|"]
    for case, row in result["cases"].items():
        cells = []
        for c in cs:
            share = result["shares"].get(case, {}).get(c)
            cells += [f"{1e3 * row[c]['rmsd']:.2f}",
                      "" if share is None else f"{round(100 * share['rmsd']):d} %",
                      f"{1e3 * row[c]['reversal_peak']:.2f}",
                      "" if share is None else f"{round(100 * share['reversal_peak']):d} %"]
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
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
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    cases = list(result["cases"])
    cs = result["controllers"]
    fig, axes = plt.subplots(1, 2, figsize=(7.0, 3.6), sharey=True, constrained_layout=True)
    y = np.arange(len(cases))
    h = 0.8 / len(cs)
    for ax, metric, label in ((axes[0], "rmsd", "RMSD [mrad]"),
                              (axes[1], "reversal_peak", "mean reversal peak [mrad]")):
        for i, c in enumerate(cs):
            values = [1e3 * (result["cases"][k][c][metric] or 0.0) for k in cases]
            ax.barh(y + (i - (len(cs) - 1) / 2) * h, values, height=h, label=c)
        ax.set_xlabel(label)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, cases)
    axes[0].invert_yaxis()
    fig.suptitle(f"{result['scenario']}: each effect alone on a rigid, ideal bench", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(cs), fontsize=8,
               frameon=False)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "budget.png", out / "budget.svg"]
    for p in paths:
        fig.savefig(p, dpi=150)
    plt.close(fig)
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m marc.budget SCENARIO``: print the budget, write JSON and figures."""
    parser = argparse.ArgumentParser(prog="python -m marc.budget",
                                     description="Error budget: each bench effect alone.")
    parser.add_argument("scenario", type=Path, help="scenario YAML (scenarios/paper_hardware.yaml)")
    parser.add_argument("--out", type=Path, default=Path("runs/budget"), metavar="DIR",
                        help="folder for budget.json, budget.png, budget.svg")
    parser.add_argument("--controllers", nargs="+", default=["PID", "I-adaptive"],
                        metavar="NAME", help="controllers to run (default: PID I-adaptive)")
    args = parser.parse_args(argv)
    try:
        scenario = load(args.scenario)
        result = budget(scenario, args.controllers, progress=lambda name: print(
            f"running: {name}", file=sys.stderr) if sys.stderr.isatty() else None)
    except ScenarioError as exc:
        print(f"marc: error: {exc}", file=sys.stderr)
        return 2
    print(format_budget(result))
    try:
        write_json_atomic(args.out / "budget.json", result)
        paths = plot_budget(result, args.out)
    except OSError as exc:
        print(f"marc: error: {args.out}: {exc.strerror}", file=sys.stderr)
        return 1
    print(f"wrote {args.out / 'budget.json'}, " + ", ".join(map(str, paths)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
