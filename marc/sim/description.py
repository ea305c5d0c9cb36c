"""The plant description: the scenario's ``plant`` section resolved once into what both
plants take.

Symbols
-------
J_i, D_i, U_i : inertia [kg m^2], viscous damping [N m s/rad], unbalance torque [N m] of
    side i (1: motor 1, read by the encoder; 2: motor 2)
Fc_i, Fs_i    : Coulomb and breakaway (static) friction of side i [N m]
v_s,i         : Stribeck velocity of side i [rad/s];  g_i : torque gain of motor i
k, c          : coupling stiffness [N m/rad] and damping [N m s/rad]
dt            : physics step, Tu / substeps [s]

A value a side leaves null is its share of the plant's total: ``motor1_share`` for side 1,
the rest for side 2 (the breakaway's share at least the side's Coulomb level). The ideal
plant of eq. 2 is the sum of the two sides as one rigid body. :func:`describe_plant` also
checks that the explicit parts of the physics step are stable at dt.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from marc.config.disturbance import (DisturbanceConfig, NoiseTorqueConfig, SineTorqueConfig,
                                     StepTorqueConfig)
from marc.config.plant import Actuator, Coupling, Encoder, LoadChange, PlantConfig
from marc.registry.rates import first_tick_at
from marc.sim.disturbances import NoiseTorque, SineTorque, StepTorque, TabulatedTorque

Torque = StepTorque | SineTorque | NoiseTorque | TabulatedTorque
"""An external torque d(t) [N m]: ``torque(t)`` of an array of times."""

__all__ = ["SideParams", "PlantParams", "PlantDescription", "PlantError", "describe_plant",
           "frictionless", "load_change_time", "sides_of"]


class PlantError(RuntimeError):
    """The plant cannot be built, or the simulation went bad (the message names the field
    or the time)."""


@dataclass(frozen=True)
class SideParams:
    """One side of the bench with every value resolved (see :class:`marc.config.Side` for
    the meaning and the units)."""

    J: float
    D: float
    U: float
    coulomb: float
    breakaway: float
    stribeck_velocity: float
    torque_gain: float
    J_source: tuple[str, float] = field(default=("plant.J", 0.0), compare=False)
    """The scenario key this side's J comes from and its value there, for messages."""

    @property
    def has_breakaway(self) -> bool:
        """Whether static friction exceeds the Coulomb level (the Stribeck term is on)."""
        return self.breakaway > self.coulomb

    @property
    def stribeck_law(self) -> tuple[float, float, float]:
        """(Fc, Fs - Fc, 1 / v_s) of the side's friction law [N m], [N m], [s/rad]."""
        return self.coulomb, self.breakaway - self.coulomb, 1.0 / self.stribeck_velocity


@dataclass(frozen=True)
class PlantParams:
    """Effective parameters of a plant as eq. 2 sees them.

    Attributes
    ----------
    J : float
        Total inertia about the axis [kg m^2].
    D : float
        Total viscous damping [N m s/rad].
    U : float
        Maximum unbalance torque [N m].
    coulomb : float
        Total Coulomb (sliding) friction torque [N m].
    breakaway : float
        Total static friction torque [N m] (equal to ``coulomb`` without breakaway).
    """

    J: float
    D: float
    U: float
    coulomb: float
    breakaway: float


