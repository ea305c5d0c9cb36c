"""Scenario schema: the typed, validated form of a scenario YAML file.

The frozen dataclasses below *are* the schema. :func:`load` reads a YAML file, applies
``--set`` overrides and builds a :class:`Scenario`, rejecting unknown keys, wrong types,
non-finite numbers, non-positive physical quantities and periods that are not integer
multiples of each other. Every error is a :class:`ScenarioError` whose one-line message
names the dotted path of the field, the value and what was expected, e.g.::

    timing.Tr: 0.0007 s is not an integer multiple of timing.Ty = 0.0004 s

Units are SI (angles in rad, periods in s) unless the key says otherwise (``amplitude_deg``).
Numbers may be written as the paper writes them (``20e-4``): YAML 1.1 would read that as a
string; this loader reads it as a float, in files and in ``--set`` values.

Reading YAML, building the dataclasses from it with those messages, ``--set`` overrides and
the schema table are the generic machinery of :mod:`marc.typed_yaml`; this module holds the
schema and the checks across fields.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from marc import typed_yaml
from marc.control import user
from marc.control.user import UserEntry
from marc.typed_yaml import (MAX_FILE_BYTES, MAX_YAML_NODES, Check,  # noqa: F401 - re-exported
                             InputError, TaggedUnion, apply_override, build, describe, mapping,
                             parse_override, parse_value, read_yaml_mapping)
from marc.typed_yaml import spec as _spec

__all__ = [
    "ScenarioError",
    "check_name",
    "Timing",
    "Coupling",
    "Encoder",
    "LoadChange",
    "Side",
    "SideParams",
    "Cogging",
    "Actuator",
    "PlantConfig",
    "Nominal",
    "TrajectoryConfig",
    "PidConfig",
    "EstimatorConfig",
    "MarcConfig",
    "ControllerConfig",
    "AnalysisConfig",
    "Expectation",
    "Variant",
    "Scenario",
    "load",
    "validate",
    "read_yaml_mapping",
    "from_dict",
    "parse_override",
    "parse_value",
    "schema_text",
]


MAX_TICKS = 1e9
"""Most ticks of Tu one run may have (4.6 days of simulated time at 0.4 ms)."""


MAX_ANGLE_DEG = 3600.0
"""Largest |start_deg| and |amplitude_deg| a scenario may ask for [deg]: ten turns, far
beyond a tilting table and well inside the scheduler's divergence bound of 100 rad."""


ScenarioError = InputError
"""A scenario (or sweep file) that does not match the schema; the message is one line. The
same class as :class:`marc.typed_yaml.InputError`, which the generic loader raises, so that
``except ScenarioError`` catches a file that cannot be read as well as a wrong field."""


MAX_NAME = 64
"""Longest scenario, variant, sweep or controller name [characters]."""

MAX_NAME_BYTES = 128
"""Longest name in UTF-8 bytes: a folder name is at most 255 bytes, and marc's hidden
siblings add about 25."""


def check_name(value: Any, where: str, forbidden: str = "") -> str:
    """Validate a name that becomes a folder, a log topic or a table row.

    Parameters
    ----------
    value : Any
        The name as read.
    where : str
        Dotted path of the field, for the message.
    forbidden : str
        More characters the name may not contain (controllers: ``.`` of metric paths).

    Returns
    -------
    str
        The name.

    Raises
    ------
    ScenarioError
        Unless it is a non-empty string of at most :data:`MAX_NAME` printable characters,
        without surrounding spaces, path separators or ``..``.
    """
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{where}: {describe(value)} is not a non-empty name")
    if len(value) > MAX_NAME or len(value.encode("utf-8")) > MAX_NAME_BYTES:
        raise ScenarioError(f"{where}: {describe(value)} is {len(value)} characters, "
                            f"{len(value.encode('utf-8'))} bytes long (at most {MAX_NAME} "
                            f"characters and {MAX_NAME_BYTES} bytes of UTF-8)")
    if not value.isprintable() or value != value.strip():
        raise ScenarioError(f"{where}: {describe(value)} has control characters or "
                            f"surrounding spaces (expected a printable name)")
    for c in "/\\":
        if c in value:
            raise ScenarioError(f"{where}: {describe(value)} contains {c!r} (a name becomes a "
                                f"folder: no path separators)")
    if ".." in value or value == ".":
        raise ScenarioError(f"{where}: {describe(value)} is '.' or contains '..' (a name "
                            f"becomes a folder inside the output folder)")
    for c in forbidden:
        if c in value:
            raise ScenarioError(f"{where}: {describe(value)} contains {c!r} (it separates the "
                                f"controller from the metric in expect)")
    return value


_ANGLE = Check("angle", lambda v: "" if abs(v) <= MAX_ANGLE_DEG else
               f"is beyond +-{MAX_ANGLE_DEG:g} deg (ten turns; a table tilts by less than one)")
