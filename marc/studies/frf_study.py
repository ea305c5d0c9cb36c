"""``marc frf``: every controller's frequency responses on each plant and operating angle,
beside their models, into one record (studies stage).

The tests are those of :mod:`marc.studies.frf`, the models those of
:mod:`marc.studies.frf_models`. :func:`predict` checks every test's command against the
drive's limit before anything runs; :func:`frf_study` runs them and returns
:class:`FrfResult`: ``summary`` is what ``frf.json`` holds (its shape is in
docs/analysis.md), ``panels`` the plain arrays the Bode figures of :mod:`marc.plots.frf`
draw.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Sequence

import control
import numpy as np

from marc.analysis.frequency import measured_margins, resonance_or_none
from marc.analysis.linear import coupling_mode_hz, margins
from marc.config import Scenario, ScenarioError
from marc.control.interface import Model
from marc.runs.build import BuiltRun
from marc.studies import frf
from marc.studies.frf_limits import check_size, refuse_saturation
from marc.studies.frf_models import (PlantModels, cogging_stiffness, pid_loops, pid_of,
                                     plant_models, response)

__all__ = ["FrfResult", "frf_study", "predict", "selected", "refine_mode"]

DENSE = 400
"""Frequencies of a model's curve in the figures, log-spaced over the band."""


@dataclass(frozen=True)
class FrfResult:
    """What ``marc frf`` measured.

    Attributes
    ----------
    summary : dict
        The content of ``frf.json`` (JSON types only).
    panels : list of dict
        Per plant and angle, the arrays of its Bode figure (:func:`marc.plots.frf.plot_frf`).
    """

    summary: dict[str, Any]
    panels: list[dict[str, Any]]


def selected(scenario: Scenario, names: Sequence[str] | None) -> list[int]:
    """Indices of the controllers to measure (all when ``names`` is None or empty).

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    names : sequence of str or None
        Controller names.

    Returns
    -------
    list of int

    Raises
    ------
    ScenarioError
        ``controller (--controller): ...`` naming an unknown controller.
    """
    known = [c.name for c in scenario.controllers]
    for n in names or ():
        if n not in known:
            raise ScenarioError(f"controller (--controller): {n!r} is not one of the "
                                f"scenario's controllers ({', '.join(known)})")
    return [i for i, n in enumerate(known) if not names or n in names]


def _frozen(built: BuiltRun, index: int, how: str) -> Model | None:
    """The model an adaptive built-in holds: the plant's J, D, U, or None (its initial)."""
    cfg = built.controllers[index].config
    if how != "plant" or not getattr(cfg, "adaptive", False):
        return None
    p = built.plant.params
    return Model(p.J, p.D, p.U)


def _feedforward(built: BuiltRun, index: int, models: PlantModels, frozen: Model | None,
                 Tu: float) -> control.LTI | None:
    """The feedforward's linear view F: the inverse of the sampled model the PTC and MNC
    invert (eqs. 11-17, linearized at theta0); None for a controller without one."""
    cfg = built.controllers[index].config
    if cfg.kind != "marc":
        return None
    n = frozen or Model(*(getattr(built.scenario.nominal, k) for k in ("J", "D", "U")))
    P = control.sample_system(control.tf([1.0], [n.J, n.D, n.U * math.cos(models.theta0)]),
                              Tu, method="zoh")
    return 1 / control.tf(P)


def _peak(x: np.ndarray, freqs: np.ndarray, gains: np.ndarray, Tu: float) -> tuple[float, float]:
    """Peak of x filtered by ``gains`` at its lines [x's unit], and the line leading it [Hz]."""
    X = np.fft.rfft(x)
    k = np.round(freqs * x.size * Tu).astype(int)
    Y = np.zeros_like(X)
    Y[k] = X[k] * gains
    lead = float(freqs[int(np.argmax(np.abs(Y[k])))])
    return float(np.abs(np.fft.irfft(Y, x.size)).max()), lead


