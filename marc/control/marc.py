"""MARC controllers: PTC + multirate nonlinearity compensator (MNC) + PID, optionally adaptive.

Symbols
-------
J, D, U          : model used by the feedforward: nominal, or the RLS estimate (adaptive)
theta_d[k]       : desired angle at tick k; a frame spans ticks k, k+1 (Tr = 2 Tu)
u_PTC, u_MNC     : feedforward torques of the frame's two ticks [N m]
y0               : nominal output, the PID's reference at each tick (Fig. 3)

Algorithm I (Table 1, eq. 13): PTC on the linear part (eq. 3) plus
    u_MNC = [U sin theta_d[k], U sin theta_d[k+2]]
(``mnc_second_sample: 1`` uses theta_d[k+1] for the second entry instead, for comparison).

Algorithm II (eqs. 14-17): at each frame theta_offset = theta_d[k]; the model linearized
there, x' = [[0, 1], [-U cos(theta_offset)/J, -D/J]] x + [0, 1/J] u (eq. 16), is discretized
anew each frame; PTC on the delta states of eq. 17,
    x_d[i] = [0, theta_d'[k]],  x_d[i+1] = [theta_d[k+2] - theta_offset, theta_d'[k+2]],
plus u_MNC = [U sin(theta_offset), U sin(theta_offset) cos(delta theta[k+2])] (eq. 16).

Beyond the paper (``friction: true``): the RLS also estimates the Coulomb torque Fc and
the MNC adds Fc tanh(theta_d'[k] / v_s), Fc tanh(theta_d'[k+2] / v_s) to the frame.

Adaptive variants (eq. 12 and the adaptive forms of eqs. 13, 16) take J, D, U from the
conditional RLS and re-discretize only when the RLS has updated (at most once per T_rls):
Algorithm I its ZOH, Algorithm II the constants of :class:`LinearizedZoh`, the closed form
from which each frame's exact ZOH at theta_offset is evaluated.
"""

from __future__ import annotations

import math

from marc.control.base import Controller
from marc.control.pid import Pid
from marc.control.ptc import LiftedPtc, LinearizedZoh, linear_part
from marc.control.rls import ConditionalRls, TriangularRegressor

__all__ = ["MarcController"]