"""The check of an angle in degrees: at most :data:`MAX_ANGLE_DEG` either way."""


@dataclass(frozen=True)
class Timing:
    """Sampling periods of the multirate loop (paper section 5.1)."""

    Tu: float = _spec("control (torque hold) period, the base tick", "s", "positive", 4e-4)
    Ty: float = _spec("encoder sampling period, an integer multiple of Tu", "s", "positive", 4e-4)
    Tr: float = _spec("reference / PTC frame period, an integer multiple of Ty", "s",
                      "positive", 8e-4)
    T_rls: float = _spec("estimator period, an integer multiple of Tr", "s", "positive", 4e-3)


@dataclass(frozen=True)
class Coupling:
    """Compliant coupling between the two rotors (bench plant only)."""

    stiffness: float = _spec("torsional stiffness", "N m/rad", "positive", 800.0)
    damping: float = _spec("torsional damping", "N m s/rad", "nonnegative", 0.05)


@dataclass(frozen=True)
class Encoder:
    """Motor 1 encoder: quantization and optional Gaussian noise."""

    counts_per_rev: int = _spec("encoder resolution (0: no quantization)", "counts/rev",
                                "nonnegative", 131072)
    noise: float = _spec("standard deviation of added Gaussian noise, seeded by `seed`", "rad",
                         "nonnegative", 0.0)
    dropout_start: float | None = _spec("fault: from this time the encoder holds its last "
                                        "value (null: no dropout)", "s", "nonnegative", None)
    dropout_samples: int = _spec("fault: samples the encoder holds its value for", "",
                                 "nonnegative", 0)


@dataclass(frozen=True)
class LoadChange:
    """Fault: the load changes during the run (J and U jump)."""

    time: float | None = _spec("when J and U jump (null: never)", "s", "nonnegative", None)
    J_factor: float = _spec("J after the jump / J before", "", "positive", 1.0)
    U_factor: float = _spec("U after the jump / U before", "", "nonnegative", 1.0)


@dataclass(frozen=True)
class Side:
    """One side of the bench: a motor, its bearing and its disc.

    A value left null is the side's share of the plant's total (``motor1_share`` for side 1,
    the rest for side 2). Friction of the side at velocity v (the Stribeck law):
    ``F(v) = sign(v) (coulomb + (breakaway - coulomb) exp(-(v / stribeck_velocity)^2)) + D v``,
    holding any torque up to ``breakaway`` at rest.
    """

    J: float | None = _spec("inertia of this side (null: share of plant.J)", "kg m^2",
                            "positive", None)
    D: float | None = _spec("viscous damping of this side's bearing (null: share of plant.D)",
                            "N m s/rad", "nonnegative", None)
    U: float | None = _spec("unbalance torque of this side's disc (null: share of plant.U)",
                            "N m", "nonnegative", None)
    coulomb: float | None = _spec("Coulomb (sliding) friction of this side (null: share of "
                                  "plant.coulomb)", "N m", "nonnegative", None)
    breakaway: float | None = _spec("static (breakaway) friction of this side, at least its "
                                    "Coulomb level (null: share of plant.breakaway)", "N m",
                                    "nonnegative", None)
    stribeck_velocity: float | None = _spec("Stribeck velocity of this side (null: "
                                            "plant.stribeck_velocity)", "rad/s", "positive",
                                            None, bounds=(1e-6, 1e3))
    torque_gain: float = _spec("this motor's torque constant over the nominal one: its torque "
                               "is torque_gain times its half of the shared command", "",
                               "positive", 1.0, bounds=(1e-3, 10.0))


@dataclass(frozen=True)
class Cogging:
    """Cogging torque of each motor, -amplitude sin(periods_per_rev theta_motor)."""

    amplitude: float = _spec("cogging torque amplitude per motor (0: none)", "N m",
                             "nonnegative", 0.0, bounds=(0.0, 100.0))
    periods_per_rev: int = _spec("cogging periods per revolution (slots and poles)", "",
                                 "nonnegative", 0, bounds=(0, 1000))


@dataclass(frozen=True)
class Actuator:
    """The computer and the drives between the command and the motor torque; all off by
    default."""

    delay_samples: Literal[0, 1] = _spec(
        "computation delay: 1 applies the command u[k] computed after sampling y[k] at tick "
        "k + 1, as a controller that computes between samples does", default=0)
    current_loop_hz: float | None = _spec(
        "bandwidth of a first-order current (torque) loop per motor (null: ideal, instant "
        "torque)", "Hz", "positive", None, bounds=(1.0, 1e6))
    cogging: Cogging = _spec("cogging torque of each motor", factory=Cogging)