def predict(built: BuiltRun, index: int, grid: frf.Grid, signals: dict[str, np.ndarray],
            models: PlantModels, options: frf.FrfOptions) -> dict[str, tuple[float, float]]:
    """Predicted peak command of each test [N m] and its leading line [Hz].

    Plant input: u = S w. Reference: u = S (F + C) theta_d, F the feedforward's inverse
    model (0 for PID), y0 taken as theta_d. Both plus the static U sin(theta0) of the
    plant. From the PID loop on the true plant; empty for a controller without a model.

    Parameters
    ----------
    built : BuiltRun
        The plant and controllers.
    index : int
        The controller.
    grid : Grid
        The tests' lines.
    signals : dict
        One period of the plant-input torque (``input``) [N m] and of the reference
        about theta0 (``reference``) [rad].
    models : PlantModels
        The models at theta0.
    options : FrfOptions
        Where an adaptive estimate is frozen.

    Returns
    -------
    dict
        ``{"input": (peak, f), "reference": (peak, f)}`` [N m], [Hz].
    """
    pid = pid_of(built.controllers[index].config)
    if pid is None or built.scenario.timing.Ty != built.scenario.timing.Tu:
        return {}
    Tu = built.scenario.timing.Tu
    nominal = Model(built.scenario.nominal.J, built.scenario.nominal.D, built.scenario.nominal.U)
    lp = pid_loops(models, nominal, pid, Tu, built.description.actuator.delay_samples)["true"]
    f = grid.freqs_hz
    S, C = response(lp.S, f), response(lp.C, f)
    F = _feedforward(built, index, models, _frozen(built, index, options.estimate), Tu)
    FC = C + (response(F, f) if F is not None else 0.0)
    static = built.plant.params.U * abs(math.sin(models.theta0))
    out = {}
    for key, x, g in (("input", signals["input"], S), ("reference", signals["reference"],
                                                        S * FC)):
        peak, lead = _peak(x, f, g, Tu)
        out[key] = (peak + static, lead)
    return out


def _jsonable(H: np.ndarray) -> dict[str, list[float]]:
    """A response as magnitude [dB] and phase [deg], 4 significant digits."""
    return {"mag_db": [float(f"{v:.4g}") for v in 20.0 * np.log10(np.abs(H))],
            "phase_deg": [float(f"{v:.4g}") for v in np.degrees(np.angle(H))]}


def _margins_json(m) -> dict[str, float | None]:
    """Margins as JSON numbers (inf and NaN as null), 4 significant digits."""
    return {k: (float(f"{v:.4g}") if math.isfinite(v) else None)
            for k, v in dataclasses.asdict(m).items()}


def _mode(desc, kind: str, theta0: float) -> float | None:
    """The compiled coupling mode at theta0 (coupling_mode_hz) [Hz]; None off the bench."""
    if kind != "bench":
        return None
    s1, s2 = desc.sides
    return coupling_mode_hz(s1.J, s2.J, s1.U, s2.U, desc.coupling.stiffness, theta0,
                            cogging_stiffness(desc, theta0))


