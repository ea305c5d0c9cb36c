"""A discrete PID placed by pole placement, for the example controllers.

Written against nothing of marc: the same law as the paper's section 4.1. On the nominal
model 1 / (J s^2 + D s) the gains Kp = 3 J w^2, Ki = J w^3, Kd = 3 J w - D put all three
closed-loop poles at s = -w. The integrator and the filtered derivative Kd s / (tau s + 1)
are discretized by Tustin; the integrator holds while the last applied command sat at
the torque limit and the error would drive it further (conditional integration).
"""

from __future__ import annotations


class DiscretePid:
    """PID feedback on the error [rad] -> torque [N m], sampled every T.

    Parameters
    ----------
    J, D : float
        Nominal inertia [kg m^2] and damping [N m s/rad].
    pole : float
        Closed-loop pole magnitude w [rad/s].
    T : float
        Sampling period [s].
    tau : float
        Derivative filter time constant [s].
    limit : float
        Torque limit [N m], for the anti-windup.
    """

    def __init__(self, J: float, D: float, pole: float, T: float, tau: float,
                 limit: float) -> None:
        self.kp, self.ki, self.kd = 3 * J * pole**2, J * pole**3, 3 * J * pole - D
        self.T, self.limit = T, limit
        self.ad = (2 * tau - T) / (2 * tau + T)
        self.bd = 2 * self.kd / (2 * tau + T)
        self.integral = self.derivative = 0.0
        self.e_prev: float | None = None

    def __call__(self, e: float, u_applied: float) -> float:
        """Feedback torque for error ``e`` [rad], given the last applied torque [N m]."""
        e_prev = e if self.e_prev is None else self.e_prev
        self.derivative = self.ad * self.derivative + self.bd * (e - e_prev)
        saturated = abs(u_applied) >= self.limit and e * u_applied > 0
        if not saturated:
            self.integral += 0.5 * self.ki * self.T * (e + e_prev)
        self.e_prev = e
        return self.kp * e + self.integral + self.derivative
