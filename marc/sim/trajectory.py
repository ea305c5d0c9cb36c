"""The reference of a scenario: the paper's periodic S-curve (Fig. 6), and
:func:`make_reference`, which builds whichever profile the ``trajectory`` section names.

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

from marc.config.reference import (ChirpConfig, MultisineConfig, QuinticConfig, RampConfig,
                                   ReferenceConfig, SineConfig, StepConfig)
from marc.sim.excitations import Chirp, Multisine
from marc.sim.references import Ramp, Sine, Step
from marc.sim.tabulated import Tabulated

__all__ = ["SCurve", "make_reference", "Reference"]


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

    @property
    def initial(self) -> tuple[float, float]:
        """Angle [rad] and velocity [rad/s] at t = 0: at rest at the start."""
        return self.start, 0.0

    def describe(self) -> dict:
        """The profile and its parameters in SI units (what an external program's hello
        carries, to evaluate the reference ahead of the tick).

        Returns
        -------
        dict
        """
        return {"profile": "quintic", "start": self.start, "amplitude": self.amplitude,
                "move_time": self.move_time, "dwell": self.dwell}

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


Reference = SCurve | Step | Ramp | Sine | Chirp | Multisine | Tabulated
"""Every reference a scenario can name."""


def make_reference(cfg: ReferenceConfig) -> Reference:
    """The reference a ``trajectory`` section describes, its keys converted to SI.

    Parameters
    ----------
    cfg : marc.config.ReferenceConfig
        The section: its ``profile`` says which reference.

    Returns
    -------
    Reference
        With ``sample(t)``, ``period``, ``reversal_times(t_end)`` and ``initial``.

    Raises
    ------
    ValueError
        One line naming the file, the row or the column, for a CSV table that is not one.
    """
    rad = math.radians
    if isinstance(cfg, QuinticConfig):
        return SCurve.from_config(cfg)
    if isinstance(cfg, StepConfig):
        return Step(start=rad(cfg.start_deg), amplitude=rad(cfg.amplitude_deg), time=cfg.time,
                    filter=None if cfg.filter == "none" else cfg.filter,
                    natural_frequency_hz=cfg.natural_frequency_hz, damping=cfg.damping,
                    rise_time=cfg.rise_time)
    if isinstance(cfg, RampConfig):
        return Ramp(start=rad(cfg.start_deg), rate=rad(cfg.rate_deg_per_s), time=cfg.time)
    if isinstance(cfg, SineConfig):
        return Sine(offset=rad(cfg.offset_deg), amplitude=rad(cfg.amplitude_deg),
                    frequency_hz=cfg.frequency_hz, phase=rad(cfg.phase_deg))
    if isinstance(cfg, ChirpConfig):
        return Chirp(offset=rad(cfg.offset_deg), amplitude=rad(cfg.amplitude_deg),
                     f0_hz=cfg.f0_hz, f1_hz=cfg.f1_hz, duration=cfg.duration, method=cfg.method)
    if isinstance(cfg, MultisineConfig):
        return Multisine(offset=rad(cfg.offset_deg), amplitudes=rad(cfg.amplitude_deg),
                         frequencies_hz=cfg.frequencies_hz, seed=cfg.seed, period=cfg.period)
    return Tabulated.from_csv(cfg.table.path, cfg.table.text)