@dataclass(frozen=True)
class PlantConfig:
    """The true plant the controllers run against."""

    kind: Literal["bench", "ideal"] = _spec("MuJoCo bench or the ideal model of eq. 2 "
                                            "(one rigid body, with the same friction and "
                                            "actuator)", default="bench")
    J: float = _spec("total inertia (eq. 2)", "kg m^2", "positive", 20e-4)
    D: float = _spec("total viscous damping at the bearings (eq. 2)", "N m s/rad",
                     "nonnegative", 10e-3)
    U: float = _spec("maximum unbalance torque (eq. 2)", "N m", "nonnegative", 10e-2)
    coulomb: float = _spec("total Coulomb friction torque at the bearings", "N m",
                           "nonnegative", 0.01)
    breakaway: float | None = _spec("total static (breakaway) friction torque, at least "
                                    "coulomb (null: equal to coulomb, no breakaway)", "N m",
                                    "nonnegative", None)
    stribeck_velocity: float = _spec("velocity over which friction falls from breakaway to "
                                     "Coulomb (Stribeck law, see plant.side1)", "rad/s",
                                     "positive", 0.02, bounds=(1e-6, 1e3))
    coupling: Coupling = _spec("compliant coupling (bench only)", factory=Coupling)
    encoder: Encoder = _spec("encoder of motor 1", factory=Encoder)
    substeps: int = _spec("physics steps per Tu (physics timestep = Tu / substeps)", "",
                          "positive", 4)
    motor1_share: float = _spec("share of J, D, U and friction on motor 1's side for the "
                                "values a side leaves null (0.5 with equal sides leaves the "
                                "coupling untwisted)", "", "fraction", 0.5)
    side1: Side = _spec("motor 1's side, read by the encoder (bench; the ideal plant sums "
                        "the sides)", factory=Side)
    side2: Side = _spec("motor 2's side", factory=Side)
    actuator: Actuator = _spec("computation delay, current loop and cogging", factory=Actuator)
    torque_limit: float = _spec("peak torque per motor; the total command is limited to "
                                "twice this (paper 5.1)", "N m", "positive", 15.27)
    load_change: LoadChange = _spec("fault: a load change during the run", factory=LoadChange)

    def sides(self) -> tuple["SideParams", "SideParams"]:
        """Both sides with every value resolved from the totals and ``motor1_share``."""
        breakaway = self.coulomb if self.breakaway is None else self.breakaway
        out = []
        for side, share in ((self.side1, self.motor1_share), (self.side2, 1.0 - self.motor1_share)):
            def pick(name: str, total: float) -> float:
                value = getattr(side, name)
                return share * total if value is None else value
            coulomb = pick("coulomb", self.coulomb)
            out.append(SideParams(
                J=pick("J", self.J), D=pick("D", self.D), U=pick("U", self.U), coulomb=coulomb,
                breakaway=(side.breakaway if side.breakaway is not None
                           else max(share * breakaway, coulomb)),
                stribeck_velocity=(side.stribeck_velocity if side.stribeck_velocity is not None
                                   else self.stribeck_velocity),
                torque_gain=side.torque_gain))
        return out[0], out[1]


@dataclass(frozen=True)
class SideParams:
    """One side with every value resolved (see :class:`Side` for the meaning and units)."""

    J: float
    D: float
    U: float
    coulomb: float
    breakaway: float
    stribeck_velocity: float
    torque_gain: float

    @property
    def has_breakaway(self) -> bool:
        """Whether static friction exceeds the Coulomb level (the Stribeck term is on)."""
        return self.breakaway > self.coulomb


@dataclass(frozen=True)
class Nominal:
    """The model the controllers are designed on (paper Table 2)."""

    J: float = _spec("nominal inertia", "kg m^2", "positive", 20e-4)
    D: float = _spec("nominal damping", "N m s/rad", "nonnegative", 10e-3)
    U: float = _spec("nominal unbalance torque", "N m", "nonnegative", 10e-2)


@dataclass(frozen=True)
class TrajectoryConfig:
    """Periodic point-to-point reference (paper Fig. 6: 0 to 90 deg in 1 s and back)."""

    profile: Literal["quintic"] = _spec("move profile: quintic minimum-jerk S-curve",
                                        default="quintic")
    start_deg: float = _spec("start (and return) angle", "deg", _ANGLE, 0.0)
    amplitude_deg: float = _spec("signed travel of each move", "deg", _ANGLE, 90.0)
    move_time: float = _spec("duration of one move", "s", "positive", 1.0)
    dwell: float = _spec("rest at each end of a move", "s", "nonnegative", 0.0)


@dataclass(frozen=True)
class PidConfig:
    """PID feedback by pole placement on the nominal model (paper section 4.1).

    Every controller kind has this PID as its feedback part.
    """

    name: str = _spec("unique controller name, used in tables, logs and `expect`")
    kind: Literal["pid"] = _spec("controller kind", default="pid")
    pole: float = _spec("PID: triple closed-loop pole at -pole", "rad/s", "positive",
                        10 * math.pi, bounds=(1e-6, 1e5))
    derivative_tau: float = _spec("PID: time constant of the derivative filter", "s",
                                  "positive", 1e-3, bounds=(1e-9, 1e3))


