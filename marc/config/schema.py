"""The scenario schema: a reproducible study as frozen dataclasses.

The records below *are* the schema of a scenario YAML file (with those of
:mod:`marc.config.plant` and :mod:`marc.config.controllers`); :mod:`marc.config.loading`
reads a file into them and :mod:`marc.config.checks` checks across fields. Units are SI
(angles in rad, periods in s) unless the key says otherwise (``amplitude_deg``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from marc.config.controllers import ControllerEntry
from marc.config.plant import Nominal, PlantConfig
from marc.config.reference import MAX_ANGLE_DEG, QuinticConfig, ReferenceEntry
from marc.registry.rates import Rates
from marc.typed import spec as _spec

__all__ = ["Timing", "AnalysisConfig", "Variant", "Expectation", "Scenario", "MAX_TICKS",
           "MAX_ANGLE_DEG", "MAX_SUBSTEPS", "MIN_MOVE_FRAMES"]


MAX_TICKS = 1e9
"""Most ticks of Tu one run may have (4.6 days of simulated time at 0.4 ms)."""


@dataclass(frozen=True)
class Timing:
    """Sampling periods of the multirate loop (paper section 5.1)."""

    Tu: float = _spec("control (torque hold) period, the base tick", "s", "positive", 4e-4)
    Ty: float = _spec("encoder sampling period, an integer multiple of Tu", "s", "positive", 4e-4)
    Tr: float = _spec("reference / PTC frame period, an integer multiple of Ty", "s",
                      "positive", 8e-4)
    T_rls: float = _spec("estimator period, an integer multiple of Tr", "s", "positive", 4e-3)


@dataclass(frozen=True)
class AnalysisConfig:
    """Settings of the trace metrics (:mod:`marc.analysis.metrics`)."""

    reversal_window: float = _spec("length of the window after each velocity reversal of the "
                                   "reference in which the friction peak is measured", "s",
                                   "positive", 0.25)
    record_substeps: bool = _spec("record the angle at every physics substep, for the "
                                  "inter-sample error (one C call a tick on the bench; off: "
                                  "intersample_max_abs_error is null)", default=True)


@dataclass(frozen=True)
class Variant:
    """One variant of a scenario: its name, its ``set`` (dotted key -> value) and the fully
    validated scenario it gives."""

    name: str
    scenario: "Scenario"
    overrides: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Expectation:
    """An outcome the scenario claims, checked by ``marc check``.

    ``metric`` is ``CONTROLLER.METRIC`` or a ratio ``A.METRIC / B.METRIC``; metrics are the
    keys of a controller's entry in ``summary.json`` (``rmsd``, ``max_abs_error``,
    ``estimate_error.D``, ``reversal_peak``, ...). With ``variants`` the bounds hold in every
    variant (or in ``variant``), and ``trend`` compares the variants in order.
    """

    metric: str = _spec("CONTROLLER.METRIC or CONTROLLER.METRIC / CONTROLLER.METRIC")
    min: float | None = _spec("lower bound (inclusive)", default=None)
    max: float | None = _spec("upper bound (inclusive)", default=None)
    abs: bool = _spec("check the absolute value of the metric", default=False)
    variant: str = _spec("check in this variant only (default: every variant)", default="")
    trend: Literal["", "increasing", "decreasing"] = _spec(
        "the metric rises (falls) strictly from each variant to the next, in file order",
        default="")
    why: str = _spec("where the bound comes from", default="")


@dataclass(frozen=True)
class Scenario:
    """A reproducible study: plant, timing, reference, controllers and expected outcome."""

    name: str = _spec("scenario name; the default output folder is runs/<name>/")
    description: str = _spec("what the study shows", default="")
    duration: float = _spec("simulated time of each controller's run", "s", "positive", 4.0)
    seed: int = _spec("seed of the encoder noise", "", "nonnegative", 0)
    timing: Timing = _spec("sampling periods", factory=Timing)
    plant: PlantConfig = _spec("true plant", factory=PlantConfig)
    nominal: Nominal = _spec("design model of the controllers", factory=Nominal)
    trajectory: ReferenceEntry = _spec("reference trajectory: profile quintic (the paper's "
                                       "S-curve, the default), step, ramp, sine, chirp, "
                                       "multisine or csv, each with its keys",
                                       factory=QuinticConfig)
    controllers: tuple[ControllerEntry, ...] = _spec("controllers, each run in turn",
                                                 factory=tuple)
    analysis: AnalysisConfig = _spec("metrics computed from the traces", factory=AnalysisConfig)
    baseline: str | None = _spec("the controller the ratios (/PID, improvement) are taken "
                                 "against (null: the first kind: pid, else the first "
                                 "controller)", default=None)
    expect: tuple[Expectation, ...] = _spec("claimed outcome", factory=tuple)
    variants: tuple[Variant, ...] = _spec(
        "variants of the scenario, each {name, set: {dotted.key: value}} run in turn; "
        "`expect` then holds per variant and `trend` compares them", factory=tuple,
        caller=True)                                  # from_dict builds each variant

    @property
    def n_ticks(self) -> int:
        """Number of control ticks (of Tu) in one controller's run."""
        return round(self.duration / self.timing.Tu)

    @property
    def rates(self) -> Rates:
        """The periods of :attr:`timing` in ticks of Tu (checked at load)."""
        t = self.timing
        return Rates.from_periods(t.Tu, t.Ty, t.Tr, t.T_rls)

    @property
    def baseline_name(self) -> str:
        """The controller the ratios are taken against (see :attr:`baseline`)."""
        if self.baseline is not None:
            return self.baseline
        pids = [c.name for c in self.controllers if c.kind == "pid"]
        return pids[0] if pids else self.controllers[0].name


MAX_SUBSTEPS = 1000
"""Most physics steps per Tu (0.4 us at Tu = 0.4 ms)."""

MIN_MOVE_FRAMES = 5
"""Shortest move of the reference in frames of Tr: a shorter one is sampled too coarsely
to be a reference at all (1e-6 s aliased to a constant)."""
