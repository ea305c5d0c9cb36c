"""The controller registry: each built-in kind's parameters, class and timing needs.

Config and control both stand on this module and neither imports the other: the scenario
schema (:mod:`marc.config`) validates a built-in controller's keys against its parameters
record here, and the controller (:mod:`marc.control`) takes the same record, or a plain
mapping of it, as its keyword arguments. Every controller, built-in or a user's, is
constructed ``Class(**params)`` by one path (:func:`marc.sim.build.construct`).

A class may state what timing it needs as a class attribute ``timing_needs``: a tuple of
``(period, ticks, reason)``, e.g. ``(("Tr", 2, "the frame spans the plant order"),)`` for
Tr = 2 Tu; :func:`check_timing` reads it. This module imports no controller code: a
built-in's class is named by its entry string and imported only by :func:`load_class`.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from typing import Any, Literal

from marc.registry.rates import Rates, ticks
from marc.typed import InputError
from marc.typed import spec as _spec

P0_MAX = 1e12
"""Largest initial covariance: P0 = 1e308 overflows the first update (u = nan at 0.12 s)."""

LAMBDA_MIN = 1e-3
"""Smallest forgetting factor: 1e-300 overflows P / lambda on the first update."""

__all__ = ["PidParams", "EstimatorParams", "MarcParams", "Kind", "KINDS", "load_class",
           "check_timing", "MAX_SPAN", "MAX_PE_WINDOW"]

MAX_SPAN = 1.0
"""Longest RLS kernel half-width [s] (its window is held in memory at every tick)."""

MAX_PE_WINDOW = 100_000
"""Longest PE window W of eq. 8 [RLS samples]."""


@dataclass(frozen=True)
class PidParams:
    """PID feedback by pole placement on the nominal model (paper section 4.1).

    Every controller kind has this PID as its feedback part.
    """

    pole: float = _spec("PID: triple closed-loop pole at -pole", "rad/s", "positive",
                        10 * math.pi, bounds=(1e-6, 1e5))
    derivative_tau: float = _spec("PID: time constant of the derivative filter", "s",
                                  "positive", 1e-3, bounds=(1e-9, 1e3))


@dataclass(frozen=True)
class EstimatorParams:
    """Conditional RLS of J, D, U (eqs. 4-8, 18); see :mod:`marc.control.rls`."""

    forgetting: Literal["per_parameter", "scalar"] = _spec(
        "per_parameter: each parameter's variance inflated by (1/lambda_i - 1) inflation per "
        "update (Table 2 factors, see marc.control.rls); scalar: eq. 6 with lambda_scalar",
        default="per_parameter")
    lambda_J: float = _spec("forgetting factor of J (per_parameter, Table 2)", "", "factor",
                            0.995, bounds=(LAMBDA_MIN, 1.0))
    lambda_D: float = _spec("forgetting factor of D (per_parameter, Table 2)", "", "factor",
                            0.950, bounds=(LAMBDA_MIN, 1.0))
    lambda_U: float = _spec("forgetting factor of U (per_parameter, Table 2)", "", "factor",
                            0.900, bounds=(LAMBDA_MIN, 1.0))
    lambda_scalar: float = _spec("forgetting factor of eq. 6 (scalar)", "", "factor", 0.995,
                                 bounds=(LAMBDA_MIN, 1.0))
    # P0 (eq. 6's start): each parameter's Table 2 value as one standard deviation of its
    # prior, for an equation error of about 0.03 N m (the order of the Coulomb torque the
    # model lacks); the paper leaves P0 open, and 100 I throws J, D and U onto their
    # projection bounds on the first update of some plants (docs/reports/robust.md)
    p0_J: float = _spec("initial covariance of J (per torque^2)", "(kg m^2)^2/(N m)^2",
                        "positive", 0.004, bounds=(1e-30, P0_MAX))
    p0_D: float = _spec("initial covariance of D (per torque^2)", "(N m s/rad)^2/(N m)^2",
                        "positive", 0.1, bounds=(1e-30, P0_MAX))
    p0_U: float = _spec("initial covariance of U (per torque^2)", "", "positive", 10.0,
                        bounds=(1e-30, P0_MAX))
    inflation: float = _spec("per_parameter: variance scale s, P_ii += (1/lambda_i - 1) s per "
                             "update", "", "positive", 1e-4)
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
                             "factor", 0.950, bounds=(LAMBDA_MIN, 1.0))
    p0_Fc: float = _spec("initial covariance of Fc (friction only)", "", "positive", 100.0,
                         bounds=(1e-30, P0_MAX))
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
class MarcParams(PidParams):
    """MARC: PTC + MNC (Algorithm I or II) + PID, optionally adaptive (Fig. 3, Table 1)."""

    algorithm: Literal[1, 2] = _spec("MNC algorithm: 1 (eq. 13) or 2 (eqs. 14-17)", default=1)
    adaptive: bool = _spec("update PTC and MNC from the RLS estimates (eq. 12)", default=False)
    mnc_second_sample: Literal[1, 2] = _spec(
        "Algorithm I: tick of theta_d in the second MNC entry, 2 = eq. 13 as printed (k+2), "
        "1 = k+1 for comparison", default=2)
    estimator: EstimatorParams = _spec("conditional RLS (adaptive only)", factory=EstimatorParams)
    friction: bool = _spec("beyond the paper: also estimate the Coulomb torque Fc and feed "
                           "Fc tanh(theta_d' / v_s) forward (adaptive only)", default=False)

    def check(self, where: str) -> None:
        """The checks across fields that need no timing.

        Parameters
        ----------
        where : str
            Dotted path of the controller (``controllers[2]``), for the message.

        Raises
        ------
        marc.typed.InputError
            Naming the field, the value and what was expected.
        """
        if self.friction and not self.adaptive:
            raise InputError(f"{where}.friction: true needs adaptive: true (Fc comes from the "
                             f"RLS)")
        e = self.estimator
        if e.max_rate is not None and not self.adaptive:
            raise InputError(f"{where}.estimator.max_rate: {e.max_rate:g} 1/s needs "
                             f"adaptive: true (it limits how fast the RLS estimate is used)")
        for name in ("J", "D", "U", "Fc"):
            lo, hi = getattr(e, f"{name}_min"), getattr(e, f"{name}_max")
            if not lo < hi:
                raise InputError(f"{where}.estimator.{name}_min: {lo:g} is not below "
                                 f"{name}_max = {hi:g}")
        if e.span > MAX_SPAN:
            raise InputError(f"{where}.estimator.span: {e.span:g} s is longer than "
                             f"{MAX_SPAN:g} s (the kernel is 0.01 s by default)")
        if e.pe_window > MAX_PE_WINDOW:
            raise InputError(f"{where}.estimator.pe_window: {e.pe_window} is more than "
                             f"{MAX_PE_WINDOW} RLS samples")

    def span_ticks(self, Ty: float, where: str) -> int:
        """The RLS kernel's half-width in samples of Ty.

        Parameters
        ----------
        Ty : float
            Encoder sampling period [s].
        where : str
            Dotted path of the controller, for the message.

        Returns
        -------
        int

        Raises
        ------
        marc.typed.InputError
            If ``estimator.span`` is not an integer multiple of Ty.
        """
        return ticks(self.estimator.span, Ty, f"{where}.estimator.span", "timing.Ty")


@dataclass(frozen=True)
class Kind:
    """A built-in controller kind.

    Attributes
    ----------
    name : str
        The ``kind`` key's value.
    entry : str
        ``module:Class`` of its class.
    params : type
        The record of its parameters (the scenario keys beside ``name`` and ``kind``).
    """

    name: str
    entry: str
    params: type


KINDS: dict[str, Kind] = {
    "pid": Kind("pid", "marc.control.pid:PidController", PidParams),
    "marc": Kind("marc", "marc.control.two_dof:MarcController", MarcParams),
}
"""The built-in kinds; ``python`` (a user's class) and ``external`` (a program) name their
own."""


def load_class(entry: str) -> type:
    """The class a ``module:Class`` entry of an importable module names.

    Parameters
    ----------
    entry : str
        For example ``marc.control.pid:PidController``.

    Returns
    -------
    type
    """
    module, _, name = entry.partition(":")
    obj: Any = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def check_timing(cls: type, rates: Rates, kind: str, where: str) -> None:
    """Raise unless the run's periods meet the class's ``timing_needs``.

    Parameters
    ----------
    cls : type
        The controller class; without ``timing_needs`` any timing is fine.
    rates : Rates
        The run's periods in ticks of Tu.
    kind : str
        The controller's kind, for the message.
    where : str
        Dotted path of the controller (``controllers[1]``).

    Raises
    ------
    marc.typed.InputError
        ``controllers[1].kind: marc needs timing.Tr = 2 Tu = 0.0008 s (the frame spans the
        plant order), got Tr = 0.0012 s``.
    """
    for period, n, why in getattr(cls, "timing_needs", ()):
        if rates.count(period) != n:
            want = "timing.Tu" if n == 1 else f"{n} Tu = {n * rates.Tu:g} s"
            got = rates.count(period) * rates.Tu
            raise InputError(f"{where}.kind: {kind} needs timing.{period} = {want} ({why}), "
                             f"got {period} = {got:g} s")