@dataclass(frozen=True)
class EstimatorConfig:
    """Conditional RLS of J, D, U (eqs. 4-8, 18); see :mod:`marc.control.rls`."""

    forgetting: Literal["per_parameter", "scalar"] = _spec(
        "per_parameter: each parameter's variance inflated by (1/lambda_i - 1) inflation per "
        "update (Table 2 factors, see marc.control.rls); scalar: eq. 6 with lambda_scalar",
        default="per_parameter")
    lambda_J: float = _spec("forgetting factor of J (per_parameter, Table 2)", "", "factor", 0.995)
    lambda_D: float = _spec("forgetting factor of D (per_parameter, Table 2)", "", "factor", 0.950)
    lambda_U: float = _spec("forgetting factor of U (per_parameter, Table 2)", "", "factor", 0.900)
    lambda_scalar: float = _spec("forgetting factor of eq. 6 (scalar)", "", "factor", 0.995)
    p0_J: float = _spec("initial covariance of J (per torque^2)", "(kg m^2)^2/(N m)^2",
                        "positive", 100.0)
    p0_D: float = _spec("initial covariance of D (per torque^2)", "(N m s/rad)^2/(N m)^2",
                        "positive", 100.0)
    p0_U: float = _spec("initial covariance of U (per torque^2)", "-", "positive", 100.0)
    inflation: float = _spec("per_parameter: variance scale s, P_ii += (1/lambda_i - 1) s per "
                             "update", "-", "positive", 1e-4)
    J_min: float = _spec("projection bound (eq. 7)", "kg m^2", "positive", 2e-4)
    J_max: float = _spec("projection bound (eq. 7)", "kg m^2", "positive", 2e-2)
    D_min: float = _spec("projection bound (eq. 7)", "N m s/rad", "nonnegative", 0.0)
    D_max: float = _spec("projection bound (eq. 7)", "N m s/rad", "positive", 0.1)
    U_min: float = _spec("projection bound (eq. 7)", "N m", "nonnegative", 0.0)
    U_max: float = _spec("projection bound (eq. 7)", "N m", "positive", 1.0)
    span: float = _spec("half-width L of the triangular regressor kernel, a multiple of Ty",
                        "s", "positive", 0.01)
    pe_window: int = _spec("W of the PE matrix (eq. 8), in RLS samples", "", "positive", 100)
    kappa_min: float | None = _spec(
        "an update needs kappa, the smallest eigenvalue of the PE matrix (eq. 8), above this; "
        "null: 0 for J, D, U (the paper's kappa > 0) and 1e-5 with friction (the fourth "
        "regressor is less excited)", "", "nonnegative",
        None)
    lambda_Fc: float = _spec("forgetting factor of Fc (per_parameter, friction only)", "",
                             "factor", 0.950)
    p0_Fc: float = _spec("initial covariance of Fc (friction only)", "-", "positive", 100.0)
    Fc_min: float = _spec("projection bound of Fc (friction only)", "N m", "nonnegative", 0.0)
    Fc_max: float = _spec("projection bound of Fc (friction only)", "N m", "positive", 0.1)
    friction_velocity: float = _spec("v_s of the smoothed sign tanh(v / v_s) in the friction "
                                     "regressor and feedforward", "rad/s", "positive", 0.05)
    max_rate: float | None = _spec(
        "start-up remedy (beyond the paper): the model the feedforward uses follows the RLS "
        "estimate at most this fast, as a fraction of each parameter's initial value per "
        "second; the RLS itself is untouched (null: the estimate is used at once, eq. 12)",
        "1/s", "positive", None)
    theta_min: float = _spec("gate (18): theta_d above this", "rad", default=0.1)
    omega_min: float = _spec("gate (18): |theta_d'| above this", "rad/s", "nonnegative", 0.5)
    alpha_min: float = _spec("gate (18): |theta_d''| above this", "rad/s^2", "nonnegative", 1.0)


@dataclass(frozen=True)
class MarcConfig(PidConfig):
    """MARC: PTC + MNC (Algorithm I or II) + PID, optionally adaptive (Fig. 3, Table 1)."""

    kind: Literal["marc"] = _spec("controller kind", default="marc")
    algorithm: Literal[1, 2] = _spec("MNC algorithm: 1 (eq. 13) or 2 (eqs. 14-17)", default=1)
    adaptive: bool = _spec("update PTC and MNC from the RLS estimates (eq. 12)", default=False)
    mnc_second_sample: Literal[1, 2] = _spec(
        "Algorithm I: tick of theta_d in the second MNC entry, 2 = eq. 13 as printed (k+2), "
        "1 = k+1 for comparison", default=2)
    estimator: EstimatorConfig = _spec("conditional RLS (adaptive only)", factory=EstimatorConfig)
    friction: bool = _spec("beyond the paper: also estimate the Coulomb torque Fc and feed "
                           "Fc tanh(theta_d' / v_s) forward (adaptive only)", default=False)


