"""Frequency responses measured with the loop closed, on the bench and the ideal plant
(studies stage; ``marc frf``).

For each controller, at each operating angle theta0, two periodic tests about theta0
(multisines of :func:`marc.analysis.frequency.multisine`, random phases, one line per grid
frequency, a stated amplitude per line), each run for one discarded period and
``periods`` averaged ones:

1. **plant input**: the reference held at theta0, the excitation w added to the
   controller's command u_c (:class:`marc.control.injection.Injected`). With the
   applied torque u_a = z^-d u (d the computation delay), y = P u_a and the controller's
   feedback u_c = -C y about theta0 (its feedforward is constant), so u = S w:

       P = Y / U_a,   S = U / W = 1 / (1 + L),   T = -U_c / W = L / (1 + L),
       L = C P z^-d = T / S = -U_c / U.

   The feedforward does not enter: S, T and the feedback margins are the PID loop's, the
   same for PID, I, II and the adaptive ones (with the same PID parameters).
2. **reference**: theta_d = theta0 + a multisine, no injection: the reference-to-error
   response E / Theta_d, e = theta_d - y, where the PTC and MNC act (Table 3 measures its
   RMS). For PID it is S. MARC's feedforward is periodic in Tr (a frame of Tr / Tu ticks),
   so a line at f also leaves images at m / Tr -+ f; what is measured is the response at
   the excitation frequency, and the images' size is reported beside it (``image_ratio``).

Linearity is checked twice: the test is repeated at ``linearity_factor`` times the
amplitude (a linear loop gives the same response: :func:`~marc.analysis.frequency.
linearity_error`), and the energy at the non-excited bins is reported
(:func:`~marc.analysis.frequency.nonexcited_ratio`). Before any run the command's peak is
predicted from the models (:mod:`marc.studies.frf_models`); a linear measurement whose
predicted peak passes the drive's limit is refused, naming the line that leads it. On the
bench the plant test is repeated on a dense grid about the largest peak of |P|, so that the
coupling's mode is located between grid points (:func:`~marc.analysis.frequency.resonance`).
Adaptive controllers run with the estimator off and the feedforward's model frozen
(:class:`FrfOptions` ``estimate``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from marc.analysis.frequency import (estimate_frf, image_ratio, linearity_error, multisine,
                                     nonexcited_ratio)
from marc.config import PlantConfig, Scenario, ScenarioError, Side
from marc.control.injection import Injected
from marc.control.interface import Model
from marc.runs.build import BuiltRun, build_run, context_for
from marc.sim.excitations import Multisine
from marc.sim.references import Step
from marc.sim.scheduler import simulate
from marc.studies.frf_limits import check_grid

__all__ = ["FrfOptions", "Grid", "measurement_grid", "zoom_grid", "frictionless_plant", "Test",
           "run_test", "input_test", "reference_test", "torque_amplitudes", "torque_excitation",
           "reference_multisine", "hold", "linearity", "build", "check_options", "NOTES"]


@dataclass(frozen=True)
class FrfOptions:
    """What ``marc frf`` measures and how.

    Attributes
    ----------
    band_hz : tuple of 2 float
        Lowest and highest line [Hz], f0 < f1 < 1 / (2 Tu).
    points_per_decade : int
        Lines per decade of the log grid.
    periods : int
        Periods averaged after the one discarded.
    torque_amplitude : float
        Amplitude of the plant-input test's top line, at f1 [N m].
    torque_slope : float
        The plant-input lines' amplitudes go as (f / f1)^slope [-]: 1 (the default) keeps
        the motion of the low lines, where |P S| is large, small against the cogging's
        period and the unbalance's curvature, and the high lines well above the encoder's
        quantization.
    reference_amplitude : float
        Amplitude of each line of the reference test [rad].
    angles_deg : tuple of float
        Operating angles theta0 [deg].
    plants : tuple of str
        ``bench`` and/or ``ideal``.
    frictionless : bool
        Remove the bearings' Coulomb and breakaway friction from the plant.
    linear : bool
        Refuse an amplitude whose predicted command passes the drive's limit.
    linearity_factor : float
        Amplitude of the repeated test over the first, in (0, 1).
    estimate : {"plant", "initial"}
        Where an adaptive controller's estimate is frozen: the plant's effective J, D, U
        (what a converged, unbiased RLS would hold) or its initial estimate (the
        scenario's nominal model, Table 2).
    refine : bool
        Refine the largest peak of the bench's |P| on a dense grid.
    seed : int
        Seed of the multisines' phases.
    """

    band_hz: tuple[float, float] = (1.0, 200.0)
    points_per_decade: int = 20
    periods: int = 2
    torque_amplitude: float = 0.2
    torque_slope: float = 1.0
    reference_amplitude: float = 5e-4
    angles_deg: tuple[float, ...] = (0.0, 45.0)
    plants: tuple[str, ...] = ("bench", "ideal")
    frictionless: bool = False
    linear: bool = True
    linearity_factor: float = 0.5
    estimate: Literal["plant", "initial"] = "plant"
    refine: bool = True
    seed: int = 0


@dataclass(frozen=True)
class Grid:
    """The excited lines of one periodic test.

    Attributes
    ----------
    freqs_hz : ndarray
        Excited frequencies [Hz], whole multiples of 1 / period, increasing.
    period : float
        Period of the excitation [s], a whole multiple of Tr (and so of Tu).
    """

    freqs_hz: np.ndarray
    period: float


def _nice_period(at_least: float, Tr: float) -> float:
    """The smallest 1, 2 or 5 times a power of ten [s] >= at_least, rounded up to a whole
    multiple of Tr."""
    decade = 10.0 ** math.floor(math.log10(at_least))
    period = next(m * decade for m in (1.0, 2.0, 5.0, 10.0) if m * decade >= at_least * 0.999999)
    return math.ceil(period / Tr - 1e-9) * Tr


def measurement_grid(band_hz: tuple[float, float], points_per_decade: int, Tu: float,
                     Tr: float) -> Grid:
    """The log grid of a band at ``points_per_decade``, on the resolution of its period.

    The period is the shortest 1, 2 or 5 times a power of ten seconds whose resolution
    1 / period is at most the grid's smallest spacing, f0 (10^(1/ppd) - 1), so every
    line rounds to its own multiple of 1 / period (20 per decade from 1 Hz: 10 s,
    0.1 Hz).

    Parameters
    ----------
    band_hz : tuple of 2 float
        f0 and f1 [Hz].
    points_per_decade : int
        Lines per decade.
    Tu : float
        Control period [s]: f1 must be below its Nyquist frequency 1 / (2 Tu).
    Tr : float
        Feedforward frame period [s]: the period is a whole multiple of it.

    Returns
    -------
    Grid

    Raises
    ------
    ScenarioError
        ``band_hz (--band): ...`` if f0 <= 0, f0 >= f1 or f1 >= 1 / (2 Tu);
        ``points_per_decade (--points-per-decade): ...`` if it is not a whole number >= 1;
        or as :func:`marc.studies.frf_limits.check_grid` (too many lines or ticks).
    """
    f0, f1 = (float(f) for f in band_hz)
    nyquist = 0.5 / Tu
    if not (math.isfinite(f0) and f0 > 0.0):
        raise ScenarioError(f"band_hz (--band): f0 = {f0:g} Hz must be above 0 Hz")
    if not f0 < f1:
        raise ScenarioError(f"band_hz (--band): f0 = {f0:g} Hz must be below f1 = {f1:g} Hz")
    if not f1 < nyquist:
        raise ScenarioError(f"band_hz (--band): f1 = {f1:g} Hz is not below the Nyquist "
                            f"frequency 1/(2 Tu) = {nyquist:g} Hz of Tu = {Tu:g} s")
    if isinstance(points_per_decade, bool) or not isinstance(points_per_decade, int) \
            or points_per_decade < 1:
        raise ScenarioError(f"points_per_decade (--points-per-decade): {points_per_decade!r} "
                            f"must be a whole number >= 1")
    at_least = check_grid(f0, f1, points_per_decade, Tu)
    n = math.floor(points_per_decade * math.log10(f1 / f0) + 1e-9)
    nominal = f0 * 10.0 ** (np.arange(n + 1) / points_per_decade)
    if nominal[-1] < f1 * (1.0 - 1e-9):
        nominal = np.append(nominal, f1)
    period = _nice_period(at_least, Tr)
    below = math.ceil(nyquist * period)                 # the highest bin below Nyquist,
    while below / period >= nyquist:                    # to the float of bin / period
        below -= 1
    bins = np.unique(np.minimum(np.round(nominal * period).astype(int), below))
    if bins.size < 2:
        raise ScenarioError(f"band_hz (--band): {f0:g} .. {f1:g} Hz at {points_per_decade} "
                            f"per decade is one line on the grid of {1.0 / period:g} Hz; "
                            f"widen the band or raise --points-per-decade")
    return Grid(freqs_hz=bins / period, period=period)


def zoom_grid(peak_hz: float, half_width: float, resolution: float, Tu: float,
              Tr: float) -> Grid:
    """Dense lines about a peak: peak (1 -+ half_width) every ``resolution`` x peak.

    Parameters
    ----------
    peak_hz : float
        Centre [Hz].
    half_width : float
        Half the band over the centre [-].
    resolution : float
        Line spacing over the centre [-].
    Tu, Tr : float
        Control and frame periods [s].

    Returns
    -------
    Grid
    """
    period = _nice_period(1.0 / (resolution * peak_hz), Tr)
    lo = max(1, math.ceil(peak_hz * (1.0 - half_width) * period))
    hi = min(math.floor(peak_hz * (1.0 + half_width) * period), math.ceil(period / (2 * Tu)) - 1)
    step = max(1, round(resolution * peak_hz * period))
    return Grid(freqs_hz=np.arange(lo, hi + 1, step) / period, period=period)


def frictionless_plant(plant: PlantConfig) -> PlantConfig:
    """The plant section without bearing friction (Coulomb and breakaway 0, both sides).

    Parameters
    ----------
    plant : PlantConfig

    Returns
    -------
    PlantConfig
    """
    def side(s: Side) -> Side:
        return dataclasses.replace(s, coulomb=None, breakaway=None)
    return dataclasses.replace(plant, coulomb=0.0, breakaway=None, side1=side(plant.side1),
                               side2=side(plant.side2))


class _Recorder:
    """A sink keeping, from tick ``skip`` on, the signals a frequency response needs."""

    NAMES = ("y", "u", "theta_d", "theta1")

    def __init__(self, skip: int) -> None:
        self.skip = skip
        self.parts: dict[str, list[np.ndarray]] = {n: [] for n in
                                                   (*self.NAMES, "excitation", "u_c")}

    def write(self, controller: str, chunk) -> None:
        keep = slice(max(0, self.skip - chunk.k0), None)
        for n in self.NAMES:
            self.parts[n].append(getattr(chunk, n)[keep])
        for n in ("excitation", "u_c"):
            self.parts[n].append(chunk.signals[n][keep])

    def arrays(self) -> dict[str, np.ndarray]:
        return {n: np.concatenate(v) for n, v in self.parts.items()}


@dataclass
class Test:
    """The record of one periodic test and what it gives.

    Attributes
    ----------
    grid : Grid
        Its lines.
    periods : int
        Periods kept (after the discarded one).
    signals : dict of str to ndarray
        ``y``, ``u`` (applied), ``theta_d``, ``theta1``, ``excitation``, ``u_c`` over the
        kept periods.
    saturated_ticks : int
        Ticks whose command reached the drive's limit.
    peak_command : float
        Largest |u| [N m].
    """

    grid: Grid
    periods: int
    signals: dict[str, np.ndarray]
    saturated_ticks: int
    peak_command: float


def run_test(built: BuiltRun, index: int, grid: Grid, periods: int, theta0: float,
             reference, excitation: np.ndarray, frozen: Model | None,
             sinks: tuple = ()) -> Test:
    """Run one controller of a built run through one periodic test.

    Parameters
    ----------
    built : BuiltRun
        The plant and controllers.
    index : int
        Which controller.
    grid : Grid
        The test's lines (its period).
    periods : int
        Periods kept after one discarded.
    theta0 : float
        Operating angle: the plant starts there at rest [rad].
    reference : Trajectory
        theta_d.
    excitation : ndarray
        One period of the torque added to the command [N m] (zeros: none).
    frozen : Model or None
        Model an adaptive controller holds.
    sinks : tuple
        More sinks (a progress bar).

    Returns
    -------
    Test

    Raises
    ------
    marc.sim.scheduler.Divergence, ControllerError, PlantError
        If the run stops.
    """
    scenario, plant = built.scenario, built.plant
    Tu = scenario.timing.Tu
    n = round(grid.period / Tu)
    rec = _Recorder(n)
    b = built.controllers[index]
    simulate(plant, Injected(b.controller, excitation, frozen), reference, scenario.rates,
             n * (periods + 1), (rec, *sinks), context=context_for(scenario, plant.u_max),
             name=b.config.name, initial=(theta0, 0.0))
    s = rec.arrays()
    command = s["u_c"] + s["excitation"]
    return Test(grid=grid, periods=periods, signals=s,
                saturated_ticks=int(np.count_nonzero(np.abs(command) >= plant.u_max)),
                peak_command=float(np.abs(command).max()))


def input_test(test: Test, Tu: float) -> dict[str, Any]:
    """P, S, T of a plant-input test (module docstring), with its linearity measure.

    Parameters
    ----------
    test : Test
        The record.
    Tu : float
        Control period [s].

    Returns
    -------
    dict
        ``P``, ``S``, ``T`` (FrequencyResponseData), ``nonexcited_ratio`` of y.
    """
    s, f, p = test.signals, test.grid.freqs_hz, test.periods
    w = s["excitation"]
    return {"P": estimate_frf(s["u"], s["y"], Tu, f, p, 0),
            "S": estimate_frf(w, s["u_c"] + w, Tu, f, p, 0),
            "T": estimate_frf(w, -s["u_c"], Tu, f, p, 0),
            "nonexcited_ratio": nonexcited_ratio(s["y"], Tu, f, p, 0)}


def reference_test(test: Test, Tu: float, Tr: float, theta0: float) -> dict[str, Any]:
    """E / Theta_d of a reference test, its linearity measure and the frame's images.

    Parameters
    ----------
    test : Test
        The record.
    Tu, Tr : float
        Control and frame periods [s].
    theta0 : float
        The reference's mean [rad].

    Returns
    -------
    dict
        ``E`` (FrequencyResponseData), ``nonexcited_ratio`` of e, ``image_ratio`` (the
        largest |E| at an image m / Tr -+ f over |E| at f, over the lines).
    """
    s, f, p = test.signals, test.grid.freqs_hz, test.periods
    e = s["theta_d"] - s["y"]
    return {"E": estimate_frf(s["theta_d"] - theta0, e, Tu, f, p, 0),
            "nonexcited_ratio": nonexcited_ratio(e, Tu, f, p, 0),
            "image_ratio": image_ratio(e, Tu, f, p, 0, Tr)}


def torque_amplitudes(grid: Grid, amplitude: float, slope: float) -> np.ndarray:
    """Amplitude of each plant-input line, ``amplitude`` (f / f_top)^slope [N m]."""
    return amplitude * (grid.freqs_hz / grid.freqs_hz[-1]) ** slope


def torque_excitation(grid: Grid, amplitudes: np.ndarray, Tu: float, seed: int) -> np.ndarray:
    """One period of the plant-input multisine [N m], ``amplitudes`` per line."""
    return multisine(grid.freqs_hz, amplitudes, grid.period, Tu, seed)


def reference_multisine(grid: Grid, amplitude: float, theta0: float, seed: int) -> Multisine:
    """theta_d = theta0 + a multisine of ``amplitude`` [rad] per line."""
    return Multisine(offset=theta0, amplitudes=amplitude, frequencies_hz=grid.freqs_hz.tolist(),
                     seed=seed, period=grid.period)


def hold(theta0: float) -> Step:
    """theta_d = theta0 throughout.

    Parameters
    ----------
    theta0 : float
        The angle [rad].

    Returns
    -------
    Step
    """
    return Step(start=theta0, amplitude=0.0)


def linearity(a: dict[str, Any], b: dict[str, Any], key: str) -> float:
    """Largest relative difference of response ``key`` between two amplitudes [-]."""
    return float(np.max(linearity_error(a[key], b[key])))


def build(scenario: Scenario, kind: str, frictionless: bool) -> BuiltRun:
    """The run of the scenario on one plant, friction removed if asked.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    kind : {"bench", "ideal"}
        The plant.
    frictionless : bool
        Remove the bearings' friction (:func:`frictionless_plant`).

    Returns
    -------
    BuiltRun
    """
    if frictionless:
        scenario = dataclasses.replace(scenario, plant=frictionless_plant(scenario.plant))
    return build_run(scenario, kind)


NOTES = (
    "S, T and the feedback margins are the PID loop's: with the reference held at theta0 the "
    "feedforward of I, II and the adaptive controllers is constant, so they equal PID's (for "
    "the same pole and derivative_tau); the controllers differ in the reference test, E / "
    "Theta_d.",
    "P = Y / U_a with U_a the torque applied (after the computation delay); S = U / W, T = "
    "-U_c / W, L = T / S, w the injected torque, u = u_c + w the command.",
    "MARC's feedforward works in frames of Tr: a line at f also answers at 1/Tr - f (image_ratio "
    "is its size over the response at f); the response is measured at f. Near the Nyquist "
    "frequency of Tr, 1/(2 Tr), the image falls onto the line itself and the two cannot be "
    "told apart: the band stops below it.",
)


def check_options(options: FrfOptions) -> None:
    """Check the options the grid does not (the band and lines per decade).

    Parameters
    ----------
    options : FrfOptions

    Raises
    ------
    ScenarioError
        One line naming the option (and its flag) out of range.
    """
    checks = (
        ("periods (--periods)", options.periods, isinstance(options.periods, int)
         and not isinstance(options.periods, bool) and options.periods >= 1, "a whole number >= 1"),
        ("torque_amplitude (--amplitude)", options.torque_amplitude,
         math.isfinite(options.torque_amplitude) and options.torque_amplitude > 0.0, "> 0 N m"),
        ("reference_amplitude (--reference-amplitude)", options.reference_amplitude,
         math.isfinite(options.reference_amplitude) and options.reference_amplitude > 0.0,
         "> 0 rad"),
        ("linearity_factor", options.linearity_factor, 0.0 < options.linearity_factor < 1.0,
         "in (0, 1)"),
        ("angles_deg (--angle-deg)", list(options.angles_deg), len(options.angles_deg) >= 1
         and all(math.isfinite(a) and abs(a) <= 180.0 for a in options.angles_deg),
         "angles within +-180 deg"),
        ("plants (--plant)", list(options.plants), len(options.plants) >= 1
         and set(options.plants) <= {"bench", "ideal"}, "bench and/or ideal"),
        ("estimate (--estimate)", options.estimate, options.estimate in ("plant", "initial"),
         "'plant' or 'initial'"))
    for name, value, ok, what in checks:
        if not ok:
            raise ScenarioError(f"{name}: {value!r} must be {what}")
