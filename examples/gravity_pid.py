"""PID with gravity compensation: a user controller for marc's `kind: python`.

It uses only marc's public controller interface (reset(context), update(obs)), and no
import from marc at all. The unbalanced discs pull with U sin(theta); the nominal model's U
fed forward at the desired angle takes that load off the PID:

    u = U_nominal sin(theta_d) + PID(theta_d - y)
"""

from __future__ import annotations

import math

from discrete_pid import DiscretePid


class GravityPid:
    """PID by pole placement plus the nominal unbalance torque fed forward.

    Parameters
    ----------
    pole : float
        Closed-loop pole magnitude [rad/s] (the paper: 10 pi).
    derivative_tau : float
        Derivative filter time constant [s].
    """

    signals = ("u_gravity",)            # logged on /<name>/signals every tick

    def __init__(self, pole: float = 10 * math.pi, derivative_tau: float = 1e-3) -> None:
        if not pole > 0 or not derivative_tau > 0:
            raise ValueError(f"pole and derivative_tau must be positive, got {pole}, "
                             f"{derivative_tau}")
        self.pole, self.derivative_tau = pole, derivative_tau

    def reset(self, context) -> None:
        """Design on the nominal model at Ty; clear the state."""
        n = context.nominal
        self.U = n.U
        self.pid = DiscretePid(n.J, n.D, self.pole, context.Ty, self.derivative_tau,
                               context.torque_limit)
        self.u_ff = self.u_fb = self.u_gravity = 0.0

    def update(self, obs) -> float:
        """Gravity feedforward plus PID on a fresh sample [N m]."""
        self.u_gravity = self.u_ff = self.U * math.sin(obs.theta_d)
        if obs.fresh:
            self.u_fb = self.pid(obs.theta_d - obs.y, obs.u)
        return self.u_ff + self.u_fb
