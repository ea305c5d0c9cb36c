"""The checks across the fields of a scenario that its schema alone cannot state.

Each raises a one-line :class:`marc.typed.InputError` naming the dotted path of the field,
the value and what was expected. The physics of the plant (the resolved sides, the stability
of the physics step) is checked where it is computed, by
:func:`marc.sim.description.describe_plant`; the controllers' timing needs and the metric
names of ``expect`` when a run is built (:func:`marc.runs.build.prepare`).
"""

from __future__ import annotations

import re

from marc.config.controllers import MarcConfig
from marc.config.disturbance import NoiseTorqueConfig
from marc.config.reference import (ChirpConfig, MultisineConfig, QuinticConfig, SineConfig,
                                   StepConfig)
from marc.config.names import check_name
from marc.config.schema import MAX_SUBSTEPS, MAX_TICKS, MIN_MOVE_FRAMES, Scenario
from marc.registry.rates import ticks
from marc.typed import InputError

__all__ = ["check_scenario", "check_expectations_form", "METRIC_TERM"]

METRIC_TERM = re.compile(r"^\s*([^./]*[^./\s])\.([A-Za-z_][A-Za-z0-9_.]*)\s*$")
"""One term of an expectation's metric: ``CONTROLLER.METRIC`` (metric paths dotted; a
controller name has no ``.`` or ``/`` and may hold spaces)."""


def check_scenario(sc: Scenario) -> None:
    """Check the timing, the reference, the run's length, the plant's totals and faults,
    and the controllers' names and parameters.

    Parameters
    ----------
    sc : Scenario
        As built from the file.

    Raises
    ------
    marc.typed.InputError
        Naming the field, the value and what was expected.
    """
    t = sc.timing
    rates = sc.rates                                  # raises on a non-integer ratio
    _check_reference(sc)
    if sc.plant.substeps > MAX_SUBSTEPS:
        raise InputError(f"plant.substeps: {sc.plant.substeps} is more than {MAX_SUBSTEPS} "
                         f"physics steps per Tu")
    ratio = sc.duration / t.Tu
    if ratio > MAX_TICKS:
        raise InputError(f"duration: {sc.duration:g} s is {ratio:.3g} ticks of Tu = "
                         f"{t.Tu:g} s; at most {MAX_TICKS:.0e} ticks are allowed")
    ticks(sc.duration, t.Tu, "duration", "timing.Tu")
    if sc.plant.encoder.dropout_start is not None and rates.ny != 1:
        raise InputError(f"plant.encoder.dropout_start: a dropout needs timing.Ty = "
                         f"timing.Tu (it counts samples of Tu), got Ty = {t.Ty:g} s")
    p = sc.plant
    if p.breakaway is not None and p.breakaway < p.coulomb:
        raise InputError(f"plant.breakaway: {p.breakaway:g} N m is below plant.coulomb "
                         f"{p.coulomb:g} N m (static friction is at least the sliding one)")
    for i, d in enumerate(p.disturbances):
        if isinstance(d, NoiseTorqueConfig):
            _check_band(d.band_hz, f"plant.disturbances[{i}].band_hz", t.Tu)
    cog = p.actuator.cogging
    if cog.amplitude > 0 and cog.periods_per_rev == 0:
        raise InputError(f"plant.actuator.cogging.periods_per_rev: 0 with amplitude "
                         f"{cog.amplitude:g} N m (expected the cogging periods per "
                         f"revolution, e.g. 24)")
    _check_controllers(sc)


def _nyquist(value: float, where: str, Tu: float) -> None:
    """Refuse a frequency at or above the Nyquist frequency of Tu."""
    if value >= 0.5 / Tu:
        raise InputError(f"{where}: {value:g} Hz is at or above the Nyquist frequency of "
                         f"timing.Tu, 1 / (2 Tu) = {0.5 / Tu:g} Hz")


def _check_band(band: tuple[float, ...], where: str, Tu: float) -> None:
    """A pass band [low, high]: 0 <= low < high < the Nyquist frequency of Tu."""
    if len(band) != 2 or not 0.0 <= band[0] < band[1]:
        raise InputError(f"{where}: {list(band)} is not [low, high] with 0 <= low < high [Hz]")
    _nyquist(band[1], f"{where}[1]", Tu)