def refine_mode(built: BuiltRun, index: int, P: control.FrequencyResponseData,
                models: PlantModels, options: frf.FrfOptions, sinks: tuple,
                expected_hz: float | None = None) -> dict[str, Any] | None:
    """Locate the coupling's mode: the largest peak of |P| over the rigid model's (the
    rigid body's roll-off and its low resonance on the unbalance and cogging taken out),
    within a factor 1.5 of ``expected_hz`` when given, then a dense test of 61 lines over
    +-15 % about it, 0.5 % apart, at the top line's amplitude; the mode from
    :func:`~marc.analysis.frequency.resonance_or_none` on each. Where |P| itself has no local
    maximum (a mode motor 1 barely sees: sides nearly equal), that fit is None.

    Parameters
    ----------
    built : BuiltRun
        The plant and controllers.
    index : int
        The controller in the loop during the dense test.
    P : control.FrequencyResponseData
        The plant's response on the coarse grid.
    models : PlantModels
        The models at the operating angle (its rigid model).
    options : FrfOptions
        Amplitude, periods, seed, frozen estimate.
    sinks : tuple
        More sinks (a progress bar).
    expected_hz : float, optional
        The compiled coupling mode [Hz]: peaks farther than a factor 1.5 from it are not
        the coupling's (friction's at low frequency).

    Returns
    -------
    dict or None
        ``peak_hz``, ``grid_fit_hz``, ``refined_hz``, ``damping_ratio`` (each fit None when
        |P| has no local maximum in its band), ``zoom`` (the dense response),
        ``controller``; None without an inner peak near ``expected_hz``.
    """
    f = P.omega / (2.0 * math.pi)
    Tu, Tr = built.scenario.timing.Tu, built.scenario.timing.Tr
    theta0 = models.theta0
    rigid = control.sample_system(models.rigid, Tu, method="zoh")
    weighted = np.abs(P.complex.ravel() / response(rigid, f))
    inner = 1 + np.flatnonzero((weighted[1:-1] > weighted[:-2]) & (weighted[1:-1] > weighted[2:]))
    if expected_hz is not None:
        inner = inner[np.abs(np.log(f[inner] / expected_hz)) <= math.log(1.5)]
    if not inner.size:
        return None
    peak = float(f[inner[np.argmax(weighted[inner])]])
    grid_fit = resonance_or_none(P, 0.8 * peak, 1.25 * peak)
    zoom = frf.zoom_grid(peak, 0.15, 0.005, Tu, Tr)
    w = frf.torque_excitation(zoom, np.full(zoom.freqs_hz.size, options.torque_amplitude), Tu,
                              options.seed)
    test = frf.run_test(built, index, zoom, options.periods, theta0, frf.hold(theta0), w,
                        _frozen(built, index, options.estimate), sinks)
    Pz = frf.input_test(test, Tu)["P"]
    fit = resonance_or_none(Pz, zoom.freqs_hz[0], zoom.freqs_hz[-1])
    return {"peak_hz": peak, "grid_fit_hz": None if grid_fit is None else grid_fit.frequency_hz,
            "refined_hz": None if fit is None else fit.frequency_hz,
            "damping_ratio": None if fit is None else fit.damping_ratio,
            "zoom": Pz, "controller": built.controllers[index].config.name}


def _departure(H: np.ndarray, model: np.ndarray) -> dict[str, float]:
    """Largest |dB| and |deg| between a measured and a model response."""
    ratio = H / model
    return {"max_db": float(f"{np.abs(20.0 * np.log10(np.abs(ratio))).max():.3g}"),
            "max_deg": float(f"{np.abs(np.degrees(np.angle(ratio))).max():.3g}")}


def _low_band(built: BuiltRun, P: control.FrequencyResponseData, test: frf.Test,
              models: PlantModels, below_hz: float) -> tuple[dict[str, Any], Any]:
    """Measured P against the rigid model below ``below_hz`` and, with friction, against
    the rigid model whose damping holds Coulomb friction's random-input describing
    function, D_eq = Fc sqrt(2 / pi) / sigma_v (sigma_v the RMS velocity of motor 1 in the
    test); returns the record and the describing-function model (None without friction)."""
    Tu = built.scenario.timing.Tu
    f = P.omega / (2.0 * math.pi)
    low = f <= below_hz
    H = P.complex.ravel()[low]
    rigid = control.sample_system(models.rigid, Tu, method="zoh")
    out: dict[str, Any] = {"below_hz": float(f"{below_hz:.4g}"),
                           "rigid": _departure(H, response(rigid, f[low]))}
    Fc = built.plant.params.coulomb
    if Fc == 0.0 or not low.any():
        return out, None
    sigma = float(np.std(np.diff(test.signals["theta1"])) / Tu)
    D_eq = Fc * math.sqrt(2.0 / math.pi) / sigma
    desc = built.description
    df_desc = dataclasses.replace(desc, sides=tuple(
        dataclasses.replace(s, D=s.D + D_eq * s.coulomb / Fc) for s in desc.sides))
    nominal = Model(built.scenario.nominal.J, built.scenario.nominal.D, built.scenario.nominal.U)
    df = control.sample_system(plant_models(df_desc, "ideal", nominal, models.theta0).rigid,
                               Tu, method="zoh")
    out["describing_function"] = {"coulomb_Nm": Fc, "velocity_rms": float(f"{sigma:.3g}"),
                                  "D_eq": float(f"{D_eq:.3g}"),
                                  **_departure(H, response(df, f[low]))}
    return out, df


