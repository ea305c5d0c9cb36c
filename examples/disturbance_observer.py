"""A disturbance observer (DOB) with inverse-model feedforward: a user controller for marc's
`kind: python`, using only marc's public controller interface and no import from marc.

The nominal model J theta'' + D theta' = u - d lumps everything else (the discs'
U sin(theta), friction, model error) into a disturbance d. The observer recovers it from the
torque applied and the encoder through a low-pass Q(s) = wq^2 / (s + wq)^2:

    d_hat = Q(s) u - Q(s) (J s^2 + D s) y

and the command adds it back to the nominal model's inverse and a PID:

    u = J theta_d'' + D theta_d' + PID(theta_d - y) + d_hat

so, below wq, the loop sees the nominal double integrator the PID was placed on and the
feedforward that model needs. Q u is discretized exactly (the torque is held over each
tick, so ZOH) and is driven by the torque applied at the previous tick (obs.u);
Q (J s^2 + D s) y by Tustin. scipy does the discretization.
"""

from __future__ import annotations

import math

from scipy.signal import cont2discrete

from discrete_pid import DiscretePid


class Biquad:
    """A second-order discrete filter in direct form, fed one sample at a time.

    Parameters
    ----------
    num, den : sequence of 3 floats
        Coefficients of z^0, z^-1, z^-2 (den[0] = 1).
    """

    def __init__(self, num, den) -> None:
        self.b0, self.b1, self.b2 = (float(v) for v in num)
        _, self.a1, self.a2 = (float(v) for v in den)
        self.x1 = self.x2 = self.y1 = self.y2 = 0.0

    def __call__(self, x: float) -> float:
        """Output for input ``x``."""
        y = (self.b0 * x + self.b1 * self.x1 + self.b2 * self.x2
             - self.a1 * self.y1 - self.a2 * self.y2)
        self.x2, self.x1, self.y2, self.y1 = self.x1, x, self.y1, y
        return y


class DisturbanceObserver:
    """Inverse-model feedforward + PID + disturbance observer on the nominal model.

    Parameters
    ----------
    pole : float
        PID closed-loop pole magnitude [rad/s].
    derivative_tau : float
        PID derivative filter time constant [s].
    bandwidth : float
        Observer bandwidth wq [rad/s] (the double pole of Q).
    """

    signals = ("d_hat",)                # the disturbance estimate [N m], logged every tick

    def __init__(self, pole: float = 10 * math.pi, derivative_tau: float = 1e-3,
                 bandwidth: float = 200.0) -> None:
        for name, value in (("pole", pole), ("derivative_tau", derivative_tau),
                            ("bandwidth", bandwidth)):
            if not value > 0:
                raise ValueError(f"{name} must be positive, got {value!r}")
        self.pole, self.derivative_tau, self.bandwidth = pole, derivative_tau, bandwidth

    def reset(self, context) -> None:
        """Design the PID and discretize the observer at Tu; clear the state."""
        if abs(context.Ty - context.Tu) > 1e-12:
            raise ValueError("the observer needs an encoder sample every tick (Ty = Tu)")
        n, T, wq = context.nominal, context.Tu, self.bandwidth
        self.J, self.D = n.J, n.D
        self.pid = DiscretePid(n.J, n.D, self.pole, T, self.derivative_tau,
                               context.torque_limit)
        den = [1.0, 2 * wq, wq * wq]
        num_u, den_u, _ = cont2discrete(([wq * wq], den), T, method="zoh")
        num_y, den_y, _ = cont2discrete(([n.J * wq * wq, n.D * wq * wq, 0.0], den), T,
                                        method="bilinear")
        # ZOH of a strictly proper Q: y[k] = b1 u[k-1] + b2 u[k-2] - ...; obs.u is u[k-1],
        # so the filter is fed it with the coefficients shifted by one tick
        b0, b1, b2 = num_u[0]
        assert abs(b0) < 1e-12 * abs(b1), "Q must be strictly proper"
        self.q_u, self.q_y = Biquad((b1, b2, 0.0), den_u), Biquad(num_y[0], den_y)
        self.y0: float | None = None
        self.d_hat = self.u_ff = self.u_fb = 0.0

    def update(self, obs) -> float:
        """Observer step, then feedforward + PID + d_hat [N m]."""
        if self.y0 is None:
            self.y0 = obs.y                  # the observer sees y relative to the start
        self.d_hat = self.q_u(obs.u) - self.q_y(obs.y - self.y0)
        self.u_ff = self.J * obs.alpha_d + self.D * obs.omega_d
        self.u_fb = self.pid(obs.theta_d - obs.y, obs.u)
        return self.u_ff + self.u_fb + self.d_hat