@dataclass(frozen=True)
class PlantDescription:
    """Everything a plant is built from, each value resolved.

    Attributes
    ----------
    sides : tuple of 2 SideParams
        Motor 1's side and motor 2's.
    coupling : marc.config.Coupling
        The compliant coupling (the bench only).
    actuator : marc.config.Actuator
        Computation delay, current loop and cogging.
    encoder : marc.config.Encoder
        Motor 1's encoder and its dropout fault.
    load_change : marc.config.LoadChange
        The load change fault.
    torque_limit : float
        Peak torque per motor [N m]; the total command is limited to twice this.
    substeps : int
        Physics steps per Tu.
    initial_angle : float or None
        Angle of both rotors at t = 0 [rad] (None: the reference's theta_d(0)).
    initial_velocity : float
        Velocity of both rotors at t = 0 [rad/s].
    disturbances : tuple of (int, Torque)
        External torques: the side (1 or 2) and the torque d(t) [N m].
    """

    sides: tuple[SideParams, SideParams]
    coupling: Coupling
    actuator: Actuator
    encoder: Encoder
    load_change: LoadChange
    torque_limit: float
    substeps: int
    initial_angle: float | None = None
    initial_velocity: float = 0.0
    disturbances: tuple[tuple[int, Torque], ...] = ()

    def torques(self, t: np.ndarray) -> np.ndarray | None:
        """The external torque on each side at the times ``t``.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Times [s].

        Returns
        -------
        ndarray, shape (n, 2), or None
            Side 1's and side 2's torque [N m]; None without disturbances.
        """
        if not self.disturbances:
            return None
        out = np.zeros((len(t), 2))
        for side, d in self.disturbances:
            out[:, side - 1] += d.torque(t)
        return out

    @property
    def totals(self) -> PlantParams:
        """J, D, U and friction of the two sides as one rigid body (eq. 2)."""
        s1, s2 = self.sides
        return PlantParams(J=s1.J + s2.J, D=s1.D + s2.D, U=s1.U + s2.U,
                           coulomb=s1.coulomb + s2.coulomb, breakaway=s1.breakaway + s2.breakaway)

    def scaled(self, J_factor: float, U_factor: float) -> "PlantDescription":
        """Both sides with J and U scaled (a load change).

        Parameters
        ----------
        J_factor, U_factor : float
            New J / old J and new U / old U [-].

        Returns
        -------
        PlantDescription
        """
        return dataclasses.replace(self, sides=tuple(
            dataclasses.replace(s, J=s.J * J_factor, U=s.U * U_factor) for s in self.sides))


def sides_of(cfg: PlantConfig) -> tuple[SideParams, SideParams]:
    """Both sides of a plant section, every value resolved from the totals and
    ``motor1_share`` (unchecked: :func:`describe_plant` checks them).

    Parameters
    ----------
    cfg : marc.config.PlantConfig
        The ``plant`` section.

    Returns
    -------
    tuple of 2 SideParams
    """
    breakaway = cfg.coulomb if cfg.breakaway is None else cfg.breakaway
    out = []
    for side, share in ((cfg.side1, cfg.motor1_share), (cfg.side2, 1.0 - cfg.motor1_share)):
        def pick(name: str, total: float) -> float:
            value = getattr(side, name)
            return share * total if value is None else value
        coulomb = pick("coulomb", cfg.coulomb)
        out.append(SideParams(
            J=pick("J", cfg.J), D=pick("D", cfg.D), U=pick("U", cfg.U), coulomb=coulomb,
            breakaway=(side.breakaway if side.breakaway is not None
                       else max(share * breakaway, coulomb)),
            stribeck_velocity=(side.stribeck_velocity if side.stribeck_velocity is not None
                               else cfg.stribeck_velocity),
            torque_gain=side.torque_gain,
            J_source=(f"plant.side{len(out) + 1}.J", side.J) if side.J is not None
            else ("plant.J", cfg.J)))
    return out[0], out[1]