def _keyword_arguments(value: Any, path: str) -> dict[str, Any]:
    """A mapping (None: empty) whose keys are Python identifiers, copied."""
    return copy.deepcopy(mapping(value, path, lambda k: isinstance(k, str) and k.isidentifier(),
                                 "a Python identifier (the keys are keyword arguments)"))


@dataclass(frozen=True, kw_only=True)
class PythonConfig:
    """A controller of your own (``kind: python``): ``Class(**params)``, then the public
    interface of :mod:`marc.control.interface` (``reset(context)``, ``update(obs)``)."""

    name: str = _spec("unique controller name, used in tables, logs and `expect`")
    kind: Literal["python"] = _spec("controller kind", default="python")
    entry: str = _spec("module:Class (importable) or path.py:Class (relative to the scenario "
                       "file)")
    params: dict[str, Any] = _spec("keyword arguments of the class's constructor",
                                   factory=dict, convert=_keyword_arguments)
    source: UserEntry | None = dataclasses.field(default=None, metadata={"internal": True})
    """The resolved entry (its file's source), filled in at load."""


ControllerConfig = PidConfig | MarcConfig | PythonConfig

_Controller = Annotated[ControllerConfig, TaggedUnion("kind", default="pid")]
"""A controller as read: its ``kind`` (pid when left out) says which of the three it is."""


@dataclass(frozen=True)
class AnalysisConfig:
    """Settings of the trace metrics (:mod:`marc.metrics`)."""

    reversal_window: float = _spec("length of the window after each velocity reversal of the "
                                   "reference in which the friction peak is measured", "s",
                                   "positive", 0.25)
    record_substeps: bool = _spec("record the angle at every physics substep, for the "
                                  "inter-sample error (costs a Python loop over the substeps)",
                                  default=True)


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
    trajectory: TrajectoryConfig = _spec("reference trajectory", factory=TrajectoryConfig)
    controllers: tuple[_Controller, ...] = _spec("controllers, each run in turn",
                                                 factory=tuple)
    analysis: AnalysisConfig = _spec("metrics computed from the traces", factory=AnalysisConfig)
    expect: tuple[Expectation, ...] = _spec("claimed outcome", factory=tuple)
    variants: tuple[Variant, ...] = _spec(
        "variants of the scenario, each {name, set: {dotted.key: value}} run in turn; "
        "`expect` then holds per variant and `trend` compares them", factory=tuple,
        caller=True)                                  # from_dict builds each variant

    @property
    def n_ticks(self) -> int:
        """Number of control ticks (of Tu) in one controller's run."""
        return round(self.duration / self.timing.Tu)


_METRIC_TERM = re.compile(r"^\s*([^./\s]+)\.([A-Za-z_][A-Za-z0-9_.]*)\s*$")

CONTROLLER_METRICS = frozenset({
    "rmsd", "settled_rmsd", "max_abs_error", "intersample_max_abs_error", "reversal_peak",
    "reversal_share", "peak_ratio", "saturation_share", "rls_update_share", "recovery_time",
    "twist_rms", "twist_max", "coupling_torque_rms", "coupling_torque_max", "wall_s", "ticks",
    "kappa_min",
    *(f"{group}.{p}" for group in ("estimates", "estimate_error") for p in ("J", "D", "U", "Fc")),
})
"""The metrics an ``expect`` may name (the numbers of a controller's entry in summary.json,
defined in :mod:`marc.metrics`; a test keeps the two in step)."""

MAX_SUBSTEPS = 1000
"""Most physics steps per Tu (0.4 us at Tu = 0.4 ms)."""

MIN_MOVE_FRAMES = 5
"""Shortest move of the reference in frames of Tr: a shorter one is sampled too coarsely
to be a reference at all (1e-6 s aliased to a constant)."""

MAX_SPAN = 1.0
"""Longest RLS kernel half-width [s] (its window is held in memory at every tick)."""

MAX_PE_WINDOW = 100_000
"""Longest PE window W of eq. 8 [RLS samples]."""


def validate(sc: Scenario) -> None:
    """Check a scenario built or changed in code as :func:`load` checks a file.

    Parameters
    ----------
    sc : Scenario
        The scenario (e.g. after :func:`dataclasses.replace`).

    Raises
    ------
    ScenarioError
        Naming the field, the value and what was expected.
    """
    _validate(sc)
    _validate_expectations(sc)


