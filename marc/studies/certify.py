"""``marc certify``: the circle-criterion region of the PID loop over the J-U plane beside
the boundary the bench shows (studies stage).

The certificate (:mod:`marc.analysis.certificate`) is for the feedback loop alone, the PID
placed on the scenario's nominal model, against J theta'' + D theta' + U sin(theta) = u
with U sin(theta) in its global sector and the feedforward a bounded input; at each ratio
J_true / J_nom it gives the largest certified U.

The bench boundary is found by bisection (:func:`~marc.analysis.certificate.
bisect_boundary`, on log U or log J): a run of the scenario's trajectory with one
controller (PID by default) on the plant with plant.J and plant.U set, classed as

- ``unstable``: the error |theta_d - theta1| passes :data:`ERROR_BOUND` or the run
  diverges, while the command has stayed within the drive's limit;
- ``limited by saturation``: the command reached the limit first (the bench cannot tell
  an unstable loop from a drive too weak for the load);
- ``stable``: neither;
- ``not realizable``: the bench cannot be built so (its discs cannot carry U at that J).

All but "stable" count as the far side of the boundary; the record says which was met
there.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from marc.analysis.certificate import SINC_MIN, bisect_boundary, certified_region
from marc.config import Scenario, ScenarioError
from marc.runs.build import build_run, context_for
from marc.sim.description import PlantError, describe_plant
from marc.sim.scheduler import Divergence, simulate
from marc.studies.frf_models import pid_of

__all__ = ["ERROR_BOUND", "CertifyOptions", "bench_outcome", "certify_study"]

ERROR_BOUND = 1.0
"""|theta_d - theta1| [rad] past which a bench run counts as unstable (a loop that has lost
its reference by a radian)."""


@dataclass(frozen=True)
class CertifyOptions:
    """What ``marc certify`` computes.

    Attributes
    ----------
    j_ratios : tuple of float
        J_true / J_nom of the certificate's curve [-].
    bench_j_ratios : tuple of float
        J_true / J_nom where the bench's U boundary is bisected [-].
    U_range : tuple of 2 float
        Range of U searched, on the certificate and the bench [N m].
    J_range : tuple of 2 float
        Range of J_true / J_nom searched on the bench at the scenario's U [-].
    steps : int
        Bisection steps of each bench boundary (on the log scale).
    controller : str or None
        The controller run on the bench (None: the first built-in).
    plant : {"bench", "ideal"}
        The plant of the boundary runs.
    """

    j_ratios: tuple[float, ...] = tuple(np.geomspace(0.05, 50.0, 41).tolist())
    bench_j_ratios: tuple[float, ...] = (0.6, 1.0, 2.0, 4.0, 8.0)
    U_range: tuple[float, float] = (1e-2, 30.0)
    J_range: tuple[float, float] = (0.02, 50.0)
    steps: int = 6
    controller: str | None = None
    plant: str = "bench"


class _Watch:
    """A sink noting the first tick the applied command is at the limit and the first the
    error passes :data:`ERROR_BOUND`."""

    def __init__(self, u_max: float) -> None:
        self.u_max = u_max
        self.saturated: float | None = None
        self.lost: float | None = None

    def write(self, controller: str, chunk) -> None:
        if self.saturated is None:
            hit = np.flatnonzero(np.abs(chunk.u) >= self.u_max * (1.0 - 1e-12))
            self.saturated = float(chunk.t[hit[0]]) if hit.size else None
        if self.lost is None:
            hit = np.flatnonzero(np.abs(chunk.theta_d - chunk.theta1) > ERROR_BOUND)
            self.lost = float(chunk.t[hit[0]]) if hit.size else None


def bench_outcome(scenario: Scenario, index: int, J: float, U: float, plant: str) -> str:
    """One boundary run: ``stable``, ``unstable`` or ``limited by saturation``.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its trajectory and duration).
    index : int
        The controller.
    J, U : float
        plant.J [kg m^2] and plant.U [N m] of the run (the sides' shares of them).
    plant : {"bench", "ideal"}

    Returns
    -------
    str
    """
    sc = dataclasses.replace(scenario, plant=dataclasses.replace(scenario.plant, J=J, U=U))
    try:
        built = build_run(sc, plant)
    except PlantError:
        return "not realizable"
    b = built.controllers[index]
    watch = _Watch(built.plant.u_max)
    diverged = None
    try:
        simulate(built.plant, b.controller, built.reference, sc.rates, sc.n_ticks, (watch,),
                 context=context_for(sc, built.plant.u_max), name=b.config.name,
                 initial=built.initial)
    except Divergence:
        diverged = math.inf
    lost = watch.lost if watch.lost is not None else diverged
    if watch.saturated is not None and (lost is None or watch.saturated <= lost):
        return "limited by saturation"
    return "unstable" if lost is not None else "stable"


def _bisect(outcome, lo: float, hi: float, steps: int) -> dict[str, Any]:
    """Bisect log x between a stable ``lo`` and a far ``hi`` (either order) in ``steps``."""
    ends = {lo: outcome(lo), hi: outcome(hi)}
    if ends[lo] != "stable":
        return {"boundary": None, "cause": f"{ends[lo]} at the near end {lo:.3g}"}
    if ends[hi] == "stable":
        return {"boundary": None, "cause": f"stable up to the far end {hi:.3g}"}
    seen = dict(ends)

    def far(log_x: float) -> bool:
        x = math.exp(log_x)
        seen[x] = outcome(x)
        return seen[x] != "stable"

    a, b = sorted((math.log(lo), math.log(hi)))
    width = (b - a) / 2 ** steps
    stable, unstable = bisect_boundary(far, a, b, width * 1.0001)
    x_s, x_u = math.exp(stable), math.exp(unstable)
    return {"boundary": float(f"{x_s:.4g}"), "far": float(f"{x_u:.4g}"),
            "cause": seen.get(x_u, ends[hi])}


def _certificate(scenario: Scenario, index: int, options: CertifyOptions, ratios) -> np.ndarray:
    """Largest certified U at each ratio [N m] (NaN: none), global sector."""
    pole, tau = pid_of(scenario.controllers[index])
    n, t = scenario.nominal, scenario.timing
    desc = describe_plant(scenario.plant, t.Tu)
    region = certified_region(n.J, n.D, pole, t.Ty, tau, np.asarray(ratios, dtype=float),
                              options.U_range[1], D_true=desc.totals.D,
                              delay_samples=desc.actuator.delay_samples,
                              tol=options.U_range[0])
    return region.U_max


def certify_study(scenario: Scenario, options: CertifyOptions,
                  progress=None) -> dict[str, Any]:
    """The certificate's region and the bench's boundary (module docstring).

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario without variants, with a built-in controller.
    options : CertifyOptions
    progress : callable, optional
        ``progress()`` after each bench run.

    Returns
    -------
    dict
        JSON types only: ``certificate`` (``j_ratio``, ``U_max``), ``bench`` (one entry
        per ratio: ``boundary`` U, ``cause``; and ``J`` at the scenario's U: ``low`` and
        ``high``), ``conservatism`` (certified over bench U at each bench ratio), the
        scenario's own point and the counts of runs.

    Raises
    ------
    ScenarioError
        If the controller is unknown or has no PID model, or Ty != Tu.
    """
    names = [c.name for c in scenario.controllers]
    name = options.controller or next((c.name for c in scenario.controllers
                                       if pid_of(c) is not None), None)
    if name not in names or pid_of(scenario.controllers[names.index(name)]) is None:
        raise ScenarioError(f"controller (--controller): {name!r} is not a built-in controller "
                            f"of the scenario ({', '.join(names)})")
    if scenario.timing.Ty != scenario.timing.Tu:
        raise ScenarioError("timing.Ty: the certificate models Ty = Tu only")
    index = names.index(name)
    J_nom, U_s = scenario.nominal.J, scenario.plant.U
    runs = [0]

    def outcome_at(J: float, U: float) -> str:
        runs[0] += 1
        out = bench_outcome(scenario, index, J, U, options.plant)
        if progress is not None:
            progress()
        return out

    U_lo, U_hi = options.U_range
    bench = [{"j_ratio": r, **_bisect(lambda U, r=r: outcome_at(r * J_nom, U), U_lo, U_hi,
                                       options.steps)} for r in options.bench_j_ratios]
    j_true = scenario.plant.J / J_nom
    j_bench = {side: _bisect(lambda r: outcome_at(r * J_nom, U_s), j_true, end, options.steps)
               for side, end in (("low", options.J_range[0]), ("high", options.J_range[1]))}
    cert = _certificate(scenario, index, options, options.j_ratios)
    at_bench = _certificate(scenario, index, options, options.bench_j_ratios)
    j_cert = _certified_j(scenario, index, options, j_true, U_s)
    return {"scenario": scenario.name, "controller": name, "plant": options.plant,
            "sector": f"global: U sin(theta) in [{SINC_MIN:.4f} U, U]",
            "nominal": dataclasses.asdict(scenario.nominal),
            "scenario_point": {"j_ratio": float(f"{j_true:.4g}"), "U": U_s},
            "certificate": {"j_ratio": [float(f"{r:.4g}") for r in options.j_ratios],
                            "U_max": [None if math.isnan(u) else float(f"{u:.3g}") for u in cert],
                            "U_max_at_bench_ratios": [None if math.isnan(c) else float(f"{c:.3g}")
                                                      for c in at_bench],
                            "J_at_scenario_U": j_cert},
            "bench": {"U": bench, "J_at_scenario_U": j_bench},
            "conservatism": {
                "U": [float(f"{b['boundary'] / c:.3g}") if b["cause"] == "unstable"
                      and not math.isnan(c) else None for b, c in zip(bench, at_bench)],
                **{f"J_{side}": (float(f"{j_bench[side]['boundary'] / j_cert[side]:.3g}")
                                 if j_bench[side]["cause"] == "unstable" and j_cert[side]
                                 else None) for side in ("low", "high")}},
            "runs": runs[0], "error_bound_rad": ERROR_BOUND}


def _certified_j(scenario: Scenario, index: int, options: CertifyOptions, j_true: float,
                 U: float) -> dict[str, float | None]:
    """The certified range of J_true / J_nom at U, bisected on log J to 0.1 %."""
    from marc.analysis.certificate import certify
    pole, tau = pid_of(scenario.controllers[index])
    n, t = scenario.nominal, scenario.timing
    desc = describe_plant(scenario.plant, t.Tu)

    def fails(log_r: float) -> bool:
        return not certify(n.J, n.D, U, math.exp(log_r) * n.J, desc.totals.D, pole, t.Ty, tau,
                           desc.actuator.delay_samples).holds

    out: dict[str, float | None] = {}
    for side, end in (("low", options.J_range[0]), ("high", options.J_range[1])):
        a, b = math.log(j_true), math.log(end)
        if fails(a) or not fails(b):
            out[side] = None
            continue
        out[side] = float(f"{math.exp(bisect_boundary(fails, min(a, b), max(a, b), 1e-3)[0]):.4g}")
    return out