def _run_controller(built: BuiltRun, index: int, grid: frf.Grid, theta0: float,
                    options: frf.FrfOptions, sinks: tuple) -> dict[str, Any]:
    """The four tests of one controller: plant input and reference, each at two amplitudes."""
    Tu, Tr = built.scenario.timing.Tu, built.scenario.timing.Tr
    frozen = _frozen(built, index, options.estimate)
    w = frf.torque_excitation(grid, frf.torque_amplitudes(grid, options.torque_amplitude,
                                                          options.torque_slope), Tu, options.seed)
    hold, none, c = frf.hold(theta0), np.zeros(1), options.linearity_factor
    tests = [frf.run_test(built, index, grid, options.periods, theta0, hold, scale * w, frozen,
                          sinks) for scale in (1.0, c)]
    tests += [frf.run_test(built, index, grid, options.periods, theta0, frf.reference_multisine(
        grid, scale * options.reference_amplitude, theta0, options.seed), none, frozen, sinks)
        for scale in (1.0, c)]
    inputs = [frf.input_test(t, Tu) for t in tests[:2]]
    refs = [frf.reference_test(t, Tu, Tr, theta0) for t in tests[2:]]
    return {"tests": tests, "input": inputs[0], "reference": refs[0], "frozen": frozen,
            "linearity": {k: frf.linearity(*inputs, k) for k in ("P", "S", "T")}
            | {"E": frf.linearity(*refs, "E")}}


def _controller_record(built: BuiltRun, index: int, res: dict[str, Any], models: PlantModels,
                       predicted: dict[str, tuple[float, float]]) -> dict[str, Any]:
    """The frf.json entry of one controller at one plant and angle."""
    Tu = built.scenario.timing.Tu
    cfg = built.controllers[index].config
    inp, ref, (a, _, ra, _) = res["input"], res["reference"], res["tests"]
    f = a.grid.freqs_hz
    out: dict[str, Any] = {
        "controller": cfg.name,
        "frozen_estimate": (dataclasses.asdict(res["frozen"]) if res["frozen"] is not None
                            else "initial" if getattr(cfg, "adaptive", False) else None),
        "plant_input": {k: _jsonable(inp[k].complex.ravel()) for k in ("P", "S", "T")}
        | {"nonexcited_ratio": float(f"{inp['nonexcited_ratio']:.3g}"),
           "saturated_ticks": a.saturated_ticks, "peak_command_Nm": round(a.peak_command, 3),
           "predicted_peak_Nm": round(predicted["input"][0], 3) if predicted else None},
        "reference": {"E": _jsonable(ref["E"].complex.ravel()),
                      "nonexcited_ratio": float(f"{ref['nonexcited_ratio']:.3g}"),
                      "image_ratio_max": float(f"{np.nanmax(ref['image_ratio']):.3g}"),
                      "saturated_ticks": ra.saturated_ticks,
                      "peak_command_Nm": round(ra.peak_command, 3),
                      "predicted_peak_Nm": (round(predicted["reference"][0], 3) if predicted
                                            else None)},
        "linearity_error": {k: float(f"{v:.3g}") for k, v in res["linearity"].items()},
        "margins": {"measured": _margins_json(measured_margins(inp["S"], inp["T"]))}}
    pid = pid_of(cfg)
    if pid is not None and built.scenario.timing.Ty == Tu:
        n = built.scenario.nominal
        loops = pid_loops(models, Model(n.J, n.D, n.U), pid, Tu,
                          built.description.actuator.delay_samples)
        out["pid"] = {"pole": pid[0], "derivative_tau": pid[1]}
        for name, lp in loops.items():
            out["margins"][f"model_{name}"] = _margins_json(margins(lp))
        out["model"] = {"P_true": _jsonable(response(loops["true"].P, f)),
                        **{f"{k}_{name}": _jsonable(response(getattr(lp, k), f))
                           for name, lp in loops.items() for k in ("S", "T")}}
    return out