def _validate(sc: Scenario) -> None:
    t = sc.timing
    physics_dt = t.Tu / sc.plant.substeps
    for name, big, small, small_name in (("Ty", t.Ty, t.Tu, "Tu"), ("Tr", t.Tr, t.Ty, "Ty"),
                                         ("T_rls", t.T_rls, t.Tr, "Tr"),):
        ratio = big / small
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ScenarioError(f"timing.{name}: {big:g} s is not an integer multiple of "
                                f"timing.{small_name} = {small:g} s")
    tr = sc.trajectory
    if tr.move_time < MIN_MOVE_FRAMES * t.Tr * (1 - 1e-9):
        raise ScenarioError(f"trajectory.move_time: {tr.move_time:g} s is shorter than "
                            f"{MIN_MOVE_FRAMES} reference frames ({MIN_MOVE_FRAMES} Tr = "
                            f"{MIN_MOVE_FRAMES * t.Tr:g} s): the sampled reference would alias")
    if sc.plant.substeps > MAX_SUBSTEPS:
        raise ScenarioError(f"plant.substeps: {sc.plant.substeps} is more than {MAX_SUBSTEPS} "
                            f"physics steps per Tu")
    ratio = sc.duration / t.Tu
    if ratio > MAX_TICKS:
        raise ScenarioError(f"duration: {sc.duration:g} s is {ratio:.3g} ticks of Tu = "
                            f"{t.Tu:g} s; at most {MAX_TICKS:.0e} ticks are allowed")
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ScenarioError(f"duration: {sc.duration:g} s is not an integer multiple of "
                            f"timing.Tu = {t.Tu:g} s")
    if sc.plant.encoder.dropout_start is not None and abs(t.Ty - t.Tu) > 1e-12 * t.Tu:
        raise ScenarioError(f"plant.encoder.dropout_start: a dropout needs timing.Ty = "
                            f"timing.Tu (it counts samples of Tu), got Ty = {t.Ty:g} s")
    p = sc.plant
    if p.breakaway is not None and p.breakaway < p.coulomb:
        raise ScenarioError(f"plant.breakaway: {p.breakaway:g} N m is below plant.coulomb "
                            f"{p.coulomb:g} N m (static friction is at least the sliding one)")
    sides = sc.plant.sides()
    # Checked whatever plant.kind says: --plant and marc compare run either plant.
    h = physics_dt
    J, D, U = (sum(getattr(s, k) for s in sides) for k in ("J", "D", "U"))
    if h * D / J > 2.5:
        raise ScenarioError(f"plant.D: {D:g} N m s/rad on J = {J:g} kg m^2 gives D/J * dt = "
                            f"{h * D / J:.3g} > 2.5 at dt = Tu / substeps = {h:g} s (the ideal "
                            f"plant's RK4 goes unstable); raise plant.substeps")
    for n, side in zip((1, 2), sides):
        if h * math.sqrt(side.U / side.J) > 2.0:
            raise ScenarioError(f"plant.U: side {n}'s {side.U:g} N m on {side.J:g} kg m^2 gives "
                                f"sqrt(U/J) * dt = {h * math.sqrt(side.U / side.J):.3g} > 2 "
                                f"at dt = {h:g} s (explicit gravity goes unstable); raise "
                                f"plant.substeps")
    for n, side in zip((1, 2), sides):
        if side.breakaway < side.coulomb:
            raise ScenarioError(
                f"plant.side{n}.breakaway: {side.breakaway:g} N m is below the side's Coulomb "
                f"friction {side.coulomb:g} N m (static friction is at least the sliding one)")
    cog = sc.plant.actuator.cogging
    if cog.amplitude > 0 and cog.periods_per_rev == 0:
        raise ScenarioError(f"plant.actuator.cogging.periods_per_rev: 0 with amplitude "
                            f"{cog.amplitude:g} N m (expected the cogging periods per "
                            f"revolution, e.g. 24)")
    omega = math.sqrt(sc.plant.coupling.stiffness * (1.0 / sides[0].J + 1.0 / sides[1].J))
    if omega * physics_dt >= 2.0:                  # the bench's coupling (see above)
        raise ScenarioError(
            f"plant.coupling.stiffness: {sc.plant.coupling.stiffness:g} N m/rad gives "
            f"omega_n * dt = {omega * physics_dt:.3g} >= 2 at dt = Tu / substeps = "
            f"{physics_dt:g} s (explicit stiffness goes unstable); raise plant.substeps "
            f"or lower the stiffness")
    if not sc.controllers:
        raise ScenarioError("controllers: the list is empty (expected at least one controller)")
    seen: set[str] = set()
    check_name(sc.name, "name")
    for i, c in enumerate(sc.controllers):
        check_name(c.name, f"controllers[{i}].name", forbidden=".")
        if c.name in seen:
            raise ScenarioError(f"controllers[{i}].name: {c.name!r} is used twice "
                                f"(names must be unique)")
        seen.add(c.name)
        if isinstance(c, MarcConfig):
            _validate_marc(sc, c, f"controllers[{i}]")


