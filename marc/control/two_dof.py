"""The MARC controller of Fig. 3 (``kind: marc``): feedforward (PTC + MNC, Algorithm I or
II) plus PID feedback on the nominal output, optionally adaptive (the RLS updates the
feedforward's model, eq. 12).

This module only wires the blocks: :mod:`marc.control.feedforward` (PTC + MNC),
:mod:`marc.control.pid` (feedback) and :mod:`marc.control.adaptive` (RLS). It implements the
public interface of :mod:`marc.control.interface`, like a user's controller.

Beyond the paper (``friction: true``): the RLS also estimates the Coulomb torque Fc and the
feedforward adds Fc tanh(theta_d'[k] / v_s), Fc tanh(theta_d'[k+2] / v_s) to the frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from marc.control.adaptive import AdaptiveEstimator
from marc.control.feedforward import AlgorithmI, AlgorithmII, coulomb_feedforward
from marc.control.interface import Context, EstimatorRecord, Observation
from marc.control.pid import Pid
from marc.control.rls import RlsConfig, TriangularRegressor
from marc.registry.controllers import EstimatorParams
from marc.registry.rates import ticks
from marc.typed import build

__all__ = ["MarcController", "rls_config", "KAPPA_MIN_DEFAULT"]

KAPPA_MIN_DEFAULT = {3: 0.0, 4: 1e-5}
"""Default PE threshold by number of parameters: the paper's kappa > 0 (eq. 8) for J, D, U;
for the friction extension's 4x4 PE matrix (median kappa near 2e-4 along the paper's
trajectory, where the 3x3 one has 2e-3; measured) 1e-5, without which Fc drifts."""


def rls_config(est: EstimatorParams, friction: bool = False) -> RlsConfig:
    """RLS settings from the ``estimator`` block of a marc controller.

    Parameters
    ----------
    est : marc.registry.controllers.EstimatorParams
        The ``estimator`` block of a marc controller.
    friction : bool
        Add the fourth parameter Fc.

    Returns
    -------
    RlsConfig
    """
    names = ("J", "D", "U", "Fc") if friction else ("J", "D", "U")
    return RlsConfig(forgetting=est.forgetting,
                     lambdas=tuple(getattr(est, f"lambda_{n}") for n in names),
                     lam=est.lambda_scalar, p0=tuple(getattr(est, f"p0_{n}") for n in names),
                     inflation=est.inflation,
                     lower=tuple(getattr(est, f"{n}_min") for n in names),
                     upper=tuple(getattr(est, f"{n}_max") for n in names),
                     kappa_min=(est.kappa_min if est.kappa_min is not None
                                else KAPPA_MIN_DEFAULT[len(names)]),
                     window=est.pe_window, theta_min=est.theta_min,
                     omega_min=est.omega_min, alpha_min=est.alpha_min)


class MarcController:
    """Two-degree-of-freedom MARC controller of Fig. 3.

    The parameters are those of :class:`marc.registry.controllers.MarcParams` (the keys of
    a ``kind: marc`` entry), so that ``kind: python`` with ``entry:
    marc.control.two_dof:MarcController`` and the same ``params`` is the same controller.

    Parameters
    ----------
    pole : float
        PID: triple closed-loop pole at -pole [rad/s], placed on the nominal model.
    derivative_tau : float
        PID: derivative filter time constant [s].
    algorithm : {1, 2}
        MNC algorithm (Table 1).
    adaptive : bool
        Update PTC and MNC from the RLS estimates (eq. 12).
    mnc_second_sample : {1, 2}
        Algorithm I: tick offset of theta_d in the second MNC entry (eq. 13 as printed: 2).
    estimator : EstimatorParams or mapping, optional
        RLS settings (a mapping of some of its keys: the others at their defaults).
    friction : bool
        Also estimate and feed forward the Coulomb torque (adaptive only).

    Attributes
    ----------
    u_ff, u_fb : float
        Feedforward and feedback parts of the last command [N m].
    """

    timing_needs = (("Ty", 1, "the PTC of eqs. 9-11 samples the encoder at Tu"),
                    ("Tr", 2, "the frame spans the plant order"))
    """Ty = Tu and Tr = 2 Tu (read by :func:`marc.registry.controllers.check_timing`)."""

    def __init__(self, pole: float = 10 * math.pi, derivative_tau: float = 1e-3,
                 algorithm: int = 1, adaptive: bool = False, mnc_second_sample: int = 2,
                 estimator: EstimatorParams | Mapping[str, Any] | None = None,
                 friction: bool = False) -> None:
        if algorithm not in (1, 2):
            raise ValueError(f"algorithm must be 1 or 2, not {algorithm!r}")
        if not isinstance(estimator, EstimatorParams):
            estimator = build(EstimatorParams, dict(estimator or {}), "estimator")
        self.algorithm = algorithm
        self.pole = pole
        self.derivative_tau = derivative_tau
        self.mnc_second_sample = mnc_second_sample
        self.estimator_config = estimator if adaptive else None
        self.friction = friction and adaptive
        self.u_ff = self.u_fb = 0.0
        if not adaptive:
            self.estimate = None         # no estimator hook: the scheduler skips the call

    def reset(self, context: Context) -> None:
        """Design from the context: PID, feedforward at the nominal (or initial) model, RLS.

        Parameters
        ----------
        context : Context
            Periods, nominal model, torque limit and seed of the run.
        """
        n = context.nominal
        self.pid = Pid.from_poles(n.J, n.D, self.pole, context.Ty, self.derivative_tau,
                                  context.torque_limit)
        self._nr = context.ticks(context.Tr, "Tr")
        self.feedforward = (AlgorithmI(context.Tu, self.mnc_second_sample)
                            if self.algorithm == 1 else AlgorithmII(context.Tu))
        self.adaptive: AdaptiveEstimator | None = None
        self.model = (n.J, n.D, n.U, 0.0)
        est = self.estimator_config
        if est is not None:
            Ty = context.Ty
            initial = (n.J, n.D, n.U, 0.0) if self.friction else (n.J, n.D, n.U)
            regressor = TriangularRegressor(ticks(est.span, Ty, "estimator.span", "Ty"), Ty,
                                            est.friction_velocity if self.friction else 0.0,
                                            max(1, round(2e-3 / Ty)))
            max_step = None if est.max_rate is None else est.max_rate * context.T_rls
            self.adaptive = AdaptiveEstimator(rls_config(est, self.friction), initial,
                                              regressor, max_step)
            self.model = self.adaptive.model
            self.v_s = est.friction_velocity
        self.feedforward.set_model(*self.model[:3])
        self._uff, self._y0 = self.feedforward.u, self.feedforward.y0   # updated in place
        # The RLS gets each tick's sample with the torque applied after it, which the
        # scheduler reports at the next tick (obs.u): the sample waits in _y_held until then.
        self._push = self.adaptive.push if self.adaptive is not None else None
        self._y_held: float | None = None
        self.u_ff = self.u_fb = 0.0

    def hold_model(self, J: float, D: float, U: float) -> None:
        """Stop adapting and feed forward with (J, D, U) from now on (a frozen estimate,
        for a frequency response measured about an operating point).

        Parameters
        ----------
        J, D, U : float
            The model [kg m^2], [N m s/rad], [N m] (eq. 2).
        """
        self.model = (J, D, U, 0.0)
        self.feedforward.set_model(J, D, U)
        self._push = None
        self._y_held = None

    @property
    def kappa_min(self) -> float | None:
        """The PE threshold of eq. 8 the RLS uses (None when not adaptive)."""
        return self.adaptive.rls.cfg.kappa_min if self.adaptive is not None else None

    def estimate(self, obs: Observation) -> EstimatorRecord:
        """RLS step on the window ending at the previous tick; refresh the model (eq. 12).

        Parameters
        ----------
        obs : Observation
            This tick's sample and reference.

        Returns
        -------
        EstimatorRecord
            The estimate and its gates after the call.
        """
        adaptive = self.adaptive
        if self._y_held is not None:
            self._push(self._y_held, obs.u)
            self._y_held = None
        ref = obs.reference(-adaptive.delay)                 # the regressor's centre
        if adaptive.step(ref.theta_d, ref.omega_d, ref.alpha_d):
            self.model = adaptive.model
            self.feedforward.set_model(*self.model[:3])
        return adaptive.record()

    def frame(self, obs: Observation) -> None:
        """Feedforward and nominal outputs of the frame starting now (eqs. 11-17).

        Parameters
        ----------
        obs : Observation
            This tick's sample and reference.
        """
        nr = self._nr
        ahead = obs.reference(nr)
        theta_mid = obs.reference(1).theta_d if self.mnc_second_sample == 1 else 0.0
        ff = self.feedforward
        ff.frame(obs.theta_d, obs.omega_d, ahead.theta_d, ahead.omega_d, theta_mid)
        if self.friction:
            Fc, v_s = self.model[3], self.v_s
            ff.u[0] += coulomb_feedforward(Fc, obs.omega_d, v_s)
            ff.u[1] += coulomb_feedforward(Fc, ahead.omega_d, v_s)

    def update(self, obs: Observation) -> float:
        """Feedforward of this tick of the frame plus PID on y0 - y.

        Parameters
        ----------
        obs : Observation
            This tick's sample and reference.

        Returns
        -------
        float
            Torque command [N m].
        """
        j = obs.k % self._nr
        u_ff = self._uff[j]
        self.u_ff = u_ff
        if obs.fresh:
            self.u_fb = self.pid.update(self._y0[j] - obs.y, u_ff)
        push = self._push
        if push is not None:
            if self._y_held is not None:
                push(self._y_held, obs.u)
            self._y_held = obs.y
        return u_ff + self.u_fb
