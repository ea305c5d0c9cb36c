"""The ``plant`` and ``nominal`` sections of a scenario: the true plant and the design model.

These records hold what the YAML says, SI units unless the key says otherwise. What a side
of the bench is, with every value resolved from the totals, is computed once from them by
:func:`marc.sim.description.describe_plant`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from marc.config.disturbance import DisturbanceEntry
from marc.config.reference import MAX_ANGLE_DEG
from marc.typed import Check
from marc.typed import spec as _spec

_ANGLE = Check("angle", lambda v: "" if abs(v) <= MAX_ANGLE_DEG else
               f"is beyond +-{MAX_ANGLE_DEG:g} deg (ten turns)")

__all__ = ["Coupling", "Encoder", "LoadChange", "Side", "Cogging", "Actuator", "Initial",
           "PlantConfig", "Nominal"]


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
class Initial:
    """The plant's state at t = 0: both rotors at one angle (no twist), one velocity."""

    angle_deg: float | None = _spec("angle (null: the reference's theta_d at t = 0)", "deg",
                                    _ANGLE, None)
    velocity: float = _spec("velocity", "rad/s", "", 0.0, bounds=(-1e3, 1e3))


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
    initial: Initial = _spec("the state at t = 0", factory=Initial)
    disturbances: tuple[DisturbanceEntry, ...] = _spec(
        "external torques, each {kind: step | sine | noise | csv, side: 1 | 2, ...}; on "
        "the ideal plant every one acts on the rigid body", factory=tuple)


@dataclass(frozen=True)
class Nominal:
    """The model the controllers are designed on (paper Table 2)."""

    J: float = _spec("nominal inertia", "kg m^2", "positive", 20e-4)
    D: float = _spec("nominal damping", "N m s/rad", "nonnegative", 10e-3)
    U: float = _spec("nominal unbalance torque", "N m", "nonnegative", 10e-2)