class MarcController(Controller):
    """Two-degree-of-freedom MARC controller of Fig. 3 (``kind: marc``).

    Parameters
    ----------
    name : str
        Controller name.
    algorithm : {1, 2}
        MNC algorithm (Table 1).
    pid : Pid
        Feedback, discretized at Ty.
    model : tuple of 3 floats
        Nominal J [kg m^2], D [N m s/rad], U [N m] (and the RLS initial estimate).
    Tu : float
        Control period [s] (= Ty; the frame is Tr = 2 Tu).
    mnc_second_sample : {1, 2}
        Algorithm I: tick offset of theta_d in the second MNC entry (eq. 13 as printed: 2).
    rls : ConditionalRls, optional
        Estimator; adaptive when given.
    regressor : TriangularRegressor, optional
        Builds the RLS regressor; required with ``rls``.
    max_step : float, optional
        Start-up remedy: at each estimator call the feedforward model moves toward the RLS
        estimate by at most this fraction of each parameter's initial value (Fc: of 1 % of
        its projection range); None uses the estimate at once (eq. 12).
    """

    uses_frame = True

    def __init__(self, name: str, algorithm: int, pid: Pid, model: tuple[float, float, float],
                 Tu: float, mnc_second_sample: int = 2, rls: ConditionalRls | None = None,
                 regressor: TriangularRegressor | None = None,
                 max_step: float | None = None) -> None:
        super().__init__(name)
        if algorithm not in (1, 2):
            raise ValueError(f"algorithm must be 1 or 2, not {algorithm!r}")
        self.algorithm = algorithm
        self.pid = pid
        self.nominal = tuple(model)
        self.Tu = Tu
        self.mnc_second_sample = mnc_second_sample
        self._mnc_k1 = algorithm == 1 and mnc_second_sample == 1
        self.rls = rls
        self.regressor = regressor
        self.uses_estimate = rls is not None
        self.estimate_delay = regressor.M + 1 if regressor is not None else 0
        self.friction = rls is not None and rls.n == 4
        self.v_s = regressor.friction_velocity if self.friction else 1.0
        self.ptc = LiftedPtc()
        self.u_max = pid.u_max
        self._push = regressor.push if regressor is not None else None
        self._max_delta = None
        if max_step is not None and rls is not None:
            self._max_delta = [max_step * (abs(v) if v else 0.01 * (hi - lo))
                               for v, lo, hi in zip(rls.initial, rls.cfg.lower, rls.cfg.upper)]
        self.reset()

    def reset(self) -> None:
        """Nominal model, cleared PID, RLS and regressor."""
        super().reset()
        self.pid.reset()
        self.J, self.D, self.U = self.nominal
        self.Fc = 0.0
        if self.rls is not None:
            self.rls.reset()
            self.regressor.reset()
            self.J, self.D, self.U = self.rls.estimate[:3]        # the initial estimate
            if self.friction:
                self.Fc = self.rls.estimate[3]
        self._rediscretize()
        self._uff = [0.0, 0.0]
        self._ufc = [0.0, 0.0]
        self._uptc1 = 0.0
        self._y0 = [0.0, 0.0]

    def _rediscretize(self) -> None:
        """New model (nominal or estimate): Algorithm I's ZOH, or Algorithm II's
        interpolant of the per-frame ZOH in w = U cos(theta_offset) / J."""
        if self.algorithm == 1:
            self.ptc.set_model(*linear_part(self.J, self.D, self.Tu))
        else:
            self._linearized = LinearizedZoh(self.J, self.D, self.U, self.Tu)

    def _take_estimate(self) -> bool:
        """Feedforward model from the RLS estimate (rate-limited with ``max_step``); whether
        it changed."""
        est = self.rls.estimate
        if self._max_delta is not None:
            model = [self.J, self.D, self.U, self.Fc][:len(est)]
            est = [m + max(-b, min(b, e - m)) for m, e, b in zip(model, est, self._max_delta)]
        new = (est[0], est[1], est[2], est[3] if self.friction else 0.0)
        changed = new != (self.J, self.D, self.U, self.Fc)
        self.J, self.D, self.U, self.Fc = new
        return changed

    @property
    def estimates(self) -> dict[str, float] | None:
        """Current RLS estimate {J, D, U[, Fc]} (None when not adaptive)."""
        if self.rls is None:
            return None
        return dict(zip(("J", "D", "U", "Fc"), self.rls.estimate))

    def estimator_record(self) -> tuple:
        """(J, D, U[, Fc], kappa, gate (18), updated) after the last :meth:`estimate`."""
        r = self.rls
        return (*r.estimate, r.kappa, r.gate, r.updated)

    def frame(self, theta_d0: float, omega_d0: float, theta_d1: float, omega_d1: float) -> None:
        """Feedforward and nominal outputs of the frame starting now (eqs. 11-17)."""
        U = self.U
        if self.friction:                 # beyond the paper: Fc tanh(theta_d' / v_s), k and k+2
            self._ufc[0] = self.Fc * math.tanh(omega_d0 / self.v_s)
            self._ufc[1] = self.Fc * math.tanh(omega_d1 / self.v_s)
        if self.algorithm == 1:
            u0, u1, y1 = self.ptc.frame(theta_d0, omega_d0, theta_d1, omega_d1)
            self._uff[0] = u0 + U * math.sin(theta_d0)
            self._uff[1] = u1 + U * math.sin(theta_d1)      # eq. 13 (k+2)
            self._uptc1 = u1                                # for the k+1 variant in update()
            self._y0[0], self._y0[1] = theta_d0, y1
            return
        s, c = math.sin(theta_d0), math.cos(theta_d0)
        d11, d12, d21, d22, b1, b2 = self._linearized.at(U * c / self.J)              # eq. 16
        self.ptc.set_model((d11, d12, d21, d22), (b1, b2))
        delta = theta_d1 - theta_d0                                                   # eq. 17
        u0, u1, y1 = self.ptc.frame(0.0, omega_d0, delta, omega_d1)
        self._uff[0] = u0 + U * s
        self._uff[1] = u1 + U * s * math.cos(delta)
        self._y0[0], self._y0[1] = theta_d0, theta_d0 + y1

    def estimate(self, theta_d: float, omega_d: float, alpha_d: float) -> None:
        """RLS step on the window ending at the previous tick; refresh the feedforward model.

        Parameters
        ----------
        theta_d, omega_d, alpha_d : float
            Desired state at the regressor's centre (``estimate_delay`` ticks ago), for the
            gate (18).
        """
        if not self.regressor.ready:
            self.rls.kappa, self.rls.gate, self.rls.updated = 0.0, False, False
            return
        *phi, u = self.regressor.regress()
        updated = self.rls.update(tuple(phi), u, theta_d, omega_d, alpha_d)
        if (updated or self._max_delta is not None) and self._take_estimate():
            self._rediscretize()                                              # eq. 12

    def update(self, j: int, y: float, theta_d: float, fresh: bool) -> float:
        """Feedforward of tick ``j`` of the frame plus PID on y0 - y [N m]."""
        if j == 1 and self._mnc_k1:
            u_ff = self._uptc1 + self.U * math.sin(theta_d)     # MNC at theta_d[k+1]
        else:
            u_ff = self._uff[j]
        if self.friction:
            u_ff += self._ufc[j]
        self.u_ff = u_ff
        if fresh:
            self.u_fb = self.pid.update(self._y0[j] - y, u_ff)
        u = u_ff + self.u_fb
        u_max = self.u_max
        u = -u_max if u < -u_max else (u_max if u > u_max else u)
        if self._push is not None:
            self._push(y, u)
        return u
