"""Reference trajectory: the paper's periodic S-curve (Fig. 6).

Symbols
-------
theta_d : desired angle [rad]; omega_d = d theta_d/dt [rad/s]; alpha_d = d2 theta_d/dt2 [rad/s^2]
A       : signed travel of one move [rad]
T       : duration of one move [s]; dwell: rest at each end [s]

One period is: move start -> start + A in T (quintic minimum-jerk profile
s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, zero velocity and acceleration at both ends), dwell,
move back in T, dwell. With the defaults (0 -> 90 deg in 1 s, no dwell) the period is 2 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SCurve"]


@dataclass(frozen=True)
class SCurve:
    """Periodic quintic point-to-point motion with analytic derivatives.

    Parameters
    ----------
    start : float
        Start and return angle [rad].
    amplitude : float
        Signed travel of each move [rad].
    move_time : float
        Duration of one move [s].
    dwell : float
        Rest at each end of a move [s].
    """

    start: float = 0.0
    amplitude: float = math.pi / 2
    move_time: float = 1.0
    dwell: float = 0.0

    @classmethod
    def from_config(cls, cfg) -> "SCurve":
        """Build from a scenario's trajectory section (degrees converted here).

        Parameters
        ----------
        cfg : marc.config.TrajectoryConfig
            The ``trajectory`` section.

        Returns
        -------
        SCurve
        """
        return cls(start=math.radians(cfg.start_deg), amplitude=math.radians(cfg.amplitude_deg),
                   move_time=cfg.move_time, dwell=cfg.dwell)

    @property
    def period(self) -> float:
        """Period of the motion [s]."""
        return 2.0 * (self.move_time + self.dwell)

    def reversal_times(self, t_end: float) -> np.ndarray:
        """Instants in (0, t_end) where the motion restarts in the opposite direction [s].

        These are the starts of every move but the first: n (move_time + dwell), n >= 1.

        Parameters
        ----------
        t_end : float
            End of the run [s].

        Returns
        -------
        ndarray
            The instants [s], ascending.
        """
        step = self.move_time + self.dwell
        times = step * np.arange(1, math.ceil(t_end / step) + 1)
        return times[times < t_end]

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the reference at times ``t``.

        Parameters
        ----------
        t : ndarray, shape (n,)
            Times [s], any real values (the motion is periodic).

        Returns
        -------
        theta_d, omega_d, alpha_d : ndarray, shape (n,)
            Angle [rad], velocity [rad/s] and acceleration [rad/s^2].
        """
        t = np.asarray(t, dtype=float)
        T, half = self.move_time, self.move_time + self.dwell
        phase = np.mod(t, self.period)
        back = phase >= half                      # second half of the period: move back
        local = np.where(back, phase - half, phase)
        tau = np.clip(local / T, 0.0, 1.0)        # dwell: tau held at 1
        moving = local < T
        s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = np.where(moving, 30.0 * tau**2 * (1.0 - tau) ** 2 / T, 0.0)
        dds = np.where(moving, 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T**2, 0.0)
        sign = np.where(back, -1.0, 1.0)
        theta = self.start + self.amplitude * np.where(back, 1.0 - s, s)
        return theta, sign * self.amplitude * ds, sign * self.amplitude * dds