def _metric_missing(sc: Scenario, c: ControllerConfig, metric: str) -> str:
    """Why ``metric`` cannot exist for controller ``c`` in ``sc`` ("" when it can)."""
    runs = [v.scenario for v in sc.variants] or [sc]
    if metric.startswith(("estimates.", "estimate_error.")) or metric in ("rls_update_share",
                                                                          "kappa_min"):
        if isinstance(c, PythonConfig):
            if c.source is not None and not callable(getattr(user.load_class(c.source),
                                                             "estimate", None)):
                return "needs an estimate(obs) hook (the class has none)"
        elif not (isinstance(c, MarcConfig) and c.adaptive):
            return "needs an adaptive controller (it has no estimator)"
        elif metric.endswith(".Fc") and not c.friction:
            return "needs friction: true (Fc is not estimated)"
    if metric == "recovery_time" and all(r.plant.load_change.time is None for r in runs):
        return "needs a plant.load_change (there is nothing to recover from)"
    if metric == "intersample_max_abs_error" and not all(r.analysis.record_substeps
                                                       for r in runs):
        return "needs analysis.record_substeps: true"
    return ""


def _validate_expectations(sc: Scenario) -> None:
    names = {c.name for c in sc.controllers}
    controllers = {c.name: c for c in sc.controllers}
    variant_names = [v.name for v in sc.variants]
    for i, e in enumerate(sc.expect):
        for term in e.metric.split("/"):
            m = _METRIC_TERM.match(term)
            if not m:
                raise ScenarioError(f"expect[{i}].metric: {e.metric!r} is not "
                                    f"CONTROLLER.METRIC or A.METRIC / B.METRIC")
            if m.group(1) not in names:
                raise ScenarioError(f"expect[{i}].metric: controller {m.group(1)!r} is not in "
                                    f"controllers ({', '.join(sorted(names))})")
            if m.group(2) not in CONTROLLER_METRICS:
                raise ScenarioError(f"expect[{i}].metric: {m.group(2)!r} is not a metric (one "
                                    f"of {', '.join(sorted(CONTROLLER_METRICS))})")
            why = _metric_missing(sc, controllers[m.group(1)], m.group(2))
            if why:
                raise ScenarioError(f"expect[{i}].metric: {term.strip()} {why}")
        if len(e.metric.split("/")) > 2:
            raise ScenarioError(f"expect[{i}].metric: {e.metric!r} has more than one '/'")
        if e.min is None and e.max is None and not e.trend:
            raise ScenarioError(f"expect[{i}]: needs min, max or trend")
        period = 2.0 * (sc.trajectory.move_time + sc.trajectory.dwell)
        runs = [v.scenario for v in sc.variants] or [sc]
        if "settled_rmsd" in e.metric and any(r.duration <= period for r in runs):
            raise ScenarioError(f"expect[{i}].metric: settled_rmsd is measured after the first "
                                f"period ({period:g} s), and duration {sc.duration:g} s leaves "
                                f"nothing after it")
        if e.min is not None and e.max is not None and e.min > e.max:
            raise ScenarioError(f"expect[{i}].min: {e.min:g} is above max = {e.max:g} (no value "
                                f"can pass)")
        if e.trend and len(variant_names) < 2:
            raise ScenarioError(f"expect[{i}].trend: {e.trend!r} needs at least two variants")
        if e.variant and e.variant not in variant_names:
            raise ScenarioError(f"expect[{i}].variant: {e.variant!r} is not in variants "
                                f"({', '.join(variant_names) or 'none'})")


def _validate_marc(sc: Scenario, c: MarcConfig, path: str) -> None:
    t = sc.timing
    if abs(t.Ty - t.Tu) > 1e-12 * t.Tu:
        raise ScenarioError(f"{path}.kind: marc needs timing.Ty = timing.Tu (the PTC of eqs. "
                            f"9-11 samples the encoder at Tu), got Ty = {t.Ty:g} s")
    if abs(t.Tr - 2 * t.Tu) > 1e-12 * t.Tu:
        raise ScenarioError(f"{path}.kind: marc needs timing.Tr = 2 Tu = {2 * t.Tu:g} s (the "
                            f"frame spans the plant order), got Tr = {t.Tr:g} s")
    if c.friction and not c.adaptive:
        raise ScenarioError(f"{path}.friction: true needs adaptive: true (Fc comes from the RLS)")
    if c.estimator.max_rate is not None and not c.adaptive:
        raise ScenarioError(f"{path}.estimator.max_rate: {c.estimator.max_rate:g} 1/s needs "
                            f"adaptive: true (it limits how fast the RLS estimate is used)")
    e = c.estimator
    for name in ("J", "D", "U", "Fc"):
        lo, hi = getattr(e, f"{name}_min"), getattr(e, f"{name}_max")
        if not lo < hi:
            raise ScenarioError(f"{path}.estimator.{name}_min: {lo:g} is not below "
                                f"{name}_max = {hi:g}")
    if e.span > MAX_SPAN:
        raise ScenarioError(f"{path}.estimator.span: {e.span:g} s is longer than {MAX_SPAN:g} s "
                            f"(the kernel is 0.01 s by default)")
    if e.pe_window > MAX_PE_WINDOW:
        raise ScenarioError(f"{path}.estimator.pe_window: {e.pe_window} is more than "
                            f"{MAX_PE_WINDOW} RLS samples")
    ratio = e.span / t.Ty
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ScenarioError(f"{path}.estimator.span: {e.span:g} s is not an integer multiple "
                            f"of timing.Ty = {t.Ty:g} s")