def _panel(built: BuiltRun, indices: list[int], results: dict[int, dict[str, Any]],
           models: PlantModels, options: frf.FrfOptions, extra: dict[str, Any]) -> dict[str, Any]:
    """The arrays of one Bode figure: measured responses per controller, model curves."""
    Tu = built.scenario.timing.Tu
    f0, f1 = options.band_hz
    dense = np.geomspace(f0, f1, DENSE)
    measured = {k: {} for k in ("P", "S", "T", "E")}
    for i in indices:
        name = built.controllers[i].config.name
        for k in ("P", "S", "T"):
            r = results[i]["input"][k]
            measured[k][name] = (r.omega / (2.0 * math.pi), r.complex.ravel())
        r = results[i]["reference"]["E"]
        measured["E"][name] = (r.omega / (2.0 * math.pi), r.complex.ravel())
    curves: dict[str, dict[str, np.ndarray]] = {k: {} for k in measured}
    sampled = {n: control.sample_system(getattr(models, n), Tu, method="zoh")
               for n in ("true", "rigid", "nominal")}
    curves["P"] = {"true plant model": response(sampled["true"], dense),
                   "rigid model": response(sampled["rigid"], dense),
                   "nominal model": response(sampled["nominal"], dense)}
    if extra.get("describing_function") is not None:
        curves["P"]["rigid + friction's describing function"] = response(
            extra["describing_function"], dense)
    pid = next((pid_of(built.controllers[i].config) for i in indices
                if pid_of(built.controllers[i].config) is not None), None)
    if pid is not None and built.scenario.timing.Ty == Tu:
        n = built.scenario.nominal
        loops = pid_loops(models, Model(n.J, n.D, n.U), pid, Tu,
                          built.description.actuator.delay_samples)
        for k in ("S", "T"):
            curves[k] = {"true plant model": response(getattr(loops["true"], k), dense),
                         "nominal model": response(getattr(loops["nominal"], k), dense)}
        curves["E"] = {"true plant model": response(loops["true"].S, dense)}   # PID: E = S
    return {"plant": built.plant.kind, "theta0_deg": round(math.degrees(models.theta0), 9),
            "dense_hz": dense, "measured": measured, "models": curves,
            "zoom": extra.get("zoom"), "mode_hz": extra.get("mode_hz"),
            "refined_hz": extra.get("refined_hz"), "friction": built.plant.params.coulomb > 0}


def _predict_all(builts: dict[str, BuiltRun], models: dict, indices: list[int], grid: frf.Grid,
                 options: frf.FrfOptions) -> dict:
    """Every test's predicted peak command, refusing a linear measurement that saturates."""
    Tu = next(iter(builts.values())).scenario.timing.Tu
    w = frf.torque_excitation(grid, frf.torque_amplitudes(grid, options.torque_amplitude,
                                                          options.torque_slope), Tu, options.seed)
    out = {}
    for (kind, theta0), m in models.items():
        b = builts[kind]
        ref = frf.reference_multisine(grid, options.reference_amplitude, theta0, options.seed)
        x = ref.sample(Tu * np.arange(w.size))[0] - theta0
        for i in indices:
            p = predict(b, i, grid, {"input": w, "reference": x}, m, options)
            out[kind, theta0, i] = p
            for key, (peak, lead) in p.items():
                if options.linear and peak > b.plant.u_max:
                    refuse_saturation(key, options, kind, theta0, b.controllers[i].config.name,
                                      peak, lead, b.plant.u_max)
    return out