def _check_reference(sc: Scenario) -> None:
    """The keys of the reference's profile that depend on each other or on the timing."""
    tr, t = sc.trajectory, sc.timing
    if isinstance(tr, QuinticConfig) and tr.move_time < MIN_MOVE_FRAMES * t.Tr * (1 - 1e-9):
        raise InputError(f"trajectory.move_time: {tr.move_time:g} s is shorter than "
                         f"{MIN_MOVE_FRAMES} reference frames ({MIN_MOVE_FRAMES} Tr = "
                         f"{MIN_MOVE_FRAMES * t.Tr:g} s): the sampled reference would alias")
    if isinstance(tr, SineConfig):
        _nyquist(tr.frequency_hz, "trajectory.frequency_hz", t.Tu)
    if isinstance(tr, ChirpConfig):
        if tr.f0_hz >= tr.f1_hz:
            raise InputError(f"trajectory.f0_hz: {tr.f0_hz:g} Hz is not below f1_hz = "
                             f"{tr.f1_hz:g} Hz (a chirp sweeps up from f0 to f1)")
        _nyquist(tr.f1_hz, "trajectory.f1_hz", t.Tu)
    if isinstance(tr, MultisineConfig):
        if not tr.frequencies_hz:
            raise InputError("trajectory.frequencies_hz: the list is empty")
        for j, f in enumerate(tr.frequencies_hz):
            k = f * tr.period
            if not (f > 0 and abs(k - round(k)) <= 1e-6 * max(1.0, k)):
                raise InputError(f"trajectory.frequencies_hz[{j}]: {f:g} Hz is not on the "
                                 f"grid k / period = k * {1.0 / tr.period:g} Hz (k = 1, 2, "
                                 f"...), so the signal would not repeat with its period")
            _nyquist(f, f"trajectory.frequencies_hz[{j}]", t.Tu)
    if isinstance(tr, StepConfig):
        need = {"second_order": ("natural_frequency_hz", "damping"),
                "quintic": ("rise_time",)}.get(tr.filter, ())
        for key in need:
            if getattr(tr, key) is None:
                raise InputError(f"trajectory.{key}: missing (filter {tr.filter} needs it)")


def _check_controllers(sc: Scenario) -> None:
    if not sc.controllers:
        raise InputError("controllers: the list is empty (expected at least one controller)")
    seen: set[str] = set()
    check_name(sc.name, "name")
    for i, c in enumerate(sc.controllers):
        check_name(c.name, f"controllers[{i}].name", forbidden=".")
        if c.name in seen:
            raise InputError(f"controllers[{i}].name: {c.name!r} is used twice "
                             f"(names must be unique)")
        seen.add(c.name)
        if isinstance(c, MarcConfig):
            c.check(f"controllers[{i}]")
            c.span_ticks(sc.timing.Ty, f"controllers[{i}]")
    if sc.baseline is not None and sc.baseline not in seen:
        raise InputError(f"baseline: {sc.baseline!r} is not in controllers "
                         f"({', '.join(c.name for c in sc.controllers)})")


def check_expectations_form(sc: Scenario) -> None:
    """Check the form of each expectation: its terms, controllers, bounds and variants (the
    metric names are checked against the summary's record when a run is built).

    Parameters
    ----------
    sc : Scenario
        With its variants.

    Raises
    ------
    marc.typed.InputError
        Naming ``expect[i]`` and the field.
    """
    names = {c.name for c in sc.controllers}
    variant_names = [v.name for v in sc.variants]
    runs = [v.scenario for v in sc.variants] or [sc]
    for i, e in enumerate(sc.expect):
        for term in e.metric.split("/"):
            m = METRIC_TERM.match(term)
            if not m:
                raise InputError(f"expect[{i}].metric: {e.metric!r} is not "
                                 f"CONTROLLER.METRIC or A.METRIC / B.METRIC")
            if m.group(1) not in names:
                raise InputError(f"expect[{i}].metric: controller {m.group(1)!r} is not in "
                                 f"controllers ({', '.join(sorted(names))})")
        if len(e.metric.split("/")) > 2:
            raise InputError(f"expect[{i}].metric: {e.metric!r} has more than one '/'")
        if e.min is None and e.max is None and not e.trend:
            raise InputError(f"expect[{i}]: needs min, max or trend")
        period = sc.trajectory.period
        if ("settled_rmsd" in e.metric and period is not None
                and any(r.duration <= period for r in runs)):
            raise InputError(f"expect[{i}].metric: settled_rmsd is measured after the first "
                             f"period ({period:g} s), and duration {sc.duration:g} s leaves "
                             f"nothing after it")
        if e.min is not None and e.max is not None and e.min > e.max:
            raise InputError(f"expect[{i}].min: {e.min:g} is above max = {e.max:g} (no value "
                             f"can pass)")
        if e.trend and len(variant_names) < 2:
            raise InputError(f"expect[{i}].trend: {e.trend!r} needs at least two variants")
        if e.variant and e.variant not in variant_names:
            raise InputError(f"expect[{i}].variant: {e.variant!r} is not in variants "
                             f"({', '.join(variant_names) or 'none'})")