def describe_plant(cfg: PlantConfig, Tu: float) -> PlantDescription:
    """Resolve a plant section, and check its physics step.

    Parameters
    ----------
    cfg : marc.config.PlantConfig
        The scenario's ``plant`` section (``kind`` is not part of the description).
    Tu : float
        Control period [s]; the physics step is Tu / ``substeps``.

    Returns
    -------
    PlantDescription

    Raises
    ------
    PlantError
        Naming the field if a side's breakaway is below its Coulomb level, or the damping,
        the unbalance or the coupling would make the explicit physics step unstable. Both
        plants are checked whatever ``kind`` says: ``--plant`` and ``marc compare`` run
        either.
    """
    a = cfg.initial.angle_deg
    desc = PlantDescription(sides=sides_of(cfg), coupling=cfg.coupling, actuator=cfg.actuator,
                            encoder=cfg.encoder, load_change=cfg.load_change,
                            torque_limit=cfg.torque_limit, substeps=cfg.substeps,
                            initial_angle=None if a is None else math.radians(a),
                            initial_velocity=cfg.initial.velocity,
                            disturbances=tuple(_torque(d, Tu, f"plant.disturbances[{i}]")
                                               for i, d in enumerate(cfg.disturbances)))
    h = Tu / cfg.substeps
    s1, s2 = desc.sides
    J, D = s1.J + s2.J, s1.D + s2.D
    if h * D / J > 2.5:
        raise PlantError(f"plant.D: {D:g} N m s/rad on J = {J:g} kg m^2 gives D/J * dt = "
                         f"{h * D / J:.3g} > 2.5 at dt = Tu / substeps = {h:g} s (the ideal "
                         f"plant's RK4 goes unstable); raise plant.substeps")
    for n, side in zip((1, 2), desc.sides):
        if h * math.sqrt(side.U / side.J) > 2.0:
            raise PlantError(f"plant.U: side {n}'s {side.U:g} N m on {side.J:g} kg m^2 gives "
                             f"sqrt(U/J) * dt = {h * math.sqrt(side.U / side.J):.3g} > 2 "
                             f"at dt = {h:g} s (explicit gravity goes unstable); raise "
                             f"plant.substeps")
    for n, side in zip((1, 2), desc.sides):
        if side.breakaway < side.coulomb:
            raise PlantError(
                f"plant.side{n}.breakaway: {side.breakaway:g} N m is below the side's Coulomb "
                f"friction {side.coulomb:g} N m (static friction is at least the sliding one)")
    omega = math.sqrt(cfg.coupling.stiffness * (1.0 / s1.J + 1.0 / s2.J))
    if omega * h >= 2.0:
        raise PlantError(
            f"plant.coupling.stiffness: {cfg.coupling.stiffness:g} N m/rad gives "
            f"omega_n * dt = {omega * h:.3g} >= 2 at dt = Tu / substeps = {h:g} s (explicit "
            f"stiffness goes unstable); raise plant.substeps or lower the stiffness")
    return desc


def _torque(cfg: DisturbanceConfig, Tu: float, where: str) -> tuple[int, Torque]:
    """The side and the torque of a ``plant.disturbances`` entry (PlantError naming it)."""
    try:
        if isinstance(cfg, StepTorqueConfig):
            return cfg.side, StepTorque(cfg.amplitude, cfg.time)
        if isinstance(cfg, SineTorqueConfig):
            return cfg.side, SineTorque(cfg.amplitude, cfg.frequency_hz,
                                        math.radians(cfg.phase_deg))
        if isinstance(cfg, NoiseTorqueConfig):
            return cfg.side, NoiseTorque(cfg.rms, tuple(cfg.band_hz), cfg.seed, Tu)
        return cfg.side, TabulatedTorque.from_csv(cfg.table.path, cfg.table.text)
    except ValueError as exc:
        raise PlantError(f"{where}: {exc}") from None


def frictionless(desc: PlantDescription) -> PlantDescription:
    """The same plant without bearing friction (Coulomb and breakaway 0 on both sides).

    Parameters
    ----------
    desc : PlantDescription
        A resolved plant.

    Returns
    -------
    PlantDescription
    """
    return dataclasses.replace(desc, sides=tuple(
        dataclasses.replace(s, coulomb=0.0, breakaway=0.0) for s in desc.sides))


def load_change_time(change: LoadChange, Tu: float) -> float | None:
    """When a plant applies a load change, on its own clock: half a tick before the first
    tick at or after ``change.time`` [s] (safe from the clock's roundoff); None without one.

    Parameters
    ----------
    change : marc.config.LoadChange
        The fault.
    Tu : float
        Control period [s].

    Returns
    -------
    float or None
    """
    return None if change.time is None else (first_tick_at(change.time, Tu) - 0.5) * Tu