def from_dict(data: Any, base: str | Path | None = None) -> Scenario:
    """Build and validate a scenario from plain data (as read from YAML).

    Parameters
    ----------
    data : dict
        The scenario mapping.
    base : str or Path, optional
        Folder that a ``kind: python`` controller's relative ``entry`` path is relative to
        (the scenario file's); the current folder when None.

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        Naming the field, the value and what was expected.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: {describe(data)} is not a mapping")
    data = dict(data)
    raw_variants = data.pop("variants", None) or []
    sc = build(Scenario, data)
    _validate(sc)
    sc = _resolve_user_controllers(sc, Path(base) if base is not None else None)
    if not isinstance(raw_variants, list):
        raise ScenarioError(f"variants: {describe(raw_variants)} is not a list")
    variants = []
    for i, v in enumerate(raw_variants):
        where = f"variants[{i}]"
        if not isinstance(v, dict) or set(v) - {"name", "set"} or "name" not in v:
            raise ScenarioError(f"{where}: {describe(v)} is not {{name: ..., set: {{...}}}}")
        name, overrides = v["name"], v.get("set") or {}
        check_name(name, f"{where}.name")
        if name in {w.name for w in variants}:
            raise ScenarioError(f"{where}.name: {name!r} is used twice (names must be unique)")
        if not isinstance(overrides, dict):
            raise ScenarioError(f"{where}.set: {describe(overrides)} is not a mapping")
        variant_data = copy.deepcopy(data)
        variant_data.pop("expect", None)             # the expectations belong to the parent
        for key, value in overrides.items():
            apply_override(variant_data, str(key), copy.deepcopy(value))
        try:
            variant_sc = from_dict(variant_data, base)
        except ScenarioError as exc:
            raise ScenarioError(f"{where} ({name}): {exc}") from None
        variants.append(Variant(name, variant_sc, copy.deepcopy(overrides)))
    sc = dataclasses.replace(sc, variants=tuple(variants))
    _validate_expectations(sc)
    return sc


def _resolve_user_controllers(sc: Scenario, base: Path | None) -> Scenario:
    """Read each ``kind: python`` entry's source and construct it once with its params."""
    controllers = list(sc.controllers)
    for i, c in enumerate(controllers):
        if not isinstance(c, PythonConfig):
            continue
        where = f"controllers[{i}]"
        try:
            entry = user.load(c.entry, base, c.params)
        except user.ParamsError as exc:
            raise ScenarioError(f"{where}.params: {exc}") from None
        except user.EntryError as exc:
            raise ScenarioError(f"{where}.entry: {exc}") from None
        controllers[i] = dataclasses.replace(c, source=entry)
    return dataclasses.replace(sc, controllers=tuple(controllers))


def load(path: str | Path, overrides: list[str] | tuple[str, ...] = (),
         set_values: dict[str, Any] | None = None) -> Scenario:
    """Read, override and validate a scenario YAML file.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    overrides : list of str
        ``dotted.key=value`` strings applied before validation (``--set``); list items are
        addressed by index or by ``name`` (``controllers.PID.pole=40``).
    set_values : dict, optional
        Dotted key -> value overrides applied after ``overrides`` (sweeps).

    Returns
    -------
    Scenario
        The validated scenario.

    Raises
    ------
    ScenarioError
        If the file cannot be read or any field is wrong.
    """
    data = read_yaml_mapping(path)
    for text_override in overrides:
        key, value = parse_override(text_override)
        apply_override(data, key, value)
    for key, value in (set_values or {}).items():
        apply_override(data, str(key), copy.deepcopy(value))
    return from_dict(data, Path(path).parent)


def schema_text() -> str:
    """Render the scenario schema as a Markdown table (``marc schema``).

    Returns
    -------
    str
        One row per dotted key: type, default, unit, check and description.
    """
    return typed_yaml.schema_text(Scenario)