def _case(b: BuiltRun, indices: list[int], theta0: float, m: PlantModels, grid: frf.Grid,
          options: frf.FrfOptions, predicted: dict, sinks: tuple) -> tuple[dict, dict]:
    """Every controller at one plant and angle: the frf.json case and the figure's panel."""
    from marc.control.interface import ControllerError
    from marc.sim.description import PlantError
    from marc.sim.scheduler import Divergence
    results, failed = {}, []
    for i in indices:
        try:
            results[i] = _run_controller(b, i, grid, theta0, options, sinks)
        except (Divergence, ControllerError, PlantError) as exc:
            failed.append({"controller": b.controllers[i].config.name, "error": str(exc)})
    kind = b.plant.kind
    mode = _mode(b.description, kind, theta0)
    case: dict[str, Any] = {"plant": kind, "theta0_deg": round(math.degrees(theta0), 9),
                            "coupling_mode_hz": None if mode is None else round(mode, 2),
                            "failed": failed}
    extra: dict[str, Any] = {"mode_hz": mode}
    if not results:
        return case, {}
    first = min(results)
    P = results[first]["input"]["P"]
    if kind == "bench" and options.refine:
        found = refine_mode(b, first, P, m, options, sinks, expected_hz=mode)
        if found is not None:
            z = found.pop("zoom")
            extra.update(zoom=(z.omega / (2.0 * math.pi), z.complex.ravel()),
                         refined_hz=found["refined_hz"])
            case["resonance"] = {k: (round(v, 4) if isinstance(v, float) else v)
                                 for k, v in found.items()}
    low, df = _low_band(b, P, results[first]["tests"][0], m,
                        mode / 10.0 if mode else options.band_hz[1])
    case["low_band"], extra["describing_function"] = low, df
    case["controllers"] = [_controller_record(b, i, results[i], m, predicted[kind, theta0, i])
                           for i in results]
    return case, _panel(b, list(results), results, m, options, extra)


def frf_study(scenario: Scenario, options: frf.FrfOptions, names: Sequence[str] | None = None,
              sinks: tuple = ()) -> FrfResult:
    """Measure the frequency responses of a scenario's controllers.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario without variants.
    options : FrfOptions
        What to measure.
    names : sequence of str, optional
        Controllers to measure (all when None).
    sinks : tuple
        More sinks for every run (a progress bar).

    Returns
    -------
    FrfResult

    Raises
    ------
    ScenarioError
        If an option is out of range, a controller unknown, or (``options.linear``) a
        test's command is predicted to saturate the drive; before anything runs.
    """
    if scenario.variants:
        raise ScenarioError("variants: marc frf measures a scenario without variants")
    frf.check_options(options)
    t = scenario.timing
    grid = frf.measurement_grid(options.band_hz, options.points_per_decade, t.Tu, t.Tr)
    indices = selected(scenario, names)
    builts = {k: frf.build(scenario, k, options.frictionless) for k in options.plants}
    check_size(options.periods, grid.period, t.Tu, len(options.plants) * len(options.angles_deg)
               * len(indices) * 4, options.torque_amplitude,
               min(b.plant.u_max for b in builts.values()))
    n = scenario.nominal
    models = {(k, math.radians(a)): plant_models(b.description, k, Model(n.J, n.D, n.U),
                                                  math.radians(a))
              for k, b in builts.items() for a in options.angles_deg}
    predicted = _predict_all(builts, models, indices, grid, options)
    cases, panels = [], []
    for (kind, theta0), m in models.items():
        case, panel = _case(builts[kind], indices, theta0, m, grid, options, predicted, sinks)
        cases.append(case)
        if panel:
            panels.append(panel)
    summary = {
        "scenario": scenario.name, "timing": {"Tu": t.Tu, "Ty": t.Ty, "Tr": t.Tr},
        "grid": {"band_hz": list(options.band_hz), "points_per_decade": options.points_per_decade,
                 "period_s": grid.period, "periods_discarded": 1,
                 "periods_averaged": options.periods, "freqs_hz": grid.freqs_hz.tolist()},
        "excitation": {"torque_amplitude_Nm": options.torque_amplitude,
                       "torque_slope": options.torque_slope,
                       "reference_amplitude_rad": options.reference_amplitude,
                       "linearity_factor": options.linearity_factor, "seed": options.seed},
        "friction": "off" if options.frictionless else "scenario",
        "estimate": options.estimate, "notes": list(frf.NOTES), "cases": cases}
    return FrfResult(summary=summary, panels=panels)
