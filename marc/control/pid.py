"""PID feedback by pole placement on the nominal model (paper section 4.1).

Symbols
-------
J, D   : nominal inertia [kg m^2] and damping [N m s/rad] of G(s) = 1 / (J s^2 + D s)
omega  : closed-loop pole magnitude [rad/s] (paper: 10 pi); all three poles at s = -omega
Kp, Ki, Kd : proportional [N m/rad], integral [N m/(rad s)], derivative [N m s/rad] gains
tau    : derivative filter time constant [s];  T : sampling period Ty [s]

Closed loop of C(s) = Kp + Ki/s + Kd s with G(s):
J s^3 + (D + Kd) s^2 + Kp s + Ki = J (s + omega)^3, so
Kd = 3 J omega - D,  Kp = 3 J omega^2,  Ki = J omega^3.

Discretization at Ty: the integrator and the filtered derivative Kd s / (tau s + 1) by the
bilinear (Tustin) transform; anti-windup by conditional integration: the integrator holds
while the total command (feedforward + feedback) is beyond the torque limit and the error
would drive it further.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from marc.control.interface import Context, Observation

__all__ = ["pid_gains", "Pid", "PidController"]


def pid_gains(J: float, D: float, omega: float) -> tuple[float, float, float]:
    """PID gains placing all three closed-loop poles at ``-omega``.

    Parameters
    ----------
    J : float
        Nominal inertia [kg m^2].
    D : float
        Nominal damping [N m s/rad].
    omega : float
        Pole magnitude [rad/s].

    Returns
    -------
    Kp, Ki, Kd : float
        Gains [N m/rad], [N m/(rad s)], [N m s/rad].
    """
    return 3.0 * J * omega**2, J * omega**3, 3.0 * J * omega - D


@dataclass
class Pid:
    """Discrete PID with filtered derivative and conditional-integration anti-windup.

    Parameters
    ----------
    Kp, Ki, Kd : float
        Gains [N m/rad], [N m/(rad s)], [N m s/rad].
    T : float
        Sampling period [s].
    tau : float
        Derivative filter time constant [s].
    u_max : float
        Total torque limit [N m].
    """

    Kp: float
    Ki: float
    Kd: float
    T: float
    tau: float
    u_max: float

    def __post_init__(self) -> None:
        self._ki = 0.5 * self.Ki * self.T                       # Tustin integrator
        self._ad = (2.0 * self.tau - self.T) / (2.0 * self.tau + self.T)
        self._bd = 2.0 * self.Kd / (2.0 * self.tau + self.T)    # Tustin filtered derivative
        self.reset()

    @classmethod
    def from_poles(cls, J: float, D: float, omega: float, T: float, tau: float,
                   u_max: float) -> "Pid":
        """PID placing the three poles at ``-omega`` [rad/s] on ``1/(J s^2 + D s)``."""
        Kp, Ki, Kd = pid_gains(J, D, omega)
        return cls(Kp, Ki, Kd, T, tau, u_max)

    def reset(self) -> None:
        """Clear the integrator, the derivative filter and the previous error."""
        self.integral = 0.0
        self.derivative = 0.0
        self.e_prev = None

    def update(self, e: float, u_ff: float = 0.0) -> float:
        """Feedback torque for error ``e`` [rad] at one sample.

        Parameters
        ----------
        e : float
            Tracking error reference - measurement [rad].
        u_ff : float
            Feedforward torque added to the output [N m], for the anti-windup test.

        Returns
        -------
        float
            Feedback torque [N m].
        """
        e_prev = e if self.e_prev is None else self.e_prev
        self.derivative = self._ad * self.derivative + self._bd * (e - e_prev)
        integral = self.integral + self._ki * (e + e_prev)
        u = self.Kp * e + integral + self.derivative
        total = u + u_ff
        if (total > self.u_max and e > 0.0) or (total < -self.u_max and e < 0.0):
            u -= integral - self.integral                      # hold the integrator
        else:
            self.integral = integral
        self.e_prev = e
        return u


class PidController:
    """PID feedback alone, on the error theta_d - y (``kind: pid``).

    Parameters
    ----------
    pole : float
        Triple closed-loop pole at -pole [rad/s], placed on the nominal model.
    derivative_tau : float
        Derivative filter time constant [s].

    Attributes
    ----------
    u_ff, u_fb : float
        Feedforward (NaN: PID has none, so it reports none and the figures draw none) and
        feedback torque of the last command [N m].
    """

    def __init__(self, pole: float = 10 * math.pi, derivative_tau: float = 1e-3) -> None:
        self.pole = pole
        self.derivative_tau = derivative_tau
        self.u_ff, self.u_fb = math.nan, 0.0

    def reset(self, context: Context) -> None:
        """Place the poles on the nominal model at Ty; clear the PID state.

        Parameters
        ----------
        context : Context
            Periods, nominal model, torque limit and seed of the run.
        """
        n = context.nominal
        self.pid = Pid.from_poles(n.J, n.D, self.pole, context.Ty, self.derivative_tau,
                                  context.torque_limit)
        self.u_ff, self.u_fb = math.nan, 0.0

    def update(self, obs: Observation) -> float:
        """PID on a fresh sample, the held feedback otherwise.

        Parameters
        ----------
        obs : Observation
            This tick's sample and reference.

        Returns
        -------
        float
            Torque command [N m].
        """
        if obs.fresh:
            self.u_fb = self.pid.update(obs.theta_d - obs.y)
        return self.u_fb
